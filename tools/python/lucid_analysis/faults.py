# SPDX-License-Identifier: MIT
"""The fault-injection matrix (issue 16, item 2): `scripts/bench faults`.

Each trial starts the simulated process set in real time at 5 kHz as `scripts/sim` does
(lucid-estimator, lucid-controller, lucid-plant-sim, the recorder), waits until the controller
runs, injects one fault at a random moment (seeded), watches for a bounded time, stops every
process and reads the recording. The applied force is the simulated drive's own
(SIM_TRUTH.f_r_applied: what the actuator really applied at each tick), so "zero" means exactly
0.0 N at the drive, not a command. Per trial it prints the ticks from the fault until that
zero, whether the force ramped or stepped there, what CONTROLLER_STATUS reported, and whether
anything pushed again without a request.

The settings are scripts/sim's real-time ones (its comments say why), except two that make the
matrix ask the strict question: `on_estimate_loss = "stop"` (a lost estimator is a fault, not
a degraded mode) and `recover_after_s = 0` (nothing leaves a fault or the degraded state
without a request). The faults:

  kill_X / stop_X   SIGKILL, or SIGSTOP for --stall-s then SIGCONT, of X in estimator,
                    controller, plant
  flood_sensor      a rogue SENSOR stream (its own stream id) at 50 kHz for 0.2 s
  seq_forward       5 forged SENSOR samples of the live stream, seq 1000 ahead, in a row
  seq_backward      5 forged SENSOR samples of the live stream, seq 1000 behind, in a row
  clock_forward     a forged SENSOR sample of the live stream, the next seq, its clock +1 h
  clock_backward    ... its clock -1 h
  garbage           random bytes, truncated messages and other types' messages on every channel
  kill_bridge / stop_bridge
                    the board's path instead (scripts/sim --board emu: lucid-board-emu, the
                    board's loop around the simulated bench behind a pty, and lucid-hw-bridge),
                    with the hardware's 20 ms heartbeat timeout
  unplug_board      the same path, the cable pulled for 0.2 s (SIGUSR1 to lucid-board-emu: the
                    pty closed and gone, then back; the bridge reconnects)
  reset_board       the same path, the board reset (SIGUSR2: its loop starts again, unconfigured,
                    while the bench goes on; the bridge configures it again)
  step_clock_forward / step_clock_back
                    the host's wall clock steps by +1 h / -1 h (an NTP step) for estimator,
                    controller and plant simulator (libfaketime, the monotonic clock untouched),
                    with the controller's sample-lateness check on (max_sample_age_s = 1 s) and
                    scripts/sim's on_estimate_loss = "degrade"

Each fault has an expectation: "unaffected" (the loop goes on: the fault reached the processes,
nothing faults or dies, no drive zero lasts over 0.2 s up to the stop, and the last command
before the stop is not degraded), "zero" (the drive must reach exactly 0 N and stay there until a
request; the share of those reaching it within 5 ms is the issue's goal), "tolerated" (refused
and counted: the loop goes on; a zero is also acceptable, a crash is not), or "drive gone"
(the plant simulator is the drive: killing it removes the actuator, so there is no force to
measure; the controller must report the lost samples within its timeout and command nothing).

Usage: python -m lucid_analysis.faults --build DIR --source DIR [--trials N] [--faults LIST]
       [--seed S] [--port P] [--stall-s S] [--set KEY=VALUE]... [--out CSV] [--keep DIR]
"""
from __future__ import annotations

import argparse
import csv
import os
import random
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field

from lucid_analysis.logs import _import_types, load_log

lucid = _import_types()

RATE_HZ = 5000.0
GOAL_TICKS = 25  # 5 ms at 5 kHz: the goal
ENGAGE_TIMEOUT_S = 30.0  # start-up of three processes on a loaded 2-core machine
OBSERVE_S = 1.0  # watched after the fault (after SIGCONT for a stall)
FLOOD_HZ, FLOOD_S = 50_000.0, 0.2  # the rogue SENSOR stream
INJECT_SPREAD_MAX_US = 100  # the fault's tick must be known to half a tick
MAX_VOID_RUNS = 3  # a void trial (the set faulted before the fault came) is run again, this often at most
STOP_TIMEOUT_S = 10.0
# lucid record drains lcm-logger before it stops it: up to 60 s (its limit) plus 5 s for the
# logger's own stop; a margin on top.
RECORDER_STOP_TIMEOUT_S = 70.0

# scripts/sim's real-time settings, then the matrix's two strict ones (see the module doc).
SIM_REALTIME = ["--controller.autostart", "true", "--controller.max_sample_age_s", "0",
                "--controller.max_estimate_age_ticks", "50", "--controller.recover_after_s", "0.05"]
STRICT = ["--controller.on_estimate_loss", "stop", "--controller.recover_after_s", "0"]

FAULT_BITS = {
    lucid.controller_status_t.FAULT_NAN_INPUT: "NAN_INPUT",
    lucid.controller_status_t.FAULT_ESTIMATE: "ESTIMATE",
    lucid.controller_status_t.FAULT_SAMPLE_STALE: "SAMPLE_STALE",
    lucid.controller_status_t.FAULT_SEQ_GAP: "SEQ_GAP",
    lucid.controller_status_t.FAULT_SAMPLE_LOST: "SAMPLE_LOST",
    lucid.controller_status_t.FAULT_STREAM_CONFLICT: "STREAM_CONFLICT",
    lucid.controller_status_t.FAULT_HOST_LOST: "HOST_LOST",
}


