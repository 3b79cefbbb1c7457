#!/usr/bin/env bash
# Sets up and runs every test: the Release build, then the same suite under ASan + UBSan.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
jobs=$(nproc)
"$root/tools/install-deps.sh"

"$root/tools/build.sh" release
ctest --test-dir "$root/build" --output-on-failure -j "$jobs"

"$root/tools/build.sh" sanitize
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir "$root/build-asan" --output-on-failure -j "$jobs"
