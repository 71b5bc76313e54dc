"""Mission files from the ground stations: QGroundControl `.plan` (JSON) and the `QGC WPL 110`
plain-text format (QGroundControl, Mission Planner, MAVProxy).

Both become a `MissionFile`: the planned home (latitude, longitude, altitude) and the mission
items in order, each its MAVLink command, frame, seven parameters and sequence number.
- `.plan`: `fileType` "Plan", `version` 1, `mission.version` 2; `mission.plannedHomePosition`
  is home; `mission.items` are SimpleItems (their `doJumpId` is the sequence number DO_JUMP
  targets) and ComplexItems, whose transect items (survey, corridor scan) are read through the
  simple items QGroundControl stores with them (`TransectStyleComplexItem.Items`); a complex item
  without them (a fixed-wing landing pattern, a structure scan) is skipped with the others.
- WPL: the first line `QGC WPL 110`, then one item per line, 12 fields separated by tabs (or
  spaces): index, current, frame, command, param1–4, latitude, longitude, altitude,
  autocontinue. Item 0 is home, as Mission Planner and ArduPilot write it.
Anything malformed is a `MissionFileError`: one line naming the file and the item (or line).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fwguide.files import InputFileError, read_text_capped

MAX_MISSION_BYTES = 32 << 20
MAX_ITEMS = 100_000
PLAN_VERSION = 1
PLAN_MISSION_VERSION = 2
WPL_HEADER = "QGC WPL 110"

COMMAND_NAMES = {16: "NAV_WAYPOINT", 17: "NAV_LOITER_UNLIM", 18: "NAV_LOITER_TURNS", 19: "NAV_LOITER_TIME",
                 20: "NAV_RETURN_TO_LAUNCH", 21: "NAV_LAND", 22: "NAV_TAKEOFF", 177: "DO_JUMP",
                 178: "DO_CHANGE_SPEED", 206: "DO_SET_CAM_TRIGG_DIST", 530: "SET_CAMERA_MODE",
                 2000: "IMAGE_START_CAPTURE", 2500: "VIDEO_START_CAPTURE", 84: "NAV_VTOL_TAKEOFF",
                 85: "NAV_VTOL_LAND", 183: "DO_SET_SERVO", 201: "DO_SET_ROI", 203: "DO_DIGICAM_CONTROL",
                 205: "DO_MOUNT_CONTROL", 112: "CONDITION_DELAY"}


class MissionFileError(ValueError):
    """A mission file that cannot be read; the message is one line naming the file and item."""


@dataclass(frozen=True)
class MissionItem:
    sequence: int
    command: int
    frame: int
    params: tuple[float | None, ...]
    """param1 … param7 (5, 6, 7: latitude, longitude, altitude); None where the file has null."""

    @property
    def name(self) -> str:
        return COMMAND_NAMES.get(self.command, f"MAV_CMD {self.command}")

    @property
    def label(self) -> str:
        return f"item {self.sequence} ({self.name})"

    def param(self, number: int) -> float | None:
        """param1 … param7 by their MAVLink number."""
        return self.params[number - 1]


@dataclass(frozen=True)
class MissionFile:
    source: str
    home: tuple[float, float, float] | None
    """(latitude_deg, longitude_deg, altitude_m) of the planned home, None if the file has none."""
    items: tuple[MissionItem, ...]
    kind: str  # "plan" or "wpl"
    skipped: tuple[str, ...] = ()
    """Complex items without simple items to read ("3 (ComplexItem 'fwLandingPattern')")."""


def read_mission(path: str | Path) -> MissionFile:
    """The mission in a `.plan` or WPL file (told apart by content, not by name)."""
    try:
        text = read_text_capped(path, "mission", MAX_MISSION_BYTES)
    except InputFileError as exc:
        raise MissionFileError(str(exc)) from None
    return parse_mission(text, str(path))


def parse_mission(text: str, source: str = "mission") -> MissionFile:
    stripped = text.lstrip("\ufeff").lstrip()
    if stripped.startswith("{"):
        return _parse_plan(stripped, source)
    if stripped.startswith("QGC WPL"):
        return _parse_wpl(stripped, source)
    raise MissionFileError(f"{source}: neither a QGroundControl .plan (JSON) nor a '{WPL_HEADER}' file")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _number(value: Any, where: str) -> float | None:
    """A JSON parameter: a finite number, or None for null (QGroundControl writes NaN as null)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionFileError(f"{where}: {_short(value)} is not a number")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise MissionFileError(f"{where}: {_short(value)} is not a finite number")
    return number


def _integer(value: Any, where: str, low: int, high: int) -> int:
    """A whole number in [low, high] (MAVLink's command is 16 bits, frame 8, a sequence 16)."""
    number = _number(value, where)
    if number is None or not number.is_integer() or not low <= number <= high:
        raise MissionFileError(f"{where}: {_short(value)}; allowed: a whole number in [{low}, {high}]")
    return int(number)


