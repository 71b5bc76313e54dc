"""JSBSim 6-DOF plant with inner loops of our own, behind the kinematic plant's interface.

N aircraft are N `jsbsim.FGFDMExec` instances stepped in lock-step: every physics step reads
each FDM's state into (N,) arrays, computes the inner loops for all of them at once with NumPy,
writes the surface commands back and runs each FDM once. The cost is linear in N (JSBSim
itself is one C++ model per aircraft); see docs/jsbsim.md for the measured scaling.

Start: trimmed level flight (`simulation/do_simple_trim`) at the scenario's position, altitude,
true airspeed, heading and steady wind, engines running. Initial conditions are set in the order
JSBSim needs (position, then heading, then speed, then wind and ground velocity; ../shared/notes).

Inner loops (`fwguide.plants.inner_loops`): bank hold on the aileron, altitude hold on the
elevator (climb-rate inner loop), airspeed hold on the throttle, sideslip-zeroing rudder. The
guidance law sees ground velocity, heading, bank and the scenario's steady wind, exactly as on
the kinematic plant.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import os
import sys
import tempfile
import types
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from fwguide.frames import GRAVITY_MPS2, min_turn_radius, wrap_angle
from fwguide.plants.aircraft import AIRCRAFT, AircraftModel
from fwguide.plants.inner_loops import InnerLoops, InnerLoopState, TrimSchedule
from fwguide.messages import Kinematics, UAVState
from fwguide.plants.kinematic import check_airspeed_range

if TYPE_CHECKING:
    from jsbsim import FGFDMExec

FT = 0.3048
KT = 0.514444
ORIGIN = (47.0, 8.0)  # geodetic latitude/longitude of the local NED origin, degrees

READ = ("attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad", "velocities/p-rad_sec", "velocities/q-rad_sec",
        "velocities/r-rad_sec", "position/h-sl-meters", "velocities/h-dot-fps", "velocities/vt-fps", "aero/beta-rad")


class JSBSimError(ValueError):
    """A JSBSim plant that cannot be built or flown (unknown aircraft, trim failure, envelope)."""


@dataclass(frozen=True)
class JSBSimState(UAVState):
    """The kinematic state message plus the FDMs it was read from and the inner-loop states.
    The FDMs are mutable handles: stepping advances them; keep only the newest state."""

    fdms: tuple = ()
    loops: InnerLoopState | None = None
    ground_north_mps: np.ndarray | None = None
    ground_east_mps: np.ndarray | None = None
    airspeed_true_mps: np.ndarray | None = None
    altitude_command_m: np.ndarray | None = None
    max_altitude_deviation_m: np.ndarray | None = None
    max_sideslip_rad: np.ndarray | None = None
    time_s: float = 0.0


@functools.lru_cache(maxsize=1)
def _scratch_dir() -> str:
    import atexit
    import shutil

    path = tempfile.mkdtemp(prefix="fwguide-jsbsim-")
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


@contextlib.contextmanager
def _silenced_stdout() -> Iterator[None]:
    """JSBSim's C++ side prints trim diagnostics ("udot doesn't appear to be trimmable") to
    file descriptor 1; the outcome is reported as an exception instead."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _quiet_jsbsim() -> types.ModuleType:
    import jsbsim

    jsbsim.FGJSBBase().debug_lvl = 0
    return jsbsim


TRIM_SCHEDULE_POINTS = 5
"""Level-flight trims across an airspeed range: J3Cub's elevator trim moves by 0.5 of its travel
between 22.4 and 32 m/s and is close to linear in speed there (5 points: within 0.01)."""


LEVEL_TRIM, TURN_TRIM = 1, 5
"""JSBSim's `simulation/do_simple_trim` modes: full (level flight) and turn."""


def _trim(fdm: FGFDMExec, mode: int, failure: str) -> None:
    """Apply the initial conditions, start the engines and trim in `mode`; on failure a
    JSBSimError of `failure` with JSBSim's reason in its {} (e.g. "Trim Failed")."""
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    try:
        fdm["simulation/do_simple_trim"] = mode
    except Exception as exc:  # jsbsim.TrimFailureError and friends
        raise JSBSimError(failure.format(exc)) from None


def _take_trims(fdm: FGFDMExec) -> list[float]:
    """(aileron, elevator, rudder, throttle) of a trimmed FDM, the elevator's pitch trim folded
    into it: JSBSim's trim sets `fcs/pitch-trim-cmd-norm`, and the FCS clips the sum of the two, so a
    trim left there would take its share of the elevator's travel from our altitude loop."""
    elevator = fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"]
    fdm["fcs/pitch-trim-cmd-norm"] = 0.0
    fdm["fcs/elevator-cmd-norm"] = elevator
    return [fdm["fcs/aileron-cmd-norm"], elevator, fdm["fcs/rudder-cmd-norm"], fdm["fcs/throttle-cmd-norm"]]


