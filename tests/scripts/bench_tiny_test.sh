#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every benchmark at a tiny size, so that none rots (issue 15): `scripts/bench NAME ARGS...` on
# the current build (LUCID_BENCH_NO_BUILD: no rebuild under the running tests) must exit 0 and
# end with `RESULT NAME key=value ...`: at least two pairs, every key a lower-case name, every
# value a finite number. The figures of a tiny run mean nothing, so no goal is checked here:
# `scripts/bench all` runs them full size.
# Usage: bench_tiny_test.sh SOURCE_DIR BUILD_DIR NAME [--nan-allowed REGEX] [--sim-recordings N S] [ARGS...]
#   ARGS                  the bench's own; @WORK@ in them is this test's scratch directory
#   --nan-allowed REGEX   keys (the whole key matches REGEX) that may be nan: figures that do not
#                         exist for the tiny input (a ratio to a dataset's anchor, for recordings
#                         that have none)
#   --sim-recordings N S  make N recordings of S s with `lucid simulate` in a scratch directory
#                         and pass it first (estimation-ic2d: the shared recordings are not CI's)
set -uo pipefail
src=$1 build=$2 name=$3
shift 3
work=$(mktemp -d "${TMPDIR:-/tmp}/lucid-bench-tiny.XXXXXX")
trap 'rm -rf "$work"' EXIT
args=()
nan_allowed='$^'
if [ "${1:-}" = --nan-allowed ]; then nan_allowed=$2; shift 2; fi
if [ "${1:-}" = --sim-recordings ]; then
  n=$2 seconds=$3
  shift 3
  mkdir -p "$work/recordings"
  for i in $(seq "$n"); do
    "$build/tools/lucid" simulate --controller.mode ff --actuator.bandwidth_hz 5 --plant_sim.seed "$i" \
      --plant_sim.duration_s "$seconds" -o "$work/recordings/session$i.csv" > /dev/null ||
      { echo "FAIL: lucid simulate could not make recording $i"; exit 1; }
  done
  args+=("$work/recordings")
fi
for a in "$@"; do args+=("${a//@WORK@/$work}"); done  # @WORK@: this test's scratch directory
start=$SECONDS
LUCID_BENCH_NO_BUILD=1 LUCID_BUILD_DIR=$build TMPDIR=$work "$src/scripts/bench" "$name" "${args[@]}" > "$work/out.txt" 2>&1
rc=$?
tail -n 30 "$work/out.txt"
echo "scripts/bench $name: exit $rc after $((SECONDS - start)) s"
[ "$rc" = 0 ] || { echo "FAIL: scripts/bench $name exited $rc"; exit 1; }
python3 - "$name" "$(tail -n 1 "$work/out.txt")" "$nan_allowed" <<'PY'
import math, re, sys
name, line, nan_allowed = sys.argv[1], sys.argv[2], sys.argv[3]
words = line.split()
if words[:2] != ["RESULT", name]:
    sys.exit(f"FAIL: the last line is not 'RESULT {name} ...': {line!r}")
pairs = words[2:]
if len(pairs) < 2:
    sys.exit(f"FAIL: RESULT {name} holds {len(pairs)} key=value pairs (at least 2 expected)")
for p in pairs:
    key, eq, value = p.partition("=")
    if not eq or not re.fullmatch(r"[a-z][a-z0-9_]*", key):
        sys.exit(f"FAIL: '{p}' is not key=value with a lower-case key")
    if re.fullmatch(r"[0-9]+/[0-9]+", value):  # a count of a total, e.g. pairs_coverage_met=3/12
        continue
    try:
        v = float(value)
    except ValueError:
        sys.exit(f"FAIL: {key}={value} is not a number")
    if math.isnan(v) and re.fullmatch(nan_allowed, key):
        continue
    if not math.isfinite(v):
        sys.exit(f"FAIL: {key}={value} is not finite")
print(f"RESULT {name}: {len(pairs)} figures, all finite numbers")
PY
