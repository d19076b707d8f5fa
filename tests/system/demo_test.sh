#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# README command 1 end to end: scripts/demo --lockstep (setup check, build, passive and
# controlled runs as separate processes with lcm-logger, summary, plots). Args: SOURCE_DIR BUILD_DIR PORT
set -u
src=$1 build=$2 port=$3
export LUCID_BUILD_DIR=$build
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"; pkill -KILL -f "239.255.76.67:$port" 2>/dev/null' EXIT
fail=0
"$src/scripts/demo" --lockstep --duration 1 --port "$port" --out "$tmp/run" > "$tmp/out.txt" 2>&1
rc=$?
cat "$tmp/out.txt"
[ $rc -eq 0 ] || { echo "FAIL: scripts/demo exited with $rc"; exit 1; }
for pattern in "RMS interaction force" "transparency ratio" "estimator RMSE vs truth" "lost samples" \
               "logs: $tmp/run/controlled.lcmlog" "plot: $tmp/run/demo.png"; do
  grep -qF -- "$pattern" "$tmp/out.txt" || { echo "FAIL: summary lacks '$pattern'"; fail=1; }
done
[ -s "$tmp/run/demo.png" ] || { echo "FAIL: no plot"; fail=1; }
for png in estimate transparency latency; do
  [ -s "$tmp/run/$png.png" ] || { echo "FAIL: no $png.png"; fail=1; }
done
grep -qF "figures: $tmp/run/estimate.png" "$tmp/out.txt" || { echo "FAIL: summary lacks the figures line"; fail=1; }
[ -s "$tmp/run/passive.lcmlog" ] && [ -s "$tmp/run/controlled.lcmlog" ] || { echo "FAIL: logs missing"; fail=1; }
"$src/.venv/bin/python" - "$tmp/run/summary.json" <<'PY' || fail=1
import json, sys
s = json.load(open(sys.argv[1]))
ratio, lost = s["transparency_ratio"], s["lost"]
assert 0 < ratio < 0.1, f"transparency ratio {ratio}"
assert lost["estimates_missing"] == 0 and lost["command_seq_gaps"] == 0 and lost["lockstep_timeouts"] == 0, lost
assert s["controlled"]["ticks"] == 5000 and s["passive"]["ticks"] == 5000, (s["controlled"]["ticks"], s["passive"]["ticks"])
print(f"demo summary: ratio {ratio:.4f}, nothing lost")
PY
# lucid metrics computes the ratio from the logs; the plant simulator from its own accounting.
"$src/.venv/bin/python" - "$tmp/run/summary.json" "$tmp/run/metrics.json" <<'PY' || fail=1
import json, sys
s, m = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
# A log that lost events disagrees; its seq counts say how: samples < 5000 with none lost
# inside is a cut start or end, lost > 0 a gap (the logger's socket overflowed).
seqs = {k: v for k, v in m.items() if k.startswith("seq_SENSOR")}
assert abs(m["transparency_ratio"] - s["transparency_ratio"]) < 1e-6 * s["transparency_ratio"], (m["transparency_ratio"], s["transparency_ratio"], seqs)
assert abs(m["estimate_rmse_n"] - s["controlled"]["estimate_rmse_n"]) < 1e-6, (m["estimate_rmse_n"], s["controlled"]["estimate_rmse_n"])
print(f"lucid metrics agrees: ratio {m['transparency_ratio']:.6f}")
PY
# A log the recorder lost messages of says so in the summary: here the passive log's second half,
# dropped. The whole logs above said nothing of the kind.
grep -qF "RECORDER LOST" "$tmp/out.txt" && { echo "FAIL: whole logs reported as lossy"; fail=1; }
"$src/.venv/bin/python" - "$tmp/run/passive.lcmlog" "$tmp/half.lcmlog" <<'PY' || fail=1
import lcm, sys
events = list(lcm.EventLog(sys.argv[1], "r"))
out = lcm.EventLog(sys.argv[2], "w", overwrite=True)
for e in events[: len(events) // 2]:
    out.write_event(e.timestamp, e.channel, e.data)
out.close()
PY
out=$(env PYTHONPATH="$src/tools/python:$build/python" "$src/.venv/bin/python" -m lucid_analysis.demo_report \
  --passive-summary "$tmp/run/passive.json" --controlled-summary "$tmp/run/controlled.json" \
  --passive-log "$tmp/half.lcmlog" --controlled-log "$tmp/run/controlled.lcmlog" --mode full 2>&1)
grep -qE "RECORDER LOST MESSAGES: $tmp/half.lcmlog holds SIM_TRUTH for [0-9]+ of 5000 ticks" <<< "$out" ||
  { echo "FAIL: a half log was not reported as lossy:"; echo "$out"; fail=1; }
grep -qF "RECORDER LOST MESSAGES: $tmp/run/controlled.lcmlog" <<< "$out" && { echo "FAIL: the whole log reported as lossy"; fail=1; }
exit $fail