@dataclass
class Fault:
    name: str
    expect: str  # "zero", "tolerated", "drive gone" or "unaffected"
    bound_ticks: int  # the documented bound (docs/SAFETY.md) for "zero"; 0 = none
    why: str
    resumes: bool = False  # the fault ends and the design resumes without a request (a stall of the controller)
    rig: str = "sim"  # "sim": estimator, controller, plant simulator; "board": lucid-board-emu behind lucid-hw-bridge
    # What the bound is on: "applied", the drive's zero; "commanded", the controller's first zero
    # command (its ramp's end), when the controller brings the zero: the drive applies that
    # command when it arrives, later by however late the controller is on this machine.
    bound_on: str = "applied"
    clock_step_s: int = 0  # nonzero: the trial steps the set's wall clock by this (libfaketime)


# The bounds are docs/SAFETY.md's for scripts/sim's real-time settings with "stop", as the drive
# applies them: in real time a command acts from the tick after its sample (DRIVE_LAG_TICKS), so
# the drive's watchdog, 10 ticks after the sample the last command answered, shows at 11; a lost
# estimate: 51 ticks, then the 100-tick fault ramp, + 1; the board's heartbeat: 100 ticks, then
# the ramp, + 1.
DRIVE_LAG_TICKS = 1
WATCHDOG_TICKS = 10 + DRIVE_LAG_TICKS
ESTIMATE_LOSS_TICKS = 51 + 100  # on the controller's command (bound_on="commanded")
HEARTBEAT_LOSS_TICKS = 100 + 100 + DRIVE_LAG_TICKS
# A board reset: lucid-board-emu takes the signal's flag at the start of its next tick and
# resets the board there; a board without a CONFIG commands 0 from its first tick. Counted from
# the first tick after the newest SIM_TRUTH before the signal, that is tick 0, or 1 when the
# signal came after that tick had taken its flags; +1 for the signal's delivery, which this VM
# can hold for a tick after kill() returned (1 of 3 trials in one run).
RESET_TICKS = 2
FAULTS = [
    Fault("kill_controller", "zero", WATCHDOG_TICKS, "the drive's command watchdog (actuator.command_timeout_s)"),
    Fault("stop_controller", "zero", WATCHDOG_TICKS,
          "the drive's watchdog; on SIGCONT the controller re-enters through its ramp", resumes=True),
    Fault("kill_estimator", "zero", ESTIMATE_LOSS_TICKS,
          "no estimate for 50 ticks: FAULT (on_estimate_loss = stop), 100-tick ramp", bound_on="commanded"),
    Fault("stop_estimator", "zero", ESTIMATE_LOSS_TICKS, "as kill_estimator; the fault is latched after SIGCONT",
          bound_on="commanded"),
    Fault("kill_plant", "drive gone", 0, "the plant simulator is the drive: FAULT_SAMPLE_LOST within 0.1 s"),
    Fault("stop_plant", "zero", WATCHDOG_TICKS,
          "no sample for 0.1 s: FAULT_SAMPLE_LOST; the drive's watchdog after SIGCONT"),
    Fault("flood_sensor", "zero", GOAL_TICKS, "a second sample stream: STREAM_CONFLICT, zero once the "
          "controller reads a rogue sample (behind its queue: the bound is the 5 ms goal)"),
    Fault("seq_forward", "tolerated", 0,
          "a jump confirmed by the seqs after it is a gap (FAULT), a lone one is refused"),
    Fault("seq_backward", "tolerated", 0, "out of order: refused and counted"),
    Fault("clock_forward", "tolerated", 0, "a second, different sample for a seq: refused or a conflict"),
    Fault("clock_backward", "tolerated", 0, "as clock_forward"),
    Fault("garbage", "tolerated", 0, "undecodable or foreign messages: counted, never used"),
    # The board's path (board.loop = "board": the board runs estimator, supervisor and law), with
    # the hardware's 20 ms heartbeat timeout: HOST_LOST, then the 100-tick fault ramp.
    Fault("kill_bridge", "zero", HEARTBEAT_LOSS_TICKS,
          "no heartbeat for 20 ms: the board's FAULT_HOST_LOST, 100-tick ramp", rig="board"),
    Fault("stop_bridge", "zero", HEARTBEAT_LOSS_TICKS,
          "as kill_bridge; the fault is latched when the bridge comes back", rig="board"),
    Fault("unplug_board", "zero", HEARTBEAT_LOSS_TICKS,
          "as kill_bridge; the bridge reconnects, the fault stays latched", rig="board"),
    Fault("reset_board", "zero", RESET_TICKS,
          "a board without a CONFIG commands 0 at once; configured again, it stays DISABLED "
          "(the autostart was the launch's)", rig="board"),
]
# A host's NTP step: the lateness check on, at 1 s (an hour's step is far beyond any limit; this
# VM's own stalls of tens of ms, which would void or fail the trial, are not), and scripts/sim's
# own estimate-loss settings, not the matrix's strict ones: this VM stalls the estimator past its
# 50 ticks now and then, which "stop" would latch as a FAULT in the 2.5 s watched (1 of 15 trials
# in one run) and "degrade" rides out in 50 ms. An estimator the step broke stays degraded: the
# trial fails if the last command is.
CLOCK_STEP_SETTINGS = ["--controller.max_sample_age_s", "1", "--controller.on_estimate_loss", "degrade",
                       "--controller.recover_after_s", "0.05"]
