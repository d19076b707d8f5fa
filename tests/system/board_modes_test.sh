#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The other ways over the board link, through scripts/sim as a user runs them:
#   - `--board DEVICE` (a real board's path): here lucid-board-emu started by hand, its link given
#     as the device, so scripts/sim starts only the bridge (and what the loop mode needs);
#   - host-loop mode (--set board.loop=host): lucid-controller commands the board over the link;
#   - --shadow: lucid-estimator runs on the telemetry and publishes ESTIMATE_SHADOW, not ESTIMATE.
# Checks that the board ran FULL without a fault, that the host's commands acted on the
# interaction force, and what the log holds.
# At loop.rate_hz = 500 (RATE_HZ): the host loop with its shadow estimator is seven processes
# exchanging LCM at the loop rate, every process hearing every message of the group. At 5 kHz a
# shared 2-core CI machine could not keep them on time (the emulator overran half its ticks and
# the board rejected a third of the late commands); at 1 kHz a CI run once lost the CPU for a
# third of its run (the emulator woke more than 1 ms late 496 times) and the board zeroed 1230 of
# 3000 ticks for want of a fresh command. The plumbing under test does not depend on the rate;
# the 5 kHz board loop is system.demo_board's and the PIL tests'.
# Args: SOURCE_DIR BUILD_DIR PORT [RATE_HZ]
set -u
src=$1 build=$2 port=$3 rate=${4:-500}
export LUCID_BUILD_DIR=$build
tmp=$(mktemp -d)
url="udpm://239.255.76.67:$port?ttl=0"
trap 'kill -INT $emu 2>/dev/null; rm -rf "$tmp"; pkill -KILL -f "239.255.76.67:$port" 2>/dev/null' EXIT
fail=0
"$build/hw_bridge/lucid-board-emu" --lcm-url "$url" --link "$tmp/board" --plant_sim.duration_s 3 --loop.rate_hz "$rate" \
  --log-level warn --summary "$tmp/emu.json" 2> "$tmp/emu.err" &
emu=$!
for _ in $(seq 100); do [ -e "$tmp/board" ] && break; sleep 0.05; done
[ -e "$tmp/board" ] || { cat "$tmp/emu.err"; echo "FAIL: no emulated board"; exit 1; }
"$src/scripts/sim" --board "$tmp/board" --duration 4 --port "$port" --quiet --shadow \
  --set board.loop=host --set loop.rate_hz="$rate" --set board.heartbeat_timeout_s=0.5 --set controller.autostart=true \
  --log "$tmp/run.lcmlog" --bridge-summary "$tmp/link.json" > "$tmp/sim.out" 2>&1
rc=$?
wait $emu
[ $rc -eq 0 ] || { cat "$tmp/sim.out"; echo "FAIL: scripts/sim --board DEVICE exited with $rc"; fail=1; }
"$src/.venv/bin/python" - "$tmp/emu.json" "$tmp/link.json" "$tmp/run.lcmlog" "$rate" <<'PY' || fail=1
import collections, json, sys
import lcm
emu, link = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
print(f"host loop over the link: RMS f_i {emu['rms_f_i_n']:.3f} N, board mode {emu['controller_mode_seen']}, "
      f"faults {emu['board_faults']}, {link['commands_forwarded']} HOST_COMMANDs forwarded, "
      f"{emu['watchdog_zero_ticks']} ticks at zero for want of a fresh one")
assert emu["controller_mode_seen"] == 4 and emu["board_faults"] == 0, emu
# The passive robot leaves about 15 N RMS with this seed (scripts/demo). The host loop pays the
# link's round trip and this shared machine's jitter (0.25 N on a quiet machine, more under load), so the
# check is that the host's commands act: at least half of the force removed, the board at zero
# for want of a fresh command on fewer than a quarter of the ticks.
assert emu["rms_f_i_n"] < 7.5, emu["rms_f_i_n"]
assert emu["watchdog_zero_ticks"] < emu["ticks"] / 4, emu
ticks = emu["ticks"]
assert ticks == 3 * int(sys.argv[4]), emu
assert link["commands_forwarded"] > ticks / 2, link
counts = collections.Counter(e.channel for e in lcm.EventLog(sys.argv[3], "r"))
print(dict(counts))
assert counts["ESTIMATE_SHADOW"] > ticks / 2, "the shadow estimator published too little"
assert counts["ESTIMATE"] > ticks / 2 and counts["COMMAND"] > ticks / 2 and counts["BRIDGE_STATUS"] > 10, counts
PY
exit $fail
