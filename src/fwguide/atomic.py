"""Atomic file writes: write to a temporary file beside the target, then rename over it, so a
reader (or a killed run) never sees a half-written result."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from collections.abc import Mapping, Sequence
from typing import Any, Callable, Iterator


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; on success it replaces the target."""
    target = Path(target)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp creates 0600; give the result the mode a plain open() would (0666 minus umask).
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def make_parents(folder: Path) -> list[Path]:
    """Create `folder` and its missing parents; the folders created, outermost first (for undoing)."""
    missing = []
    current = Path(folder)
    while not current.exists():
        missing.append(current)
        if current.parent == current:
            break
        current = current.parent
    created = []
    try:
        for path in reversed(missing):
            path.mkdir()
            created.append(path)
    except BaseException:
        remove_empty(created)
        raise
    return created


def remove_empty(folders: list[Path]) -> None:
    """Remove the folders (innermost first) that are still empty."""
    for path in reversed(folders):
        with contextlib.suppress(OSError):
            path.rmdir()


@contextlib.contextmanager
def staged_folder(target: str | Path) -> Iterator[Path]:
    """Yield an empty temporary folder beside `target`; on success its files replace the files of
    the same names in `target` (created if missing; its other files are left alone), one rename
    each; on any failure `target` is as it was and nothing is left behind (no stage, no folder
    created for it). Creating the stage first also tests that the destination is writable before
    any work is done."""
    target = Path(target)
    created = make_parents(target.parent)
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    except BaseException:
        remove_empty(created)
        raise
    made_target = False
    try:
        yield stage
        if not target.exists():
            target.mkdir()
            made_target = True
        items = sorted(stage.iterdir())
        for item in items:  # all or nothing: what would stop a move is found before the first
            destination = target / item.name
            if os.path.lexists(destination) and (item.is_dir() != destination.is_dir() or destination.is_symlink()
                                                 and item.is_dir()):
                kind = "a directory" if destination.is_dir() else "not a directory"
                raise IsADirectoryError(21, f"{destination} is {kind}, in the way of the {item.name} written",
                                        str(destination))
        for item in items:
            destination = target / item.name
            if item.is_dir() and destination.is_dir() and not destination.is_symlink():
                shutil.rmtree(destination)  # a folder of results (a run inside) replaces the old one whole
            os.replace(item, destination)
    except BaseException:
        if made_target:
            remove_empty([target])
        shutil.rmtree(stage, ignore_errors=True)
        remove_empty(created)
        raise
    shutil.rmtree(stage, ignore_errors=True)


def write_atomic(target: str | Path, writer: Callable[[Path], object]) -> Path:
    with atomic_path(target) as tmp:
        writer(tmp)
    return Path(target)


def json_ready(value: Any) -> Any:
    """NaN/inf become null, NumPy scalars become Python numbers (JSON has no NaN)."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_text_atomic(target: str | Path, text: str) -> Path:
    return write_atomic(target, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_csv_atomic(target: str | Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Rows as CSV, written atomically; the columns are every key, in the order they first appear
    (rows may differ in their keys; a missing value is empty)."""
    columns = list(dict.fromkeys(key for row in rows for key in row))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return write_text_atomic(target, buffer.getvalue())


def write_report(out: str | Path | None, text: str) -> Path | None:
    """A benchmark's report: printed, and written atomically to `out` (its folder made) if given."""
    print(text)
    if out is None:
        return None
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(out, text)


def write_json_atomic(target: str | Path, data: Any) -> Path:
    return write_text_atomic(target, json.dumps(json_ready(data), indent=2, allow_nan=False) + "\n")