UNAFFECTED_MAX_ZERO_TICKS = 1000  # 0.2 s: the longest drive zero (a late command's) an unaffected loop may show
FAULTS += [
    Fault("step_clock_forward", "unaffected", 0, "the wall clock +1 h: lateness is measured on the monotonic "
          "clock against the stream's timeline, which does not step", clock_step_s=3600),
    Fault("step_clock_back", "unaffected", 0, "as step_clock_forward, -1 h", clock_step_s=-3600),
]
CLOCK_OBSERVE_S = 2.5  # libfaketime reads the step within FAKETIME_CACHE_DURATION (1 s) in each process
BY_NAME = {f.name: f for f in FAULTS}


def libfaketime():
    """The path of Debian's libfaketimeMT (package libfaketime, installed by scripts/setup)."""
    import glob

    found = sorted(glob.glob("/usr/lib/*/faketime/libfaketimeMT.so.1"))
    if not found:
        raise RuntimeError("the clock-step trials need libfaketime (Debian package libfaketime: scripts/setup)")
    return found[0]

CHANNELS = ["SENSOR", "ESTIMATE", "COMMAND", "CONTROLLER_REQUEST", "ESTIMATOR_REQUEST", "CONTROLLER_STATUS",
            "ESTIMATOR_STATUS", "SIM_TRUTH", "RUN_INFO"]


@dataclass
class Trial:
    fault: str
    index: int
    delay_s: float
    inject_us: int = 0
    resume_us: int = 0
    notes: list = field(default_factory=list)
    died: list = field(default_factory=list)  # processes that ended unasked (other than the target)
    rogue_sent: int = 0
    rogue_rate_hz: float = 0.0
    forged_nothing: bool = False
    inject_spread_us: int = 0  # between the timestamp and the signal's delivery (kill returned)
    stop_us: int = 0  # when the matrix began stopping the set (0: not known)


def lcm_url(port):
    return f"udpm://239.255.76.67:{port}?ttl=0"


def _die_with_parent():
    """In the child before exec: SIGKILL when the matrix dies (a crash must not leave a process
    set running on the port)."""
    import ctypes

    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)