def _plan_item(raw: Any, sequence: int, source: str) -> MissionItem:
    where = f"{source}: item {sequence}"
    if not isinstance(raw, dict):
        raise MissionFileError(f"{where}: not a JSON object")
    if "command" not in raw:
        raise MissionFileError(f"{where}: has no 'command'")
    command = _integer(raw["command"], f"{where} command", 0, 65535)
    params = raw.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise MissionFileError(f"{where}: 'params' must be a list of 7 numbers (or nulls)")
    jump_id = raw.get("doJumpId", sequence)
    number = _integer(jump_id, f"{where} doJumpId", 0, 65535) if jump_id is not None else sequence
    frame = _integer(raw.get("frame", 3), f"{where} frame", 0, 255)
    return MissionItem(number, command, frame, tuple(_number(p, f"{where} param{k + 1}") for k, p in enumerate(params)))


def _parse_plan(text: str, source: str) -> MissionFile:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{source}: not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise MissionFileError(f"{source}: JSON nested too deeply") from None
    except ValueError:  # an integer of more digits than Python converts
        raise MissionFileError(f"{source}: not valid JSON: a number has too many digits") from None
    if not isinstance(data, dict) or data.get("fileType") != "Plan":
        raise MissionFileError(f"{source}: not a QGroundControl plan (fileType must be \"Plan\")")
    if type(data.get("version")) is not int or data.get("version") != PLAN_VERSION:
        raise MissionFileError(f"{source}: unknown plan version {data.get('version')!r}; fwguide reads version "
                               f"{PLAN_VERSION}")
    mission = data.get("mission")
    if not isinstance(mission, dict):
        raise MissionFileError(f"{source}: has no 'mission' object")
    if type(mission.get("version")) is not int or mission.get("version") != PLAN_MISSION_VERSION:
        raise MissionFileError(f"{source}: unknown mission version {mission.get('version')!r}; fwguide reads version "
                               f"{PLAN_MISSION_VERSION}")
    home = None
    planned = mission.get("plannedHomePosition")
    if planned is not None:
        if not isinstance(planned, list) or len(planned) != 3:
            raise MissionFileError(f"{source}: plannedHomePosition must be [latitude, longitude, altitude]")
        values = [_number(v, f"{source}: plannedHomePosition") for v in planned]
        if values[0] is None or values[1] is None:
            raise MissionFileError(f"{source}: plannedHomePosition has no coordinates")
        home = (values[0], values[1], values[2] or 0.0)
    raw_items = mission.get("items")
    if not isinstance(raw_items, list):
        raise MissionFileError(f"{source}: mission.items must be a list")
    items: list[MissionItem] = []
    skipped: list[str] = []
    for position, raw in enumerate(raw_items, start=1):
        if isinstance(raw, dict) and raw.get("type") == "ComplexItem":
            transect = raw.get("TransectStyleComplexItem")
            kind = _short(raw.get("complexItemType", "?"))
            if transect is None:
                # a fixed-wing landing pattern or a structure scan stores no simple items: skipped
                skipped.append(f"{position} (ComplexItem {kind})")
                continue
            inner = transect.get("Items") if isinstance(transect, dict) else None
            if not isinstance(inner, list):
                raise MissionFileError(f"{source}: item {position} (ComplexItem {kind}): TransectStyleComplexItem "
                                       "must be an object whose Items is a list of simple items")
            for sub in inner:
                items.append(_plan_item(sub, len(items) + 1, source))
        elif isinstance(raw, dict) and raw.get("type", "SimpleItem") == "SimpleItem":
            items.append(_plan_item(raw, len(items) + 1, source))
        else:
            raise MissionFileError(f"{source}: item {position}: type must be SimpleItem or ComplexItem")
        if len(items) > MAX_ITEMS:
            raise MissionFileError(f"{source}: more than {MAX_ITEMS} items")
    return MissionFile(source, home, tuple(items), "plan", tuple(skipped))


def _parse_wpl(text: str, source: str) -> MissionFile:
    lines = text.splitlines()
    header = lines[0].strip()
    if header != WPL_HEADER:
        raise MissionFileError(f"{source}: unknown waypoint file version {header!r}; fwguide reads '{WPL_HEADER}'")
    home = None
    items: list[MissionItem] = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split()
        if len(fields) != 12:
            raise MissionFileError(f"{source}: line {number}: {len(fields)} fields; a WPL item has 12 (index, current, "
                                   "frame, command, param1-4, latitude, longitude, altitude, autocontinue)")
        try:
            index, _current, frame, command = (int(f) for f in fields[:4])
            values = [float(f) for f in fields[4:11]]
        except ValueError:
            raise MissionFileError(f"{source}: line {number}: not numbers where the item's fields are") from None
        if not all(math.isfinite(v) for v in values):
            raise MissionFileError(f"{source}: line {number}: a parameter is not finite")
        if index == 0 and not items:
            home = (values[4], values[5], values[6])
            continue
        items.append(MissionItem(index, command, frame, tuple(values)))
        if len(items) > MAX_ITEMS:
            raise MissionFileError(f"{source}: more than {MAX_ITEMS} items")
    return MissionFile(source, home, tuple(items), "wpl")
