# SPDX-License-Identifier: MIT
"""Reads lucid LCM logs with the generated Python types."""
from __future__ import annotations

import os
import struct
import sys
from dataclasses import dataclass, field

import numpy as np


def _import_types():
    try:
        import lucid  # noqa: F401  (generated into build/python by CMake)
    except ImportError:
        here = os.path.dirname(os.path.abspath(__file__))
        build_python = os.path.join(here, "..", "..", "..", "build", "python")
        sys.path.insert(0, os.path.abspath(os.environ.get("LUCID_PYTHON_TYPES", build_python)))
    import lucid  # noqa: F811

    return lucid


_lucid = _import_types()

#: Default channel name -> generated type.
CHANNEL_TYPES = {
    "SENSOR": _lucid.sensor_sample_t,
    "ESTIMATE": _lucid.estimate_t,
    "COMMAND": _lucid.actuator_cmd_t,
    "SIM_TRUTH": _lucid.sim_truth_t,
    "CONTROLLER_STATUS": _lucid.controller_status_t,
    "CONTROLLER_REQUEST": _lucid.controller_request_t,
    "RUN_INFO": _lucid.run_info_t,
}

#: Fingerprint -> generated type, for channels with other names (REPLAY_ESTIMATE, ...).
TYPES_BY_FINGERPRINT = {t._get_packed_fingerprint(): t for t in CHANNEL_TYPES.values()}


@dataclass
class LoadedLog:
    """Per channel (without prefix): a structured numpy array with one row per message
    (rows with a ``seq`` field are sorted by seq, duplicates dropped)."""

    channels: dict = field(default_factory=dict)
    events: int = 0
    duplicates: dict = field(default_factory=dict)
    unknown_channels: dict = field(default_factory=dict)
    decode_errors: dict = field(default_factory=dict)
    #: The log's run record (lucid.run_info_t: config_toml, git_revision, ...), or None.
    run_info: object = None

    def __getitem__(self, name):
        return self.channels[name]

    def __contains__(self, name):
        return name in self.channels

    def missing_seqs(self, name):
        """Seqs absent between the first and last seq of the channel."""
        seq = self.channels[name]["seq"]
        if len(seq) == 0:
            return 0
        return int(seq[-1] - seq[0] + 1 - len(seq))


def _scalar_fields(msg):
    out = {}
    for slot in msg.__slots__:
        value = getattr(msg, slot)
        if isinstance(value, (int, float)):
            out[slot] = value
    return out


def load_log(path, prefix=""):
    """Loads a log written by lcm-logger, lucid record or lucid replay. Channels are found by
    name (SENSOR, ESTIMATE, ...) or by fingerprint (REPLAY_ESTIMATE is an estimate_t); each
    row also gets ``log_utime_us``, the logger's timestamp. Array fields (e.g.
    estimate_t.state) are kept as 2-D columns; the run record is ``.run_info``."""
    import lcm

    rows = {}
    types_seen = {}
    result = LoadedLog()
    log = lcm.EventLog(path, "r")
    for event in log:
        result.events += 1
        channel = event.channel
        if channel == "LCM_SELF_TEST":  # written by LCM itself at start-up
            continue
        if prefix and not channel.startswith(prefix):
            result.unknown_channels[channel] = result.unknown_channels.get(channel, 0) + 1
            continue
        name = channel[len(prefix):]
        msg_type = CHANNEL_TYPES.get(name) or TYPES_BY_FINGERPRINT.get(bytes(event.data[:8]))
        if msg_type is None:
            result.unknown_channels[channel] = result.unknown_channels.get(channel, 0) + 1
            continue
        if types_seen.setdefault(name, msg_type) is not msg_type:
            # A channel found by fingerprint holds one type: another type's message there is
            # someone else's (a forger's, a misconfigured publisher's), counted, not mixed in.
            result.decode_errors[channel] = result.decode_errors.get(channel, 0) + 1
            continue
        try:
            msg = msg_type.decode(event.data)
        except (ValueError, struct.error):  # another type's fingerprint, or truncated (struct: too short)
            result.decode_errors[channel] = result.decode_errors.get(channel, 0) + 1
            continue
        if msg_type is _lucid.run_info_t:
            if result.run_info is None:
                result.run_info = msg
            continue
        row = _scalar_fields(msg)
        row["log_utime_us"] = event.timestamp  # the logger's clock
        for slot in msg.__slots__:
            value = getattr(msg, slot)
            if isinstance(value, (list, tuple)):
                row[slot] = np.asarray(value, dtype=float)
        rows.setdefault(name, []).append(row)
    log.close()

    for name, items in rows.items():
        keys = list(items[0].keys())
        columns = {k: np.asarray([r[k] for r in items]) for k in keys}
        if "seq" in columns:
            order = np.argsort(columns["seq"], kind="stable")
            seq_sorted = columns["seq"][order]
            keep = np.ones(len(order), dtype=bool)
            keep[1:] = seq_sorted[1:] != seq_sorted[:-1]
            result.duplicates[name] = int((~keep).sum())
            order = order[keep]
            columns = {k: v[order] for k, v in columns.items()}
        dtype = [(k, v.dtype, v.shape[1:]) for k, v in columns.items()]
        array = np.empty(len(next(iter(columns.values()))), dtype=dtype)
        for k, v in columns.items():
            array[k] = v
        result.channels[name] = array
    return result
