#!/usr/bin/env bash
# Pipeline speed benchmark: `deflash run` over scan sizes, and the Open3D 0.16 peer (open3d_peer.py) on
# the 600k-point case in the same run. Prints markdown tables (see README.md beside this file).
#
#   tools/bench/pipeline/run.sh [BUILD_DIR]      (default BUILD_DIR: <source>/build, as tools/build.sh makes it)
#
# Environment (defaults in brackets):
#   SIZES            scan sizes, points                          [100000 300000 600000 1000000 3000000]
#   REFERENCE_POINTS points sampled on the reference             [200000]
#   REPS             deflash runs per size (median reported)     [3]
#   PEER_SIZE        scan size the Open3D peer runs on           [600000]   (empty: no peer)
#   PEER_REPS        Open3D peer runs (median reported)          [3]
#   REFERENCE        reference file in the generated directory   [reference_points.ply]   (reference.ply: the mesh)
#   SEED             generator seed (one casting for all sizes)  [1]
#   GEN_ARGS         extra generator arguments, e.g. "--top-only"
#   CPUS             pin every run to these CPUs with taskset, e.g. "0,1"   [not pinned]
#   WORK             directory for inputs and outputs            [a temporary one, removed at exit]
#   DEFLASH, SYNTH   the binaries          [$BUILD_DIR/tools/deflash/deflash, .../synth-casting/deflash-synth-casting]
#   PYTHON           the interpreter that has Open3D 0.16        [/usr/bin/python3 (Debian python3-open3d)]
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source_dir=$(cd "$here/../../.." && pwd)
build_dir=${1:-$source_dir/build}
deflash=${DEFLASH:-$build_dir/tools/deflash/deflash}
synth=${SYNTH:-$build_dir/tools/synth-casting/deflash-synth-casting}
python=${PYTHON:-/usr/bin/python3}
sizes=${SIZES:-100000 300000 600000 1000000 3000000}
reference_points=${REFERENCE_POINTS:-200000}
reps=${REPS:-3}
peer_size=${PEER_SIZE-600000}
peer_reps=${PEER_REPS:-3}
reference_name=${REFERENCE:-reference_points.ply}
seed=${SEED:-1}
read -r -a gen_args <<<"${GEN_ARGS:-}"

fail() { echo "run.sh: $*" >&2; exit 2; }
[[ -x $deflash ]] || fail "$deflash not built (cmake --build $build_dir --target deflash), or set DEFLASH"
[[ -x $synth ]] || fail "$synth not built (cmake --build $build_dir --target deflash-synth-casting), or set SYNTH"
[[ -x /usr/bin/time ]] || fail "/usr/bin/time missing (Debian package: time)"
[[ $reps =~ ^[1-9][0-9]*$ ]] || fail "REPS must be a positive integer, is '$reps'"
[[ $peer_reps =~ ^[1-9][0-9]*$ ]] || fail "PEER_REPS must be a positive integer, is '$peer_reps'"
for n in $sizes $reference_points $peer_size; do
  [[ $n =~ ^[1-9][0-9]*$ ]] || fail "sizes must be positive integers, got '$n'"
done
if [[ -n $peer_size ]]; then
  "$python" -c 'import open3d, numpy, scipy, cv2' 2>/dev/null ||
    fail "$python lacks open3d/numpy/scipy/cv2 (apt-get install python3-open3d python3-scipy python3-opencv)"
fi
# The generator's flags may change: check the ones used here before spending minutes on anything.
help=$("$synth" --help 2>&1) || fail "$synth --help failed: $help"
for flag in --out --seed --scan-points --reference-points; do
  grep -q -- "$flag" <<<"$help" || fail "$synth has no $flag flag any more; update run.sh"
done

pin=()
[[ -n ${CPUS:-} ]] && pin=(taskset -c "$CPUS")
if [[ -n ${WORK:-} ]]; then
  work=$WORK
  mkdir -p "$work"
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
results=$work/results.jsonl
: >"$results"

