#!/usr/bin/env bash
# 2 MB samples across an emulated 1 Gbit/s factory LAN (tools/bench/lan/netns.sh, as root), with the
# factory-LAN example configuration bound to the namespaces' prod0 NICs, without and with DDS Security:
# bench_transport publisher in host a, subscriber in host b; ddsperf ping in a, pong in b.
# Usage: tools/bench/lan/run.sh [ROUNDS] (default 2). Sets up and removes the namespaces itself.
set -euo pipefail
root=$(cd "$(dirname "$0")/../../.." && pwd)
rounds=${1:-2}
bench="$root/build/tools/bench/transport/bench_transport"
[[ -x $bench ]] || { echo "build bench_transport first" >&2; exit 1; }
work=$(mktemp -d)
net="$root/tools/bench/lan/netns.sh"
trap '"$net" down a b c mes; rm -rf "$work"' EXIT
"$net" up a b c mes >/dev/null
"$root/deploy/security" init --site "$work/site" >/dev/null
"$root/deploy/security" add --site "$work/site" bench --publish 'deflash_point_cloud DDSPerf*' \
  --subscribe 'deflash_point_cloud DDSPerf*' >/dev/null
# The example with this LAN's addresses and the site's path (what a site does with its SITE: values).
sed -e 's|cell7-ipc.plant.example|10.77.0.1|; s|cell7-scanner.plant.example|10.77.0.2|' \
    -e 's|cell7-robot.plant.example|10.77.0.3|; s|mes-gateway.plant.example|10.77.0.4|' \
    -e "s|/etc/deflash/dds-security|$work/site|g" "$root/deploy/cyclonedds/factory-lan.example.xml" >"$work/secure.xml"
# The same without the <Security> section.
awk '/^    <Security>/{skip=1} !skip{print} /^    <\/Security>/{skip=0}' "$work/secure.xml" >"$work/plain.xml"
in_ns() { local h=$1; shift; ip netns exec "dfl-$h" env DEFLASH_IDENTITY=bench "$@"; }
for ((r = 1; r <= rounds; r++)); do
  for mode in plain secure; do
    config="file://$work/$mode.xml"
    echo "== round $r $mode: bench_transport 200 x 2 MiB, host a -> host b"
    in_ns b "$bench" --role subscriber --samples 200 --domain 7 --config "$config" --timeout 60 >"$work/sub.log" 2>&1 &
    sleep 1
    in_ns a "$bench" --role publisher --samples 200 --domain 7 --config "$config" --timeout 60 >/dev/null 2>&1 || true
    wait || true
    grep 'subscriber:' "$work/sub.log" || tail -n 3 "$work/sub.log"
    echo "== round $r $mode: ddsperf ping/pong 2 MB, host a <-> host b (round trip)"
    CYCLONEDDS_URI=$config in_ns b timeout 12 ddsperf -D 8 pong >/dev/null 2>&1 &
    sleep 1
    CYCLONEDDS_URI=$config in_ns a timeout 10 ddsperf -D 6 ping size 2MB 2>&1 | grep -E 'mean' | tail -n 1 || true
    wait || true
  done
done
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
