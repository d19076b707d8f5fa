# SPDX-License-Identifier: MIT
"""Writes docs/PERFORMANCE.md from one `scripts/bench all` run (issue 15, item 7).

Usage: performance_report.py RUN_DIR OUTPUT.md PLOTS_RELATIVE_DIR

RUN_DIR holds, per benchmark NAME, NAME.txt (everything it printed, its RESULT line last) and
NAME.meta (`rc=N seconds=S args=...`), and machine.txt (`key=value` lines). Every figure in the
report is read from those files: nothing here is typed in by hand but the goals, which are the
issue's, and each is shown next to the figure it judges.
"""
import os
import re
import sys


def result(text, name):
    for line in reversed(text.splitlines()):
        if line.startswith(f"RESULT {name} ") or line == f"RESULT {name}":
            return dict(p.split("=", 1) for p in line.split()[2:] if "=" in p)
    return None


def num(d, key):
    try:
        return float(d[key])
    except (KeyError, ValueError, TypeError):
        return float("nan")


def fmt(v, digits=3):
    if v != v:
        return "n/a"
    if abs(v) >= 1000:
        return f"{v:,.0f}"
    return f"{v:.{digits}g}"


# One row per headline figure: (bench, figure, key, baseline label, baseline key, ratio key,
# goal text, met(d) -> bool or None). Without a ratio key the ratio is figure / baseline.
HEADLINES = [
    ("kf-step", "bench filter step, double [ns]", "bench_random_walk_double_ns",
     "dynamic-size Eigen [ns]", "dynamic_eigen_bench_double_ns", "dynamic_over_lucid", ">= 20x",
     lambda d: num(d, "dynamic_over_lucid") >= 20),
    ("kf-step", "bench filter step, double [ns]", "bench_random_walk_double_ns",
     "FilterPy [ns]", "filterpy_ns", "filterpy_over_lucid", ">= 100x",
     lambda d: num(d, "filterpy_over_lucid") >= 100),
    ("kf-step", "with the covariance schedule [ns]", "bench_random_walk_schedule_double_ns",
     "dynamic-size Eigen [ns]", "dynamic_eigen_bench_double_ns", "dynamic_over_schedule", ">= 20x",
     lambda d: num(d, "dynamic_over_schedule") >= 20),
    ("kf-step", "heap allocations per step", "lucid_allocations_per_step",
     "dynamic-size Eigen", "dynamic_allocations_per_step", None, "0",
     lambda d: num(d, "lucid_allocations_per_step") == 0),
    ("sim-speed", "closed-loop tick [ns]", "ns_per_tick", "sum of the parts [ns]", "parts_sum_ns",
     "loop_over_parts", "real time x >= 500", lambda d: num(d, "real_time_factor") >= 500),
    ("sim-speed", "real-time factor", "real_time_factor", "", None, None, ">= 500",
     lambda d: num(d, "real_time_factor") >= 500),
    ("sim-speed", "real-time factor, --reuse-covariance", "schedule_real_time_factor", "", None, None, ">= 500",
     lambda d: num(d, "schedule_real_time_factor") >= 500),
    ("loop", "separate: sample -> command p99 [us]", "latency_us_p99", "LCM round trip p99 [us]", "rtt_us_p99",
     "latency_over_rtt_p99", "<= 2x (two hops)", lambda d: num(d, "latency_over_rtt_p99") <= 2),
    ("loop", "separate: deadline misses [%]", "deadline_miss_pct", "", None, None, "", None),
]
# The composed node (lucid-node) and its scheduling options: one hop from sample to command.
for _v, _label in (("composed", "composed"), ("composed_busy", "composed, busy-poll"),
                   ("composed_fifo", "composed, pinned + SCHED_FIFO + mlockall")):
    HEADLINES += [
        ("loop", f"{_label}: sample -> command p99 [us]", f"{_v}_latency_us_p99", "LCM one way p99 [us]",
         "one_way_us_p99", f"{_v}_latency_over_one_way_p99", "<= 2x (one hop)",
         lambda d, v=_v: num(d, f"{v}_latency_over_one_way_p99") <= 2),
        ("loop", f"{_label}: deadline misses [%]", f"{_v}_deadline_miss_pct", "", None, None, "<= 0.1 %",
         lambda d, v=_v: num(d, f"{v}_deadline_miss_pct") <= 0.1),
    ]
