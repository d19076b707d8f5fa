#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Records a short lockstep run with lcm-logger through scripts/sim, then decodes every event
# with the generated Python types and with the Java jar that lcm-spy uses.
# Args: SOURCE_DIR BUILD_DIR PYTHON TYPES_JAR PORT
set -euo pipefail
src=$1 build=$2 python=$3 jar=$4 port=$5
[ -x "$python" ] || { echo "FAIL: no venv python at '$python' (scripts/setup creates it)"; exit 1; }
[ -f "$jar" ] || { echo "FAIL: no types jar at '$jar'"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
LUCID_BUILD_DIR=$build "$src/scripts/sim" --lockstep --duration 1 --port "$port" --quiet \
  --log "$tmp/run.lcmlog" --summary "$tmp/summary.json"
PYTHONPATH="$src/tools/python:$build/python" "$python" - "$tmp/run.lcmlog" <<'PY'
import sys
import lcm
import lucid
from lucid_analysis import load_log

types = {"SENSOR": lucid.sensor_sample_t, "ESTIMATE": lucid.estimate_t, "COMMAND": lucid.actuator_cmd_t,
         "SIM_TRUTH": lucid.sim_truth_t, "CONTROLLER_STATUS": lucid.controller_status_t, "RUN_INFO": lucid.run_info_t}
counts = {}
for event in lcm.EventLog(sys.argv[1], "r"):
    if event.channel == "LCM_SELF_TEST":  # LCM's own start-up message
        continue
    msg = types[event.channel].decode(event.data)  # raises on a fingerprint mismatch
    counts[event.channel] = counts.get(event.channel, 0) + 1
print("python decoded:", counts)
for channel in ("SENSOR", "ESTIMATE", "COMMAND", "SIM_TRUTH", "CONTROLLER_STATUS", "RUN_INFO"):
    assert counts.get(channel, 0) > 0, f"no {channel} events"
# 1 s at 5 kHz: with the queue shim lcm-logger records every event (the startup handshake may
# add duplicates of sample 0).
assert counts["SENSOR"] >= 5000, counts

log = load_log(sys.argv[1])
s, e, t = log["SENSOR"], log["ESTIMATE"], log["SIM_TRUTH"]
for name in ("SENSOR", "SIM_TRUTH", "ESTIMATE", "COMMAND"):
    seq = log[name]["seq"]
    assert len(seq) == 5000 and seq[0] == 0 and seq[-1] == 4999, (name, len(seq), seq[0], seq[-1])
assert (s["valid"] & lucid.sensor_sample_t.X_R).all()
common = sorted(set(e["seq"]) & set(t["seq"]))
import numpy as np
ie = np.searchsorted(e["seq"], common)
it = np.searchsorted(t["seq"], common)
rmse = float(np.sqrt(np.mean((e["f_i"][ie] - t["f_i"][it]) ** 2)))
print(f"python: {len(common)} matched estimates, RMSE {rmse:.4f} N")
assert rmse < 0.5, rmse
assert e["state_len"][0] == 5 and e["state"].shape[1] == 12
# The run record written by lucid record, parsed by the helper.
assert log.run_info is not None and "[estimator]" in log.run_info.config_toml, log.run_info
assert log.run_info.num_types == len(log.run_info.type_names) >= 7
assert "log_utime_us" in s.dtype.names
PY
# A replayed log: the new channel is found by its fingerprint (REPLAY_ESTIMATE is an estimate_t).
"$build/tools/lucid" replay "$tmp/run.lcmlog" -o "$tmp/replayed.lcmlog" > /dev/null
PYTHONPATH="$src/tools/python:$build/python" "$python" - "$tmp/replayed.lcmlog" <<'PY'
import sys
import numpy as np
from lucid_analysis import load_log
log = load_log(sys.argv[1])
r, e = log["REPLAY_ESTIMATE"], log["ESTIMATE"]
assert len(r) == 5000 and np.array_equal(r["f_i"], e["f_i"]), "a replay with the recorded configuration reproduces the estimates"
print("python: REPLAY_ESTIMATE found by fingerprint, equal to ESTIMATE")
PY
cat > "$tmp/DecodeLog.java" <<'JAVA'
import java.io.EOFException;
import java.util.HashMap;
import java.util.Map;
import lcm.logging.Log;

public class DecodeLog {
  public static void main(String[] args) throws Exception {
    Log log = new Log(args[0], "r");
    Map<String, Integer> counts = new HashMap<>();
    try {
      while (true) {
        Log.Event ev = log.readNext();
        switch (ev.channel) {
          case "SENSOR": new lucid.sensor_sample_t(ev.data); break;
          case "ESTIMATE": new lucid.estimate_t(ev.data); break;
          case "COMMAND": new lucid.actuator_cmd_t(ev.data); break;
          case "SIM_TRUTH": new lucid.sim_truth_t(ev.data); break;
          case "CONTROLLER_STATUS": new lucid.controller_status_t(ev.data); break;
          case "RUN_INFO": new lucid.run_info_t(ev.data); break;
          case "LCM_SELF_TEST": continue;
          default: throw new RuntimeException("unknown channel " + ev.channel);
        }
        counts.merge(ev.channel, 1, Integer::sum);
      }
    } catch (EOFException end) {
      // end of log
    }
    System.out.println("java decoded: " + counts);
    if (counts.size() != 6) throw new RuntimeException("missing channels: " + counts);
  }
}
JAVA
java -cp "/usr/share/java/lcm.jar:$jar" "$tmp/DecodeLog.java" "$tmp/run.lcmlog"
echo "log decodes with the Python types and the Java jar"
