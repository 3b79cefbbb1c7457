#!/usr/bin/env bash
# An emulated factory LAN on this machine (root): network namespaces dfl-<host> joined by a bridge inside a
# namespace of its own (dfl-lan), each host's production NIC named prod0 as factory-lan.example.xml wants,
# addresses 10.77.0.<n>/24, egress capped by tbf (default 1gbit). Nothing is routed out of the namespaces.
#   tools/bench/lan/netns.sh up HOST...    e.g. up a b c mes
#   tools/bench/lan/netns.sh down HOST...
#   tools/bench/lan/netns.sh cut HOST      takes a host's NIC down (the host "fails")
set -euo pipefail
rate=${DEFLASH_LAN_RATE:-1gbit}
cmd=${1:?usage: netns.sh up|down|cut HOST...}
shift
case $cmd in
  up)
    ip netns add dfl-lan
    ip -n dfl-lan link add br0 type bridge
    ip -n dfl-lan link set br0 up
    n=1
    for h in "$@"; do
      ip netns add "dfl-$h"
      ip -n "dfl-$h" link set lo up
      ip link add prod0 netns "dfl-$h" type veth peer name "v-$h" netns dfl-lan
      ip -n "dfl-$h" addr add "10.77.0.$n/24" dev prod0
      ip -n "dfl-$h" link set prod0 up
      ip -n dfl-lan link set "v-$h" master br0 up
      # 1 Gbit/s out of each host; the bridge port towards it is capped too (traffic into the host).
      ip netns exec "dfl-$h" tc qdisc add dev prod0 root tbf rate "$rate" burst 512kb latency 20ms
      ip netns exec dfl-lan tc qdisc add dev "v-$h" root tbf rate "$rate" burst 512kb latency 20ms
      ip netns exec "dfl-$h" sysctl -q -w net.core.rmem_max=4194304 net.core.wmem_max=4194304 2>/dev/null || true
      echo "dfl-$h 10.77.0.$n"
      n=$((n + 1))
    done
    ;;
  down)
    for h in "$@"; do ip netns del "dfl-$h" 2>/dev/null || true; done
    ip netns del dfl-lan 2>/dev/null || true
    ;;
  cut) ip -n "dfl-$1" link set prod0 down ;;
  *) echo "netns.sh: up, down or cut" >&2; exit 2 ;;
esac
