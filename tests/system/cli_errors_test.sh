#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every process: --help works; bad options, bad values and unknown config keys exit non-zero
# with a message that names the option or key.
set -u
fail=0
expect() {  # description, expected exit code (or "nonzero"), regex, command...
  local what=$1 want=$2 regex=$3; shift 3
  local out rc
  out=$("$@" 2>&1 </dev/null); rc=$?
  if [ "$want" = nonzero ]; then [ $rc -ne 0 ] || { echo "FAIL $what: exit 0"; fail=1; return; }
  else [ $rc -eq "$want" ] || { echo "FAIL $what: exit $rc, want $want"; echo "$out" | head -5; fail=1; return; }
  fi
  echo "$out" | grep -Eq -- "$regex" || { echo "FAIL $what: output does not match /$regex/:"; echo "$out" | head -5; fail=1; return; }
  echo "ok   $what"
}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '[robot]\nmass_kg = 16.0\nmystery = 1\n' > "$tmp/unknown.toml"
printf '[coupling]\nstiffness_n_per_m = -3\n' > "$tmp/range.toml"
for exe in "$@"; do
  name=$(basename "$exe")
  expect "$name --help shows usage" 0 "^Usage: " "$exe" --help
  expect "$name --help lists the config keys" 0 "--coupling.stiffness_n_per_m" "$exe" --help
  expect "$name unknown option" 2 "--no-such-option" "$exe" --no-such-option
  expect "$name bad value on the command line" 2 "robot.mass_kg.*out of range.*\[0.01, 1000\] kg" "$exe" --robot.mass_kg 5000
  expect "$name non-numeric value" 2 "robot.mass_kg.*not a number" "$exe" --robot.mass_kg heavy
  expect "$name unknown key in a config file" 2 "unknown.toml:3: unknown key 'robot.mystery'" "$exe" --config "$tmp/unknown.toml"
  expect "$name out-of-range key in a config file" 2 "range.toml:2: coupling.stiffness_n_per_m" "$exe" --config "$tmp/range.toml"
  expect "$name missing config file" 2 "cannot read config file '/nonexistent.toml'" "$exe" --config /nonexistent.toml
  expect "$name bad choice" 2 "controller.mode.*one of: disabled, ff, ff_acc, full" "$exe" --controller.mode turbo
  expect "$name bad LCM URL" nonzero "lcm-url|LCM" "$exe" --lcm-url "bogus://nowhere"
done
exit $fail
