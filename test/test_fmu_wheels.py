"""The bogie track FMU (``wheelrail fmu --wheels``) against the Python VehicleStepper.

One FMU for two wheels 2.5 m apart on the cheap matrix (250 x 501, dt = 0.1 ms; the
bogie needs 4 matrices): the C N-wheel stepper in ``fmu/track/model.c`` (the same
code as the single-wheel FMU, N fixed at build time) runs in fmpy (FMI 2 and 3) and in
OSP libcosim, and equals :class:`~wheelrail_ros.model.vehicle_stepper.VehicleStepper`
on the same inputs to round-off (1e-9 of each output's scale allowed). Both builds
are compiled with ``-Werror`` on top of ``-std=c11 -pedantic -Wall -Wextra``.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from _fmu_helpers import CHEAP, FMUSlave, libcosim_run, skip_without_compiler, strict_build  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from wheelrail_ros.fmi import build as fmu_build  # noqa: E402
from wheelrail_ros.model import parameters  # noqa: E402
from wheelrail_ros.model.excitation import Profile  # noqa: E402
from wheelrail_ros.model.green_matrix import compute_green_matrix  # noqa: E402
from wheelrail_ros.model.parameters import Contact, Wheel  # noqa: E402
from wheelrail_ros.model.vehicle_green import compute_vehicle_green  # noqa: E402
from wheelrail_ros.model.vehicle_stepper import VehicleStepper  # noqa: E402

DT = CHEAP.dt
OFFSETS = (0.0, 2.5)
WHEELS = (Wheel(550.0, 100e3), Wheel(600.0, 90e3))
CONTACTS = (Contact(11.86e10, None), Contact(11.0e10, None))
RTOL = 1e-9  # of each output's scale; measured ~1e-14
N_STEPS = 240

skip_without_compiler()


@pytest.fixture(scope="module")
def bogie(tmp_path_factory):
    green = compute_green_matrix(parameters.preset("uic60").track, CHEAP)
    cache = tmp_path_factory.mktemp("cache")
    return compute_vehicle_green(green, OFFSETS, cache_dir=cache)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("bogie")


def _strict_build(vehicle, path, **kwargs):
    """build_fmu with -Werror added to the strict C flags."""
    return strict_build(fmu_build.build_fmu, vehicle, path, wheel=WHEELS, contact=CONTACTS,
                        **kwargs)  # fmt: skip


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def fmu(request, bogie, workdir):
    version = request.param
    path = _strict_build(bogie, workdir / f"bogie{version}.fmu", fmi_version=version)
    return version, path, Path(extract(path, unzipdir=workdir / f"bogie{version}"))


def bogie_slave(version, unzipdir, **params):
    return FMUSlave(version, unzipdir, "bogie", **params)


def inputs(n, coupling):
    """Per-step irregularity (a dip under the leading wheel: loss of contact), loads, z_w."""
    t = np.arange(1, n + 1) * DT
    zr = np.stack([40e-6 * np.sin(2 * np.pi * 80 * t), 30e-6 * np.sin(2 * np.pi * 110 * t + 1)], 1)
    zr[120:128, 0] += 3e-4
    p0 = np.stack([100e3 + 8e3 * np.sin(2 * np.pi * 25 * t), np.full(n, 90e3)], 1)
    zw = None
    if coupling == "displacement":
        ramp = np.minimum(t / 0.005, 1.0)
        zw = np.stack([7.6e-4 * ramp, 7.0e-4 * ramp + 10e-6 * np.sin(2 * np.pi * 150 * t)], 1)
    return zr, p0, zw


def run_both(version, unzipdir, vehicle, *, coupling, initial, law="hertz", sub=1,
             precision="double", weights=None):  # fmt: skip
    """Step the FMU (held inputs, `sub` dt per step) and VehicleStepper on the same inputs."""
    n = N_STEPS
    zr, p0, zw = inputs(n, coupling)
    held = np.arange(sub - 1, n, sub)  # the FMU holds each step's last sub-step value
    zr_h, p0_h = np.repeat(zr[held], sub, axis=0), np.repeat(p0[held], sub, axis=0)
    zw_h = None if zw is None else np.repeat(zw[held], sub, axis=0)
    params = {"wheel_inside": coupling == "wheel", "preloaded": initial == "preloaded",
              "linear_contact": law == "linear"}  # fmt: skip
    drv = bogie_slave(version, unzipdir, **params)
    outs = ("contact_force", "rail_displacement", "wheel_displacement_out", "wheel_velocity",
            "position")  # fmt: skip
    names = [f"wheel_{i}.{o}" for o in outs for i in range(2)]
    got, loss = [], []
    for c in range(n // sub):
        k = held[c]
        values = {f"wheel_{i}.irregularity": zr[k, i] for i in range(2)}
        if coupling == "wheel":
            values |= {f"wheel_{i}.static_load": p0[k, i] for i in range(2)}
        else:
            values |= {f"wheel_{i}.wheel_displacement": zw[k, i] for i in range(2)}
        drv.set(**values)
        drv.step(sub * DT)
        got.append(drv.get(*names))
        loss.append([drv.boolean(f"wheel_{i}.contact_loss") for i in range(2)])
    drv.close()
    py = VehicleStepper(vehicle, list(WHEELS), list(CONTACTS), coupling=coupling,
                        initial=initial, contact_law=law, precision=precision,
                        weights=weights)  # fmt: skip
    res = py.advance(n, roughness=zr_h, static_load=p0_h if coupling == "wheel" else None,
                     wheel_displacement=zw_h)  # fmt: skip
    got = np.array(got).reshape(len(got), len(outs), 2)
    expected = {"contact_force": res["force"], "rail_displacement": res["rail_displacement"],
                "wheel_displacement_out": res["wheel_displacement"],
                "position": res["position"]}  # fmt: skip
    for o, arr in expected.items():
        a, b = got[:, outs.index(o)], arr[held]
        err = np.max(np.abs(a - b)) / np.max(np.abs(b))
        assert err <= RTOL, f"{o}: relative difference {err:.3g}"
    lost = (res["force"] == 0.0).reshape(n // sub, sub, 2).any(axis=1)
    np.testing.assert_array_equal(np.array(loss), lost)
    return res


# ------------------------------------------------------------------ equal to Python


@pytest.mark.parametrize("coupling", ["wheel", "displacement"])
@pytest.mark.parametrize("initial", ["preloaded", "rest"])
def test_equals_the_vehicle_stepper(fmu, bogie, coupling, initial):
    version, _, unzipdir = fmu
    res = run_both(version, unzipdir, bogie, coupling=coupling, initial=initial)
    assert (res["force"][:, 0] == 0.0).any(), "the dip should lift the leading wheel"
    assert res["force"][-1, 1] > 0.0  # the trailing wheel on the rail at the end


def test_linear_law_and_sub_steps(fmu, bogie):
    version, _, unzipdir = fmu
    run_both(version, unzipdir, bogie, coupling="wheel", initial="preloaded", law="linear", sub=4)


def test_cross_coupling_is_felt(fmu, bogie):
    """The trailing wheel feels the leading wheel's dip through the rail (and the FMU agrees)."""
    version, _, unzipdir = fmu
    res = run_both(version, unzipdir, bogie, coupling="wheel", initial="preloaded")
    alone = VehicleStepper(bogie, list(WHEELS), list(CONTACTS), initial="preloaded")
    zr, p0, _ = inputs(N_STEPS, "wheel")
    zr[:, 0] = 0.0  # no dip under the leading wheel
    quiet = alone.advance(N_STEPS, roughness=zr, static_load=p0)
    assert np.max(np.abs(res["force"][:, 1] - quiet["force"][:, 1])) > 100.0  # N


