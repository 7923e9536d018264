"""The QuarterVehicle FMU, the FMI co-simulation master and ``wheelrail cosim``.

Cheap Green matrix (250 x 501, dt = 0.1 ms); the two FMUs are built once per module.
The FMI master runs the algorithm of coupling.cosimulate, so the two agree to
round-off (checked to 1e-9 of P0; measured ~1e-14).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from _fmu_helpers import CHEAP, cheap_green, skip_without_compiler  # noqa: E402
from fmpy import extract  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from wheelrail_ros.cli import cosim as cli_cosim  # noqa: E402
from wheelrail_ros.fmi import master as cosim  # noqa: E402
from wheelrail_ros.fmi.build import build_fmu  # noqa: E402
from wheelrail_ros.model import parameters  # noqa: E402
from wheelrail_ros.model.coupling import cosimulate, monolithic  # noqa: E402
from wheelrail_ros.model.excitation import Indentation  # noqa: E402
from wheelrail_ros.model.parameters import Wheel  # noqa: E402
from wheelrail_ros.model.vehicle import QuarterVehicle, hold_propagator, static_state  # noqa: E402

skip_without_compiler()

DT = CHEAP.dt
DURATION = 0.06
FLAT = Indentation(0.35e-3, 0.06, 0.9)
VEHICLE = QuarterVehicle()
P0 = VEHICLE.static_load
SCHEMES = [(c, o) for c in ("displacement", "wheel") for o in ("jacobi", "gauss-seidel")]


@pytest.fixture(scope="module")
def green():
    return cheap_green()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("cosim")


@pytest.fixture(scope="module")
def track_fmu(green, workdir):
    return build_fmu(green, workdir / "WheelRailTrack.fmu",
                     wheel=Wheel(VEHICLE.unsprung_mass, P0))  # fmt: skip


@pytest.fixture(scope="module")
def vehicle_fmu(workdir):
    return cosim.build_vehicle_fmu(workdir / "QuarterVehicle.fmu", VEHICLE)


@pytest.fixture(scope="module")
def green_file(green, workdir):
    path = workdir / "cheap.npz"
    green.save(path)
    return path


# ------------------------------------------------------------------ the vehicle FMU


def test_validate_vehicle_fmu(vehicle_fmu):
    assert validate_fmu(str(vehicle_fmu)) == []


def _vehicle_slave(vehicle_fmu, workdir, coupling, z0=1e-4, name="v"):
    unzipped = extract(str(vehicle_fmu), unzipdir=str(workdir / f"unzipped-{name}"))
    s = cosim._Slave(unzipped, name)
    s.set(coupling=coupling, initial_displacement=z0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    return s


@pytest.mark.parametrize("h", [2.5e-5, 1e-3, 1e-2, 0.3])
def test_vehicle_fmu_is_the_exact_hold(vehicle_fmu, workdir, h):
    """The C expm (Pade 6 + squaring) against scipy's, displacement coupling."""
    s = _vehicle_slave(vehicle_fmu, workdir, 0, name=f"d{h}")
    prop = hold_propagator(VEHICLE, h)
    x = static_state(VEHICLE, 1e-4)
    rng = np.random.default_rng(1)
    t = 0.0
    for _ in range(20):
        p = P0 * (1.0 + 0.3 * rng.standard_normal())
        s.set(contact_force=p)
        s.fmu.doStep(t, h)
        t += h
        x = prop(x, np.array([1.0, p]))
        got = s.get("sprung_displacement", "sprung_velocity", "wheel_displacement",
                    "wheel_velocity")  # fmt: skip
        np.testing.assert_allclose(got, x, rtol=1e-9, atol=1e-13)  # 0.3 s: 10 squarings
    assert s.get("wheel_load")[0] == pytest.approx(
        VEHICLE.unsprung_mass * VEHICLE.gravity + VEHICLE.suspension_force(x), rel=1e-12
    )
    s.close()


def test_vehicle_fmu_wheel_inside(vehicle_fmu, workdir):
    s = _vehicle_slave(vehicle_fmu, workdir, 1, z0=2e-4, name="w")
    h = 1e-3
    prop = hold_propagator(VEHICLE, h, wheel_inside=True)
    x = static_state(VEHICLE, 2e-4, wheel_inside=True)
    t = 0.0
    for k in range(50):
        zu, vu = 2e-4 + 1e-5 * np.sin(0.3 * k), 1e-3 * np.cos(0.3 * k)
        s.set(wheel_displacement_in=zu, wheel_velocity_in=vu)
        load = s.get("wheel_load")[0]  # direct feedthrough of the inputs
        full = np.array([x[0], x[1], zu, vu])
        assert load == pytest.approx(
            VEHICLE.unsprung_mass * VEHICLE.gravity + VEHICLE.suspension_force(full), rel=1e-12
        )
        s.fmu.doStep(t, h)
        t += h
        x = prop(x, np.array([1.0, zu, vu]))
        np.testing.assert_allclose(s.get("sprung_displacement", "sprung_velocity"), x,
                                   rtol=1e-10, atol=1e-14)  # fmt: skip
    s.close()


