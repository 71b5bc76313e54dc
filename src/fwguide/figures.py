"""Figures drawn from plain arrays, here or in a helper process that imported matplotlib meanwhile.

The first figure a process draws pays for matplotlib's import, ≈ 0.6 s of the 2 s warm start of
`fwguide run examples/default.toml` (2 cores). A command that will draw (`fwguide run`, path
following and tracking alike) calls `prepare()` first: that starts a second Python process which
imports matplotlib on the other core while this one imports the rest and flies. `draw(name, data, target)` then hands it the figure's data (a dict of
arrays and strings) and waits for the PNG; without a helper, or if the helper fails in any way,
the figure is drawn in this process instead (so an error in the figure itself shows here, as
before). The helper draws one figure and exits; it writes only where it is told (the caller's
temporary file, `atomic.write_atomic`), and `release()` stops one that was not used.

Each figure is a function of this module, `FIGURES[name](data, target)`: arrays in, PNG out, no
pyplot (its import and figure manager cost another 0.15 s).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

HELPER_TIMEOUT_S = 120.0
"""How long `draw` waits for the helper's figure before it kills the helper and draws here."""

_helper: subprocess.Popen[bytes] | None = None
_lock = threading.Lock()


def prepare() -> None:
    """Start the helper that will draw this command's figure (no-op if one is running, or where
    no second interpreter can be started: a frozen build). The helper is given this process's
    module path, and checks that it imports this very module, so that it draws with the code the
    command runs."""
    global _helper
    with _lock:
        if _helper is not None or not sys.executable or getattr(sys, "frozen", False):
            return
        code = f"import sys; sys.path[:] = {list(sys.path)!r}; from fwguide.figures import serve; serve()"
        try:
            _helper = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                       stderr=subprocess.DEVNULL)
        except OSError:  # no process to be had: the figure is drawn here
            _helper = None


def release() -> None:
    """Stop a helper that has not drawn (the command ended before its figure)."""
    global _helper
    with _lock:
        helper, _helper = _helper, None
    if helper is not None:
        _stop(helper)


def _stop(helper: subprocess.Popen[bytes]) -> None:
    if helper.poll() is None:
        helper.kill()
    helper.wait()
    for stream in (helper.stdin, helper.stdout):
        if stream is not None:
            stream.close()


def draw(name: str, data: Mapping[str, Any], target: Path) -> None:
    """Figure `name` of `data` as a PNG at `target`: by the helper if there is one, else here."""
    global _helper
    figure = FIGURES[name]
    with _lock:
        helper, _helper = _helper, None
    if helper is not None:
        try:
            request = pickle.dumps((__file__, name, dict(data), os.path.abspath(target)))
            # The helper exits as soon as it has answered (serve), so its output ends there.
            reply, _ = helper.communicate(request, timeout=HELPER_TIMEOUT_S)
            if reply == b"drawn":
                return
        except Exception:  # noqa: BLE001 — whatever went wrong there (a dead pipe, a hang, data it cannot take), draw here
            pass
        finally:
            _stop(helper)
    figure(data, target)


def serve() -> None:
    """The helper: import matplotlib, then draw the one figure asked for on stdin (answered
    "drawn"; nothing if the request comes from another copy of this module, or none comes)."""
    import io

    from matplotlib.figure import Figure  # the import this process is for, before the request

    # A first drawing loads the fonts and the renderer's caches; done now, it is not the figure's wait.
    warm = Figure(figsize=(2, 2))
    warm.add_subplot().plot([0.0, 1.0], [0.0, 1.0], label="warm")
    warm.savefig(io.BytesIO(), format="png", dpi=50)
    request = sys.stdin.buffer.read()
    if not request:  # released unused
        return
    module, name, data, target = pickle.loads(request)
    if os.path.realpath(module) != os.path.realpath(__file__):
        return  # not the code the command runs: it draws the figure itself
    FIGURES[name](data, Path(target))
    sys.stdout.buffer.write(b"drawn")
    sys.stdout.buffer.flush()
    # Straight out: the interpreter's exit walks all of matplotlib (0.1 s).
    os._exit(0)


