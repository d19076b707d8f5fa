#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# scripts/sim stops every process it started: at the end of a run, when one process dies
# (and says which, exiting non-zero), and on SIGINT.
# Args: SOURCE_DIR BUILD_DIR PORT
set -u
src=$1 build=$2 port=$3
export LUCID_BUILD_DIR=$build
fail=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"; pkill -KILL -f "239.255.76.67:($port|$((port+1))|$((port+2))|$((port+3)))" 2>/dev/null' EXIT
leftovers() { pgrep -f "239.255.76.67:$1" >/dev/null; }

# 1. A normal lockstep run ends by itself with status 0 and leaves nothing behind.
"$src/scripts/sim" --lockstep --duration 0.5 --port "$port" --no-logger --quiet 2> "$tmp/1.err"
rc=$?
[ $rc -eq 0 ] || { echo "FAIL normal run: exit $rc"; cat "$tmp/1.err"; fail=1; }
sleep 0.2
leftovers "$port" && { echo "FAIL normal run left processes behind"; fail=1; }
[ $fail = 0 ] && echo "ok   normal run"

# 2. The estimator dies mid-run: sim names it, stops the others, exits non-zero.
before=$fail
p2=$((port + 1))
"$src/scripts/sim" --duration 0 --port "$p2" --no-logger --quiet 2> "$tmp/2.err" &
sim=$!
for _ in $(seq 100); do pgrep -f "lucid-estimator.*239.255.76.67:$p2" >/dev/null && break; sleep 0.05; done
sleep 0.5
pkill -KILL -f "lucid-estimator.*239.255.76.67:$p2"
wait $sim
rc=$?
if [ $rc -eq 0 ]; then echo "FAIL dying process: sim exited 0"; fail=1; fi
grep -q "lucid-estimator (pid [0-9]*) exited with status 137" "$tmp/2.err" \
  || { echo "FAIL dying process not named:"; cat "$tmp/2.err"; fail=1; }
sleep 0.2
leftovers "$p2" && { echo "FAIL dying process: others left running"; pgrep -af "239.255.76.67:$p2"; fail=1; }
[ $fail = "$before" ] && echo "ok   dying process reported"

# 3. SIGTERM (what a supervisor sends; a background job in a non-interactive shell ignores
#    SIGINT, so Ctrl-C itself is the same trap) stops every process.
before=$fail
p3=$((port + 2))
"$src/scripts/sim" --duration 0 --port "$p3" --log "$tmp/3.lcmlog" --quiet 2> "$tmp/3.err" &
sim=$!
sleep 1.5
kill -TERM $sim
for _ in $(seq 150); do kill -0 $sim 2>/dev/null || break; sleep 0.1; done
if kill -0 $sim 2>/dev/null; then echo "FAIL SIGTERM: sim still running after 15 s"; kill -KILL $sim; fi
wait $sim
rc=$?
[ $rc -eq 130 ] || { echo "FAIL SIGTERM: exit $rc"; cat "$tmp/3.err"; fail=1; }
sleep 0.2
leftovers "$p3" && { echo "FAIL SIGTERM: processes left running"; fail=1; }
[ -s "$tmp/3.lcmlog" ] || { echo "FAIL SIGTERM: no log"; fail=1; }
[ $fail = "$before" ] && echo "ok   SIGTERM stops everything"

# 4. --composed: lucid-node instead of lucid-estimator and lucid-controller, same loop.
before=$fail
p4=$((port + 3))
"$src/scripts/sim" --lockstep --duration 0.5 --port "$p4" --no-logger --composed --summary "$tmp/4.json" 2> "$tmp/4.err"
rc=$?
[ $rc -eq 0 ] || { echo "FAIL composed run: exit $rc"; cat "$tmp/4.err"; fail=1; }
grep -q "pids: lucid-node=[0-9]* lucid-plant-sim=" "$tmp/4.err" || { echo "FAIL composed run: not lucid-node alone"; cat "$tmp/4.err"; fail=1; }
grep -q '"estimates_missing": 0' "$tmp/4.json" || { echo "FAIL composed run: estimates missing"; cat "$tmp/4.json"; fail=1; }
sleep 0.2
leftovers "$p4" && { echo "FAIL composed run left processes behind"; fail=1; }
[ $fail = "$before" ] && echo "ok   composed run"

# 5. Options that do not go together are refused before anything starts.
before=$fail
out=$("$src/scripts/sim" --port "$p4" --no-logger --node-option --busy-poll 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q -- "--node-option needs --composed" <<< "$out" || { echo "FAIL --node-option alone: exit $rc: $out"; fail=1; }
out=$("$src/scripts/sim" --port "$p4" --no-logger --composed --board emu 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q -- "--composed runs the simulated set's estimator and controller" <<< "$out" || { echo "FAIL --composed --board: exit $rc: $out"; fail=1; }
for bad in 100 -1 high 050; do
  out=$("$src/scripts/sim" --port "$p4" --no-logger --board emu --fifo-priority "$bad" 2>&1); rc=$?
  [ $rc -eq 2 ] && grep -qF -- "--fifo-priority must be 0..99, got '$bad'" <<< "$out" || { echo "FAIL --fifo-priority $bad: exit $rc: $out"; fail=1; }
done
[ $fail = "$before" ] && echo "ok   conflicting options refused"

# 6. Over the board link the bridge and the emulated board ask for SCHED_FIFO at --fifo-priority
# (a machine that refuses it warns, and the run goes on); 0 leaves them on the normal scheduler.
before=$fail
"$src/scripts/sim" --board emu --duration 0.3 --port "$p4" --no-logger --fifo-priority 7 > "$tmp/6.out" 2> "$tmp/6.err"
rc=$?
[ $rc -eq 0 ] || { echo "FAIL board run with --fifo-priority 7: exit $rc"; cat "$tmp/6.err"; fail=1; }
for who in board-emu hw-bridge; do
  grep -E "\[$who\] \[(info|warning)\] scheduling: SCHED_FIFO (7\b|refused)" "$tmp/6.err" > /dev/null ||
    { echo "FAIL $who did not ask for SCHED_FIFO 7"; grep -F "[$who]" "$tmp/6.err" | head -5; fail=1; }
done
"$src/scripts/sim" --board emu --duration 0.3 --port "$p4" --no-logger --fifo-priority 0 > "$tmp/7.out" 2> "$tmp/7.err"
rc=$?
[ $rc -eq 0 ] || { echo "FAIL board run with --fifo-priority 0: exit $rc"; cat "$tmp/7.err"; fail=1; }
for who in board-emu hw-bridge; do
  grep -qF "[$who] [info] scheduling: normal scheduling" "$tmp/7.err" ||
    { echo "FAIL $who not on the normal scheduler with --fifo-priority 0"; fail=1; }
done
grep -F "SCHED_FIFO" "$tmp/7.err" && { echo "FAIL --fifo-priority 0 still asked for SCHED_FIFO"; fail=1; }
out=$("$src/scripts/sim" --port "$p4" --no-logger --fifo-priority 10 2>&1); rc=$?
[ $rc -eq 2 ] && grep -qF -- "--fifo-priority is for the board link's real-time processes" <<< "$out" ||
  { echo "FAIL --fifo-priority without --board: exit $rc: $out"; fail=1; }
[ $fail = "$before" ] && echo "ok   board link processes under SCHED_FIFO"
exit $fail