def test_vehicle_fmu_errors(vehicle_fmu, workdir):
    unzipped = extract(str(vehicle_fmu), unzipdir=str(workdir / "unzipped-err"))
    s = cosim._Slave(unzipped, "err")
    with pytest.raises(FMICallException):
        s.set(coupling=2)
    s.set(sprung_mass=-1.0)
    s.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    assert any("sprung_mass" in m for m in s.messages)
    s.fmu.freeInstance()
    s = _vehicle_slave(vehicle_fmu, workdir, 0, name="err2")
    with pytest.raises(FMICallException):
        s.fmu.doStep(0.0, -1e-3)
    with pytest.raises(FMICallException):
        s.fmu.doStep(0.5, 1e-3)  # not the FMU's time
    with pytest.raises(FMICallException):
        s.set(stiffness=1.0)  # a fixed parameter while stepping
    s.set(contact_force=float("nan"))
    with pytest.raises(FMICallException):
        s.fmu.doStep(0.0, 1e-3)
    assert any("not finite" in m for m in s.messages)
    s.close()


def test_build_vehicle_fmu_errors(tmp_path):
    with pytest.raises(ValueError, match="coupling"):
        cosim.build_vehicle_fmu(tmp_path / "v.fmu", coupling="rigid")
    with pytest.raises(ValueError, match="no such directory"):
        cosim.build_vehicle_fmu(tmp_path / "missing" / "v.fmu")


# ------------------------------------------------------------------ the FMI master


@pytest.mark.parametrize("case", ["smooth", "flat"])
@pytest.mark.parametrize("coupling,order", SCHEMES)
def test_fmi_master_equals_in_process(green, track_fmu, vehicle_fmu, coupling, order, case):
    exc = FLAT if case == "flat" else None
    for sub in (1, 4):
        py = cosimulate(green, VEHICLE, DURATION, sub * DT, coupling=coupling, order=order,
                        excitation=exc)  # fmt: skip
        fmi = cosim.cosimulate_fmi(green, VEHICLE, DURATION, sub * DT, coupling=coupling,
                                   order=order, excitation=exc, track_fmu=track_fmu,
                                   vehicle_fmu=vehicle_fmu)  # fmt: skip
        assert fmi.stable and py.stable
        np.testing.assert_allclose(fmi.time, py.time, rtol=0, atol=1e-12)
        assert np.max(np.abs(fmi.force - py.force)) <= 1e-9 * P0
        assert np.max(np.abs(fmi.wheel_displacement - py.wheel_displacement)) <= 1e-12
        assert np.max(np.abs(fmi.sprung_displacement - py.sprung_displacement)) <= 1e-12
        assert np.max(np.abs(fmi.wheel_load - py.wheel_load)) <= 1e-9 * P0


def test_fmi_master_converges_to_monolithic(green, track_fmu, vehicle_fmu):
    ref = monolithic(green, VEHICLE, DURATION, FLAT)
    errors = [
        cosim.cosimulate_fmi(green, VEHICLE, DURATION, sub * DT, coupling="displacement",
                             order="gauss-seidel", excitation=FLAT, track_fmu=track_fmu,
                             vehicle_fmu=vehicle_fmu).error_against(ref)
        for sub in (4, 2, 1)
    ]  # fmt: skip
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 5e-2


def test_fmi_master_reports_divergence(green, track_fmu, vehicle_fmu):
    py = cosimulate(green, VEHICLE, DURATION, 40 * DT, coupling="displacement")
    fmi = cosim.cosimulate_fmi(green, VEHICLE, DURATION, 40 * DT, coupling="displacement",
                               track_fmu=track_fmu, vehicle_fmu=vehicle_fmu)  # fmt: skip
    assert fmi.stable is False and py.stable is False
    assert fmi.diverged_at_s == pytest.approx(py.diverged_at_s)
    assert fmi.reason.split()[0] == py.reason.split()[0]


def test_fmi_master_builds_its_fmus(green):
    run = cosim.cosimulate_fmi(green, VEHICLE, 0.005, 5 * DT, coupling="wheel")
    py = cosimulate(green, VEHICLE, 0.005, 5 * DT, coupling="wheel")
    assert np.max(np.abs(run.force - py.force)) <= 1e-9 * P0


