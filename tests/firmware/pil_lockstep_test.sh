#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Processor in the loop, checked (issue 14): a fixed-seed lockstep run of the board firmware in
# QEMU (scripts/sim --board qemu --lockstep: lucid-plant-sim --pil, lucid-hw-bridge --pil
# --capture) must equal the host float build of the same board loop bit for bit
# (lucid-fw-pil-replay on the captured bytes: every TELEMETRY frame and ACK), and its
# transparency ratio (rms f_i controlled / rms f_i passive) must be within 5 % of the host
# loop's (lucid-estimator + lucid-controller, the same seed and configuration).
# --agnostic: the same with the attachment-agnostic estimator (CONFIG estimator_model, the
# calibration in a MODEL frame; the law on the sensors' signals), shorter.
# Usage: pil_lockstep_test.sh SOURCE_DIR BUILD_DIR PORT [--agnostic]
set -uo pipefail
src=$1 build=$2 port=$3 variant=${4:-}
duration=1.5
seed=5
model=()
if [ "$variant" = --agnostic ]; then
  duration=0.8
  model=(--set estimator.model=agnostic --set controller.signal_source=sensor)
elif [ -n "$variant" ]; then
  echo "FAIL: unknown option '$variant' (allowed: --agnostic)"; exit 2
fi
work=$(mktemp -d "${TMPDIR:-/tmp}/lucid-pil.XXXXXX")
trap 'rm -rf "$work"' EXIT
export LUCID_BUILD_DIR=$build
common=(--lockstep --duration "$duration" --seed "$seed" --no-logger --quiet "${model[@]}")
run() {  # name, args...
  local name=$1; shift
  if ! "$src/scripts/sim" "${common[@]}" "$@" 2> "$work/$name.stderr"; then
    echo "FAIL: the $name run failed:"; tail -30 "$work/$name.stderr"; exit 1
  fi
}
run passive --port "$port" --set controller.mode=disabled --summary "$work/passive.json"
run host --port $((port + 1)) --set controller.mode=full --summary "$work/host.json"
# A board that finds the host silent for the heartbeat timeout (1 s, the most CONFIG allows)
# ticks free, and those ticks are not in the replay. That happens only when this machine stalls
# QEMU or the bridge for over a second (QEMU's virtual clock follows the real one while the board
# waits), which a busy CI machine does now and then: the replay names it (and compares nothing
# else in that run), and the run is repeated once and compared in full. Any other failure, or
# silence twice, fails.
for attempt in 1 2; do
  rm -rf "$work/capture" && mkdir -p "$work/capture"
  start=$SECONDS
  run pil --port $((port + 2)) --set controller.mode=full --board qemu --capture "$work/capture" \
    --summary "$work/pil.json" --bridge-summary "$work/pil-link.json"
  echo "PIL run: ${duration} s simulated in $((SECONDS - start)) s"
  if "$build/firmware/lucid-fw-pil-replay" "$work/capture" > "$work/replay.out"; then
    cat "$work/replay.out"; break
  fi
  cat "$work/replay.out"
  if [ "$attempt" = 1 ] && grep -q "found the host silent" "$work/replay.out" \
      && [ "$(grep -c '^FAIL' "$work/replay.out")" -eq 1 ]; then
    echo "NOTE: this machine held QEMU or the bridge for over the board's heartbeat timeout; running the PIL once more"
    continue
  fi
  echo "FAIL: the PIL run and the host float replay differ"; exit 1
done
# Every sample of the run answered, and equal: the replay compares what both sent.
frames=$(sed -n 's/.*bit for bit: \([0-9]*\) TELEMETRY.*/\1/p' "$work/replay.out")
[ "${frames:-0}" -ge $(python3 -c "print(round($duration * 5000))") ] || { echo "FAIL: only ${frames:-0} TELEMETRY frames compared"; exit 1; }

value() { python3 -c 'import json,sys; v=json.load(open(sys.argv[1]))[sys.argv[2]]; print(v if v is not None else "nan")' "$1" "$2"; }
passive=$(value "$work/passive.json" rms_f_i_n)
host=$(value "$work/host.json" rms_f_i_n)
pil=$(value "$work/pil.json" rms_f_i_n)
timeouts=$(value "$work/pil.json" lockstep_timeouts)
ticks=$(value "$work/pil.json" ticks)
python3 - "$passive" "$host" "$pil" "$ticks" "$timeouts" "$duration" <<'EOF' || exit 1
import sys
passive, host, pil = (float(v) for v in sys.argv[1:4])
ticks, timeouts, duration = int(sys.argv[4]), int(sys.argv[5]), float(sys.argv[6])
r_host, r_pil = host / passive, pil / passive
print(f"transparency ratio: host loop {r_host:.4f}, PIL {r_pil:.4f} (rms f_i {host:.4f} / {pil:.4f} N, passive {passive:.3f} N)"
      f"; PIL/host {r_pil / r_host:.3f} (bound 0.95..1.05); {ticks} ticks, {timeouts} lockstep timeouts")
ok = abs(r_pil / r_host - 1.0) <= 0.05 and ticks == round(duration * 5000) and timeouts == 0
if not ok:
    print("FAIL: the PIL transparency ratio is not within 5 % of the host loop's, or ticks are missing, "
          "or the plant timed out waiting for the board")
sys.exit(0 if ok else 1)
EOF