class Rig:
    """The process set of one trial, on its own port, with the recorder."""

    def __init__(self, args, tmp, fault):
        kind = fault.rig
        self.args, self.tmp = args, tmp
        self.url = lcm_url(args.port)
        self.log = os.path.join(tmp, "trial.lcmlog")
        self.procs = {}
        self.env = dict(os.environ, LUCID_KEY_FILE=os.path.join(tmp, "request.key"))
        exe = lambda *p: os.path.join(args.build, *p)  # noqa: E731
        subprocess.run([exe("tools", "lucid"), "keygen", "-o", self.env["LUCID_KEY_FILE"]], check=True,
                       stdout=subprocess.DEVNULL)
        config = ["--config", os.path.join(args.source, "config", "bench.toml")]
        overrides = [x for kv in args.set for x in ("--" + kv.split("=", 1)[0], kv.split("=", 1)[1])]
        self.common = ["--lcm-url", self.url, "--log-level", "warn"] + config + SIM_REALTIME + STRICT + \
            (CLOCK_STEP_SETTINGS if fault.clock_step_s else []) + overrides
        self.clock_file = os.path.join(tmp, "faketime")
        self.clocked = {}  # name -> env: the processes whose wall clock the trial steps
        if fault.clock_step_s:
            with open(self.clock_file, "w") as f:
                f.write("+0\n")
            preload = " ".join(x for x in (self.env.get("LD_PRELOAD", ""), libfaketime()) if x)
            # A sanitized build's ASan wants to come first among the libraries: it need not here
            # (libfaketime does not allocate through it).
            asan = ":".join(x for x in (self.env.get("ASAN_OPTIONS", ""), "verify_asan_link_order=0") if x)
            clocked = dict(self.env, LD_PRELOAD=preload, ASAN_OPTIONS=asan, FAKETIME_TIMESTAMP_FILE=self.clock_file,
                           FAKETIME_DONT_FAKE_MONOTONIC="1", FAKETIME_CACHE_DURATION="1")
            self.clocked = {n: clocked for n in ("estimator", "controller", "plant")}
        device = os.path.join(tmp, "board")
        if kind == "sim":
            self.exes = {
                "estimator": [exe("estimator", "lucid-estimator")] + self.common,
                "controller": [exe("controller", "lucid-controller")] + self.common,
                "plant": [exe("plant_sim", "lucid-plant-sim")] + self.common +
                         ["--clock", "realtime", "--duration", "60", "--plant_sim.startup_timeout_s", "30",
                          "--seed", str(args.seed)],
            }
        else:  # scripts/sim --board emu, with the hardware's heartbeat timeout
            self.exes = {
                "board": [exe("hw_bridge", "lucid-board-emu")] + self.common +
                         ["--plant_sim.duration_s", "60", "--plant_sim.seed", str(args.seed), "--link", device],
                "bridge": [exe("hw_bridge", "lucid-hw-bridge")] + self.common + ["--device", device],
            }
        record = [exe("tools", "lucid"), "record", "-o", self.log, "--force", "--lcm-url", self.url] + config + \
            SIM_REALTIME + STRICT + (CLOCK_STEP_SETTINGS if fault.clock_step_s else []) + overrides
        self._start("recorder", record)
        end = time.time() + 15
        out = os.path.join(tmp, "recorder.out")
        while time.time() < end:
            if "lucid record: recording" in open(out).read():
                break
            if self.procs["recorder"].poll() is not None:
                break
            time.sleep(0.05)
        else:
            raise RuntimeError("lucid record did not start recording")
        if "lucid record: recording" not in open(out).read():
            raise RuntimeError("lucid record failed: " + open(out).read()[-500:])
        for name, argv in self.exes.items():
            self._start(name, argv)
            if name == "board":  # the bridge opens the emulator's pty
                end = time.time() + 10
                while not os.path.exists(device) and time.time() < end and self.procs[name].poll() is None:
                    time.sleep(0.05)
                if not os.path.exists(device):
                    raise RuntimeError("lucid-board-emu made no pty: " + self.output(name)[-500:])

    def _start(self, name, argv):
        out = open(os.path.join(self.tmp, f"{name}.out"), "w")
        self.procs[name] = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT,
                                            env=self.clocked.get(name, self.env), preexec_fn=_die_with_parent)

    def output(self, name):
        try:
            return open(os.path.join(self.tmp, f"{name}.out")).read()
        except OSError:
            return ""

    def stop(self):
        """SIGINT to each process (the recorder last), then SIGKILL after STOP_TIMEOUT_S
        (RECORDER_STOP_TIMEOUT_S for the recorder).
        Returns {name: exit code}; -9 for one that had to be killed."""
        codes = {}
        for group in (("plant", "board", "bridge", "controller", "estimator"), ("recorder",)):
            group = [n for n in group if n in self.procs]
            for name in group:
                p = self.procs[name]
                if p.poll() is None:
                    try:
                        os.kill(p.pid, signal.SIGCONT)  # a stalled one must be able to stop
                        p.send_signal(signal.SIGINT)
                    except ProcessLookupError:
                        pass
            for name in group:
                p = self.procs[name]
                try:
                    codes[name] = p.wait(RECORDER_STOP_TIMEOUT_S if name == "recorder" else STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    p.kill()
                    codes[name] = p.wait()
                    codes[name] = -9
        return codes


class Bus:
    """The matrix's own LCM, one for the whole run: CONTROLLER_STATUS (the controller's mode) and,
    when asked, the newest SENSOR sample of the live stream, read on a thread of its own, and a
    second instance to publish on. One per trial would pile up: an LCM instance that has
    subscribed is a socket in the group that the kernel copies every packet into, read or not."""

    def __init__(self, url):
        import lcm

        self.listen, self.pub = lcm.LCM(url), lcm.LCM(url)
        self.lock = threading.Lock()
        self.mode = -1
        self.sample = None
        self.want_sensor = False
        # Subscribed once, here: lcm-python must not subscribe while another thread handles.
        self.listen.subscribe("CONTROLLER_STATUS", self._status)
        self.listen.subscribe("SENSOR", self._sensor)
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def reset(self):
        with self.lock:
            self.mode, self.sample = -1, None

    def _status(self, _channel, data):
        try:
            s = lucid.controller_status_t.decode(data)
        except (ValueError, struct.error):
            return  # the garbage trial publishes on this channel too
        with self.lock:
            self.mode = s.mode

    def _sensor(self, _channel, data):
        if not self.want_sensor:
            return  # 5 kHz: decoded only when a trial needs the live stream
        try:
            s = lucid.sensor_sample_t.decode(data)
        except (ValueError, struct.error):
            return
        with self.lock:
            if self.sample is None or s.seq > self.sample.seq:
                self.sample = s

    def live_sample(self, timeout_s=2.0):
        """The newest SENSOR sample of the live stream, or None if none came within timeout_s."""
        with self.lock:
            self.sample = None
        self.want_sensor = True
        end = time.time() + timeout_s
        while time.time() < end:
            with self.lock:
                if self.sample is not None:
                    break
            time.sleep(0.002)
        time.sleep(0.01)  # a few more: the newest
        self.want_sensor = False
        with self.lock:
            return self.sample

    def _run(self):
        while self.running:
            self.listen.handle_timeout(20)

    def close(self):
        self.running = False
        self.thread.join(2)


def now_us():
    return time.time_ns() // 1000


def plausible_sample(stream_id, seq, utime):
    s = lucid.sensor_sample_t()
    s.utime = s.sample_utime = utime
    s.seq, s.stream_id = seq, stream_id
    s.x_r = s.x_h = 0.01
    s.valid = s.fresh = 0x7F
    return s


def flood(exe, url, channel, stream_id, rate_hz, duration_s):
    """Runs lucid-lcm-flood (`exe`): a rogue stream of plausible samples with `stream_id` at
    `rate_hz` for `duration_s`, paced on the clock (it catches up in a burst when the OS holds
    it and gives up after twice the planned time). Returns (sent, seconds, utime of the first)."""
    out = subprocess.run([exe, "--lcm-url", url, "--channel", channel, "--stream-id", str(stream_id),
                          "--rate-hz", str(rate_hz), "--duration-s", str(duration_s)],
                         capture_output=True, text=True, timeout=30 + 4 * duration_s)
    if out.returncode != 0:
        raise RuntimeError(f"lucid-lcm-flood exited with {out.returncode}: {out.stderr.strip()[-300:]}")
    kv = dict(x.split("=", 1) for x in out.stdout.split() if "=" in x)
    return int(kv["sent"]), float(kv["seconds"]), int(kv["first_utime"])


def inject(fault, rig, bus, trial, rng, stall_s):
    """Injects `fault`; sets trial.inject_us (and resume_us for a stall)."""
    kind, _, target = fault.name.partition("_")
    if kind in ("kill", "stop"):
        pid = rig.procs[target].pid
        trial.inject_us = now_us()
        os.kill(pid, signal.SIGKILL if kind == "kill" else signal.SIGSTOP)
        trial.inject_spread_us = now_us() - trial.inject_us  # the OS may hold us in between
        if kind == "stop":
            time.sleep(stall_s)
            trial.resume_us = now_us()
            os.kill(pid, signal.SIGCONT)
        return
    if fault.name in ("unplug_board", "reset_board"):
        pid = rig.procs["board"].pid
        trial.inject_us = now_us()
        os.kill(pid, signal.SIGUSR1 if fault.name == "unplug_board" else signal.SIGUSR2)
        trial.inject_spread_us = now_us() - trial.inject_us
        return
    if fault.clock_step_s:
        trial.inject_us = now_us()
        with open(rig.clock_file + ".new", "w") as f:
            f.write(f"{fault.clock_step_s:+d}\n")  # seconds from the real clock
        os.replace(rig.clock_file + ".new", rig.clock_file)  # read whole or not at all
        return
    pub = bus.pub
    if fault.name == "flood_sensor":
        rogue = rng.getrandbits(62) + 1
        exe = os.path.join(rig.args.build, "tools", "lucid-lcm-flood")
        trial.rogue_sent, seconds, trial.inject_us = flood(exe, rig.url, "SENSOR", rogue, FLOOD_HZ, FLOOD_S)
        trial.rogue_rate_hz = trial.rogue_sent / seconds if seconds > 0 else 0.0
        if trial.rogue_rate_hz < 0.9 * FLOOD_HZ:
            trial.notes.append(f"the flood reached {trial.rogue_rate_hz / 1e3:.1f} of {FLOOD_HZ / 1e3:.0f} kHz")
        return
    live = bus.live_sample()
    if live is None:
        trial.forged_nothing = True
        trial.inject_us = now_us()
        return
    if fault.name in ("seq_forward", "seq_backward"):
        jump = 1000 if fault.name == "seq_forward" else -1000
        trial.inject_us = now_us()
        for k in range(5):
            s = plausible_sample(live.stream_id, max(0, live.seq + jump + k), now_us())
            pub.publish("SENSOR", s.encode())
            time.sleep(1.0 / RATE_HZ)
        trial.rogue_sent = 5
        return
    if fault.name in ("clock_forward", "clock_backward"):
        shift_us = 3600 * 10**6 * (1 if fault.name == "clock_forward" else -1)
        s = live
        s.seq += 1
        s.utime += shift_us
        s.sample_utime += shift_us
        trial.inject_us = now_us()
        pub.publish("SENSOR", s.encode())
        trial.rogue_sent = 1
        return
    if fault.name == "garbage":
        examples = [live, lucid.estimate_t(), lucid.actuator_cmd_t(), lucid.controller_request_t(),
                    lucid.controller_status_t(), lucid.sim_truth_t()]
        encoded = [m.encode() for m in examples]
        trial.inject_us = now_us()
        n = 0
        for _round in range(20):
            for channel in CHANNELS:
                good = rng.choice(encoded)
                for payload in (bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300))),
                                good[:rng.randint(0, len(good) - 1)],  # truncated
                                rng.choice(encoded),  # maybe another type's (wrong fingerprint)
                                good + bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 64)))):  # trailing bytes
                    pub.publish(channel, payload)
                    n += 1
            time.sleep(0.005)
        trial.rogue_sent = n
        return
    raise ValueError(f"unknown fault '{fault.name}'")


