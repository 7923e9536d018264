"""The FMU's "decimated" weights (``--precision decimated``) against the Python stepper.

``Stepper(weights="decimated")`` (model/_weights.py): float32 coefficients on a grid D
steps apart, against the force filtered by a fixed kernel (per-phase rings of Q in C).
A low band keeps it cheap: fmax 1000 Hz at dt = 0.1 ms gives D = floor(1 / (3.4 fmax
dt)) = 2. The C and Python steppers hold the same rows and agree to round-off (1e-12 of
each output's range), through fmpy (both couplings, both starts, a flat that lifts the
wheel off; FMI 2 and once FMI 3) and once through OSP libcosim.
"""

from __future__ import annotations

import dataclasses
import shutil
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from _fmu_helpers import CHEAP, FMUSlave, libcosim_run, skip_without_compiler, strict_build  # noqa: E402
from fmpy import extract  # noqa: E402

from wheelrail_ros.fmi.build import build_fmu  # noqa: E402
from wheelrail_ros.fmi.track_resource import read_resource  # noqa: E402
from wheelrail_ros.model import parameters  # noqa: E402
from wheelrail_ros.model.excitation import Indentation, Profile  # noqa: E402
from wheelrail_ros.model.green_matrix import compute_green_matrix  # noqa: E402
from wheelrail_ros.model.stepper import Stepper  # noqa: E402

MODEL = parameters.preset("uic60")
SETTINGS = dataclasses.replace(CHEAP, fmax_hz=1000.0)  # D = 2 at dt = 0.1 ms
DT, STEP = SETTINGS.dt, SETTINGS.speed * SETTINGS.dt
FLAT = Indentation(depth=1.5e-3, length=0.12, centre=0.3)  # lifts the wheel off
N = 500
RTOL = 1e-12
OUTPUTS = ("contact_force", "wheel_displacement_out", "rail_displacement",
           "sleeper_displacement")  # fmt: skip

skip_without_compiler()


@pytest.fixture(scope="module")
def green():
    return compute_green_matrix(MODEL.track, SETTINGS)


@pytest.fixture(scope="module")
def built(green, tmp_path_factory):
    workdir = tmp_path_factory.mktemp("decimated")
    path = strict_build(build_fmu, green, workdir / "decimated.fmu", precision="decimated")
    return path, Path(extract(path, unzipdir=workdir / "u"))


