"""The engine's compiled loop (sim/loop.py) gives the NumPy engine's numbers: both run the same
kernels, one call per run or one NumPy call per kernel and step. (Not bit for bit: LLVM compiles
the kernels inlined into the parallel loop differently from their NumPy-facing loops, which moves
the last bit of a position now and then; over a run that stays below 1e-8.)"""

from __future__ import annotations

import math
from dataclasses import replace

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
    assert loop.supports(plant, path, law)
    kwargs = dict(duration_s=40.0, dt_s=0.05, record_every=7)
    _same(simulate(plant, path, law, state, **kwargs), simulate(plant, path, law, state, compiled=False, **kwargs))


@pytest.mark.parametrize("name", PATH_LAWS)
@pytest.mark.parametrize("curve", ["lemniscate", "open-waypoints"])
@pytest.mark.parametrize("frame", ["serret-frenet", "projection"])
def test_the_loop_flies_every_law_on_a_curve_in_either_frame(name, curve, frame):
    """A sampled curve (closed, or open with its straight extensions) in the Serret–Frenet frame
    (the virtual point's arc length moves on in the loop as in the NumPy engine) or by projection;
    the reference point and along-track error are traced."""
    from fwguide.paths import shapes
    from fwguide.paths.error_frames import SerretFrenetFrame

    path = shapes.lemniscate(40.0, -30.0, 350.0) if curve == "lemniscate" else \
        shapes.waypoints(0.0, 0.0, [[0.0, 0.0], [500.0, 0.0], [500.0, 450.0]], 80.0)
    frame = SerretFrenetFrame(path, 0.8, start_offset_m=25.0) if frame == "serret-frenet" else path
    plant = KinematicPlant(np.array([18.0, 22.0, 25.0, 20.0]), math.radians(35.0), roll_time_constant_s=0.3,
                           wind_north_mps=3.0, wind_east_mps=-2.0)
    north, east, heading = _starts(4, 7)
    state = plant.initial_state(north, east, heading)
    law = LAWS[name]()
    assert loop.supports(plant, frame, law)
    kwargs = dict(duration_s=60.0, dt_s=0.05, record_every=3)
    compiled, stepped = simulate(plant, frame, law, state, **kwargs), simulate(plant, frame, law, state, compiled=False,
                                                                            **kwargs)
    _same(compiled, stepped)
    for field in ("reference_north_m", "reference_east_m", "along_track_error_m"):
        np.testing.assert_allclose(compiled.trace[field], stepped.trace[field], rtol=1e-8, atol=1e-8, err_msg=field)
        assert np.isfinite(compiled.trace[field]).all()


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


@pytest.mark.parametrize(("name", "shape", "noise_kinds"), [
    *(("smc-dubins", shape, "gusts+navigation") for shape in ["line", "orbit", "serret-frenet", "line-frame",
                                                              "orbit-frame"]),
    ("l1", "orbit", "gusts+navigation"), ("npfg", "line-frame", "gusts+navigation"),
    ("vector-field", "serret-frenet", "gusts+navigation"),
    ("smc-dubins", "line", "gusts"), ("vector-field", "orbit", "navigation")])