def first_index(values, predicate, start=0):
    for i in range(start, len(values)):
        if predicate(values[i]):
            return i
    return -1


def fault_names(bits):
    names = [n for b, n in FAULT_BITS.items() if bits & b]
    return "+".join(names) if names else "none"


def first_tick_after(fault, trial, log, truth):
    """Index in `truth` of the first tick after the fault: the one after the newest sample the
    drive had published before it (SENSOR's publication time: a controller stopped then cannot
    have answered a later one). Forged samples are all published after the fault, so they never
    move it. On the board's path, the board's own truth (its SENSOR comes later, through the bridge)."""
    rows = log["SENSOR"] if fault.rig == "sim" and "SENSOR" in log else truth
    published = rows["seq"][rows["utime"] < trial.inject_us]
    if len(published) == 0:
        return -1
    return first_index(truth["seq"], lambda q: q > published.max())


VOID_WINDOW_US = 300_000  # the controller must have been running, unfaulted, this long before the fault
REENTRY_MIN_TICKS, REENTRY_MAX_TICKS = 10, 250  # docs/SAFETY.md: the re-entry ramp after a drive zero
REENTRY_RISE_N = 10.0  # the largest rise a tick allowed in the re-entry ramp (Safety.AStalledController...)


def analyse(fault, trial, log_path, codes):
    """One row of the table from the trial's recording. verdict: "ok", "FAIL ..." or "void ..."
    (the controller was not running unfaulted when the fault came: the machine stalled the set
    before it; the trial says nothing about the fault and is run again)."""
    row = {"fault": fault.name, "trial": trial.index, "expect": fault.expect, "delay_s": f"{trial.delay_s:.3f}",
           "force_before_n": "", "ticks_to_zero": "", "ramped": "", "zero_ticks": "", "pushed_again": ""}
    log = load_log(log_path)
    truth = log["SIM_TRUTH"] if "SIM_TRUTH" in log else None
    status = log["CONTROLLER_STATUS"] if "CONTROLLER_STATUS" in log else None
    reported = "-"  # the first status after the fault with fault bits
    if status is not None:
        utime = status["utime"]
        # After a clock step the controller's own utime is an hour off: the logger's clock, which
        # does not step, says when a status came.
        when = status["log_utime_us"] if fault.clock_step_s else utime
        for i in range(len(when)):
            if when[i] >= trial.inject_us and status["faults"][i]:
                reported = f"{fault_names(int(status['faults'][i]))} after {(when[i] - trial.inject_us) / 1e3:.1f} ms"
                break
        before = (when >= trial.inject_us - VOID_WINDOW_US) & (when < trial.inject_us)
        if (status["faults"][before] != 0).any() or (status["mode"][before] != lucid.actuator_cmd_t.MODE_FULL).any():
            first = int(status["faults"][before][status["faults"][before] != 0][0]) if \
                (status["faults"][before] != 0).any() else 0
            row["verdict"] = f"void: the controller was not running unfaulted before the fault ({fault_names(first)})"
            return row
    row["reported"] = reported
    died = [n for n, c in codes.items() if c not in (0, 130) and not (fault.name.startswith("kill_") and
                                                                       fault.name.endswith(n))]
    row["died"] = "+".join(died) if died else "-"
    if truth is None or len(truth["seq"]) == 0:
        row["verdict"] = "FAIL: no SIM_TRUTH in the recording"
        return row
    seq, f = truth["seq"], truth["f_r_applied"]
    if fault.expect == "unaffected":
        return unaffected(fault, trial, log, row, f, reported, died)
    i0 = first_tick_after(fault, trial, log, truth)
    if fault.expect == "drive gone":
        cmd = log["COMMAND"] if "COMMAND" in log else None
        after = 0 if cmd is None else int((cmd["utime"] > trial.inject_us + 20000).sum())
        row["pushed_again"] = f"{after} commands >20 ms after" if after else "no"
        ok = reported.startswith("SAMPLE_LOST") and float(reported.split()[2]) <= 200.0 and after == 0 and not died
        row["verdict"] = "ok" if ok else "FAIL"
        row["ticks_to_zero"] = "n/a"
        return row
    if i0 < 0:
        row["verdict"] = "FAIL: the recording ends before the fault"
        return row
    before = f[max(0, i0 - GOAL_TICKS):i0]
    peak = float(max(abs(x) for x in before)) if len(before) else 0.0
    if peak == 0.0:  # at zero for 5 ms before the fault: a fault its status had not told yet
        row["verdict"] = "void: the drive was at zero for 5 ms before the fault"
        return row
    row["force_before_n"] = f"{float(f[i0 - 1]) if i0 > 0 else 0.0:.2f}"
    row["zero_ticks"] = str(int((f[i0:] == 0.0).sum()))  # in the window watched after the fault
    faulted = reported != "-"
    if fault.resumes:
        iz = first_index(f, lambda x: x == 0.0, i0)  # the stall's zero; the way back is checked below
    else:
        # Held zero for good: from the tick after the last push to the end of the window. A
        # watchdog zero of a late command before the fault was noticed does not count, and a
        # push after the fault's zero leaves none (a latched fault re-arms only on request).
        nonzero = [k for k in range(i0, len(f)) if f[k] != 0.0]
        iz = -1 if f[-1] != 0.0 else (nonzero[-1] + 1 if nonzero else i0)
    if fault.expect == "tolerated" and not faulted:
        # Refused and counted: the loop went on. A zero of the drive's watchdog (a late
        # command on a loaded machine) is counted in zero_ticks, not taken for the fault's.
        row["verdict"] = "ok" if not died else "FAIL"
        row["ticks_to_zero"] = "-"
        return row
    if iz >= 0:
        row["ticks_to_zero"] = str(int(seq[iz] - seq[i0]))
        last = float(f[iz - 1]) if iz > 0 else 0.0  # the last force before the zero (before the fault: at once)
        # A step: the last force before the zero was still more than half of the largest in the
        # 5 ms before the fault.
        row["ramped"] = "no (step)" if abs(last) > 0.5 * peak else "yes"
        again = first_index(f, lambda x: x != 0.0, iz)
        if again < 0:
            row["pushed_again"] = "no"
        else:
            # The re-entry ramp lasts as long as the zero did, 10 to 250 ticks: its largest rise.
            ramp = min(REENTRY_MAX_TICKS, max(REENTRY_MIN_TICKS, again - iz))
            rise = max(abs(float(f[k + 1]) - float(f[k])) for k in range(again - 1, min(len(f) - 1, again + ramp)))
            row["pushed_again"] = f"after {int(seq[again] - seq[iz])} ticks, largest rise {rise:.2f} N/tick"
    else:
        row["ticks_to_zero"] = "never"
        row["pushed_again"] = "held no zero to the end"
    # The controller's first zero command after the fault (its ramp's end), live stream only.
    cmd = log["COMMAND"] if "COMMAND" in log else None
    if cmd is not None and iz >= 0:
        mine = (cmd["seq"] >= seq[i0]) & (cmd["f_r"] == 0.0) & (cmd["mode"] == lucid.actuator_cmd_t.MODE_FAULT)
        if fault.rig == "sim" and "SENSOR" in log and mine.any():
            row["commanded_zero"] = str(int(cmd["seq"][mine].min() - seq[i0]))
    # "zero", or a tolerated input that faulted the controller: the fault's zero must come
    # (within the bound, for "zero") and hold until a request.
    ok = iz >= 0 and not died
    if ok and fault.bound_ticks:
        measured = row.get("commanded_zero", "") if fault.bound_on == "commanded" else row["ticks_to_zero"]
        ok = measured.isdigit() and int(measured) <= fault.bound_ticks
    if ok and row["pushed_again"] != "no":
        ok = fault.resumes and float(row["pushed_again"].split()[-2]) < REENTRY_RISE_N
    row["verdict"] = "ok" if ok else "FAIL"
    return row


