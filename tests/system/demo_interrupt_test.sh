#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Ctrl-C during scripts/demo: it stops the simulation it started, says "interrupted: partial
# logs in DIR" (not "passive run failed") and exits 130. Args: SOURCE_DIR BUILD_DIR PORT
set -u
src=$1 build=$2 port=$3
export LUCID_BUILD_DIR=$build
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"; pkill -KILL -f "239.255.76.67:$port" 2>/dev/null' EXIT
# A script started with & gets SIGINT ignored (bash, no job control): env restores the default,
# as for a demo started from a terminal.
env --default-signal=INT "$src/scripts/demo" --lockstep --duration 120 --port "$port" --out "$tmp/run" \
  > "$tmp/out.txt" 2>&1 &
pid=$!
for _ in $(seq 600); do  # the passive run is recording
  grep -q "demo: 1/2" "$tmp/out.txt" && [ -s "$tmp/run/passive.lcmlog" ] && break
  kill -0 $pid 2>/dev/null || break
  sleep 0.1
done
sleep 1
kill -INT $pid
for _ in $(seq 150); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done
if kill -0 $pid 2>/dev/null; then
  echo "FAIL: scripts/demo still runs 15 s after SIGINT"; cat "$tmp/out.txt"; kill -KILL $pid; exit 1
fi
wait $pid
rc=$?
cat "$tmp/out.txt"
fail=0
[ $rc -eq 130 ] || { echo "FAIL: scripts/demo exited with $rc after SIGINT, want 130"; fail=1; }
grep -qF "demo: interrupted: partial logs in $tmp/run" "$tmp/out.txt" || { echo "FAIL: no 'interrupted: partial logs' line"; fail=1; }
grep -q "run failed" "$tmp/out.txt" && { echo "FAIL: an interrupt reported as a failed run"; fail=1; }
grep -qF "sim: interrupted: partial log in $tmp/run/passive.lcmlog" "$tmp/run/passive.stderr" \
  || { echo "FAIL: scripts/sim does not say its log is partial:"; cat "$tmp/run/passive.stderr"; fail=1; }
[ -s "$tmp/run/passive.lcmlog" ] || { echo "FAIL: no partial log"; fail=1; }
sleep 0.5
if pgrep -f "239.255.76.67:$port" > /dev/null; then
  echo "FAIL: processes of the demo still run:"; pgrep -af "239.255.76.67:$port"; fail=1
fi
[ $fail = 0 ] && echo "demo interrupt test: ok"
exit $fail
