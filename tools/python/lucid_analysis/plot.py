# SPDX-License-Identifier: MIT
"""Figures for papers from lucid logs and tables (run through ``lucid plot``).

    python -m lucid_analysis.plot estimate LOG|CSV -o est.png [--estimate-channel ESTIMATE]
    python -m lucid_analysis.plot transparency --passive P.lcmlog --controlled C.lcmlog -o tr.png
    python -m lucid_analysis.plot sensitivity SWEEP.csv -o sens.png
    python -m lucid_analysis.plot sweep SWEEP.csv --x KEY [--y METRIC] [--series KEY2] -o sweep.png
    python -m lucid_analysis.plot latency LOG -o lat.png [--period-us 200]

estimate: estimated vs. true interaction force with the filter's ±2σ band, and the error
with its band (truth: SIM_TRUTH, else the load cell; a CSV: f_i_est against f_i_true, f_i or
f_int). transparency: f_i of the controlled and the passive run, the human force, and the
command terms. sensitivity: the thesis's Fig. 3.28 (RMSE in % of the human force per condition
and model) from `lucid sweep --study thesis`. sweep: a metric of `lucid sweep --param` over
the swept value. latency: histogram
of SENSOR -> COMMAND on the logger's clock with the deadline and percentiles.
"""
from __future__ import annotations

import argparse
import csv
import sys

import numpy as np

from .logs import load_log
from .metrics import percentile, rms, transparency_ratio

RATE_HZ = 5000.0


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 10, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def _fail(msg):
    print(f"lucid plot: {msg}", file=sys.stderr)
    sys.exit(2)


def _is_log(path):
    with open(path, "rb") as f:
        return f.read(4) == b"\xed\xa1\xda\x01"


def _estimate_series(path, estimate_channel, rate_hz):
    """t, estimate, sigma, truth, truth name."""
    if _is_log(path):
        log = load_log(path)
        if estimate_channel not in log:
            _fail(f"{path} has no channel {estimate_channel} (channels: {', '.join(log.channels)})")
        est = log[estimate_channel]
        if "SIM_TRUTH" in log:
            truth, name, key = log["SIM_TRUTH"], "true $f_i$ (simulation)", "f_i"
        elif "SENSOR" in log:
            truth, name, key = log["SENSOR"], "load cell $f_i$", "f_i"
            truth = truth[(truth["valid"] & 128) != 0]  # sensor_sample_t.F_I
        else:
            _fail(f"{path} has neither SIM_TRUTH nor SENSOR to compare with")
        common, ie, it = np.intersect1d(est["seq"], truth["seq"], return_indices=True)
        if len(common) == 0:
            _fail(f"{path}: no {estimate_channel} sample has a truth")
        t = (common - common[0]) / rate_hz
        return t, est["f_i"][ie], np.sqrt(np.maximum(est["var_f_i"][ie], 0)), truth[key][it], name
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.genfromtxt(path, delimiter=",", skip_header=1)
    col = {n: i for i, n in enumerate(header)}
    for need in ("t", "f_i_est"):
        if need not in col:
            _fail(f"{path}: no column {need} (columns: {', '.join(header)})")
    truth_name = next((n for n in ("f_i_true", "f_i", "f_int") if n in col), None)
    if truth_name is None:
        _fail(f"{path}: no truth column (f_i_true, f_i or f_int)")
    var = data[:, col["var_f_i"]] if "var_f_i" in col else np.zeros(len(data))
    t = data[:, col["t"]] - data[0, col["t"]]
    return t, data[:, col["f_i_est"]], np.sqrt(np.maximum(var, 0)), data[:, col[truth_name]], truth_name


def plot_estimate(args):
    t, est, sigma, truth, name = _estimate_series(args.input, args.estimate_channel, args.rate_hz)
    ok = np.isfinite(est) & np.isfinite(truth)
    err = est - truth
    rmse = rms(err[ok])
    plt = _plt()
    fig, ax = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True,
                           gridspec_kw={"height_ratios": [2, 1]})
    ax[0].fill_between(t, est - 2 * sigma, est + 2 * sigma, color="C1", alpha=0.3, lw=0, label="estimate ± 2σ")
    ax[0].plot(t, truth, color="k", lw=1.2, label=name)
    ax[0].plot(t, est, color="C1", lw=0.7, label="estimated $\\hat f_i$")
    ax[0].set_ylabel("interaction force [N]")
    ax[0].set_title(f"Estimated vs. true interaction force ({args.estimate_channel if _is_log(args.input) else 'CSV'})")
    ax[0].legend(loc="upper right")
    ax[1].fill_between(t, -2 * sigma, 2 * sigma, color="C1", alpha=0.3, lw=0, label="± 2σ")
    ax[1].plot(t, err, color="C3", lw=0.6, label=f"error (RMSE {rmse:.3f} N)")
    ax[1].axhline(0, color="k", lw=0.5)
    ax[1].set_ylabel("error [N]")
    ax[1].set_xlabel("time [s]")
    ax[1].legend(loc="upper right")
    fig.savefig(args.output, dpi=args.dpi)
    print(f"lucid plot: {args.output} (RMSE {rmse:.4f} N over {int(ok.sum())} samples)")


