# SPDX-License-Identifier: MIT
"""Authenticated requests from Python (docs/SAFETY.md, "Authenticated requests").

The same MAC as lucid's C++ (libsodium crypto_auth = HMAC-SHA-512 truncated to 32 bytes) over
the channel name, a zero byte and the message's LCM encoding with auth_mac zeroed, written with
the standard library only:

    import lucid
    from lucid_analysis.requests import load_key, sign
    key = load_key()                      # --key-file's file, default $LUCID_KEY_FILE
    r = lucid.controller_request_t()
    r.utime = int(time.time() * 1e6); r.session_id = 7; r.request_id = 1
    r.kind = lucid.controller_request_t.KIND_DISARM
    lc.publish("CONTROLLER_REQUEST", sign(r, "CONTROLLER_REQUEST", key).encode())

Re-send with a new utime and a larger counter each time: a counter seen before is a replay.
"""
import hashlib
import hmac
import os
import stat
import struct
import time

KEY_BYTES = 32
MAC_BYTES = 32
KEY_FILE_ENV = "LUCID_KEY_FILE"


def load_key(path=None):
    """The key in `path` (default $LUCID_KEY_FILE): 64 hex digits in a file only its owner can read."""
    path = path or os.environ.get(KEY_FILE_ENV)
    if not path:
        raise ValueError(f"no key file: give a path or set ${KEY_FILE_ENV} (make one with: lucid keygen -o FILE)")
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # checked on the descriptor read: no swap in between
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"key file '{path}': not a regular file")
        if st.st_uid not in (os.geteuid(), 0):
            raise ValueError(f"key file '{path}' is owned by uid {st.st_uid}: allowed this user or root")
        if st.st_mode & 0o077:
            raise ValueError(f"key file '{path}' has mode {stat.S_IMODE(st.st_mode):04o}: allowed 0600 or stricter")
        text = f.read(2 * KEY_BYTES + 2).decode("ascii", "replace")
    text = text[:-1] if text.endswith("\n") else text
    if len(text) != 2 * KEY_BYTES or any(c not in "0123456789abcdefABCDEF" for c in text):
        raise ValueError(f"key file '{path}': allowed content is {2 * KEY_BYTES} hex digits and a newline")
    return bytes.fromhex(text)


def mac(msg, channel, key):
    """The tag of `msg` (a controller_request_t or estimator_request_t) for `channel`, as bytes."""
    saved = list(msg.auth_mac)
    msg.auth_mac = [0] * MAC_BYTES
    try:
        data = msg.encode()
    finally:
        msg.auth_mac = saved
    return hmac.new(key, channel.encode() + b"\0" + data, hashlib.sha512).digest()[:MAC_BYTES]


def sign(msg, channel, key, counter=None):
    """Sets msg.auth_counter (default: msg.utime, which grows with every send) and msg.auth_mac."""
    msg.auth_counter = msg.utime if counter is None else counter
    tag = mac(msg, channel, key)
    msg.auth_mac = [b - 256 if b > 127 else b for b in tag]  # LCM int8_t
    return msg


class RequestClient:
    """Sends controller requests on an `lcm.LCM` and waits for the CONTROLLER_STATUS that
    answers each (matched by request_id):

        client = RequestClient(lcm.LCM(url))
        status = client.ask(sign(client.request(K.KIND_DISARM, 1), "CONTROLLER_REQUEST", key))

    The controller repeats its last answer in every status it publishes. An answer counts for a
    send only if the controller had read more requests (requests_received) than any status seen
    before the send said: a repeat of an earlier answer to the same request_id, still in flight
    when the request is sent again, is not taken for the answer to the new send.
    """

    def __init__(self, lc, channel="CONTROLLER_REQUEST", status_channel="CONTROLLER_STATUS"):
        import lucid  # the generated types (build/python on the path)

        self.lc, self.channel, self.types = lc, channel, lucid
        self.answers = {}
        self.requests_received = -1  # the most any status has reported so far
        lc.subscribe(status_channel, self._on_status)

    def _on_status(self, _channel, data):
        try:
            s = self.types.controller_status_t.decode(data)
        except (ValueError, struct.error):  # garbage on the channel: not an answer
            return
        self.requests_received = max(self.requests_received, s.requests_received)
        if s.request_id:
            self.answers[s.request_id] = s

    def request(self, kind, request_id, session=0x5eed):
        """An unsigned controller_request_t of `kind`, stamped now."""
        r = self.types.controller_request_t()
        r.utime, r.session_id, r.request_id, r.kind = int(time.time() * 1e6), session, request_id, kind
        return r

    def _answered(self, request_id, seen_before):
        s = self.answers.get(request_id)
        return s is not None and s.requests_received > seen_before

    def ask(self, r, wait_s=10.0, resend_s=None):
        """Publishes `r` (again every `resend_s`, for a lossy path) and returns the status that
        answers it; AssertionError if none comes within `wait_s`."""
        end = time.time() + wait_s
        seen_before = self.requests_received  # any answer stored so far read no more than this
        self.lc.publish(self.channel, r.encode())
        sent = time.time()
        while not self._answered(r.request_id, seen_before) and time.time() < end:
            if resend_s is not None and time.time() - sent >= resend_s:
                self.lc.publish(self.channel, r.encode())
                sent = time.time()
            self.lc.handle_timeout(50)
        assert self._answered(r.request_id, seen_before), f"no answer to request {r.request_id} within {wait_s} s"
        return self.answers.pop(r.request_id)
