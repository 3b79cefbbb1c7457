#!/usr/bin/env bash
# Point-cloud transport throughput, ours (bench_transport) next to Cyclone's own ddsperf, with the same
# shipped configuration (deploy/cyclonedds/loopback.xml: 127.0.0.1 only, no multicast) and sample size.
#
#   tools/bench/transport/run.sh [BUILD_DIR]      (default BUILD_DIR: <source>/build, as tools/build.sh makes it)
#
# Environment: ROUNDS (3) rounds, SAMPLES (2000) per bench_transport run, DURATION (10) seconds per ddsperf
# run. Each round runs bench_transport twice, checking every payload by its CRC-32 (the contract's
# payload_crc32; zlib manages ~2 GB/s on one core, so this costs the subscriber ~1 ms per 2 MB sample) and
# by memcmp against the expected bytes (~10 GB/s, to show the transport without most of that cost), then
# ddsperf. They alternate because the host's CPUs are shared: a neighbour's build moves all numbers, so
# compare within a round. Prints per-round numbers and the medians.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source_dir=$(cd "$here/../../.." && pwd)
build_dir=${1:-$source_dir/build}
bench=$build_dir/tools/bench/transport/bench_transport
config=$source_dir/deploy/cyclonedds/loopback.xml
rounds=${ROUNDS:-3}
samples=${SAMPLES:-2000}
duration=${DURATION:-10}
payload_bytes=2097152  # 2 MiB; ddsperf's "size 2MB" is the same 2097152 bytes

[[ -x $bench ]] || { echo "run.sh: $bench not built (cmake --build $build_dir)" >&2; exit 2; }
command -v ddsperf >/dev/null || { echo "run.sh: ddsperf not found (package cyclonedds-tools)" >&2; exit 2; }

# Domains of our own (valid with the shipped config: 0..231) and a discovery tag of this run, so that
# nothing else on the host joins in.
ddsperf_domain=$((100 + $$ % 64))
bench_domain=$((164 + $$ % 64))
tag="<Discovery><Tag>bench-run-$$</Tag></Discovery>"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

bench_command=("$bench" --samples "$samples" --payload-bytes "$payload_bytes" --domain "$bench_domain"
               --config "file://$config,$tag")
ddsperf_uri="file://$config,$tag"
ddsperf_sub=(ddsperf -i "$ddsperf_domain" -D $((duration + 3)) sub)
ddsperf_pub=(ddsperf -i "$ddsperf_domain" -D "$duration" pub size "$payload_bytes")

echo "bench_transport: ${bench_command[*]} --verify crc32|compare"
echo "ddsperf:         CYCLONEDDS_URI='$ddsperf_uri' ${ddsperf_sub[*]} &"
echo "                 CYCLONEDDS_URI='$ddsperf_uri' ${ddsperf_pub[*]}"
echo

# Prints "MB/s samples/s lost" of one bench_transport run with payload check $1; fails if samples were lost
# or corrupt.
run_ours() {
  local out
  out=$("${bench_command[@]}" --verify "$1") || { echo "$out" >&2; echo "run.sh: bench_transport failed" >&2; return 1; }
  sed -n 's/^RESULT mb_per_s=\([0-9.]*\) samples_per_s=\([0-9.]*\) received=[0-9]* lost=\([0-9]*\).*/\1 \2 \3/p' <<<"$out"
}

# Prints "MB/s samples/s lost" of one ddsperf pub/sub pair: from the subscriber's per-second lines, the
# samples between the end of its first second and its last full second (the first one includes discovery,
# the last one the publisher's exit).
run_ddsperf() {
  CYCLONEDDS_URI=$ddsperf_uri "${ddsperf_sub[@]}" >"$work/sub.log" 2>&1 &
  local sub_pid=$!
  sleep 1
  CYCLONEDDS_URI=$ddsperf_uri "${ddsperf_pub[@]}" >"$work/pub.log" 2>&1 || true
  wait "$sub_pid" || true
  # [pid] T size S total N lost L delta D lost L rate R kS/s X Mb/s (...)
  awk -v size="$payload_bytes" '
    $3 == "size" && $5 == "total" && $9 == "delta" { t[n] = $2; total[n] = $6; lost += $8; n++ }
    END {
      if (n < 3) { print "0 0 " lost; exit }
      first = 0; last = n - 2
      while (last > first + 1 && total[last] == total[last - 1]) last--
      rate = (total[last] - total[first]) / (t[last] - t[first])
      printf "%.1f %.1f %d\n", rate * size / 1e6, rate, lost
    }' "$work/sub.log"
}

ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf (b > 0 ? "%.2f" : "n/a"), a / b }'; }
crc_mb=() ; compare_mb=() ; ddsperf_mb=()
row() { printf "%-7s %10s %10s %12s %12s %12s %10s %10s\n" "$@"; }
row "" "ours crc32" "" "ours memcmp" "ddsperf" "" "ratio" "ratio"
row round "MB/s" "samples/s" "MB/s" "MB/s" "samples/s" "crc32" "memcmp"
for ((round = 1; round <= rounds; ++round)); do
  read -r c_mb c_sps c_lost < <(run_ours crc32)
  read -r m_mb m_sps m_lost < <(run_ours compare)
  read -r d_mb d_sps d_lost < <(run_ddsperf)
  row "$round" "$c_mb" "$c_sps" "$m_mb" "$d_mb" "$d_sps" "$(ratio "$c_mb" "$d_mb")" "$(ratio "$m_mb" "$d_mb")"
  [[ $c_lost == 0 && $m_lost == 0 ]] || echo "  bench_transport lost samples ($c_lost, $m_lost)" >&2
  [[ $d_lost == 0 ]] || echo "  ddsperf reported $d_lost lost" >&2
  crc_mb+=("$c_mb"); compare_mb+=("$m_mb"); ddsperf_mb+=("$d_mb")
done

median() { printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
c=$(median "${crc_mb[@]}"); m=$(median "${compare_mb[@]}"); d=$(median "${ddsperf_mb[@]}")
row median "$c" "" "$m" "$d" "" "$(ratio "$c" "$d")" "$(ratio "$m" "$d")"
