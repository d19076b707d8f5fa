# SPDX-License-Identifier: MIT
"""lucid_analysis: load lucid LCM logs into numpy arrays (one record array per channel).

Needs the generated Python types (build/python, package ``lucid``) on sys.path, and the
``lcm`` and ``numpy`` packages from the venv that scripts/setup creates.

    from lucid_analysis import load_log
    log = load_log("runs/demo/controlled.lcmlog")
    sensor = log["SENSOR"]            # numpy structured array, one row per seq
    print(sensor["seq"][:5], sensor["x_r"][:5])
"""
from .logs import CHANNEL_TYPES, LoadedLog, load_log  # noqa: F401
