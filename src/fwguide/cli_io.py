"""What every command shares: one-line errors (exit 2, no traceback), destinations checked before
any work, and writes staged so that a failure leaves the destination as it was (issue 16).

- `fail`/`warn`: one line on stderr.
- `OneLineErrors`: click's usage errors (a missing option, a non-number, an unknown command) as
  one line too, instead of a boxed panel.
- `output_folder(out, inputs, outputs)`: `--out` must be a non-empty name, not a file, not a
  dangling link, not resolve to any input; the files are written into a stage beside it (whose
  creation proves the destination writable before the work starts) and replace OUT's files of the
  same names only once all are written. Other files in OUT are left alone.
- `output_file(out, inputs)`: the same for one file, written atomically.
- `in_place_folder(out, inputs)`: the checks for commands that resume in place (sweep, reproduce).
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Iterator, NoReturn, Sequence

import typer
from rich.console import Console
from typer.core import TyperGroup

if TYPE_CHECKING:  # typed as typer's own copy: one name cannot take its type from two alternative imports
    from typer._click.exceptions import ClickException as _ClickException
else:
    try:  # typer ≥ 0.20 carries its own copy of click
        from typer._click.exceptions import ClickException as _ClickException
    except ImportError:  # pragma: no cover - older typer: plain click
        from click.exceptions import ClickException as _ClickException

from fwguide.atomic import atomic_path, make_parents, remove_empty, staged_folder
# the commands take these from here
from fwguide.interrupts import Terminated as Terminated
from fwguide.interrupts import handle_termination as handle_termination
from fwguide.interrupts import raise_if_terminated as raise_if_terminated

console = Console()
error_console = Console(stderr=True, highlight=False, soft_wrap=True)
NAME_MAX_BYTES = 255


def check_ranges(options: Iterable[tuple[str, float | None, float, float]]) -> None:
    """Exit 2 naming the first option (flag, value, low, high) whose value is not finite within
    [low, high]; a value of None (an option not given) passes."""
    import math

    for flag, value, low, high in options:
        if value is not None and not (math.isfinite(value) and low <= value <= high):
            fail(f"{flag}: {value!r}; allowed: [{low:g}, {high:g}]")


def fail(message: str, code: int = 2) -> NoReturn:
    """One line on stderr, no traceback, exit code 2 (bad input)."""
    error_console.print(f"error: {' '.join(str(message).split())}", markup=False)
    raise typer.Exit(code)


def warn(message: str) -> None:
    error_console.print(f"warning: {message}", markup=False)


class OneLineErrors(TyperGroup):
    """The command group whose usage errors print as `error: …` on one line (exit 2)."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None, complete_var: str | None = None,
             standalone_mode: bool = True, windows_expand_args: bool = True, **extra: Any) -> Any:
        try:
            code = super().main(args=args, prog_name=prog_name, complete_var=complete_var, standalone_mode=False,
                                windows_expand_args=windows_expand_args, **extra)
        except _ClickException as exc:
            message = exc.format_message()
            if not message.strip():  # `fwguide` alone: the help was printed, as --help would
                if not standalone_mode:
                    raise
                sys.exit(0)
            context = getattr(exc, "ctx", None)
            command = f" ({context.command_path} --help)" if context is not None and context.command_path else ""
            error_console.print(f"error: {' '.join(message.split())}{command}", markup=False)
            if not standalone_mode:
                raise
            sys.exit(exc.exit_code)
        except typer.Abort:
            error_console.print("interrupted", markup=False)
            if not standalone_mode:
                raise
            sys.exit(130)
        except OSError as exc:  # standard output unwritable (a full disk, /dev/full); a closed pipe exits 1 quietly
            if not standalone_mode:
                raise
            with contextlib.suppress(OSError):
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, sys.stdout.fileno())  # the interpreter's last flush must not fail again
            error_console.print(f"error: cannot write the output: {exc.strerror or exc}", markup=False)
            sys.exit(2)
        if code == 130:  # typer turns Ctrl-C into exit code 130 and says nothing
            error_console.print("interrupted", markup=False)
        if standalone_mode:
            sys.exit(code if isinstance(code, int) else 0)
        return code


