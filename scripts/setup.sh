#!/usr/bin/env bash
# Installs what the tests and the main program need, only when missing, at pinned versions:
# Debian packages (C toolchain checks, Cortex-M cross compiler, QEMU, valgrind, cmake and
# pkg-config for the packaging checks, Chromium and chromedriver for the browser test of
# consim-ask), rustup targets for the MCU builds, a nightly
# toolchain for fuzzing, and cargo-fuzz.
# Safe to run repeatedly; prints what it installs.
set -euo pipefail

need_apt=()
command -v cc >/dev/null || need_apt+=(gcc)
command -v c++ >/dev/null || need_apt+=(g++)
command -v make >/dev/null || need_apt+=(make)
command -v valgrind >/dev/null || need_apt+=(valgrind)
command -v arm-none-eabi-gcc >/dev/null || need_apt+=(gcc-arm-none-eabi)
[ -e /usr/lib/arm-none-eabi/newlib/libc.a ] || [ -e /usr/lib/arm-none-eabi/lib/libc.a ] || need_apt+=(libnewlib-arm-none-eabi)
command -v qemu-system-arm >/dev/null || need_apt+=(qemu-system-arm)
command -v cmake >/dev/null || need_apt+=(cmake)
command -v pkg-config >/dev/null || need_apt+=(pkg-config)
# The headless-browser test of consim-ask (ask/tests/browser.rs).
command -v chromium >/dev/null || need_apt+=(chromium)
command -v chromedriver >/dev/null || need_apt+=(chromium-driver)
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${need_apt[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
fi

installed_targets=$(rustup target list --installed)
for t in thumbv7em-none-eabihf thumbv7m-none-eabi; do
  if ! grep -qx "$t" <<<"$installed_targets"; then
    echo "setup: rustup target add $t"
    rustup target add "$t"
  fi
done

if ! rustup toolchain list | grep -q '^nightly'; then
  echo "setup: installing the nightly toolchain (fuzzing)"
  rustup toolchain install nightly --profile minimal
fi

nightly_components=$(rustup component list --toolchain nightly --installed 2>/dev/null || true)
for c in miri rust-src llvm-tools; do
  if ! grep -q "^$c" <<<"$nightly_components"; then
    echo "setup: rustup component add $c --toolchain nightly"
    rustup component add "$c" --toolchain nightly
  fi
done

CARGO_FUZZ_VERSION=0.13.2
if ! command -v cargo-fuzz >/dev/null; then
  echo "setup: cargo install cargo-fuzz $CARGO_FUZZ_VERSION (takes a few minutes once)"
  cargo install cargo-fuzz --locked --version "$CARGO_FUZZ_VERSION"
fi
echo "setup: ok"