# ------------------------------------------------------------------ the description


def test_model_description(fmu):
    version, path, _ = fmu
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    v = {x.name: x for x in md.modelVariables}
    for i in range(2):
        for name, vr in (("irregularity", 0), ("static_load", 1), ("contact_force", 10),
                         ("position", 14), ("offset", 16), ("wheel_mass", 20),
                         ("contact_loss", 50)):  # fmt: skip
            assert v[f"wheel_{i}.{name}"].valueReference == vr + 100 * i
        assert float(v[f"wheel_{i}.static_load"].start) == WHEELS[i].static_load
        assert float(v[f"wheel_{i}.wheel_mass"].start) == WHEELS[i].mass
        assert float(v[f"wheel_{i}.hertz_constant"].start) == CONTACTS[i].hertz_constant
        assert float(v[f"wheel_{i}.offset"].start) == OFFSETS[i]
    assert "sleeper_displacement" not in v and "static_load" not in v
    for shared in ("start_position", "coupling", "wheel_inside", "profile_file", "speed"):
        assert shared in v
    outputs = {x.variable.name for x in md.outputs}
    assert outputs == {f"wheel_{i}.{o}" for i in range(2) for o in (
        "contact_force", "wheel_displacement_out", "rail_displacement", "position",
        "wheel_velocity", "contact_loss")}  # fmt: skip


def test_fmu_state_round_trip(fmu):
    version, _, unzipdir = fmu
    drv = bogie_slave(version, unzipdir)
    drv.set(**{"wheel_0.irregularity": 1e-4})
    drv.step(5 * DT)
    state = drv.fmu.getFMUState() if version == 2 else drv.fmu.getFMUState()
    drv.step(10 * DT)
    first = drv.get("wheel_0.contact_force", "wheel_1.contact_force")
    drv.fmu.setFMUState(state)
    drv.time -= 10 * DT
    drv.step(10 * DT)
    assert drv.get("wheel_0.contact_force", "wheel_1.contact_force") == first
    drv.close()


# ------------------------------------------------------------------ libcosim


PROFILE = Profile(tuple(np.linspace(-4.0, 2.0, 601)),
                  tuple(25e-6 * np.sin(2 * np.pi * np.linspace(-4.0, 2.0, 601) / 0.3)))  # fmt: skip


