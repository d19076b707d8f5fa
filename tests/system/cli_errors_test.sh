#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every process: --help works; bad options, bad values and unknown config keys exit non-zero
# with a message that names the option or key. A config path that is not a regular file, a
# value of the wrong TOML type and an estimator without measurements are errors (exit 2) in
# every process and in every lucid subcommand that reads a config (given as an argument
# named .../lucid).
set -u
fail=0
expect() {  # description, expected exit code (or "nonzero"), regex, command...
  local what=$1 want=$2 regex=$3; shift 3
  local out rc
  out=$(timeout 20 "$@" 2>&1 </dev/null); rc=$?
  [ $rc -eq 124 ] && { echo "FAIL $what: still running after 20 s (hangs)"; fail=1; return; }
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
printf '[robot]\nmass_kg = "3"\n' > "$tmp/string.toml"
printf '[robot]\n# an array\nmass_kg = [3.0]\n' > "$tmp/array.toml"
printf '[estimator]\nmeasurements = []\n' > "$tmp/nomeas.toml"
printf 't,x_r,f_r\n0,0,0\n0.0002,0,0\n' > "$tmp/in.csv"
mkdir "$tmp/dir"
# Bad config files: description suffix, expected message, the file.
bad_configs() {  # name, command prefix... (the config option is appended)
  local name=$1; shift
  expect "$name --config DIR" 2 "config file '$tmp/dir' is a directory" "$@" "$tmp/dir"
  expect "$name --config /dev/null" 2 "config file '/dev/null' is a character device \(allowed: a regular TOML file" "$@" /dev/null
  expect "$name --config /dev/zero (no hang)" 2 "config file '/dev/zero' is a character device" "$@" /dev/zero
  expect "$name --config /proc/self/mem" 2 "cannot read config file '/proc/self/mem': Input/output error" "$@" /proc/self/mem
  expect "$name mass_kg = \"3\"" 2 "string.toml:2: robot.mass_kg: \"3\" is a string, not a number \(allowed: \[0.01, 1000\] kg\)" "$@" "$tmp/string.toml"
  expect "$name mass_kg = [3.0]" 2 "array.toml:3: robot.mass_kg: \[3.0\] is an array, not a number" "$@" "$tmp/array.toml"
  expect "$name measurements = []" 2 "estimator.measurements = \[\]: the estimator needs at least one measurement" "$@" "$tmp/nomeas.toml"
}
for exe in "$@"; do
  name=$(basename "$exe")
  if [ "$name" = lucid ]; then
    bad_configs "lucid tune" "$exe" tune --config
    bad_configs "lucid replay" "$exe" replay "$tmp/in.csv" --no-output --config
    bad_configs "lucid record" "$exe" record -o "$tmp/rec.lcmlog" --config
    bad_configs "lucid sweep" "$exe" sweep --no-plot --param robot.mass_kg=10,20 -o "$tmp/sweep" --config
    bad_configs "lucid request" "$exe" request arm --config
    bad_configs "lucid estimate" "$exe" estimate "$tmp/in.csv" -o "$tmp/est.csv" --calibration
    continue
  fi
  if [ "$name" = lucid-hw-bridge ]; then  # its scheduling options (lucid::apply_realtime)
    expect "$name --help lists the scheduling options" 0 "--fifo-priority" "$exe" --help
    expect "$name --busy-poll with --fifo-priority" 2 "--busy-poll with --fifo-priority 5: a SCHED_FIFO loop" \
      "$exe" --device "$tmp/no-board" --busy-poll --fifo-priority 5
    expect "$name --fifo-priority out of range" 2 "--fifo-priority: Value 100 not in range 1 to 99" \
      "$exe" --device "$tmp/no-board" --fifo-priority 100
    continue
  fi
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
  bad_configs "$name" "$exe" --config
done
# --summary on a full disk: exit 3 naming the path and the OS's reason (issue 11, point 9).
url="udpm://239.255.76.67:17531?ttl=0"
expect "lucid-plant-sim --summary on a full disk" 3 "I/O error: /dev/full: No space left on device" \
  "$1" --lcm-url "$url" --clock lockstep --duration 0.001 --plant_sim.startup_timeout_s 0 --summary /dev/full
expect "lucid-controller --summary on a full disk" 3 "I/O error: /dev/full: No space left on device" \
  timeout --preserve-status -s INT 1 "$3" --lcm-url "$url" --summary /dev/full
exit $fail