@dataclass(frozen=True)
class JSBSimPlant:
    """Fixed-wing 6-DOF plant. `airspeed_mps` is the true airspeed held by the throttle loop;
    `bank_limit_rad` clips the guidance command; `physics_dt_s` must divide the guidance step."""

    aircraft: str
    airspeed_mps: float
    bank_limit_rad: float
    wind_north_mps: float = 0.0
    wind_east_mps: float = 0.0
    physics_dt_s: float = 1.0 / 120.0
    gravity_mps2: float = GRAVITY_MPS2
    turbulence: None = None
    origin_deg: tuple[float, float] = ORIGIN
    """Geodetic latitude/longitude of the local NED origin ([simulation] origin_*; else (47°, 8°))."""
    min_airspeed_mps: float | None = None
    """With `max_airspeed_mps`: the range the throttle loop's airspeed command is clipped to (inside
    the aircraft's envelope); the laws then see the measured true airspeed. None: constant."""
    max_airspeed_mps: float | None = None
    _model: AircraftModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.aircraft not in AIRCRAFT:
            raise JSBSimError(f"aircraft = {self.aircraft!r}: unknown; allowed: {', '.join(AIRCRAFT)}")
        model = AIRCRAFT[self.aircraft]
        low, high = model.airspeed_range_mps
        if not low <= self.airspeed_mps <= high:
            raise JSBSimError(f"airspeed {self.airspeed_mps:g} m/s is outside {self.aircraft}'s envelope "
                              f"[{low:g}, {high:g}] m/s")
        try:
            check_airspeed_range(self.airspeed_mps, self.min_airspeed_mps, self.max_airspeed_mps, 0.0)
        except ValueError as error:
            raise JSBSimError(str(error)) from None
        limits = self.airspeed_range_mps
        if limits is not None and not (low <= limits[0] and limits[1] <= high):
            raise JSBSimError(f"airspeed range [{limits[0]:g}, {limits[1]:g}] m/s is outside "
                              f"{self.aircraft}'s envelope [{low:g}, {high:g}] m/s")
        if not 0.0 < self.bank_limit_rad <= math.radians(model.max_bank_deg):
            raise JSBSimError(f"bank limit {math.degrees(self.bank_limit_rad):g}° is outside (0, {model.max_bank_deg:g}°] "
                              f"for {self.aircraft}")
        if not 1.0 / 1000.0 <= self.physics_dt_s <= 1.0 / 50.0:
            raise JSBSimError(f"physics dt {self.physics_dt_s:g} s: JSBSim is stable here for 1/1000 … 1/50 s")
        object.__setattr__(self, "_model", model)

    @property
    def model(self) -> AircraftModel:
        return self._model

    @property
    def airspeed_range_mps(self) -> tuple[float, float] | None:
        """(v_min, v_max) of the airspeed command, or None at constant airspeed."""
        if self.min_airspeed_mps is None or self.max_airspeed_mps is None:
            return None
        return self.min_airspeed_mps, self.max_airspeed_mps

    @property
    def variable_airspeed(self) -> bool:
        return self.airspeed_range_mps is not None

    @property
    def min_turn_radius_m(self) -> float:
        return float(min_turn_radius(self.airspeed_mps, self.bank_limit_rad, self.gravity_mps2))

    # -- building -------------------------------------------------------------------------------

    def _new_fdm(self, north_m: float, east_m: float, heading_rad: float, altitude_m: float) -> FGFDMExec:
        jsbsim = _quiet_jsbsim()
        # c172x opens its CSV output file in the working directory at load and at run_ic, even
        # with output disabled: build every FDM inside one scratch folder kept for the process.
        cwd = os.getcwd()
        os.chdir(_scratch_dir())
        try:
            with _silenced_stdout():
                fdm = jsbsim.FGFDMExec(None)
                fdm.set_debug_level(0)
                fdm.disable_output()
                if not fdm.load_model(self.aircraft):
                    raise JSBSimError(f"aircraft = {self.aircraft!r}: JSBSim could not load it")
                return self._initialise(fdm, north_m, east_m, heading_rad, altitude_m)
        finally:
            os.chdir(cwd)

    def _initialise(self, fdm: FGFDMExec, north_m: float, east_m: float, heading_rad: float,
                    altitude_m: float) -> FGFDMExec:
        import pymap3d

        fdm.set_dt(self.physics_dt_s)
        lat, lon, _ = pymap3d.ned2geodetic(north_m, east_m, 0.0, *self.origin_deg, 0.0)
        fdm["ic/lat-geod-deg"] = float(lat)
        fdm["ic/long-gc-deg"] = float(lon)
        fdm["ic/terrain-elevation-ft"] = 0.0
        fdm["ic/h-sl-ft"] = altitude_m / FT
        fdm["ic/psi-true-deg"] = math.degrees(heading_rad)
        fdm["ic/vt-kts"] = self.airspeed_mps / KT
        wind_speed = math.hypot(self.wind_north_mps, self.wind_east_mps)
        if wind_speed > 0.0:
            fdm["ic/vw-mag-fps"] = wind_speed / FT
            fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(self.wind_east_mps, self.wind_north_mps))
            fdm["ic/vn-fps"] = (self.airspeed_mps * math.cos(heading_rad) + self.wind_north_mps) / FT
            fdm["ic/ve-fps"] = (self.airspeed_mps * math.sin(heading_rad) + self.wind_east_mps) / FT
            fdm["ic/vd-fps"] = 0.0
        _trim(fdm, LEVEL_TRIM, f"{self.aircraft} does not trim at {self.airspeed_mps:g} m/s, {altitude_m:g} m ({{}})")
        return fdm

    def initial_state(self, north_m: ArrayLike, east_m: ArrayLike, heading_rad: ArrayLike, altitude_m: ArrayLike = 300.0,
                      bank_rad: ArrayLike = 0.0, rng: np.random.Generator | None = None) -> JSBSimState:
        arrays = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float))
                                       for a in (north_m, east_m, heading_rad, altitude_m)))
        north, east, heading, altitude = (np.array(a, dtype=float) for a in arrays)
        if np.any(altitude < self._model.min_altitude_m):
            raise JSBSimError(f"altitude {altitude.min():g} m: {self.aircraft} needs ≥ {self._model.min_altitude_m:g} m "
                              "above the (sea-level) ground")
        fdms = tuple(self._new_fdm(n, e, h, a) for n, e, h, a in zip(north, east, heading, altitude))
        trims = np.array([_take_trims(f) for f in fdms])
        schedule = self._trim_schedule(float(np.median(altitude))) if self.variable_airspeed else None
        loops = InnerLoops(self._model).initial(trims, schedule)
        return self._read(fdms, loops, altitude, np.zeros(north.size), np.zeros(north.size), 0.0)

    def _trim_schedule(self, altitude_m: float) -> TrimSchedule:
        """Trims (still air) at TRIM_SCHEDULE_POINTS airspeeds spanning the range, level and in a
        level turn at the bank limit (JSBSim's turn trim, `do_simple_trim` = 5)."""
        assert self.airspeed_range_mps is not None
        speeds = np.linspace(*self.airspeed_range_mps, TRIM_SCHEDULE_POINTS)
        level, turn = [], []
        for speed in speeds:
            still = dataclasses.replace(self, airspeed_mps=float(speed), wind_north_mps=0.0, wind_east_mps=0.0,
                                        min_airspeed_mps=None, max_airspeed_mps=None)
            fdm = still._new_fdm(0.0, 0.0, 0.0, altitude_m)
            level.append(_take_trims(fdm))
            turn.append(still._turn_trims(fdm))
        level_table, turn_table = np.array(level), np.array(turn)
        return TrimSchedule(speeds, level_table[:, 1], level_table[:, 3], turn_table[:, 1], turn_table[:, 3],
                            self.bank_limit_rad, self.airspeed_mps)

    def _turn_trims(self, fdm: FGFDMExec) -> list[float]:
        with _silenced_stdout():
            fdm["ic/phi-deg"] = math.degrees(self.bank_limit_rad)
            _trim(fdm, TURN_TRIM, f"{self.aircraft} does not trim in a level turn at the bank limit "
                                  f"{math.degrees(self.bank_limit_rad):g}° at {self.airspeed_mps:g} m/s, a speed of its "
                                  "airspeed range ({}): raise min_airspeed_mps or lower bank_limit_deg")
        return _take_trims(fdm)

    # -- the interface the engine uses ---------------------------------------------------------

    def _read(self, fdms: tuple[FGFDMExec, ...], loops: InnerLoopState, altitude_command: np.ndarray, max_dev: np.ndarray,
              max_beta: np.ndarray, time_s: float) -> JSBSimState:
        import pymap3d

        lat = np.array([f["position/lat-geod-deg"] for f in fdms])
        lon = np.array([f["position/long-gc-deg"] for f in fdms])
        north, east, _ = pymap3d.geodetic2ned(lat, lon, 0.0, *self.origin_deg, 0.0)
        v_north = np.array([f["velocities/v-north-fps"] for f in fdms]) * FT
        v_east = np.array([f["velocities/v-east-fps"] for f in fdms]) * FT
        true_airspeed = np.array([f["velocities/vt-fps"] for f in fdms]) * FT
        return JSBSimState(
            north_m=np.asarray(north, dtype=float), east_m=np.asarray(east, dtype=float),
            heading_rad=wrap_angle(np.array([f["attitude/psi-rad"] for f in fdms])),
            bank_rad=np.array([f["attitude/phi-rad"] for f in fdms]),
            altitude_m=np.array([f["position/h-sl-meters"] for f in fdms]),
            fdms=fdms, loops=loops, ground_north_mps=v_north, ground_east_mps=v_east,
            airspeed_true_mps=true_airspeed,
            airspeed_mps=true_airspeed if self.variable_airspeed else None,
            altitude_command_m=altitude_command, max_altitude_deviation_m=max_dev, max_sideslip_rad=max_beta,
            time_s=time_s,
        )

    def kinematics(self, state: JSBSimState) -> Kinematics:
        heading = state.heading_rad
        assert state.ground_north_mps is not None and state.ground_east_mps is not None, "a state read by this plant"
        return Kinematics(
            ground_north_mps=state.ground_north_mps, ground_east_mps=state.ground_east_mps, heading_rad=heading,
            cos_heading=np.cos(heading), sin_heading=np.sin(heading), bank_rad=state.bank_rad,
            airspeed_mps=self.airspeed_mps if state.airspeed_mps is None else state.airspeed_mps,
            bank_limit_rad=self.bank_limit_rad, gravity_mps2=self.gravity_mps2,
            wind_north_mps=self.wind_north_mps, wind_east_mps=self.wind_east_mps,
        )

    def substeps(self, dt_s: float) -> int:
        count = round(dt_s / self.physics_dt_s)
        if count < 1 or abs(count * self.physics_dt_s - dt_s) > 1e-9 * max(dt_s, 1.0):
            raise JSBSimError(f"guidance step {dt_s:g} s is not a whole number of physics steps of "
                              f"{self.physics_dt_s:g} s")
        return count

    def step(self, state: JSBSimState, bank_cmd_rad: np.ndarray, dt_s: float,
             rng: np.random.Generator | None = None, airspeed_cmd_mps: np.ndarray | None = None) -> JSBSimState:
        """Hold the bank command over dt_s (whole physics steps), inner loops at physics rate.
        `airspeed_cmd_mps` (N,): the throttle loop's airspeed command where an airspeed range is
        set (clipped to it; None: cruise); ignored at constant airspeed."""
        fdms = state.fdms
        loops = InnerLoops(self._model)
        loop_state = state.loops
        assert loop_state is not None and state.altitude_command_m is not None, "a state read by this plant"
        assert state.max_altitude_deviation_m is not None and state.max_sideslip_rad is not None
        bank_cmd = np.clip(np.asarray(bank_cmd_rad, dtype=float), -self.bank_limit_rad, self.bank_limit_rad)
        max_dev = state.max_altitude_deviation_m.copy()
        max_beta = state.max_sideslip_rad.copy()
        speed_cmd: np.ndarray | float = self.airspeed_mps
        if self.airspeed_range_mps is not None and airspeed_cmd_mps is not None:
            speed_cmd = np.clip(np.asarray(airspeed_cmd_mps, dtype=float), *self.airspeed_range_mps)
        for _ in range(self.substeps(dt_s)):
            values = np.array([[f[name] for name in READ] for f in fdms])
            phi, theta, _, p, q, r, h, hdot_fps, vt_fps, beta = values.T
            commands, loop_state = loops.update(
                loop_state, self.physics_dt_s, bank_cmd=bank_cmd, bank=phi, roll_rate=p, pitch_rate=q, yaw_rate=r,
                altitude_cmd=state.altitude_command_m, altitude=h, climb_rate=hdot_fps * FT,
                airspeed_cmd=speed_cmd, airspeed=vt_fps * FT, sideslip=beta)
            for f, (aileron, elevator, rudder, throttle) in zip(fdms, commands):
                f["fcs/aileron-cmd-norm"] = aileron
                f["fcs/elevator-cmd-norm"] = elevator
                f["fcs/rudder-cmd-norm"] = rudder
                f["fcs/throttle-cmd-norm"] = throttle
                f.run()
            max_dev = np.maximum(max_dev, np.abs(h - state.altitude_command_m))
            max_beta = np.maximum(max_beta, np.abs(beta))
        return self._read(fdms, loop_state, state.altitude_command_m, max_dev, max_beta, state.time_s + dt_s)

    def plant_metrics(self, state: JSBSimState) -> dict:
        """Per-UAV figures only a 6-DOF plant has, at the end of a run."""
        assert state.max_sideslip_rad is not None, "a state read by this plant"
        return {"max_altitude_deviation_m": state.max_altitude_deviation_m,
                "max_sideslip_deg": np.degrees(state.max_sideslip_rad)}
