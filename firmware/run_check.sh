#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs the firmware check under QEMU (STM32F405, semihosting, -icount shift=0 so SysTick counts
# instructions) and compares it with the host builds: float bit for bit, double within a
# stated tolerance. Args: FW_ELF HOST_FLOAT HOST_DOUBLE
set -u
elf=$1 host_float=$2 host_double=$3
[ -n "$elf" ] && [ -f "$elf" ] || { echo "FAIL: no firmware ELF '$elf' (arm-none-eabi-g++ missing? run scripts/setup)"; exit 1; }
command -v qemu-system-arm >/dev/null || { echo "FAIL: qemu-system-arm missing (run scripts/setup)"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
timeout 120 qemu-system-arm -M netduinoplus2 -display none -monitor none -serial none \
  -chardev file,id=sh0,path="$tmp/target.out" -semihosting-config enable=on,target=native,chardev=sh0 \
  -icount shift=0 -kernel "$elf" < /dev/null
rc=$?
[ $rc -eq 0 ] || { echo "FAIL: firmware exited with $rc under QEMU (3 = fault)"; cat "$tmp/target.out"; exit 1; }
"$host_float" > "$tmp/host_float.out" || { echo "FAIL: host float build failed"; exit 1; }
"$host_double" > "$tmp/host_double.out" || { echo "FAIL: host double build failed"; exit 1; }
grep -v '^#' "$tmp/target.out" > "$tmp/target.cmp"
grep -v '^value\|^agnostic_value\|^schedule_value' "$tmp/host_float.out" > "$tmp/host.cmp"
lines=$(grep -c '^f_i ' "$tmp/target.cmp")
[ "$lines" -eq 1000 ] || { echo "FAIL: target printed $lines of 1000 samples"; head "$tmp/target.out"; exit 1; }
agnostic_lines=$(grep -c '^agnostic f_i ' "$tmp/target.cmp")
[ "$agnostic_lines" -eq 1000 ] || { echo "FAIL: target printed $agnostic_lines of 1000 agnostic samples"; tail "$tmp/target.out"; exit 1; }
schedule_lines=$(grep -c '^schedule f_i ' "$tmp/target.cmp")
[ "$schedule_lines" -eq 1000 ] || { echo "FAIL: target printed $schedule_lines of 1000 schedule samples"; tail "$tmp/target.out"; exit 1; }
if ! diff <(sed 's/, float$//' "$tmp/target.cmp") <(sed 's/, float$//' "$tmp/host.cmp") > "$tmp/diff"; then
  echo "FAIL: Cortex-M4F and host float estimates differ:"; head -20 "$tmp/diff"; exit 1
fi
sup=$(grep '^supervisor:' "$tmp/target.cmp")
# The supervisor ran FULL, faulted on the injected Inf at step 7000 until the requests at 7500
# re-armed it (3 accepted): the fault lasted exactly 500 ticks.
[[ "$sup" == *" fault 500 requests accepted 3" ]] || { echo "FAIL: supervisor did not fault and re-arm as scripted: $sup"; exit 1; }
echo "target == host float, bit for bit: 10000 steps, $(grep '^checksum' "$tmp/target.cmp"), $(grep '^rejected' "$tmp/target.cmp" | sed "s/^rejected //") rejected samples, $sup"
echo "agnostic estimator (own float tanh): target == host float, bit for bit: 10000 steps, $(grep '^agnostic checksum' "$tmp/target.cmp" | sed 's/^agnostic //'), $(grep '^agnostic rejected' "$tmp/target.cmp" | sed 's/^agnostic //')"
# The covariance schedule took over once the pattern was periodic: at least 80 % of the ticks
# (the restarts after the injected NaN and Inf forget it), and changes f_i by at most 0.05 N (the
# float-vs-double bound: float rounds its update Δx = P⁺ Hᵀ R⁻¹ ν differently).
reused=$(sed -n 's/^schedule reused \([0-9]*\) .*/\1/p' "$tmp/target.cmp")
[ -n "$reused" ] && [ "$reused" -ge 8000 ] || { echo "FAIL: the covariance schedule was used on ${reused:-no} of 10000 ticks (want >= 8000)"; exit 1; }
echo "covariance schedule: target == host float, bit for bit: $(grep '^schedule checksum' "$tmp/target.cmp" | sed 's/^schedule //'), $(grep '^schedule reused' "$tmp/target.cmp" | sed 's/^schedule //') (of 10000 ticks)"
paste <(grep '^value' "$tmp/host_float.out") <(grep '^schedule_value' "$tmp/host_float.out") | awk '
  { d = $3 - $7; if (d < 0) d = -d; if (d > max) { max = d; at = $2 } n++ }
  END { printf "covariance schedule vs computed (float): f_i max |difference| %.3g N at step %d (bound 0.05 N), %d steps\n", max, at, n;
        exit (n == 10000 && max < 0.05) ? 0 : 1 }' || { echo "FAIL: the covariance schedule changes the estimate beyond the bound"; exit 1; }
grep '^#' "$tmp/target.out" | sed 's/^# /target: /'
# float vs double: max |f_i,float - f_i,double| over all steps, bound 0.05 N (float carries ~1e-5
# relative error on A = I + O(dt); the estimate is O(30 N)).
# f_r: the force feedback multiplies the estimate's error by K_p,f = 8, bound 0.5 N.
paste <(grep '^value' "$tmp/host_float.out") <(grep '^value' "$tmp/host_double.out") | awk '
  { d = $3 - $7; if (d < 0) d = -d; if (d > max) { max = d; at = $2 }
    e = $4 - $8; if (e < 0) e = -e; if (e > maxr) { maxr = e; atr = $2 } n++ }
  END { printf "float vs double: f_i max |difference| %.3g N at step %d (bound 0.05 N), f_r %.3g N at step %d (bound 0.5 N), %d steps\n", max, at, maxr, atr, n;
        exit (n == 10000 && max < 0.05 && maxr < 0.5) ? 0 : 1 }' || { echo "FAIL: float and double differ beyond the bounds"; exit 1; }
paste <(grep '^agnostic_value' "$tmp/host_float.out") <(grep '^agnostic_value' "$tmp/host_double.out") | awk '
  { d = $3 - $6; if (d < 0) d = -d; if (d > max) { max = d; at = $2 } n++ }
  END { printf "agnostic float vs double: f_i max |difference| %.3g N at step %d (bound 0.05 N), %d steps\n", max, at, n;
        exit (n == 10000 && max < 0.05) ? 0 : 1 }' || { echo "FAIL: agnostic float and double differ beyond the bound"; exit 1; }
