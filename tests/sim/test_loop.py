"""The engine's compiled loop (sim/loop.py) gives the NumPy engine's numbers: both run the same
kernels, one call per run or one NumPy call per kernel and step. (Not bit for bit: LLVM compiles
the kernels inlined into the parallel loop differently from their NumPy-facing loops, which moves
the last bit of a position now and then; over a run that stays below 1e-8.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwguide.guidance import LAWS
from fwguide.guidance.law_set import LawSet
from fwguide.guidance.npfg import NPFGLaw
from fwguide.paths.line import LinePath
from fwguide.paths.orbit import OrbitPath
from fwguide.plants.kinematic import KinematicPlant
from fwguide.sim import loop, simulate

PATH_LAWS = sorted(name for name in LAWS if name != "smc-dubins-weave")


def _starts(count: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-400, 400, count), rng.uniform(-400, 400, count), rng.uniform(-math.pi, math.pi, count)


def _same(compiled, stepped) -> None:
    for name, value in stepped.metrics.items():
        np.testing.assert_allclose(compiled.metrics[name], value, rtol=1e-8, atol=1e-8, err_msg=name)
    for name in ("north_m", "east_m", "heading_rad", "bank_rad", "bank_cmd_rad", "cross_track_m", "course_error_rad",
                 "ground_speed_mps", "airspeed_mps"):
        np.testing.assert_allclose(compiled.trace[name], stepped.trace[name], rtol=1e-8, atol=1e-8, err_msg=name)
    np.testing.assert_array_equal(compiled.trace.time_s, stepped.trace.time_s)
    np.testing.assert_allclose(compiled.final_state.north_m, stepped.final_state.north_m, atol=1e-8)


@pytest.mark.parametrize("name", PATH_LAWS)
@pytest.mark.parametrize("path", [LinePath(30.0, -20.0, 0.7), OrbitPath(50.0, 80.0, 250.0, -1)], ids=["line", "orbit"])
def test_the_loop_flies_every_law_as_the_numpy_engine(name, path):
    plant = KinematicPlant(np.array([18.0, 22.0, 25.0, 20.0, 19.0, 21.0]), math.radians(35.0),
                           roll_time_constant_s=0.3, bank_rate_limit_rps=math.radians(60.0), wind_north_mps=3.0,
                           wind_east_mps=-2.0)
    north, east, heading = _starts(6, 3)
    state = plant.initial_state(north, east, heading)
    law = LAWS[name]()
    assert loop.supports(plant, path, law, False)
    kwargs = dict(duration_s=40.0, dt_s=0.05, record_every=7)
    _same(simulate(plant, path, law, state, **kwargs), simulate(plant, path, law, state, compiled=False, **kwargs))


def test_a_law_set_and_an_airspeed_range_fly_as_the_numpy_engine():
    plant = KinematicPlant(20.0, math.radians(30.0), roll_time_constant_s=0.5, wind_north_mps=21.0,
                           min_airspeed_mps=15.0, max_airspeed_mps=28.0, airspeed_time_constant_s=2.0)
    laws = (NPFGLaw(nominal_airspeed_mps=20.0, max_airspeed_mps=28.0), LAWS["smc-dubins"](), LAWS["l1"]())
    law = LawSet(laws, np.array([0, 1, 2, 0, 1, 2]))
    north, east, heading = _starts(6, 5)
    state = plant.initial_state(north, east, heading)
    kwargs = dict(duration_s=60.0, dt_s=0.02, record_every=1)
    path = LinePath(0.0, 0.0, -2.0)
    compiled = simulate(plant, path, law, state, **kwargs)
    _same(compiled, simulate(plant, path, law, state, compiled=False, **kwargs))
    assert not np.allclose(compiled.trace["airspeed_mps"][:, 0], 20.0)  # NPFG's airspeed reference was flown


def test_what_the_loop_does_not_cover_stays_on_numpy():
    from fwguide.turbulence import DrydenTurbulence

    law = LAWS["smc-dubins"]()
    assert not loop.supports(KinematicPlant(20.0, 0.5, turbulence=DrydenTurbulence("moderate", 100.0, 20.0)), LinePath(0, 0, 0), law, False)
    assert not loop.supports(KinematicPlant(20.0, 0.5), LinePath(0, 0, 0), law, True)