host="$(nproc) CPUs ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'))${CPUS:+, runs pinned to CPUs $CPUS}"
load_start=$(cut -d' ' -f1 /proc/loadavg)
echo "host: $host, load average $load_start" >&2

# generate SIZE -> prints the directory
generate() {
  local dir=$work/scan-$1
  if [[ ! -f $dir/truth.json ]]; then
    "$synth" --out "$dir" --seed "$seed" --scan-points "$1" --reference-points "$reference_points" "${gen_args[@]}" \
      >"$dir.log" 2>&1 || { cat "$dir.log" >&2; fail "generator failed for $1 scan points"; }
  fi
  echo "$dir"
}

# The scan's file name: as truth.json lists it, else scan.pcd or scan.ply.
scan_file() {
  local name
  name=$("$python" -c 'import json,sys; print(json.load(open(sys.argv[1])).get("files", {}).get("scan", ""))' \
         "$1/truth.json" 2>/dev/null || true)
  for f in "$name" scan.pcd scan.ply; do
    [[ -n $f && -f $1/$f ]] && { echo "$1/$f"; return; }
  done
  fail "no scan file in $1"
}

# peak_kb TIME_V_OUTPUT; cpu_ms TIME_V_OUTPUT (user + system)
peak_kb() { sed -n 's/^[[:space:]]*Maximum resident set size (kbytes): \([0-9]*\)/\1/p' "$1"; }
cpu_ms() {
  awk -F': ' '/User time \(seconds\)|System time \(seconds\)/ { s += $2 } END { printf "%d", s * 1000 }' "$1"
}

for n in $sizes; do
  dir=$(generate "$n")
  scan=$(scan_file "$dir")
  ref=$dir/$reference_name
  [[ -f $ref ]] || fail "no reference $ref (set REFERENCE)"
  for ((r = 1; r <= reps; r++)); do
    out=$work/deflash-$n-$r
    echo "deflash run: $n scan points, run $r/$reps" >&2
    if ! /usr/bin/time -v -o "$out.time" "${pin[@]}" "$deflash" run --quiet --reference "$ref" --scan "$scan" \
        --out "$out" >"$out.log" 2>&1; then
      cat "$out.log" >&2
      fail "deflash run failed on $n scan points (inputs kept in $dir if WORK is set)"
    fi
    printf '{"tool": "deflash", "scan_points": %d, "rep": %d, "report": "%s", "truth": "%s", "peak_kb": %d, "cpu_ms": %d}\n' \
      "$n" "$r" "$out/report.json" "$dir/truth.json" "$(peak_kb "$out.time")" "$(cpu_ms "$out.time")" >>"$results"
  done
done

if [[ -n $peer_size ]]; then
  dir=$(generate "$peer_size")
  scan=$(scan_file "$dir")
  for ((r = 1; r <= peer_reps; r++)); do
    out=$work/open3d-$peer_size-$r
    echo "open3d peer: $peer_size scan points, run $r/$peer_reps" >&2
    if ! /usr/bin/time -v -o "$out.time" "${pin[@]}" "$python" "$here/open3d_peer.py" --reference "$dir/$reference_name" \
        --scan "$scan" --truth "$dir/truth.json" --seed "$r" --out "$out.json" >/dev/null 2>"$out.log"; then
      cat "$out.log" >&2
      fail "the Open3D peer failed on $peer_size scan points"
    fi
    printf '{"tool": "open3d", "scan_points": %d, "rep": %d, "report": "%s", "truth": "%s", "peak_kb": %d, "cpu_ms": %d}\n' \
      "$peer_size" "$r" "$out.json" "$dir/truth.json" "$(peak_kb "$out.time")" "$(cpu_ms "$out.time")" >>"$results"
  done
fi

load_end=$(cut -d' ' -f1 /proc/loadavg)
echo "Host: $host; 1-minute load average $load_start at the start, $load_end at the end (above $(nproc): other work"
echo "shared the CPUs and the wall times are inflated; the CPU columns are less affected)."
echo
"$python" "$here/summarize.py" "$results"
