#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every `lucid` subcommand answers --help (exit 0), and bad use gets a message and exit 2.
# Args: LUCID_EXE
set -u
lucid=$1
fail=0
for sub in record replay export metrics plot sweep calibrate estimate tune request; do
  out=$("$lucid" "$sub" --help 2>&1)
  rc=$?
  [ $rc -eq 0 ] || { echo "FAIL: lucid $sub --help exited $rc"; fail=1; }
  echo "$out" | grep -qi "usage" || { echo "FAIL: lucid $sub --help prints no usage"; fail=1; }
done
check() {  # expected-rc pattern command...
  local want=$1 pattern=$2; shift 2
  local out rc
  out=$("$@" 2>&1); rc=$?
  [ $rc -eq "$want" ] || { echo "FAIL: '$*' exited $rc, expected $want: $out"; fail=1; return; }
  echo "$out" | grep -qF -- "$pattern" || { echo "FAIL: '$*' does not say '$pattern': $out"; fail=1; }
}
check 2 "unknown subcommand 'nosuch' (allowed: record, replay," "$lucid" nosuch
check 2 "File does not exist: /nonexistent.lcmlog" "$lucid" replay /nonexistent.lcmlog
check 2 "--format: nope not in {csv,mat}" "$lucid" export /dev/null -o /tmp/x --format nope
check 2 "give either --study thesis|transparency or --param KEY=..." "$lucid" sweep --no-plot
check 2 "--param 'robot.mass_kg': expected KEY=V1,V2,... or KEY=START:STOP:N" "$lucid" sweep --param robot.mass_kg
check 2 "START:STOP:N needs numbers and 2 <= N <= 10000" "$lucid" sweep --param robot.mass_kg=1:2:1
check 2 "--allow-commands only matters with --speed or --realtime" "$lucid" replay /dev/null --allow-commands
check 2 "--robot.mass_kg -3: value -3.0 is out of range" "$lucid" replay /dev/null --robot.mass_kg -3
[ $fail = 0 ] && echo "lucid cli test: ok"
exit $fail
