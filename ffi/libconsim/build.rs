//! Link arguments of the shared library on Linux: the SONAME `libconsim.so.<ABI>` (the ABI
//! version of `ffi/src/version.rs`, so a program linked against one ABI never loads another),
//! the C library the panic handler calls, and `--no-undefined` so that any symbol left
//! unresolved (a Rust runtime symbol such as `rust_eh_personality`) fails the build instead
//! of the program's start-up.

#[allow(dead_code)]
#[path = "../src/version.rs"]
mod version;

fn main() {
    println!("cargo:rerun-if-changed=../src/version.rs");
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        let abi = version::CONSIM_ABI_VERSION;
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libconsim.so.{abi}");
        println!("cargo:rustc-cdylib-link-arg=-Wl,--no-undefined");
        println!("cargo:rustc-cdylib-link-arg=-lc");
    }
}
