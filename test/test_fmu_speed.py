"""The varying-speed track FMU (``wheelrail fmu --speed-range``) against the Python stepper.

The FMU's ``speed`` input drives the contact point (trapezoidal rule per sub-step, as
``VehicleStepper.trajectory``); its weight rows are those of a
:class:`~wheelrail_ros.model.speed_rows.SpeedRows` provider (matrices at a speed grid on
a fixed position grid, per lag block at the block's effective speed, bilinear) and the
C kernel picks the same terms per step. Cheap matrices: dt = 0.1 ms, memory 0.05 s,
speeds 20 to 30 m/s every 2 m/s, 250 positions per bay. Measured agreement ~1e-14;
allowed 1e-9 of each output's scale.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from _fmu_helpers import FMUSlave, libcosim_run, skip_without_compiler, strict_build  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from wheelrail_ros.fmi import build as fmu_build  # noqa: E402
from wheelrail_ros.model import parameters, speed_simulation  # noqa: E402
from wheelrail_ros.model.green_matrix import GreenMatrixSettings  # noqa: E402
from wheelrail_ros.model.parameters import Contact, Wheel  # noqa: E402
from wheelrail_ros.model.vehicle_stepper import VehicleStepper  # noqa: E402

CHEAP = GreenMatrixSettings(speed=30, dt=1e-4, memory=0.05, fmax_hz=2000, df_hz=4, nodes=10)
DT = CHEAP.dt
RANGE = (20.0, 30.0)
WHEEL, CONTACT = Wheel(550.0, 100e3), Contact(11.86e10, None)
RTOL = 1e-9
TRACK = parameters.preset("uic60").track

skip_without_compiler()


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def rows(cache):
    return speed_simulation.speed_rows(TRACK, CHEAP, (0.0,), RANGE, cache_dir=cache)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("speed")


def _build(provider, path, **kwargs):
    n = len(provider.offsets)
    return strict_build(fmu_build.build_fmu, provider, path, wheel=[WHEEL] * n,
                        contact=[CONTACT] * n, initial_speed=30.0, **kwargs)  # fmt: skip


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def fmu(request, rows, workdir):
    version = request.param
    path = _build(rows, workdir / f"speed{version}.fmu", fmi_version=version)
    return version, path, Path(extract(path, unzipdir=workdir / f"speed{version}"))


def track(version, unzipdir, preloaded=True, speed=30.0):
    return FMUSlave(version, unzipdir, "speed", preloaded=preloaded, speed=speed)


def braking(n_comm, sub):
    """Speed per communication step (a hard 20 m/s^2 braking from 30 m/s) and irregularity."""
    t = np.arange(1, n_comm + 1) * sub * DT
    return 30.0 - 20.0 * t, 25e-6 * np.sin(2 * np.pi * 150.0 * t)


def run_both(version, unzipdir, provider, *, preloaded, sub, n_comm=120, names=("",)):
    v, zr = braking(n_comm, sub)
    drv = track(version, unzipdir, preloaded=preloaded)
    py = VehicleStepper(provider, [WHEEL] * len(names), [CONTACT] * len(names),
                        initial="preloaded" if preloaded else "rest", speed=30.0)  # fmt: skip
    got, expected, pos, pos_py = [], [], [], []
    for c in range(n_comm):
        drv.set(speed=v[c], **{p + "irregularity": zr[c] for p in names})
        drv.step(sub * DT)
        got.append(drv.get(*[p + "contact_force" for p in names]))
        pos.append(drv.get(names[0] + "position")[0])
        r = py.advance(sub, roughness=np.full((sub, len(names)), zr[c]), speed=np.full(sub, v[c]))
        expected.append(r["force"][-1])
        pos_py.append(r["position"][-1, 0])
    got, expected = np.array(got), np.array(expected)
    err = np.max(np.abs(got - expected)) / np.max(np.abs(expected))
    assert err <= RTOL, f"force: relative difference {err:.3g}"
    np.testing.assert_allclose(pos, pos_py, rtol=1e-15, atol=0)
    assert drv.integer("speed_rejections") == 0
    return expected


@pytest.mark.parametrize("preloaded", [True, False], ids=["preloaded", "rest"])
def test_braking_equals_the_stepper(fmu, rows, preloaded):
    version, _, unzipdir = fmu
    force = run_both(version, unzipdir, rows, preloaded=preloaded, sub=3)
    assert np.ptp(force) > 1e3  # the irregularity and the braking move the force


def test_decimated_rows_equal_the_stepper(cache, workdir):
    """SpeedRows(weights="decimated"): per lag block, the coefficients whose kernel is centred
    in it (a band of 1000 Hz at dt = 0.1 ms: D = 2)."""
    low = dataclasses.replace(CHEAP, fmax_hz=1000.0)
    rows = speed_simulation.speed_rows(TRACK, low, (0.0,), RANGE, cache_dir=cache,
                                       weights="decimated")  # fmt: skip
    assert rows.weights.decimation == 2
    path = _build(rows, workdir / "decimated.fmu")
    unzipdir = Path(extract(path, unzipdir=workdir / "decimated"))
    for preloaded in (True, False):
        run_both(2, unzipdir, rows, preloaded=preloaded, sub=3)


def test_one_dt_per_step(fmu, rows):
    version, _, unzipdir = fmu
    run_both(version, unzipdir, rows, preloaded=True, sub=1, n_comm=200)


def test_speed_slope_within_a_step(rows, workdir):
    """FMI 2: fmi2SetRealInputDerivatives on the speed: linear over the step's sub-steps."""
    path = _build(rows, workdir / "slope.fmu")
    unzipdir = Path(extract(path, unzipdir=workdir / "slope"))
    drv = track(2, unzipdir)
    py = VehicleStepper(rows, WHEEL, CONTACT, initial="preloaded", speed=30.0)
    sub, a = 5, -40.0  # m/s^2
    got, expected = [], []
    for c in range(60):
        v0 = 30.0 + a * c * sub * DT
        drv.set(speed=v0)
        drv.fmu.setRealInputDerivatives([drv.vr["speed"]], [1], [a])
        drv.step(sub * DT)
        got.append(drv.get("contact_force")[0])
        vs = v0 + a * np.arange(1, sub + 1) * DT
        expected.append(py.advance(sub, speed=vs)["force"][-1, 0])
    err = np.max(np.abs(np.array(got) - expected)) / np.max(expected)
    assert err <= RTOL, err


