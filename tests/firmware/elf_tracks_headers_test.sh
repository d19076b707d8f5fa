#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The firmware ELF is rebuilt when any core header it includes changes (the hand-listed
# dependencies this replaced missed discretize.hpp and sensor_bits.hpp, so the bit-exact check
# could run a stale ELF). On a copy of the sources (the real tree is never touched): build the
# firmware project with the toolchain file, then touch each core header the ELF's objects
# depend on, one at a time, and ask ninja (dry run) whether the ELF would be relinked. A header
# the firmware does not include must not rebuild it (the check can fail).
# Usage: elf_tracks_headers_test.sh SOURCE_DIR FW_GEN_DIR EIGEN_INCLUDE
set -euo pipefail
src=$1 gen=$2 eigen=$3
work=$(mktemp -d "${TMPDIR:-/tmp}/lucid-fw-deps.XXXXXX")
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/src"
cp -r "$src/core" "$src/estimator" "$src/controller" "$src/plant_sim" "$src/hw_bridge" "$src/firmware" "$src/cmake" "$work/src/"
touch -d '@1000000000' "$work/old"  # restores a touched header to "older than the build"
find "$work/src" -type f -exec touch -r "$work/old" {} +
later="@$(($(date +%s) + 3600))"
cmake -S "$work/src/firmware/target" -B "$work/build" -G Ninja \
  "-DCMAKE_TOOLCHAIN_FILE=$work/src/cmake/arm-none-eabi.cmake" "-DLUCID_SOURCE_DIR=$work/src" \
  "-DLUCID_FW_GEN=$gen" "-DLUCID_EIGEN_INCLUDE=$eigen" >"$work/configure.log" 2>&1 ||
  { cat "$work/configure.log"; exit 1; }
# The check ELF only: the PIL and bench images are built by the same project with the same
# depfiles, and building them here too would double this test's load on a 2-core CI machine
# while every other test runs beside it.
elfs=(lucid_fw_check.elf)
ninja -C "$work/build" "${elfs[@]}" >"$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
if ninja -C "$work/build" -n "${elfs[@]}" | grep -q 'Linking'; then echo "FAIL: a fresh build is not up to date"; exit 1; fi

# The core headers the ELF's objects were compiled from (ninja's record of the depfiles).
mapfile -t headers < <(ninja -C "$work/build" -t deps | grep -o "$work/src/[a-z_]*/include/[^ ]*\.hpp" | sort -u)
[ "${#headers[@]}" -ge 6 ] || { echo "FAIL: only ${#headers[@]} core headers in the ELF's dependencies"; exit 1; }
for must in core/include/lucid/core/sensor_bits.hpp estimator/include/lucid/estimator/discretize.hpp \
            estimator/include/lucid/estimator/kalman_filter.hpp controller/include/lucid/controller/supervisor.hpp; do
  printf '%s\n' "${headers[@]}" | grep -qx "$work/src/$must" || { echo "FAIL: $must is not a dependency of the ELF"; exit 1; }
done
fail=0
for h in "${headers[@]}"; do
  touch -d "$later" "$h"
  # Every header is some ELF's (the check's, the PIL image's, the bench image's): it must relink
  # each ELF whose objects ninja recorded it for.
  users=$(ninja -C "$work/build" -t deps | awk -v h="$h" '/: #deps/ { obj = $1 } $1 == h { print obj }' |
          sed -n 's|.*CMakeFiles/\(lucid_fw_[a-z]*\.elf\)\.dir/.*|\1|p' | sort -u)
  relinked=$(ninja -C "$work/build" -n "${elfs[@]}" | sed -n 's/.*Linking CXX executable \(lucid_fw_[a-z]*\.elf\).*/\1/p' | sort -u)
  if [ -n "$users" ] && [ "$users" = "$relinked" ]; then
    echo "rebuilds: ${h#"$work/src/"} ($(echo $users))"
  else
    echo "FAIL: touching ${h#"$work/src/"} relinks '$(echo $relinked)', its users are '$(echo $users)'"; fail=1
  fi
  touch -r "$work/old" "$h"  # up to date again before the next header
done
# The control: a core header the firmware does not include.
touch -d "$later" "$work/src/plant_sim/include/lucid/plant_sim/two_mass_plant.hpp"
if ninja -C "$work/build" -n "${elfs[@]}" | grep -q 'Linking'; then echo "FAIL: an unrelated header rebuilds the ELF"; fail=1; fi
[ $fail = 0 ] && echo "ok: each of ${#headers[@]} core headers rebuilds the ELF; an unrelated one does not"
exit $fail