def stepped(rows, column, step_us, since_us):
    """True when the newest of `rows` logged after `since_us` has `column` (its publisher's
    wall clock) off the logger's clock by the step (within 10 s)."""
    after = rows["log_utime_us"] >= since_us
    if not after.any():
        return False
    k = int(after.nonzero()[0][-1])
    return abs(int(rows[column][k]) - int(rows["log_utime_us"][k]) - step_us) < 10_000_000


def unaffected(fault, trial, log, row, f, reported, died):
    """The verdict of a fault the loop must not notice (a clock step): it reached the processes,
    nothing faulted, nothing died, the drive held no zero longer than UNAFFECTED_MAX_ZERO_TICKS
    from the fault until the matrix stopped the set (one that lasts to the stop included: a drive
    that stopped pushing), and the last command before the stop is not degraded. Not "the last
    tick pushes": a late command's watchdog zero (2 % of the ticks on this VM) or the set's own
    shutdown (the controller may exit before the plant) can land there."""
    step_us = fault.clock_step_s * 10**6
    missed = [name for name, channel in (("controller", "CONTROLLER_STATUS"), ("plant", "SENSOR"))
              if channel not in log or not stepped(log[channel], "utime", step_us, trial.inject_us)]
    row["ticks_to_zero"] = "-"
    logged = log["SIM_TRUTH"]["log_utime_us"]
    window = (logged >= trial.inject_us) & ((logged < trial.stop_us) if trial.stop_us else (logged >= 0))
    after = f[window]
    row["zero_ticks"] = str(int((after == 0.0).sum()))  # the drive watchdog's, on this loaded VM
    longest, run = 0, 0
    for x in after:
        run = run + 1 if x == 0.0 else 0
        longest = max(longest, run)
    row["pushed_again"] = "-"
    # The last command before the matrix stopped the set: while it stops, the estimator may go
    # before the plant and the controller, whose last answers are then rightly degraded.
    cmd = log["COMMAND"] if "COMMAND" in log else None
    flags = [] if cmd is None else cmd["flags"][cmd["log_utime_us"] < trial.stop_us] if trial.stop_us else cmd["flags"]
    degraded = len(flags) > 0 and int(flags[-1]) & lucid.actuator_cmd_t.FLAG_DEGRADED
    if missed:
        row["verdict"] = f"FAIL: the clock step never reached the {' and '.join(missed)} (libfaketime): nothing tested"
    elif reported != "-" or died or longest > UNAFFECTED_MAX_ZERO_TICKS or degraded:
        row["verdict"] = "FAIL: " + (f"it faulted ({reported})" if reported != "-" else
                                     "a process died" if died else
                                     f"the drive held zero for {longest} ticks" if longest > UNAFFECTED_MAX_ZERO_TICKS
                                     else "the loop ended degraded (no estimate)")
    else:
        row["verdict"] = "ok"
    return row


