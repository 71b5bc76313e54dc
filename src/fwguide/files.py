"""Bounded, checked reads of the files users hand us (issue 16): a scenario or sweep is at most
MAX_TEXT_BYTES, a CSV at most MAX_CSV_BYTES, and either must be a regular file, so that /dev/zero,
a FIFO or a runaway log cannot hang a command or exhaust memory."""

from __future__ import annotations

import os
import stat
from pathlib import Path

MAX_TEXT_BYTES = 1 << 20
"""Scenario and sweep files: 1 MiB."""
MAX_CSV_BYTES = 2 << 30
"""Telemetry and other CSV inputs: 2 GiB."""


class InputFileError(ValueError):
    """An input file that cannot be read as given; the message names the file and why."""


def _size_label(limit: int) -> str:
    return f"{limit >> 30} GiB" if limit >= 1 << 30 else f"{limit >> 20} MiB"


def check_regular_file(path: str | Path, limit: int, what: str) -> Path:
    """`path` if it is an existing regular file of at most `limit` bytes, else InputFileError."""
    path = Path(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputFileError(f"{path}: no such {what} file") from None
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(f"{path}: is a directory, expected a {what} file")
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(f"{path}: not a regular file (a device, pipe or socket); give a {what} file")
    if info.st_size > limit:
        raise InputFileError(f"{path}: {info.st_size} bytes; a {what} file may have at most {_size_label(limit)}")
    return path


def read_text_capped(path: str | Path, what: str, limit: int = MAX_TEXT_BYTES) -> str:
    """The UTF-8 text of a regular file of at most `limit` bytes (read at most limit + 1, in case
    it grew after the check)."""
    path = check_regular_file(path, limit, what)
    try:
        with open(path, "rb") as handle:
            raw = handle.read(limit + 1)
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > limit:
        raise InputFileError(f"{path}: more than {_size_label(limit)}; a {what} file may have at most that")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{path}: not UTF-8 text (byte {exc.start})") from None