def test_speed_outside_the_range_is_refused_and_counted(fmu, rows):
    version, _, unzipdir = fmu
    drv = track(version, unzipdir)
    drv.set(speed=26.0)
    drv.step(2 * DT)
    drv.set(speed=35.0)  # a warning, not taken
    drv.set(speed=float("nan"))
    assert drv.integer("speed_rejections") == 2 and drv.get("speed")[0] == 26.0
    drv.step(2 * DT)  # runs on at the kept speed
    py = VehicleStepper(rows, WHEEL, CONTACT, initial="preloaded", speed=30.0)
    py.advance(2, speed=np.full(2, 26.0))
    expected = py.advance(2, speed=np.full(2, 26.0))["force"][-1, 0]
    assert abs(drv.get("contact_force")[0] - expected) <= RTOL * expected
    if version == 2:  # a slope that leaves the range within the step: refused, nothing moves
        before = drv.get("contact_force", "position")
        drv.fmu.setRealInputDerivatives([drv.vr["speed"]], [1], [-1e5])
        with pytest.raises(FMICallException):
            drv.fmu.doStep(drv.time, 10 * DT)
        assert drv.get("contact_force", "position") == before


def test_model_description(fmu):
    version, path, _ = fmu
    assert validate_fmu(str(path)) == []
    v = {x.name: x for x in read_model_description(str(path)).modelVariables}
    assert v["speed"].causality == "input" and v["speed"].valueReference == 5
    assert float(v["speed"].min) == 20.0 and float(v["speed"].max) == 30.0
    assert float(v["speed"].start) == 30.0
    assert float(v["speed_min"].start) == 20.0 and float(v["speed_max"].start) == 30.0
    assert v["speed_rejections"].causality == "output"
    assert "sleeper_displacement" not in v


def test_bogie_at_varying_speed(cache, workdir):
    bogie_rows = speed_simulation.speed_rows(TRACK, CHEAP, (0.0, 2.5), RANGE, cache_dir=cache)
    path = _build(bogie_rows, workdir / "bogie.fmu")
    unzipdir = Path(extract(path, unzipdir=workdir / "bogie"))
    run_both(2, unzipdir, bogie_rows, preloaded=True, sub=4, n_comm=60,
             names=("wheel_0.", "wheel_1."))  # fmt: skip


def test_cli_refusals(tmp_path, capsys):
    from wheelrail_ros import cli

    out = str(tmp_path / "x.fmu")
    for argv, message in (
        (["--speed-range", "30,20"], "VMIN <= VMAX"),
        (["--speed-range", "20"], "VMIN,VMAX"),
        (["--speed-range", "20,30", "--speed", "31"], "outside --speed-range"),
        (["--speed-step", "1"], "--speed-step needs --speed-range"),
    ):
        assert cli.main(["fmu", *argv, "-o", out]) == 2, argv
        assert message in capsys.readouterr().err, argv


def test_libcosim_runs_the_speed_fmu(rows, workdir):
    """OSP libcosim: the speed set as an initial value (26 m/s, not a grid speed), held."""
    path = _build(rows, workdir / "cosim.fmu")
    out = libcosim_run(path, 2 * DT, 80, ["contact_force", "position"], {"speed": 27.0})
    force, position = out[:, 0], out[:, 1]
    py = VehicleStepper(rows, WHEEL, CONTACT, initial="preloaded", speed=27.0)
    res = py.advance(160, speed=np.full(160, 27.0))
    expected = res["force"][1::2, 0]
    err = np.max(np.abs(np.array(force) - expected)) / np.max(expected)
    assert err <= RTOL, f"libcosim vs VehicleStepper: {err:.3g}"
    # one advance sums the 160 trapezoids at once, the FMU per doStep: round-off apart
    np.testing.assert_allclose(position, res["position"][1::2, 0], rtol=1e-13)
    assert abs(position[-1] - 27.0 * 160 * DT) < 1e-9