def command_panel(ax, cmd, rate_hz):
    """The command and its terms (actuator_cmd_t) over time."""
    tc = cmd["seq"] / rate_hz
    ax.plot(tc, cmd["f_r"], color="k", lw=0.8, label="$f_r$ (after limits)")
    ax.plot(tc, cmd["f_ff"], lw=0.6, label="feedforward $m_r \\ddot x_h$")
    ax.plot(tc, cmd["f_fb_acc"], lw=0.6, label="acceleration feedback")
    ax.plot(tc, cmd["f_fb_force"], lw=0.6, label="force feedback")
    ax.set_ylabel("robot force [N]")
    ax.legend(loc="upper right", ncol=2)


def plot_transparency(args):
    p, c = load_log(args.passive), load_log(args.controlled)
    for log, path in ((p, args.passive), (c, args.controlled)):
        if "SIM_TRUTH" not in log:
            _fail(f"{path} has no SIM_TRUTH: transparency needs the true interaction force")
    pt, ct = p["SIM_TRUTH"], c["SIM_TRUTH"]
    rate = args.rate_hz
    skip = int(args.from_s * rate)
    rms_p = rms(pt["f_i"][skip:])
    rms_c = rms(ct["f_i"][skip:])
    plt = _plt()
    n = 3 if "COMMAND" in c else 2
    fig, ax = plt.subplots(n, 1, figsize=(10, 3 * n), sharex=True, constrained_layout=True)
    ax[0].plot(pt["seq"] / rate, pt["f_i"], color="0.6", lw=0.8, label=f"passive robot (RMS {rms_p:.2f} N)")
    ax[0].plot(ct["seq"] / rate, ct["f_i"], color="C0", lw=0.8, label=f"transparency control (RMS {rms_c:.3f} N)")
    ax[0].set_ylabel("interaction force $f_i$ [N]")
    ax[0].set_title(f"Controlled vs. passive: RMS ratio {transparency_ratio(rms_c, rms_p):.4f} (from {args.from_s:g} s)")
    ax[0].legend(loc="upper right")
    ax[1].plot(ct["seq"] / rate, ct["f_h"], color="C2", lw=0.8, label="human force $f_h$ (controlled run)")
    ax[1].plot(pt["seq"] / rate, pt["f_h"], color="0.6", lw=0.6, ls="--", label="human force (passive run)")
    ax[1].set_ylabel("force [N]")
    ax[1].legend(loc="upper right")
    if n == 3:
        command_panel(ax[2], c["COMMAND"], rate)
    ax[-1].set_xlabel("time [s]")
    fig.savefig(args.output, dpi=args.dpi)
    print(f"lucid plot: {args.output} (ratio {transparency_ratio(rms_c, rms_p):.4f})")


def plot_sensitivity(args):
    with open(args.input) as f:
        rows = list(csv.DictReader(f))
    need = {"condition", "model", "percent"}
    if not rows or not need <= set(rows[0]):
        _fail(f"{args.input}: needs columns {', '.join(sorted(need))} (from lucid sweep --study thesis)")
    conditions = list(dict.fromkeys(r["condition"] for r in rows))
    models = list(dict.fromkeys(r["model"] for r in rows))
    value = {(r["condition"], r["model"]): float(r["percent"]) for r in rows}
    plt = _plt()
    fig, ax = plt.subplots(figsize=(max(10, 0.65 * len(conditions)), 5), constrained_layout=True)
    width = 0.8 / len(models)
    x = np.arange(len(conditions))
    for i, m in enumerate(models):
        ax.bar(x + (i - (len(models) - 1) / 2) * width, [value.get((c, m), np.nan) for c in conditions], width,
               label=m)
    ax.set_xticks(x)
    ax.set_xticklabels(conditions, rotation=40, ha="right")
    ax.set_yscale("log")
    ax.set_ylabel("RMSE of $\\hat f_i$ [% of RMS human force]")
    ax.set_title("Estimator sensitivity (thesis §3.2.1, Fig. 3.28 style)")
    for level in (5, 20):
        ax.axhline(level, color="k", lw=0.6, ls=":")
    ax.legend(ncol=min(len(models), 5), loc="lower left", bbox_to_anchor=(0, 1.08), frameon=False)
    fig.savefig(args.output, dpi=args.dpi)
    print(f"lucid plot: {args.output} ({len(conditions)} conditions x {len(models)} models)")


