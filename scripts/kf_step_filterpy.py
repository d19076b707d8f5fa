#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The bench filter in FilterPy, for scripts/bench kf-step.

Reads what `lucid-bench-kf-step export FILE` wrote (the discrete bench model, the samples'
rows, inputs and masks after the warm-up, the start state and covariance, lucid's f_i) and runs
the same filter with filterpy.kalman.KalmanFilter: predict with the actuator force, then update
with the rows the sample provides (their H and R; z - D u for the feed-through). The per-step
rows, H and R are prepared before the clock starts, so only FilterPy's predict and update are
timed. Prints key=value: ns per step and the largest difference from lucid's f_i (the same
filter: it must be ~0).
Usage: kf_step_filterpy.py FILE [STEPS]
"""
import json
import sys
import time

import numpy as np
from filterpy.kalman import KalmanFilter


def main() -> int:
    if len(sys.argv) not in (2, 3):
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    with open(sys.argv[1]) as f:
        j = json.load(f)
    steps = int(sys.argv[2]) if len(sys.argv) == 3 else len(j["u"])
    if steps < 1:
        print(f"kf_step_filterpy: STEPS must be >= 1, got {steps}", file=sys.stderr)
        return 2
    steps = min(steps, len(j["u"]))
    a, b, c, d = (np.array(j[k], dtype=float) for k in ("a", "b", "c", "d"))
    q, r = np.array(j["q"], dtype=float), np.array(j["r"], dtype=float)
    fi = np.array(j["fi_row"], dtype=float)[0]
    nx = a.shape[0]
    kf = KalmanFilter(dim_x=nx, dim_z=c.shape[0], dim_u=b.shape[1])
    kf.F, kf.B, kf.Q = a, b, q
    kf.x = np.array(j["x0"], dtype=float).reshape(nx, 1)
    kf.P = np.array(j["p0"], dtype=float)
    prepared = []
    for k in range(steps):
        u = np.array([[j["u"][k]]])
        rows = [i for i in range(c.shape[0]) if (j["mask"][k] >> i) & 1]
        if rows:
            z = (np.array(j["z"][k])[rows] - (d[rows] @ u).ravel()).reshape(-1, 1)
            prepared.append((u, len(rows), z, c[rows], r[np.ix_(rows, rows)]))
        else:
            prepared.append((u, 0, None, None, None))
    estimate = np.empty(steps)
    start = time.perf_counter()
    for k, (u, m, z, h, rr) in enumerate(prepared):
        kf.predict(u=u)
        if m:
            kf.dim_z = m  # FilterPy checks z against dim_z; the rows differ from sample to sample
            kf.update(z, R=rr, H=h)
        estimate[k] = fi @ kf.x[:, 0]
    elapsed = time.perf_counter() - start
    difference = float(np.max(np.abs(estimate - np.array(j["lucid_f_i"][:steps]))))
    print(f"filterpy_ns_per_step={elapsed / steps * 1e9:.1f} filterpy_max_difference_n={difference:.3g} "
          f"filterpy_steps={steps}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
