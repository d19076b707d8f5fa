#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every `lucid` subcommand answers --help (exit 0), and bad use gets a message and exit 2.
# Args: LUCID_EXE
set -u
lucid=$1
fail=0
for sub in record replay export metrics plot sweep calibrate estimate tune request keygen; do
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
# lucid keygen: a new file of mode 0600 holding 64 hex digits; an existing one only with --force;
# lucid request refuses a key file others can read, and one that is not a key, naming it.
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
check 0 "wrote a new request key to $scratch/k" "$lucid" keygen -o "$scratch/k"
[ "$(stat -c %a "$scratch/k")" = 600 ] || { echo "FAIL: lucid keygen wrote mode $(stat -c %a "$scratch/k")"; fail=1; }
grep -qxE '[0-9a-f]{64}' "$scratch/k" || { echo "FAIL: lucid keygen wrote: $(cat "$scratch/k")"; fail=1; }
first=$(cat "$scratch/k")
check 2 "File exists (it exists: give --force to replace it)" "$lucid" keygen -o "$scratch/k"
[ "$(cat "$scratch/k")" = "$first" ] || { echo "FAIL: lucid keygen replaced a key without --force"; fail=1; }
chmod 644 "$scratch/k"
check 0 "wrote a new request key" "$lucid" keygen -o "$scratch/k" --force
[ "$(stat -c %a "$scratch/k")" = 600 ] || { echo "FAIL: lucid keygen --force left mode $(stat -c %a "$scratch/k")"; fail=1; }
[ "$(cat "$scratch/k")" != "$first" ] || { echo "FAIL: lucid keygen --force wrote the same key"; fail=1; }
chmod 640 "$scratch/k"
check 2 "has mode 0640: allowed 0600 or stricter" "$lucid" request arm --key-file "$scratch/k" --timeout 0.1
chmod 600 "$scratch/k"
LUCID_KEY_FILE="$scratch/k" check 3 "no answer on CONTROLLER_STATUS" "$lucid" request arm --timeout 0.1 \
  --lcm-url "udpm://239.255.76.67:17471?ttl=0"
echo "not a key" > "$scratch/bad" && chmod 600 "$scratch/bad"
LUCID_KEY_FILE="$scratch/bad" check 2 "allowed content is 64 hex digits" "$lucid" request arm --timeout 0.1
check 2 "No such file or directory (make one with: lucid keygen -o $scratch/none)" "$lucid" request arm \
  --key-file "$scratch/none"
[ $fail = 0 ] && echo "lucid cli test: ok"
exit $fail
