# SPDX-License-Identifier: MIT
"""Summary and plots of a scripts/demo run: a passive run (f_r = 0) and a controlled run with
the same seed. Numbers come from the plant simulator's own ground-truth accounting (it sees
every tick); the logs feed the plots and are checked for completeness."""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .logs import load_log
from .metrics import transparency_ratio
from .plot import command_panel


def _read_json(path):
    with open(path) as f:
        return json.load(f)


def _held(log, name):
    """Events of channel `name` in the log (0 when it has none)."""
    return len(log[name]) if name in log else 0


def _log_completeness(log, ticks):
    return ", ".join(f"{name} {_held(log, name)}/{ticks}" for name in ("SENSOR", "SIM_TRUTH", "ESTIMATE", "COMMAND"))


def _plot(passive_log, controlled_log, out_png, rate_hz):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True, constrained_layout=True)
    pt = passive_log["SIM_TRUTH"]
    ct = controlled_log["SIM_TRUTH"]
    axes[0].plot(pt["seq"] / rate_hz, pt["f_i"], color="0.6", lw=0.8, label="passive robot ($f_r = 0$)")
    axes[0].plot(ct["seq"] / rate_hz, ct["f_i"], color="C0", lw=0.8, label="transparency control")
    axes[0].set_ylabel("interaction force $f_i$ [N]")
    axes[0].set_title("Interaction force: controlled vs. passive (same human force, same seed)")
    axes[0].legend(loc="upper right")
    axes[0].grid(alpha=0.3)

    est = controlled_log["ESTIMATE"]
    common, ie, it = np.intersect1d(est["seq"], ct["seq"], return_indices=True)
    t = common / rate_hz
    sigma = np.sqrt(np.maximum(est["var_f_i"][ie], 0.0))
    axes[1].fill_between(t, est["f_i"][ie] - 2 * sigma, est["f_i"][ie] + 2 * sigma, color="C1", alpha=0.3,
                         lw=0, label="estimate ± 2σ")
    axes[1].plot(t, est["f_i"][ie], color="C1", lw=0.6, alpha=0.8, label="estimated $\\hat f_i$")
    axes[1].plot(t, ct["f_i"][it], color="k", lw=1.2, label="true $f_i$")
    axes[1].set_ylabel("$f_i$ [N]")
    axes[1].set_title("Kalman-filter estimate vs. truth (controlled run, no load cell)")
    axes[1].legend(loc="upper right")
    axes[1].grid(alpha=0.3)

    command_panel(axes[2], controlled_log["COMMAND"], rate_hz)
    axes[2].set_xlabel("time [s]")
    axes[2].grid(alpha=0.3)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--passive-summary", required=True)
    ap.add_argument("--controlled-summary", required=True)
    ap.add_argument("--passive-log", required=True)
    ap.add_argument("--controlled-log", required=True)
    ap.add_argument("--mode", default="full")
    ap.add_argument("--rate-hz", type=float, default=5000.0)
    ap.add_argument("--plot", help="PNG to write")
    ap.add_argument("--json", help="write the summary numbers as JSON here")
    ap.add_argument("--link-summary", help="lucid-hw-bridge's link statistics (a run over the board link)")
    args = ap.parse_args(argv)

    p = _read_json(args.passive_summary)
    c = _read_json(args.controlled_summary)
    ratio = transparency_ratio(c["rms_f_i_n"], p["rms_f_i_n"])
    lost = {
        "estimates_missing": c["estimates_missing"],
        "command_seq_gaps": c["command_seq_gaps"],
        "lockstep_timeouts": c["lockstep_timeouts"],
        "commands_late": c["commands_late"],
        "watchdog_zero_ticks": c["watchdog_zero_ticks"],
    }
    link = _read_json(args.link_summary) if args.link_summary else None
    if link is not None:
        lost["telemetry_seq_gaps"] = link["seq_gaps"]
    plog = load_log(args.passive_log)
    clog = load_log(args.controlled_log)

    w = 28
    print()
    print(f"lucid demo: simulated closed loop, {c['clock']} clock, {c['duration_s']:g} s, seed {c['seed']}")
    print(f"  {'':{w}} {'passive (f_r = 0)':>20} {'controlled (' + args.mode + ')':>22}")
    print(f"  {'RMS interaction force':{w}} {p['rms_f_i_n']:>18.3f} N {c['rms_f_i_n']:>20.3f} N")
    print(f"  {'max |interaction force|':{w}} {p['max_abs_f_i_n']:>18.3f} N {c['max_abs_f_i_n']:>20.3f} N")
    print(f"  {'RMS human force':{w}} {p['rms_f_h_n']:>18.3f} N {c['rms_f_h_n']:>20.3f} N")
    print(f"  {'estimator RMSE vs truth':{w}} {p['estimate_rmse_n']:>18.3f} N {c['estimate_rmse_n']:>20.3f} N")
    print(f"  transparency ratio (RMS f_i controlled / passive): {ratio:.4f}"
          f"  ({100 * (1 - ratio):.1f} % of the interaction force removed)")
    print(f"  lost samples (controlled run): {c['estimates_missing']} estimates missing, "
          f"{c['command_seq_gaps']} commands missing, {c['lockstep_timeouts']} lockstep timeouts")
    if c["clock"] == "realtime":
        print(f"  real-time effects: {c['commands_late']} ticks whose command came after the next tick, "
              f"{c['watchdog_zero_ticks']} ticks at zero force (drive watchdog), "
              f"{c['stalls']} simulator stalls ({c['stalled_s']:.3f} s paused)")
    if link is not None:
        board = c.get("board", "device")
        rtt = link["heartbeat_rtt_us"]
        rtt_text = f"{rtt:.0f} us" if rtt is not None else "none measured"
        print(f"  board link ({board}, controlled run): {link['telemetry']} telemetry frames, "
              f"{link['seq_gaps']} missing, {link['crc_errors']} CRC errors, {link['resyncs']} resyncs, "
              f"{link['reconnects']} reconnects; heartbeat round trip {rtt_text}; "
              f"board max loop {link['board_max_loop_us']} us, {link['board_overruns']} overruns; "
              f"link at the end: {link['state']}")
        if link.get("board_cycle_source", "none") != "none":
            print(f"  board tick cost ({link['board_cycle_source']}): mean {link['board_tick_cycles_mean']}, "
                  f"max {link['board_tick_cycles_max']} of 33600 per 5 kHz tick at 168 MHz")
            parts = link.get("board_tick_parts", {})
            if parts:
                print("    by part (mean): " + ", ".join(f"{k} {v}" for k, v in parts.items()))
        if c.get("board_faults"):
            print(f"  the board FAULTED (fault bits {c['board_faults']}, heartbeat misses {c['board_heartbeat_misses']}): "
                  "see BRIDGE_STATUS and CONTROLLER_STATUS in the log")
    print(f"  logs: {args.controlled_log} ({clog.events} events: {_log_completeness(clog, c['ticks'])})")
    print(f"        {args.passive_log} ({plog.events} events: {_log_completeness(plog, p['ticks'])})")
    for path, log, ticks in ((args.passive_log, plog, p["ticks"]), (args.controlled_log, clog, c["ticks"])):
        # The simulator publishes SIM_TRUTH every tick: fewer in the log were lost by the recorder.
        held = _held(log, "SIM_TRUTH")
        if held < ticks:
            print(f"  the RECORDER LOST MESSAGES: {path} holds SIM_TRUTH for {held} of {ticks} ticks (lcm-logger could "
                  "not keep up on this machine): metrics from this log are not the run's")
    if args.plot:
        _plot(plog, clog, args.plot, args.rate_hz)
        print(f"  plot: {args.plot}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"passive": p, "controlled": c, "transparency_ratio": ratio, "lost": lost, "link": link}, f,
                      indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
