#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Architecture check (issue 17): process mains only parse, construct and run (<= 60 lines);
# `lucid` subcommand files only parse, call and print (<= 150 lines). Domain code belongs in
# the libraries, where it is tested directly. Usage: scripts/thin_mains.sh [SOURCE_DIR]
set -euo pipefail
root=${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}
rc=0
check() {  # LIMIT FILE...
  local limit=$1 f n
  shift
  for f in "$@"; do
    n=$(wc -l < "$f")
    if [ "$n" -gt "$limit" ]; then
      echo "thin_mains: ${f#"$root"/} has $n lines (allowed: at most $limit; move the logic into a library)"
      rc=1
    fi
  done
}
check 60 "$root"/estimator/src/estimator_main.cpp "$root"/controller/src/controller_main.cpp \
  "$root"/controller/src/node_main.cpp \
  "$root"/plant_sim/src/plant_sim_main.cpp "$root"/hw_bridge/src/hw_bridge_main.cpp \
  "$root"/hw_bridge/emu/src/board_emu_main.cpp
check 150 "$root"/tools/cli/*.cpp
[ $rc -eq 0 ] && echo "thin_mains: ok"
exit $rc
