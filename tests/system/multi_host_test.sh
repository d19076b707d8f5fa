#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Two "machines" on one lab network (issue 16, item 5): network namespaces joined by a veth
# pair, a multicast route on each side, LCM at ttl=1. Machine A runs the bench side
# (lucid-plant-sim, lucid-estimator), machine B the controller, as docs/NETWORK.md sets up a lab.
#  1. The loop closes across them: a lockstep run where every one of machine A's samples gets
#     its command from machine B, and the controlled interaction force stays small.
#  2. Authentication holds there: from machine A, an unsigned request (a stranger with only
#     the message types) is refused as unauthenticated by the controller on machine B, one
#     signed with another key too, and `lucid request` with the operators' key is obeyed.
# Needs root and network namespaces; exits 77 (CTest: skipped, with the reason) without them.
# Args: SOURCE_DIR BUILD_DIR PYTHON PORT
set -euo pipefail
src=$1 build=$2 python=$3 port=$4
skip() { echo "SKIP: $*"; exit 77; }
[ "$(id -u)" = 0 ] || skip "needs root to make network namespaces (ip netns)"
command -v ip > /dev/null || skip "no 'ip' command (iproute2)"
[ -x "$python" ] || { echo "FAIL: no venv python at '$python' (scripts/setup creates it)"; exit 1; }
tag="lucid$$"
grace_s=5         # for a process to stop after SIGINT
run_limit_s=120   # for the lockstep run (a few seconds when the loop closes)
answer_wait_s=10  # for an answer to a request
duration_s=2      # simulated time of the lockstep run
a="$tag-a" b="$tag-b"
tmp=$(mktemp -d)
pids=()
# Deletes a namespace and kills whatever still runs in it.
drop_ns() {
  local p
  for p in $(ip netns pids "$1" 2> /dev/null); do kill -KILL "$p" 2> /dev/null || true; done
  ip netns del "$1" 2> /dev/null || true
}
# Asks the processes started so far to stop, gives them grace_s, then kills what is left.
stop_all() {
  local p end=$((SECONDS + grace_s))
  for p in "${pids[@]}"; do kill -INT "$p" 2> /dev/null || true; done
  for p in "${pids[@]}"; do
    while kill -0 "$p" 2> /dev/null && [ $SECONDS -lt $end ]; do sleep 0.1; done
    kill -KILL "$p" 2> /dev/null || true
  done
  wait 2> /dev/null || true
  pids=()
}
cleanup() {
  stop_all
  drop_ns "$a"
  drop_ns "$b"
  rm -rf "$tmp"
}
trap cleanup EXIT
# A run that CTest killed (SIGKILL at its timeout) could not clean up: its namespaces go now.
for ns in $(ip netns list 2> /dev/null | grep -o '^lucid[0-9]*-[ab]' || true); do
  owner=${ns#lucid}
  kill -0 "${owner%-*}" 2> /dev/null || drop_ns "$ns"
done
ip netns add "$a" 2> "$tmp/err" || skip "cannot make a network namespace: $(cat "$tmp/err")"
ip netns add "$b"
# The lab network: one link (made inside the namespaces, so nothing is left in the host's),
# an address per machine, multicast routed onto the link.
ip link add "$tag-va" netns "$a" type veth peer name "$tag-vb" netns "$b" 2> "$tmp/err" ||
  skip "cannot make a veth pair: $(cat "$tmp/err")"
net=10.$((RANDOM % 200 + 20)).$((RANDOM % 250)).
ip -n "$a" addr add "${net}1/24" dev "$tag-va"
ip -n "$b" addr add "${net}2/24" dev "$tag-vb"
for ns in "$a" "$b"; do ip -n "$ns" link set lo up; done
ip -n "$a" link set "$tag-va" up
ip -n "$b" link set "$tag-vb" up
ip -n "$a" route add 224.0.0.0/4 dev "$tag-va"
ip -n "$b" route add 224.0.0.0/4 dev "$tag-vb"
on_a() { ip netns exec "$a" "$@"; }  # in the foreground (a background one: ip netns exec itself, so $! is its pid)
url="udpm://239.255.76.67:$port?ttl=1"
"$build/tools/lucid" keygen -o "$tmp/key" > /dev/null
export LUCID_KEY_FILE="$tmp/key"  # the operators' machines share the key

# 1. The loop across the link, lockstep (deterministic, whatever the load).
common=(--lcm-url "$url" --log-level warn)
ip netns exec "$b" "$build/controller/lucid-controller" "${common[@]}" --controller.autostart true --controller.max_sample_age_s 0 \
  --controller.estimate_wait_s 0.25 --summary "$tmp/controller.json" > "$tmp/controller.log" 2>&1 &
pids+=($!)
ip netns exec "$a" "$build/estimator/lucid-estimator" "${common[@]}" > "$tmp/estimator.log" 2>&1 &
pids+=($!)
if ! on_a timeout -k "$grace_s" "$run_limit_s" "$build/plant_sim/lucid-plant-sim" "${common[@]}" --clock lockstep \
  --duration "$duration_s" \
  --summary "$tmp/plant.json" > "$tmp/plant.log" 2>&1; then
  cat "$tmp/plant.log" "$tmp/controller.log" "$tmp/estimator.log"
  echo "FAIL: the lockstep run across the two namespaces did not finish"
  exit 1
fi
stop_all
"$python" - "$tmp/plant.json" "$duration_s" "$src/config/bench.toml" <<'PY'
import json, sys, tomllib
s = json.load(open(sys.argv[1]))
rate_hz = tomllib.load(open(sys.argv[3], "rb"))["loop"]["rate_hz"]
expected_ticks = round(float(sys.argv[2]) * rate_hz)
print(f"machine A: {s['ticks']} samples, {s['commands_received']} commands from machine B, "
      f"{s['lockstep_timeouts']} lockstep timeouts; RMS f_i {s['rms_f_i_n']:.3f} N against RMS f_h {s['rms_f_h_n']:.1f} N")
assert s["ticks"] == expected_ticks, (s["ticks"], expected_ticks)
assert s["commands_received"] == s["ticks"], "a sample went without its command from machine B"
assert s["command_seq_gaps"] == 0 and s["commands_rejected"] == 0, s
assert s["estimates_missing"] == 0, "an estimate from the estimator did not reach the plant's log"
# Transparency: the controller on machine B removes the interaction force (a passive robot
# leaves about the human's force; the closed loop on one host leaves 0.2 % of it).
max_f_i_share = 0.05
assert s["rms_f_i_n"] < max_f_i_share * s["rms_f_h_n"], s["rms_f_i_n"]
PY

# 2. Requests from machine A to the controller on machine B.
ip netns exec "$b" "$build/controller/lucid-controller" "${common[@]}" --controller.request_rate_hz 1000 \
  --controller.request_burst 1000 > "$tmp/controller2.log" 2>&1 &
pids+=($!)
on_a env PYTHONPATH="$src/tools/python:$build/python" "$python" - "$url" "$answer_wait_s" <<'PY'
import os, sys, time
import lcm
import lucid
from lucid_analysis.requests import RequestClient, sign

url, wait_s = sys.argv[1], float(sys.argv[2])
client = RequestClient(lcm.LCM(url))
request = client.request
ask = lambda r: client.ask(r, wait_s=wait_s, resend_s=0.2)  # noqa: E731 (a veth path may drop one)
S, K = lucid.controller_status_t, lucid.controller_request_t
st = ask(request(K.KIND_DISARM, 21))  # the stranger
assert not st.accepted and st.refusal == S.REFUSAL_UNAUTHENTICATED, (st.refusal, st.refusal_text)
st = ask(sign(request(K.KIND_ARM, 22), "CONTROLLER_REQUEST", os.urandom(32)))  # another key
assert not st.accepted and st.refusal == S.REFUSAL_UNAUTHENTICATED, (st.refusal, st.refusal_text)
print("machine B refused machine A's unsigned and foreign-key requests:", st.refusal_text)
PY
# The operator on machine A, with the key: obeyed (exit 0: accepted).
if ! on_a "$build/tools/lucid" request --lcm-url "$url" --timeout "$answer_wait_s" force 0 > "$tmp/request.log" 2>&1; then
  cat "$tmp/request.log" "$tmp/controller2.log"
  echo "FAIL: machine B did not accept the operator's signed request from machine A"
  exit 1
fi
echo "machine B accepted the operator's signed request: $(tail -1 "$tmp/request.log")"
stop_all

# 3. docs/NETWORK.md's single-host advice: a ttl=0 process on machine B hears machine A while
# B's multicast route is onto the link (ttl=0 limits sending only), and nothing once it is
# onto lo.
listen_on_b() {  # ROUTE_DEV: prints how many of A's 20 messages a ttl=0 listener on B heard
  ip -n "$b" route replace 224.0.0.0/4 dev "$1"
  ip netns exec "$b" "$python" - "$url" 3 > "$tmp/listen.log" 2>&1 <<'PY' &
import sys, time
import lcm
lc = lcm.LCM(sys.argv[1].replace("ttl=1", "ttl=0"))
heard = []
lc.subscribe("CONTROLLER_REQUEST", lambda channel, data: heard.append(data))
end = time.time() + float(sys.argv[2])
while time.time() < end:
    lc.handle_timeout(100)
print(len(heard))
PY
  local listener=$!
  sleep 0.5
  on_a "$python" - "$url" <<'PY'
import sys, time
import lcm
lc = lcm.LCM(sys.argv[1])
for _ in range(20):
    lc.publish("CONTROLLER_REQUEST", b"from machine A")
    time.sleep(0.1)
PY
  wait "$listener" || { cat "$tmp/listen.log" >&2; echo "FAIL: the listener on machine B failed" >&2; exit 1; }
  tail -1 "$tmp/listen.log"
}
heard=$(listen_on_b "$tag-vb")
[ "$heard" -gt 0 ] || { echo "FAIL: a ttl=0 listener on machine B, route onto the link, heard nothing from A"; exit 1; }
heard_lo=$(listen_on_b lo)
[ "$heard_lo" = 0 ] || { echo "FAIL: with multicast routed onto lo, machine B still heard $heard_lo messages from A"; exit 1; }
echo "a ttl=0 listener on machine B heard $heard of A's 20 messages with its route onto the link, none onto lo"
echo "PASS"
