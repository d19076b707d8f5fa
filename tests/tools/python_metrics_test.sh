#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The Python metrics (tools/python/lucid_analysis/metrics.py) against the C++ analysis library
# (lucid metrics, tools/analysis) on one recorded lockstep run: the two decode the log
# independently (generated Python types vs the schema decoder) and must give the same RMS
# interaction force (controlled and passive), human force, estimate RMSE and transparency ratio.
# Args: SOURCE_DIR BUILD_DIR PYTHON LUCID_EXE PORT
set -euo pipefail
src=$1 build=$2 python=$3 lucid=$4 port=$5
[ -x "$python" ] || { echo "FAIL: no venv python at '$python' (scripts/setup creates it)"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
LUCID_BUILD_DIR=$build "$src/scripts/sim" --lockstep --duration 1 --port "$port" --quiet \
  --log "$tmp/run.lcmlog" --summary "$tmp/summary.json"
LUCID_BUILD_DIR=$build "$src/scripts/sim" --lockstep --duration 1 --port "$port" --quiet \
  --set controller.mode=disabled --log "$tmp/passive.lcmlog" --summary "$tmp/passive.json"
"$lucid" metrics "$tmp/run.lcmlog" --passive "$tmp/passive.lcmlog" --from-s 0.5 --json "$tmp/metrics.json" >/dev/null
# The JSON is valid whatever the path: it names the input, and a path may hold quotes.
cp "$tmp/run.lcmlog" "$tmp/a \"quoted\" \\ name.lcmlog"
"$lucid" metrics "$tmp/a \"quoted\" \\ name.lcmlog" --json - > "$tmp/quoted.json"
"$python" -c 'import json, sys; d = json.load(open(sys.argv[1])); assert d["input"].endswith("a \"quoted\" \\ name.lcmlog"), d["input"]' \
  "$tmp/quoted.json" || { echo "FAIL: lucid metrics --json is not valid JSON for a quoted path"; cat "$tmp/quoted.json"; exit 1; }
PYTHONPATH="$src/tools/python:$build/python" "$python" - "$tmp/run.lcmlog" "$tmp/metrics.json" "$tmp/passive.lcmlog" <<'PY'
import json
import sys

import numpy as np

from lucid_analysis import load_log
from lucid_analysis.metrics import in_window, percentile, rms, transparency_ratio

cpp = json.load(open(sys.argv[2]))
period_s = cpp["deadline_us"] * 1e-6


def scored_truth(path):
    log = load_log(path)
    first = int(min(log["SENSOR"]["seq"]))
    truth = log["SIM_TRUTH"]
    return log, truth, first, in_window((truth["seq"] - first) * period_s, 0.5)


log, truth, first, scored = scored_truth(sys.argv[1])
_, passive_truth, _, passive_scored = scored_truth(sys.argv[3])
est = log["ESTIMATE"]
py = {"rms_f_i_n": rms(truth["f_i"][scored]), "rms_f_h_n": rms(truth["f_h"][scored])}
py["passive_rms_f_i_n"] = rms(passive_truth["f_i"][passive_scored])
py["transparency_ratio"] = transparency_ratio(py["rms_f_i_n"], py["passive_rms_f_i_n"])
truth_by_seq = dict(zip(truth["seq"].tolist(), truth["f_i"].tolist()))
err = [f - truth_by_seq[s] for s, f in zip(est["seq"].tolist(), est["f_i"].tolist())
       if s in truth_by_seq and in_window((s - first) * period_s, 0.5) and np.isfinite(f)]
py["estimate_rmse_n"] = rms(err)
checked = 0
for key, value in py.items():
    ok = abs(value - cpp[key]) <= 1e-8 * abs(cpp[key])  # two decoders, two summation orders
    print(f"{key}: python {value:.12g}, C++ {cpp[key]:.12g}{'' if ok else '  MISMATCH'}")
    assert ok, key
    checked += 1
# The nearest-rank rule itself (the C++ one is tested in analysis_test with the same cases).
values = [float(v) for v in np.random.default_rng(7).exponential(100.0, 999)]
assert percentile(values, 50) == sorted(values)[499] and percentile(values, 99) == sorted(values)[989]
assert percentile([3.0], 0) == 3.0 and np.isnan(percentile([], 50))
print(f"ok: {checked} metrics agree to 1e-8 (the JSON carries every digit); nearest-rank percentiles")
PY
