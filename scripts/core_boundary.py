#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The core/host boundary (docs/design.md, "packages"): every header in a core include folder
must be MCU-portable. It may include only
  - Eigen (<Eigen/...>),
  - the freestanding-friendly C library headers in their C++ form (C_HEADERS: no I/O, no
    clocks, no signals),
  - a few header-only C++ headers that need no heap, no exceptions and no OS (ALLOWED_STD),
  - other core headers ("lucid/..." found in a core include folder).
Anything else (the generated LCM types, <vector>, <string>, spdlog, the host runtime in
common/) belongs in a host folder: <package>/host/include or <package>/node/include.

Usage: core_boundary.py SOURCE_DIR            check the tree, exit 1 on a violation
       core_boundary.py --self-test           the checker fails on a bad fixture
"""
import os
import re
import sys
import tempfile

CORE_FOLDERS = ["core/include", "estimator/include", "controller/include", "plant_sim/include", "hw_bridge/include"]
# Header-only, allocation-free and exception-free in the parts the cores use (std::min/max/
# clamp, std::array, numeric_limits, type traits); the firmware build proves it by linking
# with -fno-exceptions and the allocator wrapped away.
# <optional>: an in-place value and a flag (the board builds its filter in place on a CONFIG).
# <atomic>: the firmware's interrupt rings (byte_ring.hpp) need lock-free 32-bit loads and
# stores with ordering; byte_ring.hpp static_asserts is_always_lock_free, which holds on the
# Cortex-M4 (LDREX/STREX, DMB) and needs no library.
ALLOWED_STD = {"algorithm", "array", "atomic", "limits", "optional", "type_traits", "utility"}
C_HEADERS = {"cassert", "cfloat", "cinttypes", "climits", "cmath", "cstddef", "cstdint", "cstring"}
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def core_headers(root):
    found = {}
    for folder in CORE_FOLDERS:
        base = os.path.join(root, folder)
        for dirpath, _, names in os.walk(base):
            for n in names:
                if n.endswith((".hpp", ".h")):
                    path = os.path.join(dirpath, n)
                    found[os.path.relpath(path, base)] = os.path.relpath(path, root)
    return found


def violations(root):
    headers = core_headers(root)
    out = []
    for rel, path in sorted(headers.items(), key=lambda kv: kv[1]):
        with open(os.path.join(root, path), encoding="utf-8") as f:
            for number, line in enumerate(f, 1):
                m = INCLUDE.match(line)
                if not m:
                    continue
                name = m.group(2)
                if name.startswith("Eigen/"):
                    continue
                if m.group(1) == "<" and (name in C_HEADERS or name in ALLOWED_STD):
                    continue
                if name in headers:
                    continue
                why = ("a host header (not in " + ", ".join(CORE_FOLDERS) + ")") if name.startswith(
                    "lucid/") else "not portable to the MCU"
                allowed = ", ".join(f"<{h}>" for h in sorted(C_HEADERS | ALLOWED_STD))
                out.append(f"{path}:{number}: includes <{name}>: {why}; allowed: Eigen, {allowed} and core headers")
    return out, len(headers)


def self_test():
    with tempfile.TemporaryDirectory() as d:
        os.makedirs(os.path.join(d, "core/include/lucid/core"))
        os.makedirs(os.path.join(d, "estimator/include/lucid/estimator"))
        with open(os.path.join(d, "core/include/lucid/core/ok.hpp"), "w") as f:
            f.write('#include <cstdint>\n#include <Eigen/Core>\n#include <algorithm>\n')
        with open(os.path.join(d, "estimator/include/lucid/estimator/bad.hpp"), "w") as f:
            f.write('#include "lucid/core/ok.hpp"\n#include <vector>\n#include <lucid/estimate_t.hpp>\n'
                    '#include "lucid/config/config.hpp"\n#include <chrono>\n#include <cstdio>\n')
        found, n = violations(d)
        assert n == 2, n
        assert len(found) == 5, found
        assert all("bad.hpp" in v for v in found), found
    print("core_boundary: self-test ok (a bad fixture fails with 5 violations)")


def main():
    if sys.argv[1:] == ["--self-test"]:
        self_test()
        return 0
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    found, n = violations(sys.argv[1])
    for v in found:
        print(v, file=sys.stderr)
    if found:
        print(f"core_boundary: {len(found)} includes cross the core boundary", file=sys.stderr)
        return 1
    print(f"core_boundary: ok ({n} core headers include only portable headers)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
