#!/usr/bin/env bash
# The main job on a sample: a synthetic rough casting (reference mesh, 600k-point scan in a random pose,
# and its ground truth) is generated, then `deflash run` registers the reference to the scan, measures
# the flash and fits the grinding path. The outputs land in out/demo/run.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
synth="$root/build/tools/synth-casting/deflash-synth-casting"
deflash="$root/build/tools/deflash/deflash"
for tool in "$synth" "$deflash"; do
  [ -x "$tool" ] || { echo "demo: $tool is missing; run tools/build.sh first" >&2; exit 1; }
done
out="$root/out/demo"
rm -rf "$out/run"
mkdir -p "$out"

"$synth" --out "$out/casting" --seed 7
"$deflash" run --reference "$out/casting/reference.ply" --scan "$out/casting/scan.pcd" --out "$out/run"
echo "demo: report $out/run/report.json, flash $out/run/flash.ply, images $out/run/heightmap.png and $out/run/path.png"
echo "demo: the true pose and flash are in $out/casting/truth.json"
