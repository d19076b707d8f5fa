#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# scripts/performance_report.py (the writer of docs/PERFORMANCE.md behind `scripts/bench all`)
# on a made-up run: a bench that met its goal, one that did not, one that failed, one skipped.
# Its table must carry each figure, baseline, ratio and verdict as the RESULT lines give them.
# Usage: performance_report_test.sh SOURCE_DIR PYTHON
set -uo pipefail
src=$1 py=$2
work=$(mktemp -d "${TMPDIR:-/tmp}/lucid-perf-report.XXXXXX")
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
printf 'kf-step\nsim-speed\nreplay\n' > order.txt
echo "rebuild not asked for (--with-rebuild)" > skipped.txt
printf 'date=2026-12-16 19:00 UTC\ncommit=abc1234\ncpu=Test CPU\ncores=2\nmemory=4.0 GiB RAM\nos=Debian 12\nkernel=6.1\ncommand=scripts/bench all\nwall=42\n' > machine.txt
{ echo "a table"; echo "RESULT kf-step bench_random_walk_double_ns=1000.0 dynamic_eigen_bench_double_ns=25000.0 filterpy_ns=90000.0 dynamic_over_lucid=25.00 filterpy_over_lucid=90.0 bench_random_walk_schedule_double_ns=400.0 dynamic_over_schedule=62.50 lucid_allocations_per_step=0.00 dynamic_allocations_per_step=22.00 goal_met=0"; } > kf-step.txt
echo "rc=0 seconds=30 args=" > kf-step.meta
echo "RESULT sim-speed ticks=50000 ns_per_tick=2028.2 real_time_factor=98.6 parts_sum_ns=1894.1 loop_over_parts=1.071 goal_met=0" > sim-speed.txt
echo "rc=0 seconds=5 args=--duration,10" > sim-speed.meta
echo "bench: replay: the recording failed" > replay.txt
echo "rc=2 seconds=1 args=" > replay.meta
mkdir -p docs
"$py" "$src/scripts/performance_report.py" "$work" "$work/docs/PERFORMANCE.md" perf || { echo "FAIL: the report writer failed"; exit 1; }
report=$work/docs/PERFORMANCE.md
fail=0
expect() {  # a fixed string the report must hold, and what it means
  grep -qF -- "$1" "$report" || { echo "FAIL: the report lacks $2: '$1'"; fail=1; }
}
expect "| kf-step | bench filter step, double [ns] | 1,000 | dynamic-size Eigen [ns] | 25,000 | 25 | >= 20x | yes |" "the met dynamic-Eigen goal"
expect "| kf-step | bench filter step, double [ns] | 1,000 | FilterPy [ns] | 90,000 | 90 | >= 100x | **no** |" "the unmet FilterPy goal"
expect "| kf-step | heap allocations per step | 0 | dynamic-size Eigen | 22 | 0 | 0 | yes |" "the allocation count and its ratio"
expect "| sim-speed | real-time factor | 98.6 |" "the real-time factor"
expect "| replay | samples/s estimating (median) | failed (exit 2) |" "the failed bench"
expect "- \`rebuild\`: not asked for (--with-rebuild)" "the skipped bench and why"
expect "- Commit: \`abc1234\`" "the commit"
expect "## \`scripts/bench sim-speed\` --duration 10" "the section with the bench's arguments"
expect "bench: replay: the recording failed" "the failed bench's own output"
[ "$fail" = 0 ] && echo "performance report: every expected row is there"
exit "$fail"
