#!/usr/bin/env bash
# Configures and builds deflash. Usage: tools/build.sh [release|sanitize]
#   release   build/        Release, the default
#   sanitize  build-asan/   AddressSanitizer + UndefinedBehaviorSanitizer, for tests: the libraries, the services
#                           and every test that runs no program of tools/ (those run in the Release build)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
flavour=${1:-release}
case "$flavour" in
  release)  dir="$root/build";      flags=(-DCMAKE_BUILD_TYPE=Release) ;;
  sanitize) dir="$root/build-asan"; flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEFLASH_SANITIZE=ON -DDEFLASH_TOOLS=OFF) ;;
  *) echo "build.sh: unknown flavour '$flavour' (release or sanitize)" >&2; exit 2 ;;
esac
cmake -S "$root" -B "$dir" -G Ninja -DDEFLASH_ONLY= "${flags[@]}" >/dev/null
cmake --build "$dir" -j "$(nproc)"
