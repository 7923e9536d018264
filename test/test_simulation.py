"""Batch simulations (section 5.2): the paper's figures, the summary, spectrum and files.

The paper-figure tests use the default Green matrix (24 m/s, dt 25 us, T 0.1 s,
band limit 2872 Hz, df 2 Hz, 16 nodes: 1000 x 4001), computed once per session
(~12 s) through the cache in a session temporary directory; every other test
uses a CHEAP matrix (dt 0.1 ms, T 50 ms, 2000 Hz, df 4 Hz, 10 nodes; ~1 s).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os

import numpy as np
import pytest

from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters
from wheelrail_ros.model import simulation as sim
from wheelrail_ros.model.stepper import Stepper

CHEAP = gm.GreenMatrixSettings(speed=24, dt=1e-4, memory=0.05, fmax_hz=2000, df_hz=4, nodes=10)
P0 = 100e3
N_BAY = 250
FUNDAMENTAL = 24 / 0.6  # V / d = 40 Hz


@pytest.fixture(scope="module")
def model():
    return parameters.preset("uic60")


@pytest.fixture(scope="module")
def cheap(model):
    return gm.compute_green_matrix(model.track, CHEAP)


@pytest.fixture(scope="module")
def default_matrix(model, tmp_path_factory):
    # One computation per test session: the cache lives in the session's base
    # temporary directory, shared by every module that asks for it.
    cache = tmp_path_factory.getbasetemp() / "wheelrail-cache"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("WHEELRAIL_CACHE_DIR", str(cache))
        matrix, path = gm.cached_green_matrix(model.track, gm.GreenMatrixSettings())
    assert path.parent == cache
    return matrix


def run(matrix, model, duration, excitation=None, **kw):
    return sim.simulate(matrix, model.wheel, model.contact, duration, excitation, **kw)


# ------------------------------------------------------------------ the paper's figures


def test_paper_steady_state_rms(default_matrix, model):
    # Section 5.2.1: effective dynamic force 0.765 kN at 24 m/s on a smooth rail.
    # Measured: 757.81 N (-0.94 %) over 16 bays (0.1 .. 0.5 s, preloaded start);
    # 757.59 N over 12 bays (0.2 .. 0.5 s) after the paper's rest start.
    for initial in ("preloaded", "rest"):
        s = run(default_matrix, model, 0.5, initial=initial).summary()
        assert s["force_rms_dynamic_n"] == pytest.approx(765.0, rel=0.05), (initial, s)
        assert s["force_mean_n"] == pytest.approx(P0, rel=1e-6)
        assert s["bays"] == (16 if initial == "preloaded" else 12)
        assert s["contact_loss_s"] == []
        # The force is smallest above a sleeper (the paper's Fig. 21).
        assert 97.0e3 < s["force_min_n"] < 98.5e3 and 100.5e3 < s["force_max_n"] < 101.5e3


def test_paper_wheel_flat_peak(default_matrix, model):
    # Section 5.2.3, Fig. 27: 0.35 mm x 60 mm at mid span, 24 m/s: 196.5 kN.
    # Measured: 196.568 kN (+0.03 %) at t = 0.2635 s, no loss of contact.
    flat = ex.Indentation(depth=0.35e-3, length=0.06, centre=0.3 + 0.6 * 10)
    result = run(default_matrix, model, 0.35, flat)
    s = result.summary()
    assert s["peak_force_n"] == pytest.approx(196.5e3, rel=0.05)
    assert s["contact_loss_s"] == [] and s["impacts"] == []
    # The impact follows the flat: after its deepest point (x = 6.3 m at 0.2625 s).
    assert 0.2625 < s["peak_time_s"] < 0.2625 + 0.03 / 24 + 2e-3


# ------------------------------------------------------------------ the summary


@pytest.mark.parametrize("duration", [0.3, 0.3123, 0.0751])
def test_auto_window_is_whole_bays_ending_at_the_end(cheap, model, duration):
    result = run(cheap, model, duration)
    s = result.summary()
    start, end = s["window_s"]
    assert end == pytest.approx(result.duration_s, abs=1e-15)
    assert isinstance(s["bays"], int) and s["bays"] >= 1
    assert (end - start) == pytest.approx(s["bays"] * 0.025, abs=1e-12)
    assert start >= CHEAP.memory - 1e-12  # the preloaded transient (T) is skipped
    assert start - CHEAP.memory < 0.025  # ... and no more than one bay beyond it
    sl, _, _ = result.window_slice()
    assert result.force_n[sl].size == s["bays"] * N_BAY
    p = result.force_n[sl]
    assert s["force_mean_n"] == p.mean()
    assert s["force_rms_dynamic_n"] == pytest.approx(np.std(p), rel=1e-12)
    assert s["force_min_n"] == p.min() and s["force_max_n"] == p.max()
    assert s["peak_force_n"] == result.force_n.max()


def test_rest_start_skips_the_paper_transient(cheap, model):
    result = run(cheap, model, 0.3, initial="rest")
    assert result.transient_s == sim.REST_TRANSIENT_S == 0.2
    s = result.summary()
    assert s["window_s"][0] == pytest.approx(0.2) and s["bays"] == 4
    # The transient itself: a step load on the wheel, overshoot ~1.5 P0.
    assert s["peak_force_n"] > 140e3 and s["peak_time_s"] < 0.02


def test_too_short_for_one_bay_shrinks_the_window(cheap, model, caplog):
    result = run(cheap, model, 0.07)  # 0.05 s transient + 0.025 s bay needs 0.075 s
    with caplog.at_level("WARNING", logger="wheelrail_ros.simulation"):
        s = result.summary()
    # The whole bays of the run (2, ending at its end), with a warning saying so.
    assert s["window_s"] == [pytest.approx(0.02), pytest.approx(0.07)] and s["bays"] == 2
    assert "shrinks" in caplog.text and "transient" in caplog.text
    f, _ = sim.force_spectrum(result)
    assert f.size > 1
    # An explicit window still works.
    assert result.summary(window=(0.0, 0.07))["window_s"] == [0.0, 0.07]


def test_window_override(cheap, model):
    result = run(cheap, model, 0.3)
    s = result.summary(window=(0.1, 0.2))
    assert s["window_s"] == [0.1, 0.2] and s["bays"] == 4
    p = result.force_n[(result.time_s > 0.1 + 1e-9) & (result.time_s <= 0.2 + 1e-9)]
    assert p.size == 1000
    assert s["force_mean_n"] == pytest.approx(p.mean(), rel=1e-15)
    assert s["force_rms_dynamic_n"] == pytest.approx(p.std(), rel=1e-12)
    # A steady state is periodic per bay: whole-bay windows give the same RMS, up to
    # the decaying 62 Hz wheel/track transient of the start (measured with this
    # matrix: 759.35 N over 0.1-0.2 s, 759.73 over 0.2-0.3 s, 759.7216 from 0.5 s).
    late = result.summary(window=(0.2, 0.3))["force_rms_dynamic_n"]
    other = result.summary(window=(0.175, 0.275))["force_rms_dynamic_n"]
    assert other == pytest.approx(late, rel=1e-4)
    assert s["force_rms_dynamic_n"] == pytest.approx(late, rel=1e-3)
    assert result.summary(window=(0.1, 0.11))["bays"] == pytest.approx(0.4)
    for bad, message in [
        ((0.2, 0.1), "less than its end"),
        ((0.0, 0.4), "outside the run"),
        ((-0.1, 0.1), "outside the run"),
        ((0.1, 0.1001), "fewer than 2 samples"),
        ((math.nan, 0.1), "finite"),
        ((0.1,), "window must be"),
    ]:
        with pytest.raises(ValueError, match=message):
            result.summary(window=bad)


def _synthetic(force, dt=1e-4):
    n = force.size
    t = (1 + np.arange(n)) * dt
    zeros = np.zeros(n)
    return sim.SimulationResult(
        time_s=t, position_m=24 * t, roughness_m=zeros, force_n=np.asarray(force, float),
        wheel_displacement_m=zeros, rail_displacement_m=zeros,
        sleeper_displacement_m=np.full(n, np.nan), iterations=zeros, speed_m_s=24.0,
        dt_s=dt, memory_s=0.05, bay_m=0.6, start_m=0.0, initial="preloaded",
        coupling="wheel", contact_law="hertz", sleeper=False, wheel_mass_kg=550.0,
        static_load_n=P0, hertz_constant=11.86e10, linear_stiffness_n_per_m=None,
        excitation="synthetic", track_sha256="-", green=CHEAP,
    )  # fmt: skip


def test_contact_loss_intervals_and_impacts_synthetic():
    p = np.full(2000, P0)
    p[100:120] = 0.0  # 20 samples: t = 0.0101 .. 0.0120, contact again at 0.0121
    p[125] = 3e5  # an impact 0.5 ms after: inside the 10 ms window
    p[500] = 0.0  # a single-sample loss: t = 0.0501, contact again at 0.0502
    p[601] = 2.5e5  # 10 ms after that: the window's last sample (t = 0.0602)
    p[1990:] = 0.0  # a loss that lasts to the end of the run
    r = _synthetic(p)
    loss = r.contact_loss()
    assert len(loss) == 3
    np.testing.assert_allclose(loss[0], [0.0101, 0.0121], atol=1e-15)
    np.testing.assert_allclose(loss[1], [0.0501, 0.0502], atol=1e-15)
    np.testing.assert_allclose(loss[2], [0.1991, 0.2], atol=1e-15)
    impacts = r.impacts()  # the last loss never ends: no impact
    assert len(impacts) == 2
    assert impacts[0] == {"time_s": pytest.approx(0.0126), "force_n": 3e5}
    assert impacts[1] == {"time_s": pytest.approx(0.0602), "force_n": 2.5e5}
    p2 = p.copy()
    p2[602] = 4e5  # just beyond the 10 ms window: not this loss's impact
    assert _synthetic(p2).impacts()[1]["force_n"] == 2.5e5
    s = r.summary(window=(0.1, 0.15))
    assert s["contact_loss_s"] == loss  # over the whole run, not the window
    assert s["force_min_n"] == P0
    assert _synthetic(np.full(100, P0)).contact_loss() == []


def test_contact_loss_in_a_simulation(cheap, model):
    # The paper's Fig. 30 case (1.5 mm x 120 mm flat at mid span): two losses.
    flat = ex.Indentation(depth=1.5e-3, length=0.12, centre=2.1)
    r = run(cheap, model, 0.15, flat)
    loss = r.contact_loss()
    assert len(loss) == 2
    for (a, b), impact in zip(loss, r.impacts(), strict=True):
        inside = (r.time_s >= a - 1e-9) & (r.time_s < b - 1e-9)
        assert np.all(r.force_n[inside] == 0.0)
        assert np.all(r.force_n[~inside & (r.time_s > a - 0.01) & (r.time_s < b + 0.01)] >= 0)
        assert b <= impact["time_s"] <= b + 0.01 and impact["force_n"] > P0
    assert np.count_nonzero(r.force_n == 0.0) == round(sum(b - a for a, b in loss) / CHEAP.dt)


# ------------------------------------------------------------------ spectrum


def test_spectrum_peaks_at_sleeper_passing_harmonics(cheap, model):
    result = run(cheap, model, 0.3)
    f, a = sim.force_spectrum(result)
    s = result.summary()
    assert f[1] == pytest.approx(FUNDAMENTAL / s["bays"])  # bins of 1 / window
    harmonic = np.isclose(np.mod(f + 1e-9, FUNDAMENTAL), 0.0, atol=1e-6)
    # A periodic steady state over whole bays has no leakage off the harmonics; what
    # is left is the decaying 62 Hz transient of the start. Measured: 7.8 N (at 64 Hz)
    # for this 0.3 s run, 2.1 N for 1 s, against 806 N at 40 Hz.
    assert a[~harmonic].max() < 1.5e-2 * a.max()
    top = f[np.argsort(a)[::-1][:10]]
    assert np.all(np.isclose(top / FUNDAMENTAL, np.round(top / FUNDAMENTAL)))
    # Measured (40 Hz harmonics): 806 N at 40 Hz, then 366 N at 240 Hz: the
    # wheel/rail resonance near 240 Hz (section 5.2.1).
    assert f[np.argmax(a)] == pytest.approx(40.0)
    near_240 = (f > 150) & (f < 330)
    assert f[near_240][np.argmax(a[near_240])] == pytest.approx(240.0)
    # Parseval: the amplitudes carry the whole variance.
    rms = s["force_rms_dynamic_n"]
    assert np.sqrt(0.5 * np.sum(a[1:-1] ** 2) + a[-1] ** 2) == pytest.approx(rms, rel=1e-9)


def test_spectrum_amplitude_is_calibrated():
    t = (1 + np.arange(1000)) * 1e-4
    r = _synthetic(P0 + 500.0 * np.cos(2 * np.pi * 80.0 * t + 0.3))
    f, a = sim.force_spectrum(r, window=(0.0, 0.1))
    assert f[np.argmax(a)] == pytest.approx(80.0)
    assert a.max() == pytest.approx(500.0, rel=1e-9)
    assert a[0] == pytest.approx(0.0, abs=1e-9)


# ------------------------------------------------------------------ simulate itself


def test_simulate_equals_the_stepper(cheap, model):
    # Chunked advance (4000 steps per chunk) is bitwise the single advance.
    bump = ex.Indentation(depth=0.35e-3, length=0.06, centre=2.1)
    result = run(cheap, model, 0.95, bump, sleeper=True)
    stepper = Stepper(cheap, model.wheel, model.contact, initial="preloaded", sleeper=True)
    direct = stepper.advance(9500, excitation=bump)
    np.testing.assert_array_equal(result.force_n, direct["force"])
    np.testing.assert_array_equal(result.sleeper_displacement_m, direct["sleeper_displacement"])
    np.testing.assert_array_equal(result.time_s, direct["time"])
    assert result.n_steps == 9500 and result.duration_s == pytest.approx(0.95)


def test_one_wheel_of_simulate_vehicle_is_simulate(cheap, model):
    # The N-wheel batch run with one wheel is the one-wheel run: the same band-limited
    # random roughness (not its sinusoids beyond the matrix's band), the same histories.
    from wheelrail_ros.model import vehicle_green, vehicle_simulation

    exc = ex.parse("random:spectrum=iso3095-2013-limit,seed=3") + ex.Indentation(
        depth=0.35e-3, length=0.06, centre=0.9
    )
    one = run(cheap, model, 0.06, exc, start=0.3)
    (w,) = vehicle_simulation.simulate_vehicle(
        vehicle_green.single_wheel(cheap), model.wheel, model.contact, 0.06, exc, start=0.3
    ).wheels
    assert w.excitation == one.excitation and w.roughness_m.std() > 1e-6
    for key in ("position_m", "roughness_m", "force_n", "rail_displacement_m"):
        np.testing.assert_allclose(getattr(w, key), getattr(one, key), rtol=1e-12, atol=0)


def test_simulate_vehicle_stops_at_a_divergence(cheap, model):
    # A contact far too stiff for the time step chatters: the N-wheel run stops there
    # like the one-wheel run, with the histories up to the step before.
    hard = dataclasses.replace(model.contact, hertz_constant=1e18)
    from wheelrail_ros.model import vehicle_green, vehicle_simulation

    flat = ex.Indentation(depth=0.35e-3, length=0.06, centre=0.6)
    with pytest.raises(sim.DivergenceError, match="contact chatter") as one:
        sim.simulate(cheap, model.wheel, hard, 0.08, flat, start=0.3)
    with pytest.raises(sim.DivergenceError, match="contact chatter") as info:
        vehicle_simulation.simulate_vehicle(
            vehicle_green.single_wheel(cheap), model.wheel, hard, 0.08, flat, start=0.3
        )
    assert info.value.time_s == pytest.approx(one.value.time_s, abs=1e-12)
    part = info.value.result
    assert part.time_s[-1] < info.value.time_s and part.n_steps == one.value.result.n_steps
    np.testing.assert_allclose(part.force_n, one.value.result.force_n, rtol=1e-12, atol=1e-6)


def test_progress_and_step_count(cheap, model):
    calls = []
    result = run(cheap, model, 1.0, progress=lambda stage, x: calls.append((stage, x)))
    assert result.n_steps == 10000
    fractions = [x for _, x in calls]
    assert fractions[0] == 0.0 and fractions[-1] == 1.0 and len(calls) >= 3
    assert fractions == sorted(fractions) and {s for s, _ in calls} == {"simulate"}
    assert run(cheap, model, 0.00012).n_steps == 1  # round(duration / dt)


@pytest.mark.parametrize(
    ("duration", "message"),
    [
        (0.0, "finite and > 0"),
        (-0.1, "finite and > 0"),
        (math.nan, "finite and > 0"),
        (math.inf, "finite and > 0"),
        ("abc", "number of seconds"),
        (4e-5, r"shorter than one time step dt = 0\.0001 s"),
        (1e4, "more than"),
    ],
)
def test_bad_durations(cheap, model, duration, message):
    with pytest.raises(ValueError, match=message):
        run(cheap, model, duration)


def test_excitation_errors_come_before_any_step(cheap, model, tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("x_m,z_m\n0.0,0.0\n1.0,1e-5\n")
    profile = ex.Profile.from_csv(path)
    calls = []
    with pytest.raises(ex.ExcitationError, match=r"outside the profile \[0, 1\] m"):
        run(cheap, model, 0.1, profile, progress=lambda s, x: calls.append(x))
    assert calls == []
    assert run(cheap, model, 0.04, profile).summary(window=(0, 0.04))["force_max_n"] > 0
    with pytest.raises(ValueError, match="multiple of the step"):
        run(cheap, model, 0.1, start=0.001)


def test_excitations_add(cheap, model):
    a = ex.Sine(wavelength=0.1, amplitude=5e-6)
    b = ex.Indentation(depth=0.2e-3, length=0.05, centre=1.5)
    both = run(cheap, model, 0.1, [a, b])
    summed = run(cheap, model, 0.1, a + b)
    np.testing.assert_array_equal(both.force_n, summed.force_n)
    np.testing.assert_allclose(both.roughness_m, a(both.position_m) + b(both.position_m))
    assert "Sine" in both.excitation and "Indentation" in both.excitation


def test_preloaded_start_sits_on_the_rail_surface(cheap, model):
    # A corrugation that is at its deepest at the start: the preloaded wheel
    # starts on the surface, so the first force is still ~P0 (without z_r(start)
    # in z_w(0) the contact would start 20 um too open: P ~ 0.5 P0).
    bump = ex.Sine(wavelength=0.5, amplitude=20e-6, phase=math.pi / 2)
    r = run(cheap, model, 0.01, bump)
    assert r.force_n[0] == pytest.approx(P0, rel=0.02)


def test_displacement_coupling_and_linear_law(cheap, model):
    bump = ex.Indentation(depth=0.35e-3, length=0.06, centre=1.5)
    a = run(cheap, model, 0.1, bump)
    b = run(
        cheap, model, 0.1, bump, coupling="displacement", wheel_displacement=a.wheel_displacement_m
    )
    assert np.abs(a.force_n - b.force_n).max() < 1e-9 * P0
    with pytest.raises(ValueError, match="needs wheel_displacement"):
        run(cheap, model, 0.1, coupling="displacement")
    lin = run(cheap, model, 0.1, contact_law="linear")
    assert lin.linear_stiffness_n_per_m == pytest.approx(1.68e9, rel=2e-3)
    assert run(cheap, model, 0.01).linear_stiffness_n_per_m is None
    # A time-varying static load (callable of t, x) shifts the mean force.
    heavier = run(cheap, model, 0.3, static_load=lambda t, x: np.full(t.shape, 1.1 * P0))
    assert heavier.summary()["force_mean_n"] == pytest.approx(1.1 * P0, rel=1e-4)


# ------------------------------------------------------------------ files


def test_csv_round_trip(cheap, model, tmp_path):
    result = run(cheap, model, 0.05, ex.Sine(wavelength=0.1, amplitude=1e-6), sleeper=True)
    path = tmp_path / "out.csv"
    result.save_csv(path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == list(sim.ARRAYS)  # names carry the units: _s, _m, _n
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (500, 7)
    for k, name in enumerate(sim.ARRAYS):
        np.testing.assert_array_equal(data[:, k], getattr(result, name), err_msg=name)
    # Without the sleeper, no column of NaN.
    run(cheap, model, 0.01).save_csv(path)
    assert "sleeper" not in path.read_text().splitlines()[0]


def test_npz_round_trip(cheap, model, tmp_path):
    result = run(cheap, model, 0.05, ex.Indentation(0.1e-3, 0.05, 0.6), initial="rest")
    path = tmp_path / "out.npz"
    result.save_npz(path)
    with np.load(path, allow_pickle=False) as npz:  # no object arrays anywhere
        assert all(npz[k].dtype != object for k in npz.files)
        meta = json.loads(str(npz["metadata_json"]))
    assert meta["format"] == sim.FORMAT_NAME and meta["initial"] == "rest"
    assert meta["green"] == dataclasses.asdict(CHEAP) and meta["n_steps"] == 500
    back = sim.SimulationResult.load_npz(path)
    for name in (*sim.ARRAYS, "iterations"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name), err_msg=name)
    for f in dataclasses.fields(result):
        if f.name not in (*sim.ARRAYS, "iterations"):
            assert getattr(back, f.name) == getattr(result, f.name), f.name
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.zeros(3))
    with pytest.raises(ValueError, match="not a wheelrail_ros simulation"):
        sim.SimulationResult.load_npz(foreign)
    assert os.path.getsize(path) > 0