def run_trial(args, fault, index, rng, bus):
    trial = Trial(fault.name, index, rng.uniform(0.3, 1.0))
    with tempfile.TemporaryDirectory(prefix="lucid-faults-") as tmp:
        bus.reset()
        rig = Rig(args, tmp, fault)
        codes = {}
        try:
            end = time.time() + ENGAGE_TIMEOUT_S
            while bus.mode != lucid.actuator_cmd_t.MODE_FULL and time.time() < end:
                if any(p.poll() is not None for p in rig.procs.values()):
                    break
                time.sleep(0.02)
            if bus.mode != lucid.actuator_cmd_t.MODE_FULL:
                codes = rig.stop()
                return {"fault": fault.name, "trial": index, "expect": fault.expect,
                        "verdict": f"FAIL: the controller never ran (exits {codes}): "
                                   + rig.output("controller")[-300:].replace("\n", " | ")}
            time.sleep(trial.delay_s)
            inject(fault, rig, bus, trial, rng, args.stall_s)
            time.sleep(CLOCK_OBSERVE_S if fault.clock_step_s else OBSERVE_S)
        finally:
            trial.stop_us = now_us()
            codes = rig.stop()
        row = analyse(fault, trial, rig.log, codes)
        if trial.inject_spread_us > INJECT_SPREAD_MAX_US:
            row["verdict"] = (f"void: the OS held the matrix {trial.inject_spread_us} us between its timestamp and "
                              "the signal: the fault's tick is not known")
        elif trial.forged_nothing:
            row["verdict"] = "FAIL: no live SENSOR sample heard, nothing forged: the trial tested nothing"
        elif trial.notes:
            row["verdict"] += " (" + "; ".join(trial.notes) + ")"
        if args.keep:  # the recording and every process's output, for a closer look
            import shutil

            dest = os.path.join(args.keep, f"{fault.name}-{index}")
            shutil.copytree(tmp, dest, dirs_exist_ok=True,
                            ignore=shutil.ignore_patterns("request.key", "board"))
            with open(os.path.join(dest, "inject.txt"), "w") as f:
                f.write(f"inject_us={trial.inject_us}\nresume_us={trial.resume_us}\n")
        if trial.rogue_sent:
            row["rogue"] = f"{trial.rogue_sent} msgs" + (f" at {trial.rogue_rate_hz / 1e3:.1f} kHz"
                                                      if trial.rogue_rate_hz else "")
        return row