def _checked(out: str, flag: str = "--out") -> Path:
    if out is None or not str(out).strip():
        fail(f"{flag}: empty; give a path (an unset shell variable?)")
    if str(out).startswith("-"):
        fail(f"{flag} {out}: starts with '-' (an option where the path should be?); write ./{out} for such a name")
    path = Path(out)
    for part in path.parts:
        if len(part.encode("utf-8", "surrogateescape")) > NAME_MAX_BYTES:
            fail(f"{flag} {out}: a name in it has more than {NAME_MAX_BYTES} bytes")
    if os.path.lexists(path) and not path.exists():
        fail(f"{flag} {out}: is a dangling symbolic link")
    return path


def _refuse_inputs(flag: str, out: str, written: Iterable[Path], inputs: Iterable[Path | None]) -> None:
    real = {os.path.realpath(p): p for p in inputs if p is not None}
    for path in written:
        hit = real.get(os.path.realpath(path))
        if hit is not None:
            fail(f"{flag} {out}: would overwrite the input {hit}; write the results elsewhere")


def cannot_write(out: str | Path, exc: OSError, flag: str = "--out") -> NoReturn:
    """The one-line exit 2 for a file-system error on a destination."""
    fail(f"{flag} {out}: cannot write: {exc.strerror or exc}")


def _checked_folder(out: str, inputs: Iterable[Path | None], outputs: Iterable[str], flag: str) -> Path:
    path = _checked(out, flag)
    if path.exists() and not path.is_dir():
        fail(f"{flag} {out}: exists and is not a directory")
    _refuse_inputs(flag, out, [path, *(path / name for name in outputs)], inputs)
    return path


@contextlib.contextmanager
def output_folder(out: str, inputs: Iterable[Path | None] = (), outputs: Iterable[str] = (),
                  flag: str = "--out") -> Iterator[Path]:
    """Check OUT, then yield the stage to write into (module docstring)."""
    path = _checked_folder(out, inputs, outputs, flag)
    try:
        with staged_folder(path) as stage:
            yield stage
            raise_if_terminated()
    except OSError as exc:
        cannot_write(out, exc, flag)


def check_output_file(out: str, inputs: Iterable[Path | None] = (), flag: str = "--out") -> Path:
    """OUT as a file destination, or exit 2: not a directory, not a device, FIFO or socket (a
    rename would replace it), not an input. Commands call it before their work too."""
    path = _checked(out, flag)
    if path.is_dir():
        fail(f"{flag} {out}: is a directory; give a file name")
    if path.exists() and not path.is_file():
        fail(f"{flag} {out}: exists and is not a regular file (a device, pipe or socket); give a file name")
    _refuse_inputs(flag, out, [path], inputs)
    return path


@contextlib.contextmanager
def output_file(out: str, inputs: Iterable[Path | None] = (), flag: str = "--out") -> Iterator[Path]:
    """Check OUT (a file), then yield the temporary file to write; it replaces OUT on success."""
    path = check_output_file(out, inputs, flag)
    created: list[Path] = []
    try:
        created = make_parents(path.parent)
        with atomic_path(path) as tmp:
            yield tmp
            raise_if_terminated()
    except BaseException as exc:
        remove_empty(created)
        if isinstance(exc, OSError):
            cannot_write(out, exc, flag)
        raise


def in_place_folder(out: str, inputs: Iterable[Path | None] = (), outputs: Iterable[str] = (),
                    flag: str = "--out") -> Path:
    """Check OUT for a command that writes into it in place (and resumes there)."""
    path = _checked_folder(out, inputs, outputs, flag)
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                fail(f"{flag} {out}: {parent} is not a directory")
            break
    return path
