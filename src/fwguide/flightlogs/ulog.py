"""Reading a PX4 ULog flight log (pyulog, the optional `ulog` extra): topics as arrays on one time
base, seconds since the log's start (the file header's timestamp, what Flight Review and PlotJuggler
show). Only instance 0 of a topic is read. Every problem is one line naming the file and the topic
or field (`LogError`).
"""

from __future__ import annotations

import contextlib
import io
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fwguide.files import InputFileError, check_regular_file

ULOG_MAGIC = b"ULog\x01\x12\x35"
MAX_LOG_BYTES = 2 * 1024**3
"""The largest log read (2 GiB: hours of a full PX4 log; pyulog holds it all in memory)."""


class LogError(ValueError):
    """A log fwguide cannot use: one line, naming the file and the topic or field."""


def is_ulog(path: str | Path) -> bool:
    """Whether the file starts with ULog's magic bytes (whatever its name)."""
    try:
        with open(path, "rb") as handle:
            return handle.read(len(ULOG_MAGIC)) == ULOG_MAGIC
    except OSError:
        return False


@dataclass(frozen=True)
class Topic:
    """One logged topic: its samples' times (s since the log's start, increasing) and fields."""

    name: str
    time_s: np.ndarray
    fields: dict[str, np.ndarray]

    def __len__(self) -> int:
        return int(self.time_s.size)

    def has(self, name: str) -> bool:
        return name in self.fields

    def get(self, name: str) -> np.ndarray:
        return self.fields[name]


@dataclass(frozen=True)
class FlightLog:
    """The topics of one log that fwguide reads, by name."""

    source: str
    start_us: int
    topics: dict[str, Topic]
    parameters: dict[str, float] = field(default_factory=dict)
    damaged: bool = False
    """pyulog found corruption and skipped what it could not read."""

    def has(self, name: str) -> bool:
        return name in self.topics

    def topic(self, name: str, needed_for: str, fields: tuple[str, ...] = ()) -> Topic:
        """The topic, or LogError naming it (and the first missing field) and what needs it."""
        found = self.topics.get(name)
        if found is None:
            raise LogError(f"{self.source}: no topic {name!r} in the log (needed for {needed_for})")
        for name_of_field in fields:
            if not found.has(name_of_field):
                raise LogError(f"{self.source}: topic {name!r} has no field {name_of_field!r} (needed for {needed_for})")
        return found


TOPICS = ("vehicle_global_position", "vehicle_local_position", "vehicle_attitude", "vehicle_attitude_setpoint",
          "gimbal_device_attitude_status", "position_setpoint_triplet", "home_position", "wind_estimate", "wind",
          "airspeed_validated")
"""The topics fwguide reads (the others are not loaded)."""


def read_log(path: str | Path) -> FlightLog:
    """Read the topics fwguide uses from a ULog file (instance 0 of each). Samples with a zero
    timestamp (never published) are dropped; the rest are sorted in time."""
    path = Path(path)
    try:
        check_regular_file(path, MAX_LOG_BYTES, "flight log")
    except InputFileError as exc:
        raise LogError(str(exc)) from None
    if not is_ulog(path):
        raise LogError(f"{path}: not a ULog file (it does not start with ULog's magic bytes)")
    try:
        from pyulog import ULog
    except ImportError:
        raise LogError("reading a PX4 log needs pyulog: pip install 'fwguide[ulog]'") from None
    try:
        # pyulog reports damage on stdout and numpy warns on odd values: the one line below says it
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            ulog = ULog(str(path), list(TOPICS))
            start, topics, parameters = _contents(ulog)
    except Exception as exc:  # pyulog raises bare exceptions of many kinds on a damaged file
        raise LogError(f"{path}: not a readable ULog file ({type(exc).__name__}: {exc})") from None
    return FlightLog(str(path), start, topics, parameters, bool(getattr(ulog, "file_corruption", False)))


def _contents(ulog: object) -> tuple[int, dict[str, Topic], dict[str, float]]:
    start = int(getattr(ulog, "start_timestamp"))
    if not 0 <= start < 2**63:
        raise ValueError(f"header timestamp {start} µs is out of range")
    topics: dict[str, Topic] = {}
    for data in getattr(ulog, "data_list"):
        if data.multi_id != 0 or data.name in topics or "timestamp" not in data.data:
            continue
        stamps = np.asarray(data.data["timestamp"], dtype=np.uint64)
        keep = (stamps != 0) & (stamps < np.uint64(2**63))
        # uint64 differences wrap for samples stamped before the header's start: signed here
        offset_us = stamps[keep].astype(np.int64) - np.int64(start)
        order = np.argsort(offset_us, kind="stable")
        time_s = offset_us[order] / 1e6
        if time_s.size == 0:
            continue
        fields = {name: np.asarray(values)[keep][order] for name, values in data.data.items() if name != "timestamp"}
        topics[data.name] = Topic(data.name, time_s, fields)
    parameters: dict[str, float] = {}
    for name, value in getattr(ulog, "initial_parameters").items():
        try:
            parameters[name] = float(value)
        except (TypeError, ValueError):  # a damaged parameter is not one fwguide needs
            continue
    return start, topics, parameters
