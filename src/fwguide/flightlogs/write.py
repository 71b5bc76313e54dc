"""Writing a ULog file with pyulog (its `ULog.write_ulog`): topics given as field arrays, with PX4's
message formats for the fields fwguide reads (uORB names and types; nested `position_setpoint`
flattened as `current.lat`, ...). A log fwguide writes is read back by any ULog tool (pyulog,
Flight Review, PlotJuggler).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from fwguide.atomic import write_atomic

POSITION_SETPOINT = (("double", "lat"), ("double", "lon"), ("float", "alt"), ("float", "loiter_radius"),
                     ("float", "acceptance_radius"), ("float", "cruising_speed"), ("bool", "valid"), ("uint8_t", "type"),
                     ("bool", "loiter_direction_counter_clockwise"))
FORMATS: dict[str, tuple[tuple[str, str], ...]] = {
    "vehicle_global_position": (("double", "lat"), ("double", "lon"), ("float", "alt"), ("float", "alt_ellipsoid"),
                                ("float", "eph"), ("float", "epv")),
    "vehicle_local_position": (("float", "x"), ("float", "y"), ("float", "z"), ("float", "vx"), ("float", "vy"),
                               ("float", "vz"), ("float", "heading"), ("double", "ref_lat"), ("double", "ref_lon"),
                               ("float", "ref_alt"), ("bool", "xy_valid"), ("bool", "v_xy_valid"), ("bool", "xy_global"),
                               ("bool", "z_global")),
    "vehicle_attitude": (("float[4]", "q"),),
    "vehicle_attitude_setpoint": (("float", "roll_body"), ("float", "pitch_body"), ("float", "yaw_body"),
                                  ("float[4]", "q_d")),
    "gimbal_device_attitude_status": (("uint16_t", "device_flags"), ("float[4]", "q"), ("uint32_t", "failure_flags")),
    "position_setpoint_triplet": (("position_setpoint", "previous"), ("position_setpoint", "current"),
                                  ("position_setpoint", "next")),
    "home_position": (("double", "lat"), ("double", "lon"), ("float", "alt"), ("bool", "valid_hpos")),
    "wind_estimate": (("float", "windspeed_north"), ("float", "windspeed_east")),
    "airspeed_validated": (("float", "true_airspeed_m_s"),),
}
"""The fields of each topic fwguide writes (a subset of PX4's; every topic starts with uint64_t timestamp)."""


def _format_text(name: str, fields: tuple[tuple[str, str], ...]) -> bytes:
    return (name + ":uint64_t timestamp;" + "".join(f"{kind} {field};" for kind, field in fields)).encode()


def write_ulog(target: str | Path, start_us: int, topics: Mapping[str, tuple[np.ndarray, Mapping[str, np.ndarray]]],
               info: Mapping[str, str] | None = None,
               formats: Mapping[str, tuple[tuple[str, str], ...]] | None = None) -> Path:
    """Write `topics` {name: (time_s since the start (N,), {flattened field: (N,) values})} as a
    ULog file (atomically); missing fields are 0. `info`: string info messages (sys_name, ...);
    `formats`: other fields for some topics than FORMATS' (an older PX4's, say)."""
    formats = {**FORMATS, **(formats or {})}
    from pyulog import ULog

    ulog = ULog(None)
    ulog._file_version = 1
    ulog._start_timestamp = int(start_us)
    for key, value in {"sys_name": "fwguide", **(info or {})}.items():
        ulog._msg_info_dict[key] = value
        ulog._msg_info_dict_types[key] = f"char[{len(value.encode())}]"
    ulog._message_formats["position_setpoint"] = ULog.MessageFormat(
        _format_text("position_setpoint", POSITION_SETPOINT), None)
    for msg_id, (name, (time_s, fields)) in enumerate(topics.items()):
        if name not in formats:
            raise ValueError(f"topic {name!r}: fwguide writes only {', '.join(formats)}")
        ulog._message_formats[name] = ULog.MessageFormat(_format_text(name, formats[name]), None)
        subscription = ULog._MessageAddLogged(struct.pack("<BH", 0, msg_id) + name.encode(), None, ulog._message_formats)
        time_s = np.asarray(time_s, dtype=float)
        if time_s.ndim != 1 or not np.all(np.isfinite(time_s)) or (time_s.size and time_s.min() < 0):
            raise ValueError(f"topic {name!r}: times must be finite and ≥ 0 s")
        rows = np.zeros(time_s.size, dtype=subscription.dtype)
        rows["timestamp"] = int(start_us) + np.rint(time_s * 1e6).astype(np.uint64)
        for field, values in fields.items():
            if field not in rows.dtype.names:
                raise ValueError(f"topic {name!r} has no field {field!r}; it has {', '.join(rows.dtype.names)}")
            rows[field] = values
        subscription.buffer = bytearray(rows.tobytes())
        ulog._data_list.append(ULog.Data(subscription))

    def write(tmp: Path) -> None:
        ulog.write_ulog(str(tmp))

    return write_atomic(target, write)
