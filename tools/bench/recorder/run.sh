#!/usr/bin/env bash
# Audit recorder throughput on loopback. bench_transport's publisher streams SAMPLES point-cloud samples of
# 2 MiB (incompressible bytes) on deflash_point_cloud as fast as reliable flow control lets it:
#   transport   to bench_transport's subscriber alone: the transport's own rate, for reference
#   recorder    to deflash-recorder alone: the rate the recorder sustains (it sets the pace: keep-all)
#   both        to the subscriber and the recorder at once, as in a cell
# Each recorder run checks that every published sample is in the recording (deflash-audit info) and that
# the chain verifies, and reports the recorder's rate from the recording's own reception times. The disk's
# sequential write speed (dd, fsync'd) is printed for comparison.
#
#   tools/bench/recorder/run.sh [BUILD_DIR]     (default: <source>/build)
#
# Environment: ROUNDS (3), SAMPLES (1000), RECORDER_FLAGS (extra deflash-recorder flags, e.g.
# "--zstd-level -3" or "--zstd-workers 2"), WORK (a directory on the disk to measure; default: mktemp).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source_dir=$(cd "$here/../../.." && pwd)
build_dir=${1:-$source_dir/build}
bench=$build_dir/tools/bench/transport/bench_transport
recorder=$build_dir/tools/deflash-recorder/deflash-recorder
audit=$build_dir/tools/deflash-audit/deflash-audit
rounds=${ROUNDS:-3}
samples=${SAMPLES:-1000}
payload_bytes=2097152
for exe in "$bench" "$recorder" "$audit"; do
  [[ -x $exe ]] || { echo "run.sh: $exe not built (cmake --build $build_dir)" >&2; exit 2; }
done
work=${WORK:-$(mktemp -d)}
mkdir -p "$work"
trap 'rm -rf "$work"/rec-* "$work"/dd.bin' EXIT
config=file://$source_dir/deploy/cyclonedds/loopback.xml
domain=$((100 + $$ % 120))
tag="<Discovery><Tag>bench-recorder-$$</Tag></Discovery>"
bus=(--domain "$domain")

mb_per_s() { awk -v bytes="$1" -v s="$2" 'BEGIN { printf "%.1f", bytes / 1e6 / s }'; }

dd_rate=$(dd if=/dev/zero of="$work/dd.bin" bs=1M count=2048 conv=fsync 2>&1 | awk '/copied/ { print $(NF-1), $NF }')
echo "disk: sequential write with fsync (dd, 2 GiB): $dd_rate"
echo "samples per run: $samples x $payload_bytes B; recorder flags: ${RECORDER_FLAGS:-(defaults)}"

publisher=("$bench" --role publisher --samples "$samples" --payload-bytes "$payload_bytes" "${bus[@]}" --config "$config,$tag")
subscriber=("$bench" --role subscriber --samples "$samples" --payload-bytes "$payload_bytes" "${bus[@]}" --config "$config,$tag")

# Starts the recorder into $1, waits until it is ready.
start_recorder() {
  rm -rf "$1" "$work/ready"
  # shellcheck disable=SC2086
  "$recorder" record --dir "$1" "${bus[@]}" --bus-config "$config,$tag" --ready-file "$work/ready" \
    ${RECORDER_FLAGS:-} >"$work/recorder.log" 2>&1 &
  recorder_pid=$!
  for _ in $(seq 300); do [[ -f $work/ready ]] && return 0; sleep 0.05; done
  echo "run.sh: the recorder did not start:" >&2; cat "$work/recorder.log" >&2; exit 1
}

stop_recorder() { kill -TERM "$recorder_pid"; wait "$recorder_pid"; }

# Checks the recording in $1 (the recorder stopped), prints the recorder's rate in MB/s.
check_recording() {
  local info; info=$("$audit" info "$1")
  local recorded; recorded=$(awk '$1 == "deflash_point_cloud" { print $2 }' <<<"$info")
  [[ $recorded == "$samples" ]] || { echo "run.sh: published $samples, recorded ${recorded:-0}" >&2; echo "$info" >&2; exit 1; }
  "$audit" verify "$1" >/dev/null || { echo "run.sh: the recording does not verify" >&2; exit 1; }
  sed -E -n 's/.*\(([0-9.]+) s, ([0-9.]+) MB\/s\).*/\2/p' <<<"$info"
}

printf "%-6s %-24s %-24s %-24s\n" round "transport (MB/s)" "recorder alone (MB/s)" "both: recorder (MB/s)"
for round in $(seq "$rounds"); do
  start=$(date +%s.%N)
  "${subscriber[@]}" >"$work/sub.log" 2>&1 & sub=$!
  "${publisher[@]}" >/dev/null
  wait "$sub"
  transport=$(sed -E -n 's/.* ([0-9.]+) MB\/s.*/\1/p' "$work/sub.log" | head -1)

  start_recorder "$work/rec-alone"
  "${publisher[@]}" >/dev/null
  stop_recorder
  alone=$(check_recording "$work/rec-alone")

  start_recorder "$work/rec-both"
  "${subscriber[@]}" >"$work/sub.log" 2>&1 & sub=$!
  "${publisher[@]}" --readers 2 >/dev/null
  wait "$sub"
  stop_recorder
  both=$(check_recording "$work/rec-both")
  printf "%-6s %-24s %-24s %-24s\n" "$round" "${transport:-?}" "$alone" "$both"
done
