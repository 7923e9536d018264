"""A speed that changes (issue 20): the row providers, the profile and the command line.

Cheap tables as in test_multi_wheel.py (dt 0.1 ms, memory 50 ms, band 2000 Hz, 10 nodes).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _speed_helpers import braking_errors

from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import green_table as gt
from wheelrail_ros.model import parameters
from wheelrail_ros.model import speed_profile as sp
from wheelrail_ros.model import speed_rows as sr
from wheelrail_ros.model import speed_simulation as ssim
from wheelrail_ros.model import stepper as st
from wheelrail_ros.model import vehicle_green as vg
from wheelrail_ros.model import vehicle_simulation as vsim
from wheelrail_ros.model import vehicle_stepper as vs
from wheelrail_ros.model._weights import default_weights

CHEAP = gm.GreenMatrixSettings(speed=25, dt=1e-4, memory=0.05, fmax_hz=2000, df_hz=4, nodes=10)


@pytest.fixture(scope="module")
def model():
    return parameters.preset("uic60")


@pytest.fixture(scope="module")
def table(model):
    # Reach for two wheels 2.5 m apart at up to 30 m/s over the 50 ms memory.
    s = CHEAP
    return gt.compute_green_table(model.track, s.dt, s.memory, s.fmax_hz, s.df_hz, s.nodes, 4.6)


@pytest.mark.parametrize("blocks", [(), sr.DEFAULT_BLOCKS])
def test_constant_speed_through_the_speed_rows_is_the_stepper(model, table, blocks):
    # 25 m/s is a grid speed and its steps of 2.5 mm lie on a grid of 240 rows per bay:
    # the rows are the constant-speed matrix's.
    green = gm.compute_green_matrix(model.track, CHEAP, table=table)
    exc = ex.Sine(wavelength=0.06, amplitude=10e-6) + ex.Indentation(
        depth=0.35e-3, length=0.06, centre=1.5
    )
    a = st.Stepper(green, model.wheel, model.contact, initial="preloaded", start=0.3)
    ra = a.advance(1200, excitation=exc)
    rows = sr.SpeedRows(table, (0.0,), [20.0, 25.0, 30.0], rows_per_bay=240, blocks=blocks,
                        weights="exact")  # fmt: skip
    b = vs.VehicleStepper(rows, model.wheel, model.contact, initial="preloaded", start=0.3,
                          speed=25.0)  # fmt: skip
    rb = b.advance(1200, excitation=exc, speed=np.full(1200, 25.0))
    assert ra["force"].max() > 1.2e5  # the indentation hits
    for key in ("force", "wheel_displacement", "rail_displacement"):
        np.testing.assert_allclose(rb[key][:, 0], ra[key], rtol=1e-12, atol=1e-12 * 1e5)


@pytest.mark.parametrize("offsets", [(0.0,), (0.0, 2.5)])
def test_simulate_speed_at_constant_speed_is_simulate_vehicle(model, table, offsets):
    # The two batch paths share the run and the result: at a constant grid speed whose
    # steps lie on the rows' grid, every history, setting and statistic is the same.
    green = gm.compute_green_matrix(model.track, CHEAP, table=table)
    vehicle = vg.single_wheel(green) if len(offsets) == 1 else vg.compute_vehicle_green(
        green, offsets)  # fmt: skip
    rough = ex.Sine(wavelength=0.06, amplitude=10e-6)
    hit = len(offsets) - 1  # the last wheel has a flat, met at its own contact position
    own = {hit: ex.Indentation(depth=0.35e-3, length=0.06, centre=1.2 - offsets[hit])}
    a = vsim.simulate_vehicle(vehicle, model.wheel, model.contact, 0.06, rough, own, start=0.3)
    # The weights of simulate_vehicle's rows (the default): with shaped16 in both, the
    # forces agree to 3e-14 too (measured with the default flipped).
    rows = sr.SpeedRows(table, offsets, [20.0, 25.0, 30.0], rows_per_bay=240,
                        weights=default_weights(CHEAP.dt))  # fmt: skip
    flat = sp.SpeedProfile.constant_acceleration(25.0, 0.0, 0.06)
    b = ssim.simulate_speed(rows, model.wheel, model.contact, flat, 0.06, rough, own, start=0.3)
    assert a.offsets == b.offsets and a.defects is None and b.defects is None
    assert a.wheels[hit].force_n.max() > 1.2e5  # the flat hits
    for wa, wb in zip(a.wheels, b.wheels, strict=True):
        np.testing.assert_array_equal(wa.time_s, wb.time_s)
        np.testing.assert_allclose(wb.position_m, wa.position_m, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wb.roughness_m, wa.roughness_m, rtol=0, atol=1e-15)
        for key in ("force_n", "wheel_displacement_m", "rail_displacement_m"):
            np.testing.assert_allclose(getattr(wb, key), getattr(wa, key), rtol=1e-12,
                                       atol=1e-12 * np.abs(getattr(wa, key)).max())  # fmt: skip
        meta_a, meta_b = wa.metadata(), wb.metadata()
        assert meta_a["green"] == {**meta_b["green"], "speed": 25}  # the mean of 25.0s
        meta_a.pop("green"), meta_b.pop("green")
        assert meta_b == meta_a
        np.testing.assert_array_equal(wb.speed_history_m_s, 25.0)
    sa, sb = a.summary(), b.summary()
    for key in ("force_min_n", "force_max_n", "force_mean_n", "force_rms_dynamic_n"):
        assert sb[key] == pytest.approx(sa[key], rel=1e-12)
    assert (sb["window_s"], sb["bays"], sb["peak_wheel"]) == (
        sa["window_s"], sa["bays"], sa["peak_wheel"])  # fmt: skip


@pytest.mark.parametrize("offsets", [(0.0,), (0.0, 2.5)])
def test_exact_and_quasi_static_routes_agree_on_a_hard_case(model, table, offsets):
    # Braking at 10 m/s^2 from 30 m/s over a 27 mm corrugation: ~1.1 kHz, the
    # pinned-pinned resonance. The exact rows g(x_n, x_{n-m}, m dt) from the table are the
    # reference; docs/variable_speed.md states the bounds checked here.
    dyn, err = braking_errors(model, table, offsets, {
        name: lambda blocks=blocks: sr.SpeedRows(table, offsets, sr.speed_grid(25.0, 30.0, 2.0),
                                                 blocks=blocks)
        for name, blocks in (("quasi-static", ()), ("blocks", sr.DEFAULT_BLOCKS))
    })  # fmt: skip
    assert np.all(dyn > 5e3)  # a strongly excited run
    # Measured: one wheel 0.39 % and 0.11 %; two wheels 0.13 % / 0.085 % and 0.12 % / 0.06 %.
    assert np.all(err["blocks"] < 2e-3) and np.all(err["quasi-static"] < 1e-2)
    if len(offsets) == 1:  # the blocks remove most of the quasi-static error a t^2 / 2
        assert err["blocks"][0] < 0.5 * err["quasi-static"][0]


def test_speeds_given_over_several_calls_integrate_as_one_call(model, table):
    # The trapezoid of each call starts from the last speed given, not the last step's
    # chord: otherwise the contact point drifts a dt^2/4 per call under a constant a.
    rows = sr.SpeedRows(table, (0.0,), [20.0, 30.0], rows_per_bay=240, weights="exact")
    speed = 28.0 - 40.0 * CHEAP.dt * np.arange(1, 401)  # -40 m/s^2
    one = vs.VehicleStepper(rows, model.wheel, model.contact, start=0.3, speed=28.0)
    r1 = one.advance(400, speed=speed)
    many = vs.VehicleStepper(rows, model.wheel, model.contact, start=0.3, speed=28.0)
    parts = [many.advance(4, speed=speed[k : k + 4]) for k in range(0, 400, 4)]
    x = np.concatenate([p["position"][:, 0] for p in parts])
    np.testing.assert_allclose(x, r1["position"][:, 0], rtol=0, atol=1e-12)
    force = np.concatenate([p["force"][:, 0] for p in parts])
    np.testing.assert_allclose(force, r1["force"][:, 0], rtol=1e-10)
    assert many.current_speed == pytest.approx(speed[-1], abs=1e-12)


def test_speed_range_is_enforced(model, table):
    rows = sr.SpeedRows(table, (0.0,), [20.0, 22.0], blocks=())
    s = vs.VehicleStepper(rows, model.wheel, model.contact, speed=21.0)
    with pytest.raises(ValueError, match=r"speed 23 m/s at step 3 .* outside the range"):
        s.advance(speed=[21.0, 22.0, 23.0])
    assert s.n_steps == 0  # nothing was advanced
    s.advance(speed=[21.0, 22.0, 21.5])
    assert s.n_steps == 3 and abs(s.current_speed - 21.5) < 1e-9  # the last speed given
    with pytest.raises(ValueError, match="outside the range"):
        vs.VehicleStepper(rows, model.wheel, model.contact, speed=25.0)


def test_profile_and_window_by_time():
    p = sp.SpeedProfile.constant_acceleration(30.0, -2.0, 2.0)
    t = np.array([0.0, 0.5, 2.0])
    np.testing.assert_allclose(p.distance(t), 30.0 * t - t**2, rtol=1e-14)
    assert p.range(2.0) == (26.0, 30.0)
    with pytest.raises(sp.SpeedProfileError, match="stops at t = 15 s"):
        sp.SpeedProfile.constant_acceleration(30.0, -2.0, 16.0)
    # At constant speed the window by bays passed is the constant-speed window.
    dt, d, v = 1e-4, 0.6, 25.0
    times = (1 + np.arange(3000)) * dt
    first, when, bays = sp.bay_window(times, 0.3 + v * times, 0.3, d, 0.05)
    assert bays == 10 and first == 3000 - 10 * 240 and abs(when - first * dt) < 1e-12
    # Braking: the window starts where the wheel was 'bays' bays behind its last position.
    x = 30.0 * times - times**2
    first, when, bays = sp.bay_window(times, x, 0.0, d, 0.05)
    end = x[-1]
    assert bays == int((end - (30.0 * 0.05 - 0.05**2)) // d)
    assert abs((30.0 * when - when**2) - (end - bays * d)) < 1e-9
    assert times[first] > when >= times[first] - dt


# ------------------------------------------------------------------ command line

CHEAP_ARGS = ("--dt", "1e-4", "--memory", "0.05", "--fmax", "2000", "--df", "4", "--nodes", "10")


def _script() -> str:
    exe = Path(sys.executable).with_name("wheelrail")
    return str(exe) if exe.exists() else "wheelrail"


def test_cli_acceleration_with_wheels(tmp_path):
    env = {**os.environ, "WHEELRAIL_CACHE_DIR": str(tmp_path)}
    out = subprocess.run(
        [_script(), "simulate", *CHEAP_ARGS, "--speed", "30", "--acceleration", "-2",
         "--duration", "0.2", "--wheels", "0,2.5", "--json", "-q",
         "--excitation", "sine:wavelength=0.06,amplitude=12e-6"],
        capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    # Over the samples t = dt .. 0.2 s.
    assert doc["speed_min_m_s"] == pytest.approx(29.6)
    assert doc["speed_max_m_s"] == pytest.approx(29.9998, abs=1e-9)
    assert [w["offset_m"] for w in doc["wheels"]] == [0.0, 2.5]
    lo, hi = doc["window_s"]
    assert lo >= doc["transient_s"] and hi == pytest.approx(0.2)
    for w in doc["wheels"]:
        assert 9.5e4 < w["force_mean_n"] < 1.05e5 and w["force_rms_dynamic_n"] > 500.0


@pytest.mark.parametrize(
    ("profile", "argv", "needle"),
    [
        (None, ("--speed", "10", "--acceleration", "-40"), "stops at t = 0.25 s"),
        (None, ("--acceleration", "-1", "--green", "x.npz"), "--green holds one speed"),
        (None, ("--acceleration", "1e300"), "--acceleration 1e+300: a Green table for speeds"),
        ("time_s,speed_m_s\n", (), "needs at least 2 rows"),
        ("time_s,speed\n0,20\n1,20\n", (), "missing column speed_m_s"),
        ("time_s,speed_m_s\n0,20\n0.5,21\n0.4,22\n1,20\n", (), "must increase strictly"),
        ("time_s,speed_m_s\n0,20\n0.2,-1\n1,20\n", (), "must be > 0"),
        ("time_s,speed_m_s\n0,20\n0.2,nan\n1,20\n", (), "not finite in row 2"),
        ("time_s,speed_m_s\n0,20\n0.1,20\n", (), "ends at 0.1 s, before the end"),
        ("time_s,speed_m_s\n0,20\n1,x\n", (), "line 3 is not two numbers"),
        ("time_s,speed_m_s\n0,20\n1,20\n", ("--acceleration", "1"), "not both"),
        ("time_s,speed_m_s\n0,20\n1,20\n", ("--speed", "20"), "drop --speed"),
    ],
)
def test_cli_hostile_speed_input(tmp_path, profile, argv, needle):
    env = {**os.environ, "WHEELRAIL_CACHE_DIR": str(tmp_path)}
    extra: tuple[str, ...] = ()
    if profile is not None:
        path = tmp_path / "profile.csv"
        path.write_text(profile)
        extra = ("--speed-profile", str(path))
    out = subprocess.run(
        [_script(), "simulate", *CHEAP_ARGS, "--duration", "0.3", *extra, *argv, "-q"],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert needle in out.stderr and "Traceback" not in out.stderr
    assert out.stderr.count("\n") == 1, out.stderr