def test_libcosim_runs_the_bogie(bogie, workdir):
    csv = workdir / "corrugation.csv"
    csv.write_text("x_m,z_r_m\n" + "\n".join(f"{x!r},{z!r}" for x, z in zip(PROFILE.x, PROFILE.z,
                                                                               strict=True)))
    path = _strict_build(bogie, workdir / "bogie-profile.fmu", profile=csv)
    n = 100
    force = libcosim_run(path, 2 * DT, n, ["wheel_0.contact_force", "wheel_1.contact_force"])
    py = VehicleStepper(bogie, list(WHEELS), list(CONTACTS), initial="preloaded")
    py.reset(roughness=PROFILE(-np.asarray(OFFSETS)))
    res = py.advance(2 * n, excitation=PROFILE)
    expected = res["force"][1::2]
    err = np.max(np.abs(np.array(force) - expected)) / np.max(expected)
    assert err <= RTOL, f"libcosim vs VehicleStepper: {err:.3g}"
    assert np.ptp(expected[:, 1]) > 1e3  # the corrugation moves the trailing wheel's force


# ------------------------------------------------------------------ build and CLI


def test_mixed_precision_equals_the_stepper(bogie, workdir):
    """Float32 far tails (own matrices from 10 ms, cross matrices from lag 1), as PeriodicRows."""
    path = _strict_build(bogie, workdir / "mixed.fmu", precision="mixed")
    unzipdir = Path(extract(path, unzipdir=workdir / "mixed"))
    run_both(2, unzipdir, bogie, coupling="wheel", initial="preloaded", precision="mixed")


def test_shaped16_equals_the_stepper(bogie, workdir):
    """VehicleStepper(weights="shaped16"): int16 weight rows with error feedback."""
    path = _strict_build(bogie, workdir / "shaped16.fmu", precision="shaped16")
    unzipdir = Path(extract(path, unzipdir=workdir / "shaped16"))
    run_both(2, unzipdir, bogie, coupling="wheel", initial="preloaded", weights="shaped16")


def test_decimated_equals_the_stepper(tmp_path_factory, workdir):
    """VehicleStepper(weights="decimated"): float32 coefficients every D = 2 steps against
    each source's filtered force (a band of 1000 Hz at dt = 0.1 ms)."""
    low = dataclasses.replace(CHEAP, fmax_hz=1000.0)
    green = compute_green_matrix(parameters.preset("uic60").track, low)
    vehicle = compute_vehicle_green(green, OFFSETS, cache_dir=tmp_path_factory.mktemp("low"))
    path = _strict_build(vehicle, workdir / "decimated.fmu", precision="decimated")
    unzipdir = Path(extract(path, unzipdir=workdir / "decimated"))
    for coupling, initial in (("wheel", "preloaded"), ("displacement", "rest")):
        res = run_both(2, unzipdir, vehicle, coupling=coupling, initial=initial,
                       weights="decimated")  # fmt: skip
        assert res["force"][:, 0].min() == 0.0  # the dip lifts the leading wheel


def test_build_refusals(bogie, tmp_path):
    with pytest.raises(ValueError, match="one per wheel"):
        fmu_build.build_fmu(bogie, tmp_path / "x.fmu", wheel=[WHEELS[0]] * 3)


def test_cli_fmu_wheels(bogie, tmp_path, capsys):
    from wheelrail_ros import cli

    vfile = tmp_path / "bogie.npz"
    bogie.save(vfile)
    out = tmp_path / "b.fmu"
    assert cli.main(["fmu", "--green", str(vfile), "--wheels", "0,2.5", "-q", "-o", str(out)]) == 0
    assert "2 wheels at 0,2.5 m" in capsys.readouterr().out
    names = {v.name for v in read_model_description(str(out)).modelVariables}
    assert {"wheel_0.contact_force", "wheel_1.contact_force"} <= names
    assert cli.main(["fmu", "--green", str(vfile), "--wheels", "0,3", "-o", str(out)]) == 2
    assert "stale" in capsys.readouterr().err
    # a single-wheel file: the cross matrices are made from it (cached)
    single = tmp_path / "single.npz"
    compute_green_matrix(parameters.preset("uic60").track, CHEAP).save(single)
    os.environ["WHEELRAIL_CACHE_DIR"], old = str(tmp_path / "cache"), os.environ.get(
        "WHEELRAIL_CACHE_DIR")
    try:
        assert cli.main(["fmu", "--green", str(single), "--wheels", "0,2.5", "-q", "-o",
                         str(out)]) == 0  # fmt: skip
    finally:
        if old is None:
            del os.environ["WHEELRAIL_CACHE_DIR"]
        else:
            os.environ["WHEELRAIL_CACHE_DIR"] = old
    assert "2 wheels at 0,2.5 m" in capsys.readouterr().out
    assert cli.main(["fmu", "--wheels", "0,-2.5", "-o", str(out)]) == 2
    assert "offsets must be finite and >= 0" in capsys.readouterr().err