def plot_sweep(args):
    with open(args.input) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        _fail(f"{args.input}: no rows")
    for need in [args.x, args.y] + ([args.series] if args.series else []):
        if need not in rows[0]:
            _fail(f"{args.input}: no column {need} (columns: {', '.join(rows[0])})")
    groups = {}
    for r in rows:
        groups.setdefault(r[args.series] if args.series else "", []).append((float(r[args.x]), float(r[args.y])))
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for name, pts in groups.items():
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o",
                label=f"{args.series} = {name}" if args.series else None)
    ax.set_xlabel(args.x)
    ax.set_ylabel(args.y)
    if args.y == "transparency_ratio":
        ax.set_yscale("log")
        ax.set_ylabel("transparency ratio (RMS $f_i$ controlled / passive)")
    ax.set_title(f"{args.y} over {args.x}")
    if args.series:
        ax.legend()
    fig.savefig(args.output, dpi=args.dpi)
    print(f"lucid plot: {args.output} ({len(rows)} cases)")


def plot_latency(args):
    log = load_log(args.input)
    for name in ("SENSOR", "COMMAND"):
        if name not in log:
            _fail(f"{args.input} has no {name} channel: no latency to show")
    s, c = log["SENSOR"], log["COMMAND"]
    common, i_s, i_c = np.intersect1d(s["seq"], c["seq"], return_indices=True)
    if len(common) == 0:
        _fail(f"{args.input}: no COMMAND answers a SENSOR sample")
    lat = (c["log_utime_us"][i_c] - s["log_utime_us"][i_s]).astype(float)
    p50, p99 = percentile(lat, 50), percentile(lat, 99)
    misses = int((lat > args.period_us).sum())
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    hi = max(percentile(lat, 99.9), args.period_us) * 1.2
    ax.hist(np.clip(lat, 0, hi), bins=120, range=(0, hi), color="C0")
    ax.axvline(args.period_us, color="C3", lw=1.2, label=f"deadline {args.period_us:g} µs ({misses} misses)")
    ax.axvline(p50, color="k", lw=0.8, ls="--", label=f"p50 {p50:.0f} µs")
    ax.axvline(p99, color="k", lw=0.8, ls=":", label=f"p99 {p99:.0f} µs")
    ax.set_yscale("log")
    ax.set_xlabel("SENSOR → COMMAND latency on the logger's clock [µs] (clipped at the right edge)")
    ax.set_ylabel("samples")
    ax.set_title(f"Loop latency, {len(lat)} samples")
    ax.legend(loc="upper right")
    fig.savefig(args.output, dpi=args.dpi)
    print(f"lucid plot: {args.output} (p50 {p50:.0f} us, p99 {p99:.0f} us, {misses} deadline misses)")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="lucid plot", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="kind", required=True)
    e = sub.add_parser("estimate", help="estimated vs. true f_i with error band")
    e.add_argument("input")
    e.add_argument("--estimate-channel", default="ESTIMATE")
    t = sub.add_parser("transparency", help="controlled vs. passive interaction force")
    t.add_argument("--passive", required=True)
    t.add_argument("--controlled", required=True)
    t.add_argument("--from-s", type=float, default=0.5)
    s = sub.add_parser("sensitivity", help="Fig. 3.28 bars from a sweep table")
    s.add_argument("input")
    w = sub.add_parser("sweep", help="a metric over a swept parameter (lucid sweep --param)")
    w.add_argument("input")
    w.add_argument("--x", required=True, help="swept column")
    w.add_argument("--y", default="transparency_ratio", help="metric column")
    w.add_argument("--series", help="second swept column: one line per value")
    lat = sub.add_parser("latency", help="SENSOR -> COMMAND latency histogram")
    lat.add_argument("input")
    lat.add_argument("--period-us", type=float, default=200.0)
    for p in (e, t, s, w, lat):
        p.add_argument("-o", "--output", required=True, help="PNG to write")
        p.add_argument("--dpi", type=int, default=120)
        p.add_argument("--rate-hz", type=float, default=RATE_HZ, help="loop rate (seq -> time)")
    args = ap.parse_args(argv)
    {"estimate": plot_estimate, "transparency": plot_transparency, "sensitivity": plot_sensitivity,
     "sweep": plot_sweep, "latency": plot_latency}[args.kind](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
