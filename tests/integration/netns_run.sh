#!/bin/bash
# Runs "$@" inside a private network namespace whose loopback carries multicast, so LCM traffic
# of the integration tests can never leave the machine (nor meet another test's bus).
set -euo pipefail
if [ "${PATHFORMER_IN_NETNS:-0}" = 1 ]; then
  ip link set lo up
  ip route add 224.0.0.0/4 dev lo
  exec "$@"
fi
export PATHFORMER_IN_NETNS=1
exec unshare -n "$0" "$@"