# ------------------------------------------------------------------ wheelrail cosim


def test_cli_json_contract(green_file, capsys):
    code = cli_cosim.main(["--green", str(green_file), "--case", "flat", "--duration", "0.1",
                           "--step", "1e-4", "--step", "4e-3", "--json"])  # fmt: skip
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["case"] == "flat" and data["coupling"] == "displacement"
    assert data["order"] == "jacobi" and data["fmi"] is False
    assert data["dt_s"] == DT and data["static_load_N"] == pytest.approx(P0)
    assert data["reference"]["max_force_N"] > 1.5 * P0
    first, second = data["runs"]
    assert first["step_s"] == 1e-4 and first["stable"] is True and 0 < first["error"] < 0.5
    assert second["stable"] is False and second["error"] is None
    assert second["diverged_at_s"] > 0 and second["reason"]


def test_cli_fmi_text(green_file, capsys):
    code = cli_cosim.main(["--green", str(green_file), "--duration", "0.02", "--fmi",
                           "--coupling", "wheel", "--order", "gauss-seidel",
                           "--step", "1e-4", "--step", "1e-3"])  # fmt: skip
    assert code == 0
    out = capsys.readouterr().out
    assert "FMI" in out and out.count(" yes") == 2


@pytest.mark.parametrize(
    "argv,match",
    [
        (["--step", "1.5e-4"], "whole multiple"),
        (["--step", "-1"], "must be > 0"),
        (["--coupling", "rigid"], "invalid choice"),
        (["--duration", "1e-4", "--step", "1e-3"], "shorter"),
        (["--vehicle", "/nonexistent.yaml"], "cannot read"),
    ],
)
def test_cli_bad_input_exit_2(green_file, capsys, argv, match):
    code = cli_cosim.main(["--green", str(green_file), *argv])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("wheelrail") and err.count("\n") == 1 and match in err