def test_gusts_and_navigation_noise_fly_in_the_loop_as_in_the_numpy_engine(name, shape, noise_kinds, monkeypatch):
    """Dryden gusts on the plant and Gauss–Markov navigation errors on what the law sees (and the
    frame's point moves on), each from its own stream: the loop draws their normals between
    stretches of steps (7 here) in the NumPy engine's order. Paths: a line, an orbit, and the
    Serret–Frenet frame on a curve, a line and an orbit; the thesis's law on each, every other law
    on one. The loop is compiled for each of gusts, navigation noise, both and neither
    (`sim.loop.flight`), so each is flown."""
    from fwguide.paths import shapes
    from fwguide.paths.error_frames import SerretFrenetFrame
    from fwguide.sensing.navigation import NavigationNoise
    from fwguide.sim import noise
    from fwguide.turbulence import DrydenTurbulence

    monkeypatch.setattr(noise, "NORMALS_PER_STRETCH", 3 * 4 * 7)
    path = {"line": LinePath(30.0, -20.0, 0.7), "orbit": OrbitPath(50.0, 80.0, 250.0, -1),
            "serret-frenet": SerretFrenetFrame(shapes.lemniscate(40.0, -30.0, 350.0), 0.8),
            "line-frame": SerretFrenetFrame(LinePath(30.0, -20.0, 0.7), 0.6, start_offset_m=20.0),
            "orbit-frame": SerretFrenetFrame(OrbitPath(50.0, 80.0, 250.0, -1), 1.2)}[shape]
    turbulence = DrydenTurbulence("moderate", 100.0, 20.0) if "gusts" in noise_kinds else None
    plant = KinematicPlant(20.0, math.radians(35.0), roll_time_constant_s=0.3, wind_east_mps=-2.0,
                           turbulence=turbulence)
    north, east, heading = _starts(4, 11)
    state = plant.initial_state(north, east, heading, rng=np.random.default_rng(2))
    navigation = NavigationNoise(3.0, math.radians(2.0), 5.0) if "navigation" in noise_kinds else None
    law = LAWS[name]()
    assert loop.supports(plant, path, law)
    kwargs = dict(duration_s=40.0, dt_s=0.05, record_every=2, navigation=navigation, seed=4)
    compiled = simulate(plant, path, law, state, **kwargs)
    stepped = simulate(plant, path, law, state, compiled=False, **kwargs)
    _same(compiled, stepped)
    if turbulence is not None:
        np.testing.assert_allclose(compiled.final_state.gust, stepped.final_state.gust, rtol=1e-12, atol=1e-12)
    quiet = simulate(replace(plant, turbulence=None), path, law, plant.initial_state(north, east, heading),
                     duration_s=40.0, dt_s=0.05, record_every=2, seed=4)
    assert not np.allclose(quiet.trace["bank_cmd_rad"], compiled.trace["bank_cmd_rad"])  # the noise was flown
    assert np.isfinite(compiled.trace["bank_cmd_rad"]).all()


def test_a_state_given_a_new_heading_flies_that_heading():
    plant = KinematicPlant(20.0, math.radians(30.0))
    state = plant.initial_state(0.0, 0.0, 0.0)

    turned = replace(state, heading_rad=np.array([0.5 * math.pi]))
    assert float(plant.kinematics(turned).ground_east_mps[0]) == pytest.approx(20.0)
    moved = plant.step(turned, np.zeros(1), 1.0)
    assert (float(moved.north_m[0]), float(moved.east_m[0])) == pytest.approx((0.0, 20.0), abs=1e-9)


def test_a_diverging_uav_spoils_its_maxima_as_numpy_does():
    from fwguide.sim.metrics import MetricsAccumulator

    metrics = MetricsAccumulator(2, 3.0, 1.0, 1.0)
    for k, y in enumerate((5.0, -2.0, math.nan)):
        metrics.update(float(k), np.array([y, y]), np.array([0.1, math.nan]), np.zeros(2))
    result = metrics.result()
    assert np.isnan(result["overshoot_m"]).all() and np.isnan(result["max_abs_bank_deg"][1])


