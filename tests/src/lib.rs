//! Shared helpers of the host-side test suite (`tests/tests/*.rs`).

/// The workspace root (parent of this crate's directory).
pub fn workspace_root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests crate lives inside the workspace")
        .to_path_buf()
}

/// Builds libconsim (release) and `examples_c/build/consim_demo` with
/// `make -C examples_c lib build/consim_demo`, once per test process (tests running it while
/// another rebuilds it would fail with "text file busy"), and returns the program's path.
pub fn consim_demo() -> std::path::PathBuf {
    static BUILT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let root = workspace_root();
    let ok = *BUILT.get_or_init(|| {
        std::process::Command::new("make")
            .args(["-s", "-C", "examples_c", "lib", "build/consim_demo"])
            .current_dir(&root)
            .status()
            .is_ok_and(|s| s.success())
    });
    assert!(ok, "building consim_demo failed");
    root.join("examples_c/build/consim_demo")
}
