# SPDX-License-Identifier: MIT
"""Scores `lucid estimate` output against the load cell: RMSE, MAE, bias and max error of
f_i_est - f_int (or f_i) over the rows from --from-fraction on, and with a var_f_i column the
share of errors inside +-2 sigma and the NEES.

    python -m lucid_analysis.score OUT.csv --from-fraction 0.6
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .metrics import max_abs, rms


def score(path, from_fraction=0.0):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.genfromtxt(path, delimiter=",", skip_header=1)
    col = {name: i for i, name in enumerate(header)}
    truth_name = "f_int" if "f_int" in col else "f_i"
    if truth_name not in col or "f_i_est" not in col:
        raise SystemExit(f"score: {path} needs f_i_est and f_int (or f_i) columns, has {header}")
    first = int(np.floor(from_fraction * len(data)))
    est = data[first:, col["f_i_est"]]
    truth = data[first:, col[truth_name]]
    ok = np.isfinite(est) & np.isfinite(truth)
    err = est[ok] - truth[ok]
    out = {
        "rows": int(ok.sum()),
        "rmse_n": rms(err),
        "mae_n": float(np.mean(np.abs(err))),
        "bias_n": float(np.mean(err)),
        "max_abs_error_n": max_abs(err),
        "rms_truth_n": rms(truth[ok]),
    }
    # Honest uncertainty: how often the error is inside the filter's own +-2 sigma, and the
    # normalised estimation error squared (1 for a consistent filter).
    if "var_f_i" in col:
        var = data[first:, col["var_f_i"]][ok]
        good = np.isfinite(var) & (var > 0)
        if good.any():
            out["coverage_2sigma"] = float(np.mean(np.abs(err[good]) <= 2.0 * np.sqrt(var[good])))
            out["nees"] = float(np.mean(err[good] ** 2 / var[good]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("csv")
    ap.add_argument("--from-fraction", type=float, default=0.0)
    args = ap.parse_args(argv)
    print(json.dumps(score(args.csv, args.from_fraction)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
