"""Quarter vehicle on the track: monolithic reference and in-process co-simulation.

Cheap Green matrix (250 x 501, dt = 0.1 ms). Tolerances measured on it (docs/coupling.md):
at H = dt the wheel-inside couplings reproduce the monolithic force to < 1e-5 P0
(Gauss-Seidel exactly: it *is* the monolithic scheme), the displacement couplings to
< 1e-2 P0 on the smooth rail and < 5e-2 P0 over the wheel flat (an explicit split of
the ~280 Hz contact at dt = 0.1 ms; the default dt = 25 us is 4x finer).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from wheelrail_ros.model import parameters
from wheelrail_ros.model.coupling import CosimResult, cosimulate, monolithic
from wheelrail_ros.model.excitation import Indentation
from wheelrail_ros.model.green_matrix import GreenMatrixSettings, compute_green_matrix
from wheelrail_ros.model.vehicle import QuarterVehicle

CHEAP = GreenMatrixSettings(speed=24, dt=1e-4, memory=0.05, fmax_hz=2000, df_hz=4, nodes=10)
DT = CHEAP.dt
DURATION = 0.06
FLAT = Indentation(0.35e-3, 0.06, 0.9)  # mid span, 1.5 bays ahead: at t = 37.5 ms
VEHICLE = QuarterVehicle()
SCHEMES = [(c, o) for c in ("displacement", "wheel") for o in ("jacobi", "gauss-seidel")]
TOL_AT_DT = {  # (coupling, case): max |P - P_ref| / P0 at H = dt
    ("wheel", "smooth"): 1e-5,
    ("wheel", "flat"): 1e-5,
    ("displacement", "smooth"): 1e-2,
    ("displacement", "flat"): 5e-2,
}


@pytest.fixture(scope="module")
def green():
    return compute_green_matrix(parameters.preset("uic60").track, CHEAP)


@pytest.fixture(scope="module")
def references(green):
    return {
        "smooth": monolithic(green, VEHICLE, DURATION),
        "flat": monolithic(green, VEHICLE, DURATION, FLAT),
    }


def _excitation(case):
    return FLAT if case == "flat" else None


def test_monolithic_static_and_flat(references):
    smooth, flat = references["smooth"], references["flat"]
    p0 = VEHICLE.static_load
    assert smooth.stable and flat.stable
    assert smooth.time.size == round(DURATION / DT) + 1
    # preloaded: starts at P0, stays near it on a smooth rail (sleeper passing only)
    assert smooth.force[0] == pytest.approx(p0, rel=1e-12)
    assert np.max(np.abs(smooth.force - p0)) < 0.05 * p0
    # the flat: an impact far above P0 (the paper's wheel alone: 196.5 kN) and unloading
    assert flat.force.max() > 1.5 * p0
    assert flat.force.min() < 0.5 * p0
    assert np.all(np.isfinite(flat.sprung_displacement))


def test_gauss_seidel_wheel_at_dt_is_the_monolithic(green, references):
    run = cosimulate(green, VEHICLE, DURATION, DT, coupling="wheel", order="gauss-seidel",
                     excitation=FLAT)  # fmt: skip
    np.testing.assert_array_equal(run.time, references["flat"].time)
    assert run.error_against(references["flat"]) < 1e-12


@pytest.mark.parametrize("case", ["smooth", "flat"])
@pytest.mark.parametrize("coupling,order", SCHEMES)
def test_small_step_reproduces_monolithic(green, references, coupling, order, case):
    ref = references[case]
    errors = []
    for sub in (1, 2, 4):
        run = cosimulate(green, VEHICLE, DURATION, sub * DT, coupling=coupling, order=order,
                         excitation=_excitation(case))  # fmt: skip
        assert run.stable, run.reason
        assert run.time.size == round(DURATION / (sub * DT)) + 1
        errors.append(run.error_against(ref))
    assert errors[0] <= TOL_AT_DT[(coupling, case)]
    # the error shrinks as the step shrinks (monotone over 4 dt, 2 dt, dt)
    assert errors[0] <= errors[1] <= errors[2], errors


@pytest.mark.parametrize("order", ["jacobi", "gauss-seidel"])
def test_divergence_is_detected_not_a_blow_up(green, order):
    run = cosimulate(green, VEHICLE, DURATION, 40 * DT, coupling="displacement", order=order)
    assert isinstance(run, CosimResult)
    assert run.stable is False
    assert run.diverged_at_s is not None and 0.0 < run.diverged_at_s <= DURATION
    assert run.reason and ("P0" in run.reason or "gap" in run.reason or "finite" in run.reason)
    # the samples stop at the last good point, all finite and bounded
    assert run.time[-1] < run.diverged_at_s
    assert np.all(np.isfinite(run.force)) and np.max(run.force) <= 20 * VEHICLE.static_load
    assert math.isinf(run.error_against(monolithic(green, VEHICLE, 0.01)))


def test_wheel_inside_is_stable_at_long_steps(green, references):
    run = cosimulate(green, VEHICLE, DURATION, 100 * DT, coupling="wheel", order="jacobi",
                     excitation=FLAT)  # fmt: skip
    assert run.stable
    assert run.error_against(references["flat"]) < 0.05


def test_error_against_needs_matching_samples(green, references):
    run = cosimulate(green, VEHICLE, DURATION, 2 * DT, coupling="wheel")
    short = monolithic(green, VEHICLE, DURATION / 2)
    with pytest.raises(ValueError, match="ends"):
        run.error_against(short)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(step=1.5e-4), "whole multiple"),
        (dict(step=0.0), "> 0"),
        (dict(step=math.nan), "finite"),
        (dict(step=1e-4, coupling="rigid"), "coupling"),
        (dict(step=1e-4, order="random"), "order"),
        (dict(step=1e-4, duration=-1.0), "duration"),
        (dict(step=1e-2, duration=5e-3), "shorter"),
    ],
)
def test_bad_arguments(green, kwargs, match):
    duration = kwargs.pop("duration", DURATION)
    step = kwargs.pop("step")
    with pytest.raises(ValueError, match=match):
        cosimulate(green, VEHICLE, duration, step, **kwargs)


def test_summary_is_plain(green):
    s = cosimulate(green, VEHICLE, 0.01, DT).summary()
    assert s["stable"] is True and s["diverged_at_s"] is None
    assert isinstance(s["max_force_N"], float)


def test_chatter_is_reported():
    """A bounded bouncing limit cycle (lift-off after lift-off) counts as divergence."""
    from wheelrail_ros.model.coupling import CHATTER_WINDOW, MAX_LIFTOFFS, _Recorder

    rec = _Recorder(1e5, 20.0, 5e-3)
    # one isolated lift-off (a flat) is fine
    assert not rec.contact(0.01, True) and not rec.contact(0.011, False)
    assert not rec.contact(0.5, False)
    t, hit = 1.0, False
    for _ in range(MAX_LIFTOFFS + 1):
        hit = rec.contact(t, True) or rec.contact(t + 1e-3, False)
        t += 0.5 * CHATTER_WINDOW / MAX_LIFTOFFS
    assert hit and "chatter" in rec.reason and rec.diverged_at is not None


def test_braking_quarter_vehicle_in_process(tmp_path):
    """Braking at 1.5 m/s^2 over a corrugation: the master drives the track's speed."""
    from wheelrail_ros.model.braking import cosimulate_braking, monolithic_braking
    from wheelrail_ros.model.excitation import Sine
    from wheelrail_ros.model.speed_profile import SpeedProfile
    from wheelrail_ros.model.speed_simulation import speed_rows

    model = parameters.preset("uic60")
    cheap = dataclasses.replace(CHEAP, memory=0.03)
    profile = SpeedProfile.constant_acceleration(24.0, -1.5, 0.1)
    rows = speed_rows(model.track, cheap, (0.0,), profile.range(0.1), cache_dir=tmp_path)
    corrugation = Sine(wavelength=0.06, amplitude=12e-6)
    kw = dict(speed=profile, excitation=corrugation, contact=model.contact)
    ref = monolithic_braking(rows, VEHICLE, 0.1, **kw)
    assert ref.stable and ref.force.max() > 1.03 * VEHICLE.static_load
    errors = []
    for sub in (8, 1):
        run = cosimulate_braking(rows, VEHICLE, 0.1, sub * DT, coupling="wheel", **kw)
        errors.append(run.error_against(ref))
    assert errors[1] < errors[0] < 1e-3
    # the contact point went where the profile says, x = V0 t + a t^2 / 2, to the stepper's
    # trapezoid from the last step's chord speed: a dt^2 / 4 per communication step
    from wheelrail_ros.model.bogie_coupling import StepperTrack, run_master
    from wheelrail_ros.model.braking import PythonQuarter

    track = StepperTrack(rows, parameters.Wheel(VEHICLE.unsprung_mass, VEHICLE.static_load),
                         model.contact, True, corrugation, initial_speed=24.0)  # fmt: skip
    side = PythonQuarter(VEHICLE, 4 * DT, True, track.stepper.wheel_displacement)
    run_master(track, side, VEHICLE.static_load, 250, 4, 4 * DT, coupling="wheel",
               order="jacobi", speed=lambda t: float(profile.speed(t)))  # fmt: skip
    chord = 250 * 1.5 * DT**2 / 4
    assert abs(track.stepper.lead_position - (24.0 * 0.1 - 0.75 * 0.1**2)) < 1.01 * chord
    with pytest.raises(ValueError, match="outside the range"):
        cosimulate_braking(rows, VEHICLE, 0.1, DT,
                           speed=SpeedProfile.constant_acceleration(24.0, -3.0, 0.1))  # fmt: skip
    with pytest.raises(ValueError, match="ends at 0.1 s, before the end of the run"):
        cosimulate_braking(rows, VEHICLE, 0.2, DT, speed=profile)