HEADLINES += [
    ("replay", "samples/s estimating (median)", "samples_per_s_median", "decode only, median [samples/s]",
     "decode_only_samples_per_s_median", "median_ratio_vs_decode", ">= 1e6/s and >= 0.5",
     lambda d: num(d, "goal_met") == 1),
    ("firmware", "board tick, max [instructions]", "tick_max_instr", "budget [cycles]", "budget_cycles",
     "tick_max_share", "<= 1500", lambda d: num(d, "goal_met") == 1),
    ("firmware", "board tick, mean [instructions]", "tick_mean_instr", "budget [cycles]", "budget_cycles",
     None, "<= 1500", lambda d: num(d, "tick_mean_instr") <= 1500),
    ("link", "TELEMETRY encoded [frames/s]", "encode_frames_per_s", "copy [frames/s]", "copy_frames_per_s",
     "encode_over_copy", "", None),
    ("link", "request -> ACK p99 [us]", "ack_us_p99", "pty echo p99 [us]", "echo_us_p99", "ack_over_echo_p99",
     "", None),
    ("transparency", "full controller, bench condition", "bench_full", "passive robot", None, None,
     "<= 0.03", lambda d: num(d, "goal_met") == 1),
    ("sensitivity", "worst robust model in hard conditions [%]", "worst_robust_pct_in_hard", "linear filter",
     None, None, "< 5 %", lambda d: num(d, "goal_met") == 1),
    ("estimation-ic2d", "RMSE / dataset KF (mean)", "mean_over_anchor", "dataset KF", None, None,
     "<= 0.5 each file", lambda d: num(d, "goal_met") == 1),
    ("scaling", "replay of the longest log [s wall]", "replay_longest_wall_s", "", None, None, "", None),
    ("scaling", "sweep speed-up on every core", "sweep_all_cores_speedup", "one core", None, None, "", None),
    ("scaling", "12-state step [ns]", "state_size_12_ns", "dynamic-size Eigen", None, "dynamic_over_lucid_12",
     "", None),
]

PLOTS = [("scaling_replay.png", "lucid replay: wall time against log length"),
         ("scaling_sweep.png", "lucid sweep: wall time against grid size, on one core and on all"),
         ("scaling_state_size.png", "one Kalman step against state size, fixed-size core and dynamic Eigen")]


def main():
    run_dir, output, plots_rel = sys.argv[1], sys.argv[2], sys.argv[3]
    machine = dict(line.rstrip("\n").split("=", 1) for line in open(os.path.join(run_dir, "machine.txt")) if "=" in line)
    order = [line.strip() for line in open(os.path.join(run_dir, "order.txt")) if line.strip()]
    texts, metas, results = {}, {}, {}
    for name in order:
        texts[name] = open(os.path.join(run_dir, f"{name}.txt"), errors="replace").read()
        metas[name] = dict(re.findall(r"(\w+)=(\S*)", open(os.path.join(run_dir, f"{name}.meta")).readline()))
        results[name] = result(texts[name], name)
    out = []
    w = out.append
    w("# Performance")
    w("")
    w("Written by `scripts/bench all` from one fresh run: do not edit by hand, rerun it. Every figure")
    w("below is printed by the benchmark named next to it (`scripts/bench NAME`), and every ratio is")
    w("against a baseline measured in the same run. The goals are issue 15's.")
    w("")
    w(f"- Date: {machine.get('date', '?')}")
    w(f"- Commit: `{machine.get('commit', '?')}`")
    w(f"- Machine: {machine.get('cpu', '?')}, {machine.get('cores', '?')} cores, {machine.get('memory', '?')};"
      f" {machine.get('os', '?')}, Linux {machine.get('kernel', '?')}")
    w(f"- Command: `{machine.get('command', 'scripts/bench all')}`, {machine.get('wall', '?')} s")
    w("")
    w("## Summary")
    w("")
    w("| bench | figure | value | baseline | baseline value | ratio | goal | met |")
    w("|---|---|---|---|---|---|---|---|")
    for bench, figure, key, base_label, base_key, ratio_key, goal, met in HEADLINES:
        d = results.get(bench)
        if bench not in results:
            continue
        if d is None:
            w(f"| {bench} | {figure} | failed (exit {metas[bench].get('rc', '?')}) | | | | {goal} | no |")
            continue
        v = num(d, key)
        b = num(d, base_key) if base_key else float("nan")
        r = num(d, ratio_key) if ratio_key else (v / b if base_key and b == b and b != 0 else float("nan"))
        verdict = "" if met is None else ("yes" if met(d) else "**no**")
        w(f"| {bench} | {figure} | {fmt(v)} | {base_label} | {fmt(b)} | {fmt(r)} | {goal} | {verdict} |")
    w("")
    skipped = [line.split(" ", 1) for line in open(os.path.join(run_dir, "skipped.txt")) if line.strip()]
    if skipped:
        w("Not run in this report:")
        for name, why in skipped:
            w(f"- `{name}`: {why.strip()}")
        w("")
    pngs = [(f, cap) for f, cap in PLOTS if os.path.exists(os.path.join(os.path.dirname(output), plots_rel, f))]
    if pngs:
        w("## Scaling")
        w("")
        for f, cap in pngs:
            w(f"![{cap}]({plots_rel}/{f})")
            w("")
    for name in order:
        w(f"## `scripts/bench {name}` {metas[name].get('args', '').replace(',', ' ')}".rstrip())
        w("")
        w(f"Exit {metas[name].get('rc', '?')}, {metas[name].get('seconds', '?')} s.")
        w("")
        w("```")
        lines = texts[name].rstrip("\n").splitlines()
        if len(lines) > 80:
            lines = lines[:10] + [f"... ({len(lines) - 70} lines left out) ..."] + lines[-60:]
        out.extend(lines)
        w("```")
        w("")
    with open(output, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
