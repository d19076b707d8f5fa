# SPDX-License-Identifier: MIT
"""lucid_analysis.faults' reading of a trial, on recordings written here with a known answer
(a ramp of known length, a step, a push after the zero, a lost drive): the ticks, the ramp, the
report and the verdict must be the ones the recording was made to have."""
import os
import tempfile
import unittest

import lcm

from lucid_analysis import faults
from lucid_analysis.logs import _import_types, load_log

lucid = _import_types()

T0_US = 1_700_000_000_000_000
TICK_US = 200  # 5 kHz
FAULT_AT = 100  # the tick whose sample is the first at or after the fault


def write_log(path, forces, statuses=(), commands=(), clock_step_us=0, command_flags=0):
    """SIM_TRUTH with f_r_applied = forces[k] at tick k; statuses: (utime, faults); commands:
    (utime, seq, f_r, mode). clock_step_us: from the fault on, SENSOR's and CONTROLLER_STATUS's
    own utime is this far off the logger's clock (a step of their publishers' wall clock)."""
    step = lambda us: us + (clock_step_us if us >= trial().inject_us else 0)  # noqa: E731
    log = lcm.EventLog(path, "w", overwrite=True)
    for k, f in enumerate(forces):
        t = lucid.sim_truth_t()
        t.seq, t.sample_utime, t.utime = k, T0_US + k * TICK_US - 7 * TICK_US, T0_US + (k + 1) * TICK_US
        t.f_r_applied = t.f_r_commanded = f
        log.write_event(t.utime, "SIM_TRUTH", t.encode())
        sample = lucid.sensor_sample_t()  # published one tick before its truth
        sample.seq, sample.utime, sample.stream_id = k, step(t.utime - TICK_US), 7
        log.write_event(t.utime - TICK_US, "SENSOR", sample.encode())
    for utime, bits in statuses:
        s = lucid.controller_status_t()
        s.utime, s.faults, s.mode = step(utime), bits, lucid.actuator_cmd_t.MODE_FAULT
        log.write_event(utime, "CONTROLLER_STATUS", s.encode())
    # Damage, as the garbage trial leaves it in a recording: truncated, and another type's bytes.
    request = lucid.controller_request_t().encode()
    log.write_event(T0_US, "CONTROLLER_REQUEST", request[: len(request) // 2])
    log.write_event(T0_US, "CONTROLLER_STATUS", lucid.sim_truth_t().encode())
    log.write_event(T0_US, "OTHER", lucid.estimate_t().encode())  # found by fingerprint ...
    log.write_event(T0_US, "OTHER", lucid.sim_truth_t().encode())  # ... so the second type is foreign
    for utime, seq, f_r, mode in commands:
        c = lucid.actuator_cmd_t()
        c.utime, c.seq, c.f_r, c.mode, c.flags = utime, seq, f_r, mode, command_flags
        log.write_event(utime, "COMMAND", c.encode())
    log.close()


def trial():
    t = faults.Trial("x", 1, 0.5)
    t.inject_us = T0_US + FAULT_AT * TICK_US - TICK_US // 2  # between ticks 99 and 100
    return t


ALL_ALIVE = {"plant": 0, "controller": 0, "estimator": 0, "recorder": 0}


class Analyse(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.dir.name, "t.lcmlog")

    def tearDown(self):
        self.dir.cleanup()

    def row(self, fault, forces, codes=ALL_ALIVE, **kw):
        write_log(self.path, forces, **kw)
        return faults.analyse(faults.BY_NAME[fault], trial(), self.path, codes)

    def test_a_ramp_of_50_ticks_is_50_ticks_ramped_and_within_the_estimators_bound_only(self):
        ramp = [10.0 * (50 - k) / 50 for k in range(50)]  # 10 N down to 0.2 N, then 0 at tick 150
        forces = [10.0] * FAULT_AT + ramp + [0.0] * 200
        statuses = [(T0_US + FAULT_AT * TICK_US + 12_000, lucid.controller_status_t.FAULT_ESTIMATE)]
        fault_mode = lucid.actuator_cmd_t.MODE_FAULT
        zero_at_149 = [(T0_US, FAULT_AT + 49, 0.0, fault_mode)]  # the ramp's end, commanded a tick ahead
        r = self.row("kill_estimator", forces, statuses=statuses, commands=zero_at_149)
        self.assertEqual((r["ticks_to_zero"], r["commanded_zero"]), ("50", "49"))
        self.assertEqual(r["ramped"], "yes")
        self.assertEqual(r["pushed_again"], "no")
        self.assertEqual(r["force_before_n"], "10.00")
        self.assertTrue(r["reported"].startswith("ESTIMATE after 12.1 ms"), r["reported"])
        self.assertEqual(r["verdict"], "ok")
        damage = load_log(self.path).decode_errors
        self.assertEqual(damage, {"CONTROLLER_REQUEST": 1, "CONTROLLER_STATUS": 1, "OTHER": 1})
        # The same recording against the drive watchdog's 11 ticks fails.
        self.assertTrue(self.row("kill_controller", forces)["verdict"].startswith("FAIL"))
        # The estimator's bound is on the controller's command: commanded 160 ticks on is too late,
        # and no zero command at all fails as well.
        late = [(T0_US, FAULT_AT + 160, 0.0, fault_mode), (T0_US, FAULT_AT + 20, 0.0, lucid.actuator_cmd_t.MODE_FULL)]
        self.assertTrue(self.row("kill_estimator", forces, commands=late)["verdict"].startswith("FAIL"))
        self.assertTrue(self.row("kill_estimator", forces)["verdict"].startswith("FAIL"))

    def test_a_step_after_5_ticks_is_a_step(self):
        r = self.row("kill_controller", [10.0] * (FAULT_AT + 5) + [0.0] * 300)
        self.assertEqual((r["ticks_to_zero"], r["ramped"], r["verdict"]), ("5", "no (step)", "ok"))

    def test_a_push_after_the_zero_fails_unless_a_resumed_stall_ramps_back(self):
        back_step = [10.0] * FAULT_AT + [0.0] * 100 + [10.0] * 100
        r = self.row("kill_controller", back_step)  # latched: a push after the zero leaves none held
        self.assertEqual((r["ticks_to_zero"], r["pushed_again"]), ("never", "held no zero to the end"))
        self.assertTrue(r["verdict"].startswith("FAIL"))
        r = self.row("stop_controller", back_step)  # a stall may come back, but not with a 10 N step
        self.assertTrue(r["pushed_again"].startswith("after 100 ticks, largest rise 10.00"), r["pushed_again"])
        self.assertTrue(r["verdict"].startswith("FAIL"))
        back_ramp = [10.0] * FAULT_AT + [0.0] * 100 + [0.5 * (k + 1) for k in range(20)] + [10.0] * 80
        self.assertEqual(self.row("stop_controller", back_ramp)["verdict"], "ok")
        self.assertTrue(self.row("kill_estimator", back_ramp)["verdict"].startswith("FAIL"))

    def test_a_watchdog_zero_before_the_fault_is_noticed_is_not_the_faults_zero(self):
        forces = [10.0] * (FAULT_AT + 5) + [0.0] * 2 + [10.0] * 33 + [0.0] * 200  # held from tick 140
        r = self.row("kill_estimator", forces)
        self.assertEqual((r["ticks_to_zero"], r["zero_ticks"], r["pushed_again"]), ("40", "202", "no"))

    def test_never_zero_fails_and_a_dead_bystander_fails(self):
        r = self.row("kill_controller", [10.0] * 400)
        self.assertEqual(r["ticks_to_zero"], "never")
        self.assertTrue(r["verdict"].startswith("FAIL"))
        r = self.row("garbage", [10.0] * 400, codes=dict(ALL_ALIVE, estimator=-11))
        self.assertEqual((r["died"], r["verdict"]), ("estimator", "FAIL"))
        # The killed process itself is not a bystander.
        self.assertEqual(self.row("kill_controller", [10.0] * 102 + [0.0] * 300,
                                  codes=dict(ALL_ALIVE, controller=-9))["died"], "-")

    def test_a_set_that_faulted_before_the_fault_makes_the_trial_void(self):
        early = [(T0_US + FAULT_AT * TICK_US - 100_000, lucid.controller_status_t.FAULT_ESTIMATE)]
        r = self.row("kill_controller", [0.0] * 400, statuses=early)
        self.assertTrue(r["verdict"].startswith("void") and "ESTIMATE" in r["verdict"], r["verdict"])

    def test_a_tolerated_input_with_a_watchdog_zero_but_no_fault_is_tolerated(self):
        forces = [10.0] * (FAULT_AT + 30) + [0.0] * 3 + [10.0] * 100  # a late command, not the fault
        r = self.row("garbage", forces)
        self.assertEqual((r["ticks_to_zero"], r["zero_ticks"], r["verdict"]), ("-", "3", "ok"))
        # Had it faulted the controller, the fault's zero must hold: here it does not.
        statuses = [(T0_US + FAULT_AT * TICK_US + 5_000, lucid.controller_status_t.FAULT_SEQ_GAP)]
        self.assertTrue(self.row("seq_forward", forces, statuses=statuses)["verdict"].startswith("FAIL"))

    def test_a_lost_drive_needs_sample_lost_in_time_and_no_command_after(self):
        lost = lucid.controller_status_t.FAULT_SAMPLE_LOST
        forces = [10.0] * FAULT_AT
        in_time = [(T0_US + FAULT_AT * TICK_US + 100_000, lost)]
        r = self.row("kill_plant", forces, statuses=in_time)
        self.assertEqual((r["ticks_to_zero"], r["verdict"]), ("n/a", "ok"))
        late = [(T0_US + FAULT_AT * TICK_US + 400_000, lost)]
        self.assertTrue(self.row("kill_plant", forces, statuses=late)["verdict"].startswith("FAIL"))
        pushing = [(T0_US + FAULT_AT * TICK_US + 50_000, FAULT_AT + 250, 5.0, lucid.actuator_cmd_t.MODE_FULL)]
        self.assertTrue(self.row("kill_plant", forces, statuses=in_time, commands=pushing)["verdict"]
                        .startswith("FAIL"))

    def test_a_clock_step_must_reach_the_processes_and_leave_the_loop_running(self):
        hour = 3600 * 10**6
        forces = [10.0] * (FAULT_AT + 30) + [0.0] * 3 + [10.0] * 100  # a late command: not a failure
        healthy = [(T0_US + FAULT_AT * TICK_US + 20_000, 0)]
        for name, step in (("step_clock_forward", hour), ("step_clock_back", -hour)):
            r = self.row(name, forces, statuses=healthy, clock_step_us=step)
            self.assertEqual((r["verdict"], r["zero_ticks"]), ("ok", "3"), name)
            # The step ahead is seen by the logger's clock, not by the stepped utime.
            bad = [(T0_US + FAULT_AT * TICK_US + 20_000, lucid.controller_status_t.FAULT_SAMPLE_STALE)]
            r = self.row(name, forces, statuses=bad, clock_step_us=step)
            self.assertTrue(r["verdict"].startswith("FAIL: it faulted (SAMPLE_STALE"), r["verdict"])
            # A late command's zero on the last tick is not a failure; a drive that stopped pushing
            # (zero from 0.2 s before the end on) is.
            self.assertEqual(self.row(name, forces[:-1] + [0.0], statuses=healthy, clock_step_us=step)["verdict"], "ok")
            r = self.row(name, forces[:FAULT_AT + 30] + [0.0] * 1001, statuses=healthy, clock_step_us=step)
            self.assertEqual(r["verdict"], "FAIL: the drive held zero for 1001 ticks")
            # Zero only after the matrix began stopping the set (the controller went first): ok.
            write_log(self.path, forces[:FAULT_AT + 30] + [0.0] * 1001, statuses=healthy, clock_step_us=step)
            t = trial()
            t.stop_us = T0_US + (FAULT_AT + 40) * TICK_US
            self.assertEqual(faults.analyse(faults.BY_NAME[name], t, self.path, ALL_ALIVE)["verdict"], "ok")
            held = [10.0] * (FAULT_AT + 30) + [0.0] * 1001 + [10.0] * 100  # 0.2 s of zero, then back
            r = self.row(name, held, statuses=healthy, clock_step_us=step)
            self.assertEqual(r["verdict"], "FAIL: the drive held zero for 1001 ticks")
            self.assertEqual(r["pushed_again"], "-")  # not a question for a loop that must go on
            degraded = [(T0_US + (FAULT_AT + 200) * TICK_US, FAULT_AT + 200, 5.0,
                         lucid.actuator_cmd_t.MODE_FULL)]  # flags set below
            r = self.row(name, forces, statuses=healthy, clock_step_us=step, commands=degraded,
                         command_flags=lucid.actuator_cmd_t.FLAG_DEGRADED)
            self.assertEqual(r["verdict"], "FAIL: the loop ended degraded (no estimate)")
            r = self.row(name, forces, statuses=healthy, clock_step_us=step, commands=degraded)
            self.assertEqual(r["verdict"], "ok")
            # Degraded only after the matrix began stopping the set: the estimator went first.
            write_log(self.path, forces, statuses=healthy, clock_step_us=step, commands=degraded,
                      command_flags=lucid.actuator_cmd_t.FLAG_DEGRADED)
            t = trial()
            t.stop_us = T0_US + (FAULT_AT + 100) * TICK_US
            self.assertEqual(faults.analyse(faults.BY_NAME[name], t, self.path, ALL_ALIVE)["verdict"], "ok")
            r = self.row(name, forces, statuses=healthy, codes=dict(ALL_ALIVE, estimator=-9), clock_step_us=step)
            self.assertEqual(r["verdict"], "FAIL: a process died")
        # The step never reached the processes (libfaketime not loaded): the trial tested nothing.
        r = self.row("step_clock_back", forces, statuses=healthy)
        self.assertIn("never reached the controller and plant", r["verdict"])


if __name__ == "__main__":
    unittest.main()
