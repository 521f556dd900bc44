#!/usr/bin/env bash
# Regenerates include/consim.h from the ffi crate with the pinned cbindgen (a dev-dependency of
# consim-tests, so nothing needs installing). CI checks the committed header with the same test.
set -euo pipefail
cd "$(dirname "$0")/.."
CONSIM_BLESS=1 cargo test -q -p consim-tests --test header committed_header_matches_generated
echo "include/consim.h regenerated"
