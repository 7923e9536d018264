"""The bogie coupling example: model, monolithic reference, co-simulation, FMU, CLI.

Cheap matrices (dt = 0.1 ms, memory 40 ms, band 2000 Hz); a 0.35 mm x 60 mm dip at
mid span 0.3 m ahead reaches the leading wheel at 12.5 ms and the trailing wheel,
2.5 m behind, at 116.7 ms (24 m/s).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate

from wheelrail_ros.model import bogie as bg
from wheelrail_ros.model import bogie_coupling as bc
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters
from wheelrail_ros.model import vehicle_green as vg
from wheelrail_ros.model.excitation import Indentation
from wheelrail_ros.model.parameters import ParameterError

CHEAP = gm.GreenMatrixSettings(speed=24, dt=1e-4, memory=0.04, fmax_hz=2000, df_hz=4, nodes=10)
DT = CHEAP.dt
BOGIE = bg.Bogie()
P0 = BOGIE.static_load
DIP = Indentation(0.35e-3, 0.06, 0.3)
DURATION = 0.13
SCHEMES = [(c, o) for c in ("wheel", "displacement") for o in ("jacobi", "gauss-seidel")]


@pytest.fixture(scope="module")
def single():
    return gm.compute_green_matrix(parameters.preset("uic60").track, CHEAP)


@pytest.fixture(scope="module")
def green(single, tmp_path_factory):
    return vg.compute_vehicle_green(single, BOGIE.offsets,
                                    cache_dir=tmp_path_factory.mktemp("table"))  # fmt: skip


@pytest.fixture(scope="module")
def reference(green):
    return bc.monolithic_bogie(green, BOGIE, DURATION, DIP)


# ------------------------------------------------------------------ the model


def test_preset_and_static_equilibrium():
    b = bg.load_bogie()
    assert b == BOGIE and b.static_load == pytest.approx(100e3, rel=1e-8)
    assert bg.load_any_vehicle("bogie") == b and bg.load_any_vehicle(None).static_load > 0
    z = np.array([3e-4, 2e-4])  # the wheels at different heights: the frame pitches
    for inside in (True, False):
        a, b_ = bg.system(BOGIE, inside)
        x = bg.static_state(BOGIE, z, inside)
        u = np.concatenate([[1.0], np.ravel(np.column_stack([z, [0, 0]]))]) if inside else \
            np.concatenate([[1.0], BOGIE.static_loads])  # fmt: skip
        np.testing.assert_allclose(a @ x + b_ @ u, 0.0, atol=1e-9)  # at rest
    frame = bg.static_state(BOGIE, z, True)
    np.testing.assert_allclose(BOGIE.wheel_loads(frame, z, [0, 0]), P0, rtol=1e-14)


def test_bounce_and_pitch_frequencies():
    undamped = dataclasses.replace(BOGIE, damping=0.0)
    a, _ = bg.system(undamped, wheel_inside=True)
    w = np.sort(np.abs(np.linalg.eigvals(a).imag))[::2]
    k, half = BOGIE.stiffness, BOGIE.wheelbase / 2
    bounce = np.sqrt(2 * k / BOGIE.frame_mass)
    pitch = np.sqrt(2 * k * half**2 / BOGIE.frame_pitch_inertia)
    np.testing.assert_allclose(w, sorted([bounce, pitch]), rtol=1e-12)


def test_hold_propagator_is_the_ode_solution():
    """Displacement coupling over 20 ms with the forces held: expm against an ODE solver."""
    a, b = bg.system(BOGIE, wheel_inside=False)
    u = np.array([1.0, 1.2 * P0, 0.9 * P0])
    x0 = bg.static_state(BOGIE, [1e-4, 2e-4])
    sol = scipy.integrate.solve_ivp(lambda t, x: a @ x + b @ u, (0, 0.02), x0, rtol=1e-11,
                                    atol=1e-15, method="DOP853")  # fmt: skip
    got = bg.bogie_hold_propagator(BOGIE, 0.02)(x0, u)
    np.testing.assert_allclose(got, sol.y[:, -1], rtol=1e-7, atol=1e-12)
    # a heavier force on the leading wheel pitches the frame nose up (theta < 0)
    assert got[2] < x0[2]


@pytest.mark.parametrize(
    "text,match",
    [
        ("bogie:\n  wheelbase: -1\n", "wheelbase must be finite and > 0"),
        ("bogie:\n  wheelbse: 2\n", "unknown bogie field"),
        ("bogie:\n  damping: .nan\n", "damping must be finite"),
        ("bogie:\n  stiffness: yes\n", "must be a number"),
        ("other: 1\n", "expected a 'vehicle:' .* or 'bogie:' mapping"),
        ("bogie: [\n", "not valid YAML"),
    ],
)
def test_bad_bogie_files(tmp_path, text, match):
    path = tmp_path / "b.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=match):
        bg.load_any_vehicle(path)


# ------------------------------------------------------------------ reference and co-simulation


def test_monolithic_both_wheels_meet_the_dip(reference):
    assert reference.stable and reference.force.shape == (round(DURATION / DT) + 1, 2)
    np.testing.assert_allclose(reference.force[0], P0, rtol=1e-12)  # preloaded
    t = reference.time
    peak = [t[np.argmax(reference.force[:, i])] for i in range(2)]
    assert 0.012 < peak[0] < 0.016 and reference.force[:, 0].max() > 1.5 * P0
    # the trailing wheel meets the same dip L / V later, as hard
    assert peak[1] - peak[0] == pytest.approx(BOGIE.wheelbase / CHEAP.speed, abs=5e-4)
    assert reference.force[:, 1].max() == pytest.approx(reference.force[:, 0].max(), rel=0.05)
    # the leading wheel's dip pitches the frame nose down, the trailing one's nose up
    before = reference.frame_pitch[t < 0.01].mean()
    assert reference.frame_pitch[(t > 0.015) & (t < 0.05)].max() > before
    assert reference.frame_pitch[(t > 0.12)].min() < before


def test_gauss_seidel_at_dt_is_the_monolithic_and_errors_shrink(green, reference):
    run = bc.cosimulate_bogie(green, BOGIE, DURATION, DT, coupling="wheel",
                              order="gauss-seidel", excitation=DIP)  # fmt: skip
    assert run.error_against(reference) == 0.0
    for coupling, order in SCHEMES:
        errors = [bc.cosimulate_bogie(green, BOGIE, DURATION, sub * DT, coupling=coupling,
                                      order=order, excitation=DIP).error_against(reference)
                  for sub in (4, 1)]  # fmt: skip
        assert errors[1] < errors[0], (coupling, order, errors)
        assert errors[1] < (1e-4 if coupling == "wheel" else 5e-2), (coupling, order, errors)


def test_long_displacement_step_is_unstable_wheel_inside_is_not(green, reference):
    bad = bc.cosimulate_bogie(green, BOGIE, DURATION, 4e-3, coupling="displacement",
                              excitation=DIP)  # fmt: skip
    assert not bad.stable and bad.diverged_at_s is not None and bad.reason
    assert np.all(np.isfinite(bad.force)) and bad.error_against(reference) == np.inf
    good = bc.cosimulate_bogie(green, BOGIE, DURATION, 1e-2, coupling="wheel", excitation=DIP)
    assert good.stable and good.error_against(reference) < 0.05


def test_cosimulate_bogie_refuses_bad_arguments(green, single):
    with pytest.raises(ValueError, match="coupling"):
        bc.cosimulate_bogie(green, BOGIE, 0.01, DT, coupling="rigid")
    with pytest.raises(ValueError, match="whole multiple"):
        bc.cosimulate_bogie(green, BOGIE, 0.01, 1.5 * DT)
    with pytest.raises(ValueError, match="offsets"):
        bc.cosimulate_bogie(green, dataclasses.replace(BOGIE, wheelbase=2.4), 0.01, DT)
    with pytest.raises(ValueError, match="offsets"):
        bc.cosimulate_bogie(vg.single_wheel(single), BOGIE, 0.01, DT)


# ------------------------------------------------------------------ the bogie FMU


@pytest.fixture(scope="module")
def bogie_fmu(tmp_path_factory):
    from _fmu_helpers import strict_build  # -Werror on top of the strict C flags

    from wheelrail_ros.fmi.bogie import build_bogie_fmu

    return strict_build(build_bogie_fmu, tmp_path_factory.mktemp("fmu") / "BogieVehicle.fmu",
                        BOGIE)  # fmt: skip


def test_bogie_fmu_validates_and_is_the_exact_hold(bogie_fmu, tmp_path):
    from fmpy import extract
    from fmpy.validation import validate_fmu

    from wheelrail_ros.fmi.bogie import FMUBogie
    from wheelrail_ros.fmi.master import _Slave

    assert validate_fmu(str(bogie_fmu)) == []
    z0 = np.array([1e-4, 2e-4])
    rng = np.random.default_rng(3)
    for coupling in ("displacement", "wheel"):
        inside = coupling == "wheel"
        slave = _Slave(extract(str(bogie_fmu), unzipdir=str(tmp_path / coupling)), coupling)
        fmu = FMUBogie(slave, BOGIE, coupling, z0)
        py = bc.PythonBogie(BOGIE, 1e-3, inside, z0)
        t = 0.0
        for h in (2.5e-5, 1e-3, 1e-3, 0.3, 1e-2):
            py.prop = bg.bogie_hold_propagator(BOGIE, h, inside)
            w = 1e-5 * rng.standard_normal(4)
            for side in (fmu, py):
                if inside:
                    side.set_wheels(z0 + w[:2], w[2:])
                else:
                    side.set_forces([1.1 * P0, 0.8 * P0])
                side.step(t, h)
            t += h
            np.testing.assert_allclose(fmu.frame(), py.frame(), rtol=1e-9, atol=1e-14)
            np.testing.assert_allclose(fmu.loads(), py.loads(), rtol=1e-12)
            np.testing.assert_allclose(fmu.wheels()[0], py.wheels()[0], rtol=1e-9, atol=1e-14)
        slave.close()


def test_bogie_fmu_errors(bogie_fmu, tmp_path):
    from fmpy import extract
    from fmpy.fmi1 import FMICallException

    from wheelrail_ros.fmi.bogie import build_bogie_fmu
    from wheelrail_ros.fmi.master import _Slave

    s = _Slave(extract(str(bogie_fmu), unzipdir=str(tmp_path / "e")), "e")
    with pytest.raises(FMICallException):
        s.set(coupling=3)
    s.set(frame_pitch_inertia=0.0)
    s.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    assert any("frame_pitch_inertia" in m for m in s.messages)
    s.fmu.freeInstance()
    with pytest.raises(ValueError, match="coupling"):
        build_bogie_fmu(tmp_path / "b.fmu", coupling="rigid")
    with pytest.raises(ValueError, match="no such directory"):
        build_bogie_fmu(tmp_path / "missing" / "b.fmu")


@pytest.mark.parametrize("coupling,order", SCHEMES)
def test_fmi_master_with_the_bogie_fmu_equals_in_process(green, bogie_fmu, coupling, order):
    """The bogie FMU in the master loop against the in-process stepper: round-off apart."""
    from wheelrail_ros.fmi.bogie import cosimulate_bogie_fmi

    kw = dict(coupling=coupling, order=order, excitation=DIP)
    a = bc.cosimulate_bogie(green, BOGIE, 0.03, 4e-4, **kw)
    b = cosimulate_bogie_fmi(green, BOGIE, 0.03, 4e-4, track="python", vehicle_fmu=bogie_fmu,
                             **kw)  # fmt: skip
    assert a.stable and b.stable
    assert np.max(np.abs(a.force - b.force)) < 1e-9 * P0
    np.testing.assert_allclose(b.frame_pitch, a.frame_pitch, rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def track_fmu(green, tmp_path_factory):
    from wheelrail_ros.fmi.build import build_fmu

    return build_fmu(green, tmp_path_factory.mktemp("track") / "WheelRailTrack.fmu",
                     wheel=parameters.Wheel(BOGIE.unsprung_mass, P0))  # fmt: skip


@pytest.mark.parametrize("coupling,order", [("wheel", "jacobi"), ("displacement", "gauss-seidel")])
def test_fmi_bogie_on_the_two_wheel_track_fmu(green, bogie_fmu, track_fmu, coupling, order):
    """Both FMUs (fmpy) against the in-process run, and the same divergence."""
    from wheelrail_ros.fmi.bogie import cosimulate_bogie_fmi

    kw = dict(coupling=coupling, order=order, excitation=DIP)
    a = bc.cosimulate_bogie(green, BOGIE, 0.03, 4e-4, **kw)
    b = cosimulate_bogie_fmi(green, BOGIE, 0.03, 4e-4, track_fmu=track_fmu,
                             vehicle_fmu=bogie_fmu, **kw)  # fmt: skip
    assert a.stable and b.stable and a.force.max() > 1.5 * P0
    assert np.max(np.abs(a.force - b.force)) < 1e-9 * P0
    np.testing.assert_allclose(b.rail_displacement, a.rail_displacement, rtol=0, atol=1e-13)
    if coupling == "displacement":
        kw["order"] = "jacobi"
        bad = bc.cosimulate_bogie(green, BOGIE, DURATION, 4e-3, **kw)
        badf = cosimulate_bogie_fmi(green, BOGIE, DURATION, 4e-3, track_fmu=track_fmu,
                                    vehicle_fmu=bogie_fmu, **kw)  # fmt: skip
        assert not bad.stable and not badf.stable
        assert badf.diverged_at_s == pytest.approx(bad.diverged_at_s)
        assert "gap" in bad.reason and "gap" in badf.reason


# ------------------------------------------------------------------ wheelrail cosim --vehicle bogie


def _cosim(cache, *argv):
    """Run the installed ``wheelrail cosim`` as a user would."""
    env = {**os.environ, "WHEELRAIL_CACHE_DIR": str(cache)}
    return subprocess.run([str(Path(sys.executable).parent / "wheelrail"), "cosim", *argv],
                          capture_output=True, text=True, timeout=300, env=env)  # fmt: skip


def test_cli_bogie_json(single, tmp_path):
    path = tmp_path / "cheap.npz"
    single.save(path)
    r = _cosim(tmp_path, "--vehicle", "bogie", "--green", str(path), "--case", "flat",
               "--coupling", "wheel", "--step", "1e-4", "--step", "1e-3", "--duration", "0.1",
               "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["vehicle"] == "bogie" and [w["offset_m"] for w in doc["wheels"]] == [0.0, 2.5]
    assert doc["reference"]["max_force_N"] > 1.2 * P0
    assert [run["stable"] for run in doc["runs"]] == [True, True]
    assert doc["runs"][0]["error"] < doc["runs"][1]["error"] < 0.05
    for argv, match in [
        (["--step", "1.5e-4"], "whole multiple"),
        (["--memory", "0.1"], "--memory"),
        (["--duration", "1e-5"], "shorter than a step"),
    ]:
        r = _cosim(tmp_path, "--vehicle", "bogie", "--green", str(path), *argv)
        assert r.returncode == 2 and match in r.stderr, r.stderr
        errors = [line for line in r.stderr.splitlines() if "error:" in line]
        assert len(errors) == 1 and "Traceback" not in r.stderr  # (and cache log lines)
    r = _cosim(tmp_path, "--vehicle", str(tmp_path / "none.yaml"))
    assert r.returncode == 2 and "cannot read" in r.stderr


def test_cli_bogie_fmi_text(single, tmp_path):
    path = tmp_path / "cheap.npz"
    single.save(path)
    r = _cosim(tmp_path, "--vehicle", "bogie", "--green", str(path), "--fmi", "--coupling",
               "wheel", "--step", "1e-3", "--duration", "0.02", "-q")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "bogie vehicle" in r.stdout and "FMI" in r.stdout and r.stdout.count(" yes") == 1