def _inputs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The irregularity (the flat) and a wheel displacement (a ramp to 0.76 mm) per step."""
    k = 1 + np.arange(n)
    return FLAT(k * STEP), 7.6e-4 * np.minimum(k * DT / 0.005, 1.0)


def _stepper(green, coupling: str, initial: str) -> Stepper:
    return Stepper(green, MODEL.wheel, MODEL.contact, weights="decimated", sleeper=True,
                   coupling=coupling, initial=initial)  # fmt: skip


def _python(green, coupling: str, initial: str, n: int = N) -> np.ndarray:
    zr, zw = _inputs(n)
    res = _stepper(green, coupling, initial).advance(
        roughness=zr, wheel_displacement=zw if coupling == "displacement" else None
    )
    keys = ("force", "wheel_displacement", "rail_displacement", "sleeper_displacement")
    return np.stack([res[k] for k in keys], axis=1)


def _fmu(unzipdir: Path, coupling: str, initial: str, steps: range, version: int = 2
         ) -> tuple[FMUSlave, list]:  # fmt: skip
    s = FMUSlave(version, unzipdir, "decimated", wheel_inside=coupling == "wheel",
                 preloaded=initial == "preloaded")  # fmt: skip
    return s, _steps(s, steps)


def _steps(s: FMUSlave, steps: range) -> list:
    zr, zw = _inputs(steps.stop)
    out = []
    for k in steps:
        s.set(irregularity=float(zr[k]), wheel_displacement=float(zw[k]))
        s.step(DT)
        out.append(s.get(*OUTPUTS))
    return out


def _assert_close(got, want) -> None:
    got, want = np.asarray(got), np.asarray(want)
    for c, name in enumerate(OUTPUTS):
        err = np.max(np.abs(got[:, c] - want[:, c])) / np.max(np.abs(want[:, c]))
        assert err <= RTOL, f"{name}: {err:.3g} of its range"


def test_the_resource_holds_the_steppers_decimated_rows(green, built):
    stepper = _stepper(green, "wheel", "preloaded")
    with zipfile.ZipFile(built[0]) as zf:
        _, rows = read_resource(zf.read("resources/green.bin"))
    for stack, want in zip(rows.stacks, (stepper.rail_rows, stepper.sleeper_rows), strict=True):
        assert want.representation == "decimated" and stack.decimation == want.decimation == 2
        for name in ("head", "tail", "last", "split", "kernel"):
            np.testing.assert_array_equal(getattr(stack, name), getattr(want, name))
        assert stack.first == want.first


@pytest.mark.parametrize("coupling", ["wheel", "displacement"])
@pytest.mark.parametrize("initial", ["rest", "preloaded"])
def test_equals_the_python_stepper(green, built, coupling, initial):
    want = _python(green, coupling, initial)
    s, got = _fmu(built[1], coupling, initial, range(N))
    s.close()
    _assert_close(got, want)
    force = want[:, 0]
    assert force.min() == 0.0 and force.max() > 2e5  # the flat lifts the wheel, then hits


def test_fmi3_build_equals_the_python_stepper(green, tmp_path):
    path = strict_build(build_fmu, green, tmp_path / "d3.fmu", precision="decimated",
                        fmi_version=3)  # fmt: skip
    s, got = _fmu(Path(extract(path, unzipdir=tmp_path / "u3")), "wheel", "preloaded",
                  range(N), version=3)  # fmt: skip
    s.close()
    _assert_close(got, _python(green, "wheel", "preloaded"))


def test_restored_state_rebuilds_the_filtered_forces(built):
    """setFMUstate (and a serialized state) rebuilds the Q rings from the force history."""
    s, _ = _fmu(built[1], "wheel", "preloaded", range(217))  # D does not divide 217
    state, t = s.fmu.getFMUstate(), s.time
    first = _steps(s, range(217, N))
    s.fmu.setFMUstate(state)
    s.time = t
    np.testing.assert_array_equal(_steps(s, range(217, N)), first)
    restored = s.fmu.deSerializeFMUstate(s.fmu.serializeFMUstate(state))
    s.fmu.setFMUstate(restored)
    s.time = t
    np.testing.assert_array_equal(_steps(s, range(217, N)), first)
    s.close()


@pytest.mark.parametrize(("field", "value"), [(6, 3), (6, 1), (7, 0), (5, 0)],
                         ids=["D3", "D1", "first0", "no-kernel"])  # fmt: skip
def test_inconsistent_decimated_dimensions_are_refused(built, tmp_path, capfd, field, value):
    """A resource (CRC intact) whose decimation, first coefficient or kernel width does
    not fit its rows is refused by name at instantiation."""
    raw = bytearray((built[1] / "resources" / "green.bin").read_bytes())
    (n,) = struct.unpack_from("<I", raw, 108)
    _, _, n_slots, n_speeds, n_blocks, _ = struct.unpack_from("<6I", raw, 112)
    at = 136 + 8 * n + 16 * n * n + 16 * n_slots + 8 * n_blocks + 8 * n_speeds  # rail dims
    assert struct.unpack_from("<8I", raw, at)[5:] == (32, 2, 1)  # L, D, first
    struct.pack_into("<I", raw, at + 4 * field, value)
    struct.pack_into("<I", raw, 104, zlib.crc32(raw[108:], zlib.crc32(raw[:104])))
    shutil.copytree(built[1], tmp_path / "u")
    (tmp_path / "u" / "resources" / "green.bin").write_bytes(raw)
    with pytest.raises(Exception, match="instantiate"):
        FMUSlave(2, tmp_path / "u", "bad")
    assert "green.bin: invalid weight-row dimensions" in capfd.readouterr().out


def test_libcosim_runs_the_decimated_fmu(green, tmp_path):
    """The second importer: the flat as the FMU's profile, the default (preloaded) start."""
    x = np.linspace(-0.5, 2.0, 2501)
    csv = tmp_path / "flat.csv"
    lines = [f"{float(a)!r},{float(z)!r}" for a, z in zip(x, FLAT(x), strict=True)]
    csv.write_text("x_m,z_r_m\n" + "\n".join(lines) + "\n")
    path = strict_build(build_fmu, green, tmp_path / "d.fmu", precision="decimated", profile=csv)
    n = 200
    got = libcosim_run(path, 2 * DT, n, ["contact_force"])[:, 0]
    zr = Profile.from_csv(csv)((1 + np.arange(2 * n)) * STEP)
    want = _stepper(green, "wheel", "preloaded").advance(roughness=zr)["force"][1::2]
    assert np.max(np.abs(got - want)) / np.max(want) <= RTOL
    assert want.min() == 0.0


def test_cli_precision_decimated(green, tmp_path, capsys):
    from wheelrail_ros import cli

    path = tmp_path / "g.npz"
    green.save(path)
    out = tmp_path / "cli.fmu"
    assert cli.main(["fmu", "--green", str(path), "--precision", "decimated", "-o", str(out)]) == 0
    assert "decimated weights" in capsys.readouterr().out
    with zipfile.ZipFile(out) as zf:
        _, rows = read_resource(zf.read("resources/green.bin"))
    assert rows.stacks[0].decimation == 2