def run_figure(data: Mapping[str, Any], target: Path) -> None:
    """A path-following run: ground track with the path (and a moving frame's reference point);
    cross-track and bank against time (and the airspeed, when it varies)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 6.5))
    # Fixed margins: the constrained layout took half of the plot's 0.5 s (`fwguide run`'s start).
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.0], left=0.07, right=0.93, bottom=0.08, top=0.95, wspace=0.22,
                            hspace=0.18)
    track = fig.add_subplot(grid[:, 0])
    north, east = data["north_m"], data["east_m"]
    track.plot(data["path_east_m"], data["path_north_m"], "k--", lw=1, label="path")
    track.plot(east, north, "C0", lw=1.5, label="UAV")
    track.plot(east[0], north[0], "C0o", label="start")
    reference_north, reference_east = data["reference_north_m"], data["reference_east_m"]
    if np.any(np.isfinite(reference_north)):
        track.plot(reference_east, reference_north, color="C3", lw=0.8, alpha=0.6, label="reference point")
        track.plot(reference_east[-1], reference_north[-1], "C3s", ms=5)
    track.set_xlabel("east [m]")
    track.set_ylabel("north [m]")
    track.set_aspect("equal", adjustable="datalim")
    track.legend(loc="best")
    track.set_title(data["title"])
    time_s = data["time_s"]
    cross = fig.add_subplot(grid[0, 1])
    cross.plot(time_s, data["cross_track_m"], "C0")
    cross.axhline(0.0, color="k", lw=0.5)
    cross.set_ylabel("cross-track [m]")
    cross.grid(alpha=0.3)
    bank = fig.add_subplot(grid[1, 1], sharex=cross)
    bank.plot(time_s, data["bank_cmd_deg"], "C1", lw=1, label="command")
    bank.plot(time_s, data["bank_deg"], "C0", lw=1, label="bank")
    bank.set_xlabel("time [s]")
    bank.set_ylabel("bank [deg]")
    bank.legend(loc="best")
    bank.grid(alpha=0.3)
    plot_airspeed_if_varying(bank, time_s, data["airspeed_mps"])
    fig.savefig(target, format="png", dpi=110)


def tracking_figure(data: Mapping[str, Any], target: Path) -> None:
    """A tracking run: the ground tracks (target, UAV, the estimate where it differs), the UAV in
    the target's frame with the allowed band, the distance and the bank (and the airspeed, when it
    varies) against time."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(16, 6))
    grid = fig.add_gridspec(2, 3, width_ratios=[1.1, 1.0, 1.0], left=0.05, right=0.95, bottom=0.09, top=0.93,
                            wspace=0.22, hspace=0.2)
    track = fig.add_subplot(grid[:, 0])
    relative = fig.add_subplot(grid[:, 1])
    distance = fig.add_subplot(grid[0, 2])
    bank = fig.add_subplot(grid[1, 2], sharex=distance)
    track.plot(data["target_east_m"], data["target_north_m"], "k-", lw=1.5, label="target")
    track.plot(data["east_m"], data["north_m"], lw=1, label="UAV")
    if data["estimate_north_m"] is not None:
        track.plot(data["estimate_east_m"], data["estimate_north_m"], ".", ms=1, alpha=0.4, label="estimate")
    track.set_aspect("equal", adjustable="datalim")
    track.set_xlabel("east [m]")
    track.set_ylabel("north [m]")
    track.set_title(data["title"])
    track.legend(fontsize=8)
    standoff, allowed = data["standoff_m"], data["allowed_error_fraction"]
    low, high = standoff * (1 - allowed), standoff * (1 + allowed)
    theta = np.linspace(0.0, 2.0 * np.pi, 256)
    relative.fill(np.concatenate([high * np.cos(theta), low * np.cos(theta[::-1])]),
                  np.concatenate([high * np.sin(theta), low * np.sin(theta[::-1])]), color="green", alpha=0.12,
                  label="allowed band")
    relative.plot(standoff * np.cos(theta), standoff * np.sin(theta), "k-", lw=0.8)
    right, ahead = data["right_m"], data["ahead_m"]
    relative.plot(right, ahead, lw=1, label="UAV")
    relative.plot(right[:1], ahead[:1], "o", ms=4, label="start")
    relative.plot([0.0], [0.0], "k^", ms=7, label="target (moving up)")
    relative.set_aspect("equal", adjustable="datalim")
    relative.set_xlabel("right of the target's course [m]")
    relative.set_ylabel("ahead of the target [m]")
    relative.set_title("in the target's frame")
    relative.legend(fontsize=8)
    time_s = data["time_s"]
    distance.plot(time_s, data["distance_m"], lw=1)
    distance.axhline(standoff, color="k", lw=0.8)
    distance.axhspan(low, high, color="green", alpha=0.12, label="allowed band")
    distance.set_ylabel("distance [m]")
    distance.legend(fontsize=8)
    distance.grid(alpha=0.3)
    bank.plot(time_s, data["bank_deg"], lw=1)
    bank.set_ylabel("bank [deg]")
    bank.set_xlabel("time [s]")
    bank.grid(alpha=0.3)
    plot_airspeed_if_varying(bank, time_s, data["airspeed_mps"])
    fig.savefig(target, format="png", dpi=110)


def plot_airspeed_if_varying(axes: Any, time_s: np.ndarray, airspeed_mps: np.ndarray) -> None:
    """The airspeed on a second y-axis of `axes`, when it varies (an airspeed range is flown)."""
    finite = airspeed_mps[np.isfinite(airspeed_mps)]
    if finite.size == 0 or float(np.ptp(finite)) <= 1e-9:
        return
    speed = axes.twinx()
    speed.plot(time_s, airspeed_mps, "C2", lw=1)
    speed.set_ylabel("airspeed [m/s]", color="C2")


FIGURES: dict[str, Callable[[Mapping[str, Any], Path], None]] = {"run": run_figure, "tracking": tracking_figure}
"""The figures `draw` knows, by name (the helper is asked for one by its name)."""
