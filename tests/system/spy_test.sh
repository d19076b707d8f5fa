#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# scripts/spy starts a working lcm-spy (under Xvfb) that loads every lucid type (one per lcmtypes/*.lcm) while a run
# publishes, and no exception is thrown. Args: SOURCE_DIR BUILD_DIR PORT
set -u
src=$1 build=$2 port=$3
export LUCID_BUILD_DIR=$build
command -v xvfb-run >/dev/null || { echo "FAIL: xvfb-run missing (scripts/setup installs xvfb)"; exit 1; }
out=$(mktemp)
trap 'rm -f "$out"; pkill -KILL -f "239.255.76.67:$port" 2>/dev/null' EXIT
"$src/scripts/sim" --lockstep --duration 4 --port "$port" --no-logger --quiet 2>/dev/null &
timeout 8 xvfb-run -a "$src/scripts/spy" --port "$port" > "$out" 2>&1
rc=$?
cat "$out"
[ $rc -eq 124 ] || { echo "FAIL: lcm-spy exited by itself with $rc (it should run until stopped)"; exit 1; }
types=$(ls "$src"/lcmtypes/*.lcm | wc -l)
grep -q "Found $types LCM types" "$out" || { echo "FAIL: lcm-spy did not load the $types lucid types"; exit 1; }
if grep -qi "exception" "$out"; then echo "FAIL: exception in lcm-spy"; exit 1; fi
echo "lcm-spy runs with the lucid types"
