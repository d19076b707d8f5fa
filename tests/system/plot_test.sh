#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# lucid plot's kinds that the demo does not draw (sensitivity bars, sweep curves, an estimate
# from a CSV), through `lucid sweep` and `lucid plot`, and its errors on bad input.
# Args: LUCID_EXE
set -u
lucid=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
is_png() { [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ]; }

"$lucid" sweep --param robot.mass_kg=5,7 --plant_sim.duration_s 0.5 -o "$tmp/sweep" > "$tmp/sweep.out" 2>&1 \
  || { cat "$tmp/sweep.out"; echo "FAIL: lucid sweep"; fail=1; }
is_png "$tmp/sweep/sweep.png" || { cat "$tmp/sweep.out"; echo "FAIL: sweep.png is not a PNG"; fail=1; }
[ -s "$tmp/sweep/sweep.md" ] || { echo "FAIL: no sweep.md"; fail=1; }

printf 'group,condition,model,robust,rmse_n,rms_f_h_n,percent\ng,nominal,linear,no,0.1,20,0.5\ng,nominal,agnostic,yes,0.4,20,2\ng,K x2,linear,no,8,20,40\ng,K x2,agnostic,yes,0.4,20,2\n' > "$tmp/sens.csv"
"$lucid" plot sensitivity "$tmp/sens.csv" -o "$tmp/sens.png" > "$tmp/sens.out" 2>&1 || { cat "$tmp/sens.out"; echo "FAIL: plot sensitivity"; fail=1; }
is_png "$tmp/sens.png" || { echo "FAIL: sens.png is not a PNG"; fail=1; }
grep -q "2 conditions x 2 models" "$tmp/sens.out" || { cat "$tmp/sens.out"; echo "FAIL: sensitivity summary"; fail=1; }

printf 't,f_i_est,var_f_i,f_i\n0,1,0.01,1.1\n0.001,2,0.01,1.9\n0.002,3,0.01,3\n' > "$tmp/est.csv"
"$lucid" plot estimate "$tmp/est.csv" -o "$tmp/est.png" > "$tmp/est.out" 2>&1 || { cat "$tmp/est.out"; echo "FAIL: plot estimate CSV"; fail=1; }
grep -q "RMSE 0.0816 N over 3 samples" "$tmp/est.out" || { cat "$tmp/est.out"; echo "FAIL: CSV RMSE (sqrt(0.02/3))"; fail=1; }

# Bad input: a clear message and exit 2, never a traceback.
printf 't,x\n0,1\n' > "$tmp/bad.csv"
"$lucid" plot estimate "$tmp/bad.csv" -o "$tmp/x.png" > "$tmp/bad.out" 2>&1
rc=$?
[ $rc -eq 2 ] || { echo "FAIL: plot estimate on a CSV without f_i_est exited $rc"; fail=1; }
grep -q "no column f_i_est (columns: t, x)" "$tmp/bad.out" || { cat "$tmp/bad.out"; echo "FAIL: message"; fail=1; }
grep -q Traceback "$tmp/bad.out" && { echo "FAIL: a Python traceback"; fail=1; }
"$lucid" plot sensitivity "$tmp/bad.csv" -o "$tmp/x.png" > "$tmp/bad2.out" 2>&1
[ $? -eq 2 ] && grep -q "needs columns condition, model, percent" "$tmp/bad2.out" || { cat "$tmp/bad2.out"; echo "FAIL: sensitivity on a bad CSV"; fail=1; }
[ $fail = 0 ] && echo "plot test: ok"
exit $fail