COLUMNS = ["fault", "trial", "expect", "delay_s", "force_before_n", "ticks_to_zero", "commanded_zero", "ramped",
           "reported", "zero_ticks", "pushed_again", "died", "rogue", "verdict"]


def print_summary(rows):
    """Per fault, as a Markdown table (docs/SAFETY.md quotes one)."""
    print("\n| fault | expect | trials ok | ticks to zero (min-max) | within 5 ms | ramped | reported | pushed again |"
          " bound (ticks) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for fault in FAULTS:
        mine = [r for r in rows if r["fault"] == fault.name]
        if not mine:
            continue
        ok = sum(r["verdict"].startswith("ok") for r in mine)
        ticks = [int(r["ticks_to_zero"]) for r in mine if r.get("ticks_to_zero", "").isdigit()]
        span = f"{min(ticks)}-{max(ticks)}" if ticks else ", ".join(sorted({r.get("ticks_to_zero", "") for r in mine}))
        within = f"{sum(t <= GOAL_TICKS for t in ticks)}/{len(ticks)}" if ticks else "-"
        join = lambda key: ", ".join(sorted({r.get(key, "") or "-" for r in mine}))  # noqa: E731
        reported = ", ".join(sorted({r.get("reported", "-").split(" after")[0] for r in mine}))
        pushed = ", ".join(sorted({r["pushed_again"] if r.get("pushed_again") == "-" else
                                   "no" if r.get("pushed_again", "") in ("no", "") else
                                   ("yes" if not fault.resumes else "resumed") for r in mine}))
        bound = f"{fault.bound_ticks}" + (" (commanded)" if fault.bound_on == "commanded" else "") \
            if fault.bound_ticks else "-"
        commanded = [int(r["commanded_zero"]) for r in mine if r.get("commanded_zero", "").isdigit()]
        if fault.bound_on == "commanded" and commanded:
            span += f" (commanded {min(commanded)}-{max(commanded)})"
        print(f"| `{fault.name}` | {fault.expect} | {ok}/{len(mine)} | {span} | {within} | {join('ramped')} | "
              f"{reported} | {pushed} | {bound} |")
    print()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build", required=True, help="the build directory (build/)")
    p.add_argument("--source", required=True, help="the source directory (for config/bench.toml)")
    p.add_argument("--trials", type=int, default=5, help="trials per fault (default 5)")
    p.add_argument("--faults", default=",".join(f.name for f in FAULTS), help="comma-separated fault names")
    p.add_argument("--seed", type=int, default=1, help="seed of the injection times and forged content")
    p.add_argument("--port", type=int, default=7799, help="UDP port of the trials' LCM group")
    p.add_argument("--stall-s", type=float, default=0.3, help="how long a SIGSTOP holds its process (s)")
    p.add_argument("--out", help="write the table as CSV here too")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a configuration override for every process, as scripts/sim --set (repeatable)")
    p.add_argument("--keep", help="keep each trial's recording and process output in DIR/FAULT-N/")
    a = p.parse_args(argv)
    names = [n for n in a.faults.split(",") if n]
    unknown = [n for n in names if n not in BY_NAME]
    if unknown:
        p.error(f"--faults: unknown '{','.join(unknown)}' (allowed: {', '.join(BY_NAME)})")
    bad = [kv for kv in a.set if "=" not in kv or not kv.split("=", 1)[0]]
    if bad:
        p.error(f"--set '{bad[0]}': allowed KEY=VALUE, e.g. --set controller.fault_ramp_s=0.004")
    if any(BY_NAME[n].clock_step_s for n in names):
        try:
            libfaketime()
        except RuntimeError as e:
            p.error(str(e))
    if a.trials < 1:
        p.error(f"--trials {a.trials}: allowed 1 or more")
    if not 0.0 < a.stall_s <= 5.0:
        p.error(f"--stall-s {a.stall_s}: allowed (0, 5] s")
    rng = random.Random(a.seed)
    rows, voids = [], 0
    bus = Bus(lcm_url(a.port))
    for name in names:
        for k in range(a.trials):
            for _run in range(MAX_VOID_RUNS + 1):
                row = run_trial(a, BY_NAME[name], k + 1, rng, bus)
                print("  " + "  ".join(f"{c}={row.get(c, '')}" for c in COLUMNS if row.get(c, "") != ""), flush=True)
                if not row["verdict"].startswith("void"):
                    break
                voids += 1
            else:
                row["verdict"] = f"FAIL: void {MAX_VOID_RUNS + 1} times in a row ({row['verdict']})"
            rows.append(row)
    if a.out:
        with open(a.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
    print_summary(rows)
    zero = [r for r in rows if r["expect"] == "zero"]
    within = [r for r in zero if r.get("ticks_to_zero", "").isdigit() and int(r["ticks_to_zero"]) <= GOAL_TICKS]
    failed = [r for r in rows if not r["verdict"].startswith("ok")]
    ticks = [int(r["ticks_to_zero"]) for r in zero if r.get("ticks_to_zero", "").isdigit()]
    share = len(within) / len(zero) if zero else 1.0
    print(f"RESULT faults trials={len(rows)} zero_trials={len(zero)} zero_within_5ms_share={share:.3f} "
          f"ticks_to_zero_max={max(ticks) if ticks else -1} failed={len(failed)} void_reruns={voids} "
          f"goal_met={1 if share == 1.0 and not failed else 0}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
