#!/usr/bin/env bash
# The newcomer's first command: installs what deflash needs, builds it, and runs the main job on a sample.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/tools/install-deps.sh"
"$root/tools/build.sh" release
"$root/tools/demo.sh"
