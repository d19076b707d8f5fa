#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A Python client as issue 16's stranger was (the lcm package and the generated types, nothing
# else) against a running lucid-controller: unsigned, foreign-key and replayed requests are
# refused and named; the same client with the operators' key (lucid_analysis.requests, an
# implementation of the MAC independent of the C++ one) is obeyed.
# Args: SOURCE_DIR BUILD_DIR PYTHON CONTROLLER_EXE LUCID_EXE PORT
set -euo pipefail
src=$1 build=$2 python=$3 controller=$4 lucid=$5 port=$6
[ -x "$python" ] || { echo "FAIL: no venv python at '$python' (scripts/setup creates it)"; exit 1; }
tmp=$(mktemp -d)
pid=
cleanup() { [ -z "$pid" ] || kill -INT "$pid" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$tmp"; }
trap cleanup EXIT
url="udpm://239.255.76.67:$port?ttl=0"
"$lucid" keygen -o "$tmp/key" > /dev/null
LUCID_KEY_FILE="$tmp/key" "$controller" --lcm-url "$url" --controller.request_rate_hz 1000 --controller.request_burst 1000 > "$tmp/controller.log" 2>&1 &
pid=$!
PYTHONPATH="$src/tools/python:$build/python" "$python" - "$url" "$tmp/key" <<'PY'
import os, sys, time
import lcm
import lucid
from lucid_analysis.requests import RequestClient, load_key, sign

url, key_path = sys.argv[1], sys.argv[2]
client = RequestClient(lcm.LCM(url))
ask, request = client.ask, client.request
S = lucid.controller_status_t
K = lucid.controller_request_t
# Wait for the controller's first answer (it may still be starting).
ask(request(K.KIND_SET_FORCE_TARGET, 1), wait_s=30, resend_s=0.2)

key = load_key(key_path)
for kind, rid in ((K.KIND_DISARM, 10), (K.KIND_ARM, 11), (K.KIND_RUN, 12)):
    st = ask(request(kind, rid))  # the stranger: no key
    assert not st.accepted and st.refusal == S.REFUSAL_UNAUTHENTICATED, (rid, st.refusal, st.refusal_text)
    assert "auth_mac is all zero" in st.refusal_text, st.refusal_text
st = ask(sign(request(K.KIND_ARM, 13), "CONTROLLER_REQUEST", os.urandom(32)))  # another key
assert st.refusal == S.REFUSAL_UNAUTHENTICATED and "does not verify" in st.refusal_text, st.refusal_text
st = ask(sign(request(K.KIND_ARM, 14), "B2_CONTROLLER_REQUEST", key))  # signed for another bench
assert st.refusal == S.REFUSAL_UNAUTHENTICATED, st.refusal_text
stale = request(K.KIND_ARM, 15)
stale.utime -= 5_000_000
st = ask(sign(stale, "CONTROLLER_REQUEST", key))
assert st.refusal == S.REFUSAL_STALE and "stale: utime" in st.refusal_text, st.refusal_text
# With the key: the MAC computed here verifies in C++; the supervisor answers on the merits.
good = sign(request(K.KIND_SET_FORCE_TARGET, 16), "CONTROLLER_REQUEST", key)
st = ask(good)
assert st.accepted, (st.refusal, st.refusal_text)
st = ask(good)  # the same bytes again
assert st.refusal == S.REFUSAL_REPLAYED and "replayed: auth_counter" in st.refusal_text, st.refusal_text
st = ask(sign(request(K.KIND_ARM, 17), "CONTROLLER_REQUEST", key))
assert st.refusal == S.REFUSAL_NO_SAMPLE, (st.refusal, st.refusal_text)  # authentic: no samples to arm on
assert st.mode == lucid.actuator_cmd_t.MODE_DISABLED
assert st.requests_unauthenticated >= 6 and st.requests_replayed == 1 and st.requests_stale == 1, (
    st.requests_unauthenticated, st.requests_replayed, st.requests_stale)
print("python request test: unsigned, foreign-key, other-channel, stale and replayed refused; signed obeyed")
PY
grep -q "requests: authenticated with the key of $tmp/key" "$tmp/controller.log" \
  || { echo "FAIL: the controller did not say it holds the key:"; cat "$tmp/controller.log"; exit 1; }
echo "python request test: ok"
