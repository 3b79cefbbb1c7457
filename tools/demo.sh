#!/usr/bin/env bash
# The main job on a sample, through the real system: a synthetic rough casting (reference mesh, a 600k-point
# scan in a random pose, ground truth) is generated, a cell of the five services is started on loopback,
# the casting is submitted with deflashctl as the MES would, followed to the end, and its results fetched:
# the report, the flash cloud, the images and the ABB RAPID program. The audit recorder keeps everything
# that crossed the bus; after the cell is stopped, the recording is verified and the job's history shown.
# Then the loop is closed in one process: the casting is ground in the simulator with one stretch left
# under-ground, verified (not passed: a re-grind plan over that stretch), re-ground by the plan and
# verified again (passed).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
synth="$root/build/tools/synth-casting/deflash-synth-casting"
ctl="$root/build/tools/deflashctl/deflashctl"
audit="$root/build/tools/deflash-audit/deflash-audit"
for tool in "$synth" "$ctl" "$audit"; do
  [ -x "$tool" ] || { echo "demo: $tool is missing; run tools/build.sh first" >&2; exit 1; }
done
out="$root/out/demo"
state="$out/cell"
rm -rf "$out/result"
mkdir -p "$out/models"

"$synth" --out "$out/casting" --seed 7
cp "$out/casting/reference.ply" "$out/models/CASTING-7.ply"   # the model library: <part number>.ply

"$root/deploy/cell" up --state-dir "$state" --data-root "$out" --model-library "$out/models" --record "$out/audit"
trap '"$root/deploy/cell" down --state-dir "$state" >/dev/null' EXIT
export DEFLASH_CELL_DIR="$state"   # deflashctl finds the cell's bus here (default: <checkout>/.cell)

job=$("$ctl" submit --part CASTING-7 --scan "$out/casting/scan.pcd")
echo "demo: submitted job $job"
"$ctl" watch "$job"
"$ctl" result "$job" --out "$out/result" >/dev/null
"$root/deploy/cell" down --state-dir "$state" >/dev/null   # the recorder closes its file
trap - EXIT
echo "demo: the audit recording of job $job:"
"$audit" job "$job" --dir "$out/audit" | sed 's/^/  /'
"$audit" verify "$out/audit" | tail -n 1 | sed 's/^/demo: /'
grind="$root/build/tools/synth-grind/deflash-synth-grind"
deflash="$root/build/tools/deflash/deflash"
if [ -x "$grind" ] && [ -x "$deflash" ]; then
  "$grind" --casting "$out/casting" --scan "$out/casting/scan.pcd" --of "$out/result" --out "$out/ground-1" \
    --under-ground-at-top 12:0.3 --refixture | sed 's/^/demo: grind 1: /'
  "$deflash" verify --reference "$out/casting/reference.ply" --scan "$out/ground-1/scan.pcd" --of "$out/result" \
    --out "$out/verify-1" | sed 's/^/demo: verify 1: /' || [ "$?" -eq 3 ]   # 3: not passed, a re-grind plan
  "$grind" --casting "$out/casting" --scan "$out/ground-1/scan.pcd" --of "$out/verify-1" --out "$out/ground-2" --seed 2 \
    | sed 's/^/demo: re-grind: /'
  "$deflash" verify --reference "$out/casting/reference.ply" --scan "$out/ground-2/scan.pcd" --of "$out/verify-1" \
    --out "$out/verify-2" | sed 's/^/demo: verify 2: /'
  echo "demo: verified  $out/verify-1/verify.json (re-grind plan) $out/verify-2/verify.json (passed), residual.png in each"
fi
echo "demo: report    $out/result/report.json"
echo "demo: flash     $out/result/flash.ply (flash points with their height in mm, scan frame)"
echo "demo: images    $out/result/heightmap.png $out/result/path.png"
echo "demo: program   $out/result/program.mod (ABB RAPID, robot base frame, calibration deploy/config/calibration.example.yaml)"
echo "demo: audit     $out/audit (MCAP files: deflash-audit info|verify|job, deflash-replay)"
echo "demo: the true pose and flash are in $out/casting/truth.json; service logs in $state/logs"