def test_cli_missing_green_file(tmp_path, capsys):
    assert cli_cosim.main(["--green", str(tmp_path / "none.npz")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


# ------------------------------------------------------------------ braking over FMI (issue 20)


@pytest.mark.parametrize("coupling,order", [("wheel", "jacobi"), ("displacement", "gauss-seidel")])
def test_braking_over_fmi_equals_in_process(workdir, vehicle_fmu, coupling, order):
    """QuarterVehicle.fmu on the varying-speed track FMU, its speed input driven per step."""
    from wheelrail_ros.fmi.braking import cosimulate_braking_fmi, sampled_profile
    from wheelrail_ros.model.braking import cosimulate_braking
    from wheelrail_ros.model.excitation import Sine
    from wheelrail_ros.model.speed_profile import SpeedProfile
    from wheelrail_ros.model.speed_simulation import speed_rows

    model = parameters.preset("uic60")
    profile = SpeedProfile.constant_acceleration(24.0, -1.5, 0.05)
    rows = speed_rows(model.track, CHEAP, (0.0,), profile.range(0.05), cache_dir=workdir,
                      weights="mixed")  # fmt: skip
    path = workdir / "TrackSpeed.fmu"
    if not path.exists():
        build_fmu(rows, path, wheel=Wheel(VEHICLE.unsprung_mass, P0), contact=model.contact,
                  initial_speed=24.0, precision="mixed")  # fmt: skip
    samples = sampled_profile(Sine(wavelength=0.06, amplitude=12e-6), -0.5, 2.0, 2.5e-4)
    kw = dict(speed=profile, coupling=coupling, order=order, contact=model.contact)
    a = cosimulate_braking(rows, VEHICLE, 0.05, 4e-4, excitation=samples, start_at_rest=True,
                           **kw)  # fmt: skip
    b = cosimulate_braking_fmi(rows, VEHICLE, 0.05, 4e-4, track_fmu=path, profile=samples,
                               vehicle_fmu=vehicle_fmu, **kw)  # fmt: skip
    assert a.stable and b.stable and np.ptp(a.force) > 0.02 * P0
    assert np.max(np.abs(a.force - b.force)) < 1e-9 * P0


def test_braking_in_libcosim(workdir, vehicle_fmu):
    """The second importer: OSP libcosim couples both FMUs, the speed set before each step."""
    pytest.importorskip("libcosimpy")
    from wheelrail_ros.fmi.braking import (
        braking_in_libcosim,
        cosimulate_braking_fmi,
        sampled_profile,
        write_profile_csv,
    )
    from wheelrail_ros.model.excitation import Sine
    from wheelrail_ros.model.speed_profile import SpeedProfile
    from wheelrail_ros.model.speed_simulation import speed_rows

    model = parameters.preset("uic60")
    duration, h = 0.1, 1e-3
    profile = SpeedProfile.constant_acceleration(24.0, -1.5, duration)
    rows = speed_rows(model.track, CHEAP, (0.0,), profile.range(duration), cache_dir=workdir,
                      weights="mixed")  # fmt: skip
    path = workdir / "TrackBraking.fmu"
    build_fmu(rows, path, wheel=Wheel(VEHICLE.unsprung_mass, P0), contact=model.contact,
              initial_speed=24.0, precision="mixed")  # fmt: skip
    samples = sampled_profile(Sine(wavelength=0.06, amplitude=12e-6), -0.5, 3.5, 2.5e-4)
    csv = workdir / "braking-profile.csv"
    write_profile_csv(csv, samples)
    ref = cosimulate_braking_fmi(rows, VEHICLE, duration, h, track_fmu=path, profile=samples,
                                 vehicle_fmu=vehicle_fmu, speed=profile, coupling="wheel",
                                 order="jacobi", contact=model.contact)  # fmt: skip
    got = braking_in_libcosim(path, vehicle_fmu, profile, duration, h, profile_file=csv,
                              initial_displacement=float(ref.wheel_displacement[0, 0]))  # fmt: skip
    assert got["force"].shape == (100,) and np.ptp(got["force"]) > 0.05 * P0
    # held mean speeds: the contact point within |a| T dt / 2 = 7.5e-6 m of x(t)
    drift = got["position"] - profile.distance(got["time"])
    assert np.all(np.abs(drift) <= 1.1 * 1.5 * 0.1 * CHEAP.dt / 2)
    assert np.abs(drift[-1]) > 0.5 * 1.5 * 0.1 * CHEAP.dt / 2  # it is there (measured)
    # libcosim's Jacobi reads the vehicle's load before the new wheel state arrives (the
    # fmpy master after) and the drift above: measured 3.6e-4 P0 over 0.2 s
    assert np.max(np.abs(got["force"] - ref.force[1:, 0])) < 2e-3 * P0
    np.testing.assert_allclose(got["sprung_displacement"], ref.sprung_displacement[1:],
                               rtol=0, atol=1e-7)  # fmt: skip
    z0 = float(ref.wheel_displacement[0, 0])
    fast = SpeedProfile.constant_acceleration(24.0, -50.0, duration)  # leaves the FMU's range
    with pytest.raises(RuntimeError, match=r"refused \d+ speed"):
        braking_in_libcosim(path, vehicle_fmu, fast, duration, h, initial_displacement=z0)
    out = cosimulate_braking_fmi(rows, VEHICLE, duration, h, track_fmu=path, speed=fast,
                                 vehicle_fmu=vehicle_fmu, contact=model.contact)  # fmt: skip
    assert not out.stable and "leaves the range" in out.reason  # with the slope: stopped
    with pytest.raises(ValueError, match="whole number"):
        braking_in_libcosim(path, vehicle_fmu, profile, duration, 3e-4, initial_displacement=z0)


def test_cli_braking_fmi_and_hostile(tmp_path):
    """``wheelrail cosim --acceleration`` as a user runs it (the installed script)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = {**os.environ, "WHEELRAIL_CACHE_DIR": str(tmp_path)}
    script = str(Path(sys.executable).parent / "wheelrail")

    def run(*argv):
        return subprocess.run([script, "cosim", *argv], capture_output=True, text=True,
                              timeout=600, env=env)  # fmt: skip

    r = run("--acceleration", "-1.5", "--case", "corrugation", "--coupling", "wheel", "--memory",
            "0.01", "--duration", "0.02", "--step", "1e-3", "--fmi", "--json", "-q")  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["fmi"] is True and doc["acceleration_m_s2"] == -1.5
    assert doc["speed_range_m_s"] == pytest.approx([24.0 - 1.5 * 0.02, 24.0])
    assert doc["runs"][0]["stable"] is True and doc["runs"][0]["error"] < 1e-3
    for argv, match in [
        (["--acceleration", "-1.5", "--duration", "20"], "stops at t = 16 s"),
        (["--acceleration", "nan"], "must be finite"),
        (["--acceleration", "-1", "--vehicle", "bogie"], "quarter vehicle only"),
        (["--acceleration", "-1", "--green", str(tmp_path / "g.npz")], "one speed"),
        (["--acceleration", "-1", "--step", "1.1e-5"], "whole multiple"),
    ]:
        r = run(*argv)
        assert r.returncode == 2 and match in r.stderr, (argv, r.stderr)
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
