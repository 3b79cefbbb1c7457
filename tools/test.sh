#!/usr/bin/env bash
# Sets up and runs every test: the Release build, then under ASan + UBSan every test that runs no program
# of tools/ (the multi-process tests of the cell, the recorder and the command lines run once, in Release).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
jobs=$(nproc)
"$root/tools/install-deps.sh"

"$root/tools/build.sh" release
ctest --test-dir "$root/build" --output-on-failure -j "$jobs"

"$root/tools/build.sh" sanitize
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir "$root/build-asan" --output-on-failure -j "$jobs"