def test_a_law_of_ones_own_flies_its_numpy_code_alone_and_in_a_law_set():
    from dataclasses import dataclass

    from fwguide.guidance.base import StatelessLaw, bank_for_course_rate
    from fwguide.guidance.vector_field import VectorFieldLaw

    @dataclass(frozen=True)
    class TurnTowards(StatelessLaw):
        name = "turn-towards"

        def bank_command(self, errors, kinematics):
            return bank_for_course_rate(-0.02 * np.asarray(errors.cross_track_m) - errors.course_error_rad, kinematics)

    @dataclass(frozen=True)
    class Halved(VectorFieldLaw):
        def bank_command(self, errors, kinematics):
            return 0.5 * super().bank_command(errors, kinematics)

    plant = KinematicPlant(20.0, math.radians(30.0))
    state = plant.initial_state(np.array([0.0, 0.0]), np.array([150.0, -150.0]), np.array([0.5, -0.5]))
    path = LinePath(0.0, 0.0, 0.0)
    for law in (TurnTowards(), Halved()):
        assert not loop.supports(plant, path, law)
        result = simulate(plant, path, law, state, duration_s=60.0, dt_s=0.05)
        assert np.all(np.abs(result.metrics["rms_cross_track_m"]) < 5.0)
    assert np.max(np.abs(simulate(plant, path, Halved(), state, duration_s=5.0, dt_s=0.05).trace["bank_cmd_rad"])) \
        <= 0.5 * math.radians(30.0) + 1e-12
    mixed = LawSet((TurnTowards(), VectorFieldLaw()), np.array([0, 1]))
    assert not loop.supports(plant, path, mixed)
    together = simulate(plant, path, mixed, state, duration_s=30.0, dt_s=0.05)
    alone = simulate(plant, path, VectorFieldLaw(), state, duration_s=30.0, dt_s=0.05)
    assert together.metrics["rms_cross_track_m"][1] == pytest.approx(alone.metrics["rms_cross_track_m"][1], rel=1e-9)


@pytest.mark.parametrize("example", ["mission_survey.toml", "waypoints.toml", "waypoints.toml:projection"])
@pytest.mark.parametrize("noisy", [False, True], ids=["quiet", "gusts-and-navigation-noise"])
def test_routes_and_missions_fly_in_the_loop_as_in_the_numpy_engine(example, noisy):
    """A mission (a route by its windowed projection, with DO_CHANGE_SPEED's airspeed schedule on
    an airspeed range), and a closed route of waypoints in the Serret–Frenet frame and by its
    projection: the loop's trace, metrics and legs record are the NumPy engine's."""
    from pathlib import Path

    from fwguide.build import build_setup
    from fwguide.scenario import load_scenario
    from fwguide.sensing.navigation import NavigationNoise
    from fwguide.turbulence import DrydenTurbulence
    from dataclasses import replace

    name, _, frame = example.partition(":")
    setup = build_setup(load_scenario(Path(__file__).parents[2] / "examples" / name))
    path = setup.path.path if frame == "projection" else setup.path
    plant, navigation, state = setup.plant, setup.navigation, setup.initial_state
    if noisy:
        plant = replace(plant, turbulence=DrydenTurbulence("light", 100.0, float(np.mean(plant.airspeed_mps))))
        state = plant.initial_state(state.north_m, state.east_m, state.heading_rad, rng=np.random.default_rng(3))
        navigation = NavigationNoise(2.0, math.radians(1.0), 3.0)
    assert loop.supports(plant, path, setup.law)
    kwargs = dict(duration_s=min(setup.duration_s, 400.0), dt_s=setup.dt_s, seed=5, navigation=navigation,
                  record_every=3)
    compiled = simulate(plant, path, setup.law, state, **kwargs)
    stepped = simulate(plant, path, setup.law, state, compiled=False, **kwargs)
    _same(compiled, stepped)
    assert compiled.route_record is not None and stepped.route_record is not None
    for name in ("entered", "max_cross", "max_course", "max_bank", "block"):
        np.testing.assert_allclose(getattr(compiled.route_record, name), getattr(stepped.route_record, name),
                                   rtol=1e-8, atol=1e-8, err_msg=name)
    assert np.isfinite(compiled.route_record.entered).any()  # legs were flown and recorded
    for field in ("reference_north_m", "reference_east_m"):
        np.testing.assert_allclose(compiled.trace[field], stepped.trace[field], rtol=1e-8, atol=1e-8, err_msg=field)
