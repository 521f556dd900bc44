#!/usr/bin/env bash
# Installs libconsim for C and C++ projects (the README's install command):
#   scripts/install.sh [PREFIX]        (or PREFIX=... scripts/install.sh; default /usr/local)
# Builds the release libraries (cargo, crate consim-ffi) and installs under DESTDIR/PREFIX:
#   include/consim.h
#   LIBDIR/libconsim.a                                 static library (no Rust std inside)
#   LIBDIR/libconsim.so.<ABI>.<VERSION>                shared library, SONAME libconsim.so.<ABI>
#   LIBDIR/libconsim.so.<ABI> -> libconsim.so.<ABI>.<VERSION>, LIBDIR/libconsim.so -> .so.<ABI>
#   LIBDIR/pkgconfig/consim.pc                         pkg-config (shared by default;
#                                                      ${staticlib} names the archive)
#   LIBDIR/cmake/consim/consimConfig.cmake             find_package(consim CONFIG):
#   LIBDIR/cmake/consim/consimConfigVersion.cmake        consim::static, consim::shared
# Environment: PREFIX (absolute), LIBDIR (relative to PREFIX, default lib), DESTDIR (staging
# root prepended to every installed path, not to the paths written into the files).
# The native libraries the static library needs are taken from the toolchain
# (`--print native-static-libs`) and written into consim.pc and the CMake package.
set -euo pipefail
cd "$(dirname "$0")/.."

PREFIX=${1:-${PREFIX:-/usr/local}}
LIBDIR=${LIBDIR:-lib}
DESTDIR=${DESTDIR:-}
case $PREFIX in /*) ;; *) echo "install: PREFIX must be an absolute path (got '$PREFIX')" >&2; exit 2 ;; esac
case $LIBDIR in /* | '' | *..*) echo "install: LIBDIR must be relative to PREFIX (got '$LIBDIR')" >&2; exit 2 ;; esac
PREFIX=${PREFIX%/}

header=include/consim.h
macro() { sed -n "s/^#define $1 \([0-9][0-9]*\)\$/\1/p" "$header"; }
ABI=$(macro CONSIM_ABI_VERSION)
VERSION="$(macro CONSIM_VERSION_MAJOR).$(macro CONSIM_VERSION_MINOR).$(macro CONSIM_VERSION_PATCH)"
case "$ABI.$VERSION" in *[!0-9.]* | .* | *..*) echo "install: version macros not found in $header" >&2; exit 1 ;; esac

echo "install: building libconsim $VERSION (ABI $ABI), release"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! cargo rustc --release -q -p consim-ffi -- --print native-static-libs 2>"$log"; then
  cat "$log" >&2
  exit 1
fi
# "note: native-static-libs: -lfoo -lbar" (an empty list when none is needed).
if ! grep -q '^note: native-static-libs:' "$log"; then
  echo "install: cargo printed no native-static-libs line" >&2
  exit 1
fi
NATIVE=$(sed -n 's/^note: native-static-libs: *//p' "$log" | head -1 | sed 's/ *$//')
echo "install: native libraries of libconsim.a (--print native-static-libs): ${NATIVE:-none}"

TD=$(cargo metadata --no-deps --format-version 1 | sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')
BUILT=$TD/release
for f in libconsim.a libconsim.so; do
  [ -f "$BUILT/$f" ] || { echo "install: $BUILT/$f was not built" >&2; exit 1; }
done

inc=$DESTDIR$PREFIX/include
lib=$DESTDIR$PREFIX/$LIBDIR
real=libconsim.so.$ABI.$VERSION
install -d "$inc" "$lib/pkgconfig" "$lib/cmake/consim"
install -m 644 "$header" "$inc/consim.h"
install -m 644 "$BUILT/libconsim.a" "$lib/libconsim.a"
install -m 755 "$BUILT/libconsim.so" "$lib/$real"
ln -sfn "$real" "$lib/libconsim.so.$ABI"
ln -sfn "libconsim.so.$ABI" "$lib/libconsim.so"

cat >"$lib/pkgconfig/consim.pc" <<EOF
prefix=$PREFIX
libdir=\${prefix}/$LIBDIR
includedir=\${prefix}/include
staticlib=\${libdir}/libconsim.a
abi=$ABI

Name: consim
Description: Learn a driver's reward from preference answers; driving scenarios; Bayesian dynamics models
Version: $VERSION
Cflags: -I\${includedir}
Libs: -L\${libdir} -lconsim
Libs.private: $NATIVE
EOF

# From LIBDIR/cmake/consim back up to PREFIX, so the package is relocatable.
up=$(awk -F/ '{ for (i = 1; i <= NF; i++) printf "/.." }' <<<"$LIBDIR/cmake/consim")
cmake_native=$(tr ' ' ';' <<<"$NATIVE")
cat >"$lib/cmake/consim/consimConfig.cmake" <<EOF
# CMake package of libconsim $VERSION (ABI $ABI), written by scripts/install.sh.
#   find_package(consim CONFIG REQUIRED)
#   target_link_libraries(app PRIVATE consim::static)   # or consim::shared
# Both targets carry the include directory; consim::static its native libraries too.
get_filename_component(_consim_prefix "\${CMAKE_CURRENT_LIST_DIR}$up" ABSOLUTE)
set(consim_ABI_VERSION $ABI)
if(NOT TARGET consim::static)
  add_library(consim::static STATIC IMPORTED)
  set_target_properties(consim::static PROPERTIES
    IMPORTED_LOCATION "\${_consim_prefix}/$LIBDIR/libconsim.a"
    INTERFACE_INCLUDE_DIRECTORIES "\${_consim_prefix}/include"
    INTERFACE_LINK_LIBRARIES "$cmake_native")
endif()
if(NOT TARGET consim::shared)
  add_library(consim::shared SHARED IMPORTED)
  set_target_properties(consim::shared PROPERTIES
    IMPORTED_LOCATION "\${_consim_prefix}/$LIBDIR/$real"
    IMPORTED_SONAME "libconsim.so.$ABI"
    INTERFACE_INCLUDE_DIRECTORIES "\${_consim_prefix}/include")
endif()
unset(_consim_prefix)
EOF

cat >"$lib/cmake/consim/consimConfigVersion.cmake" <<EOF
# Version check of find_package(consim <version>): until 1.0 (the ABI is not stable) the
# same major and minor version is required, and at least the requested patch level.
set(PACKAGE_VERSION "$VERSION")
set(PACKAGE_VERSION_COMPATIBLE FALSE)
if(NOT PACKAGE_FIND_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
elseif(PACKAGE_FIND_VERSION_MAJOR EQUAL $(macro CONSIM_VERSION_MAJOR)
   AND (PACKAGE_FIND_VERSION_MAJOR GREATER 0 OR PACKAGE_FIND_VERSION_MINOR EQUAL $(macro CONSIM_VERSION_MINOR))
   AND NOT PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
endif()
if(PACKAGE_FIND_VERSION VERSION_EQUAL PACKAGE_VERSION)
  set(PACKAGE_VERSION_EXACT TRUE)
endif()
EOF

echo "install: installed under ${DESTDIR}${PREFIX}: include/consim.h, $LIBDIR/{libconsim.a,$real," \
  "libconsim.so.$ABI,libconsim.so}, $LIBDIR/pkgconfig/consim.pc, $LIBDIR/cmake/consim/"
