#!/usr/bin/env bash
# The bus round trip of the foundation: a generated
# 600k-point laser-profile scan is written as an organized PCD file, published Draco-compressed by one
# process, received by another over loopback DDS, decoded, written out, and compared point by point with
# the original against the codec's error bound.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cloud="$root/build/tools/cloud/deflash-cloud"
out="$root/out/demo"
[ -x "$cloud" ] || { echo "demo: $cloud is missing; run tools/build.sh first" >&2; exit 1; }
mkdir -p "$out"
export CYCLONEDDS_URI="file://$root/deploy/cyclonedds/loopback.xml"
job="demo-$(date +%Y%m%d-%H%M%S)-$$"

"$cloud" synth --out "$out/scan.pcd"
"$cloud" receive --job "$job" --out "$out/received.pcd" --timeout 60 > "$out/receive.log" 2>&1 &
receiver=$!
trap 'kill $receiver 2>/dev/null || true' EXIT
"$cloud" send "$out/scan.pcd" --job "$job" --timeout 60
wait "$receiver" || { cat "$out/receive.log" >&2; exit 1; }
trap - EXIT
cat "$out/receive.log"
"$cloud" compare "$out/scan.pcd" "$out/received.pcd"
echo "demo: the scan is in $out/scan.pcd, what came over the bus in $out/received.pcd"
