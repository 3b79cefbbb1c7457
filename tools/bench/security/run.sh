#!/usr/bin/env bash
# The cost of DDS Security on 2 MB samples over loopback: tools/bench/transport's bench_transport and
# Cyclone's ddsperf, each without and with the deflash governance (data encrypted, metadata signed,
# discovery and liveliness encrypted). Makes a throw-away site with a "bench" identity allowed on the
# benchmark topics. Usage: tools/bench/security/run.sh [ROUNDS] (default 3, alternating plain and secure).
set -euo pipefail
root=$(cd "$(dirname "$0")/../../.." && pwd)
rounds=${1:-3}
bench="$root/build/tools/bench/transport/bench_transport"
[[ -x $bench ]] || { echo "build bench_transport first: cmake --build build --target bench_transport" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$root/deploy/security" init --site "$work/site" >/dev/null
"$root/deploy/security" add --site "$work/site" bench --publish 'deflash_point_cloud DDSPerf*' \
  --subscribe 'deflash_point_cloud DDSPerf*' >/dev/null
s=$work/site i=$work/site/identities/bench
security="<Security><Authentication><Library path=\"dds_security_auth\" initFunction=\"init_authentication\" finalizeFunction=\"finalize_authentication\"/><IdentityCA>file:$s/identity_ca.pem</IdentityCA><IdentityCertificate>file:$i/cert.pem</IdentityCertificate><PrivateKey>file:$i/key.pem</PrivateKey></Authentication><AccessControl><Library path=\"dds_security_ac\" initFunction=\"init_access_control\" finalizeFunction=\"finalize_access_control\"/><PermissionsCA>file:$s/permissions_ca.pem</PermissionsCA><Governance>file:$s/governance.p7s</Governance><Permissions>file:$i/permissions.p7s</Permissions></AccessControl><Cryptographic><Library path=\"dds_security_crypto\" initFunction=\"init_crypto\" finalizeFunction=\"finalize_crypto\"/></Cryptographic></Security>"
plain="file://$root/deploy/cyclonedds/loopback.xml"
secure="$plain,$security"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for ((r = 1; r <= rounds; r++)); do
  for mode in plain secure; do
    config=$plain
    [[ $mode == plain ]] || config=$secure
    echo "== round $r $mode: bench_transport 300 x 2 MiB"
    "$bench" --samples 300 --config "$config" | grep -v '^RESULT' || true
    echo "== round $r $mode: ddsperf pub/sub 2 MB, 5 s (throughput, Mb/s = 10^6 bit/s)"
    CYCLONEDDS_URI=$config timeout 12 ddsperf -D 7 -i 154 sub >"$work/sub.log" 2>&1 &
    sleep 1
    CYCLONEDDS_URI=$config timeout 10 ddsperf -D 5 -i 154 pub size 2MB >/dev/null 2>&1 || true
    wait
    grep -E 'size 2097152 total' "$work/sub.log" | tail -n 1 || true
    echo "== round $r $mode: ddsperf ping/pong 2 MB, 5 s (round trip)"
    CYCLONEDDS_URI=$config timeout 12 ddsperf -D 7 -i 153 pong >"$work/pong.log" 2>&1 &
    sleep 1
    CYCLONEDDS_URI=$config timeout 10 ddsperf -D 5 -i 153 ping size 2MB 2>&1 | grep -E 'mean' | tail -n 2 || true
    wait
  done
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
