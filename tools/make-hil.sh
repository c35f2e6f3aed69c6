#!/usr/bin/env bash
# make hil: vcan0 in real time; create it if missing; where the kernel has no SocketCAN, fall back to
# python-can-remote on 127.0.0.1 with the same two processes.
set -u
BIN=$1; DURATION=$2; SCENARIO=$3; OUT=$4
bus=""
if [ -e /sys/class/net/vcan0 ]; then
  bus=vcan0
else
  reason=$("$BIN/python" -c 'from hil.core.bus import socketcan_available as s; ok, why = s(); print("" if ok else why)')
  if [ -z "$reason" ]; then
    { modprobe vcan && ip link add dev vcan0 type vcan && ip link set up vcan0; } 2>/dev/null && bus=vcan0 \
      || reason="could not create vcan0 (modprobe vcan / ip link add failed; need root and the vcan module)"
  fi
fi
if [ -z "$bus" ]; then
  echo "make hil: no vcan0: $reason; falling back to python-can-remote on 127.0.0.1 (a free port, printed below)"
  bus=remote
fi
exec "$BIN/hil" run --bus "$bus" --scenario "$SCENARIO" --duration "$DURATION" --out "$OUT" --report
