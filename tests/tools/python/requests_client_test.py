# SPDX-License-Identifier: MIT
"""lucid_analysis.requests.RequestClient against a scripted fake of lcm.LCM: which status it takes
for the answer to a send. The race CI hit: the controller repeats its last answer in every status,
so a repeat of the first answer to request 16 can still be in flight when 16 is sent again."""
import unittest

import lucid
from lucid_analysis.requests import RequestClient

S = lucid.controller_status_t
K = lucid.controller_request_t


def status(request_id, requests_received, accepted, refusal=S.REFUSAL_NONE):
    s = S()
    s.request_id, s.requests_received, s.accepted, s.refusal = request_id, requests_received, accepted, refusal
    return s.encode()


class FakeLcm:
    """Delivers, on each handle_timeout, the next scripted batch of statuses; records publishes."""

    def __init__(self, batches):
        self.batches, self.published, self.handler = list(batches), [], None

    def subscribe(self, _channel, handler):
        self.handler = handler

    def publish(self, channel, data):
        self.published.append((channel, data))

    def handle_timeout(self, _ms):
        if self.batches:
            for data in self.batches.pop(0):
                self.handler("CONTROLLER_STATUS", data)


class RequestClientTest(unittest.TestCase):
    def test_a_repeat_of_an_earlier_answer_in_flight_is_not_the_answer_to_a_new_send(self):
        # The first send of 16 is read as request 5 and accepted. The second send is in flight
        # while a periodic status still repeats that answer; then the controller reads it (6)
        # and refuses it as a replay.
        lc = FakeLcm([[status(16, 5, True)], [status(16, 5, True)], [status(16, 6, False, S.REFUSAL_REPLAYED)]])
        client = RequestClient(lc)
        r = client.request(K.KIND_SET_FORCE_TARGET, 16)
        self.assertTrue(client.ask(r, wait_s=2).accepted)
        st = client.ask(r, wait_s=2)
        self.assertEqual(st.refusal, S.REFUSAL_REPLAYED)
        self.assertEqual(len(lc.published), 2)

    def test_an_answer_stored_before_the_send_does_not_count(self):
        # A status answering 7 arrived before 7 was ever sent (another client's request with the
        # same id, or a repeat): the send waits for a status that read more requests.
        lc = FakeLcm([[status(1, 3, True)], [status(7, 3, True)], [status(7, 4, False, S.REFUSAL_NO_SAMPLE)]])
        client = RequestClient(lc)
        client.ask(client.request(K.KIND_DISARM, 1), wait_s=2)
        lc.handle_timeout(0)  # the early status for 7 arrives here
        self.assertEqual(client.ask(client.request(K.KIND_ARM, 7), wait_s=2).refusal, S.REFUSAL_NO_SAMPLE)

    def test_no_answer_is_an_assertion_that_names_the_request(self):
        lc = FakeLcm([])
        client = RequestClient(lc)
        with self.assertRaisesRegex(AssertionError, "no answer to request 9 within 0.1 s"):
            client.ask(client.request(K.KIND_ARM, 9), wait_s=0.1)

    def test_resends_until_answered(self):
        lc = FakeLcm([[]] * 6 + [[status(3, 1, True)]])
        client = RequestClient(lc)
        self.assertTrue(client.ask(client.request(K.KIND_ARM, 3), wait_s=5, resend_s=0).accepted)
        self.assertGreater(len(lc.published), 1)


if __name__ == "__main__":
    unittest.main()
