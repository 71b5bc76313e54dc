"""The `fwguide` command's entry point: `fwguide.cli.main`, started without the cyclic garbage
collector's passes over the imports.

Importing the command (numba, numpy, pydantic, typer, pyarrow, the package's own kernels) makes
some hundred thousand long-lived objects; the collector walks all of them again and again while
they are made, and once more over all of them when the interpreter exits. Measured on `fwguide run
examples/default.toml` (warm cache, 2 cores): ≈ 0.5 s of a 2.4 s run. So the collector is off
while the command's modules import, what they made is frozen (`gc.freeze`: moved out of the
collector's generations, as imported modules live to the end anyway) and the collector runs again
for the command; at the end what the command made is frozen too, so the exit does not walk it.
Only the command does this: importing `fwguide` as a library leaves the collector alone.
"""

from __future__ import annotations

import gc
import sys

from fwguide import interrupts


def main() -> None:
    interrupts.handle_termination(raise_now=False)  # noted during the imports, acted on after them
    gc.disable()
    try:
        from fwguide.cli import main as command
        interrupts.raise_if_terminated()
    except KeyboardInterrupt:  # Ctrl-C while the command is still importing: no traceback
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    except interrupts.Terminated:  # SIGTERM while it imports: the same, exit 143 (128 + 15)
        print("terminated", file=sys.stderr)
        sys.exit(143)
    finally:
        gc.freeze()
        gc.enable()
    try:
        command()
    finally:
        gc.freeze()


if __name__ == "__main__":
    main()
