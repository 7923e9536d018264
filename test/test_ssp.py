"""The SSP archive (``wheelrail ssp``) run unmodified in a second importer, OSP libcosim.

``CosimExecution.from_ssp_file`` loads the archive as it is written (the FMUs, the
connections, the parameter values, the fixed step of the default experiment) and its
contact force is compared with ``wheelrail cosim --fmi --order jacobi``'s fmpy master on
the same case and step: the wheel flat at 24 m/s, wheel coupling, 0.1 ms steps, 0.25 s.
libcosim is a Jacobi master too; it reads the vehicle's load before it sets the new
wheel displacement (the master after), which is the small difference allowed here.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

pytest.importorskip("fmpy")
libcosimpy = pytest.importorskip("libcosimpy")
from _fmu_helpers import cheap_green, skip_without_compiler  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402

from wheelrail_ros.cli import ssp as cli_ssp  # noqa: E402
from wheelrail_ros.cli.cosim import FLAT_BAYS, FLAT_DEPTH, FLAT_LENGTH  # noqa: E402
from wheelrail_ros.fmi import master  # noqa: E402
from wheelrail_ros.model.excitation import Indentation  # noqa: E402
from wheelrail_ros.model.vehicle import QuarterVehicle  # noqa: E402

STEP, DURATION = 1e-4, 0.25
VEHICLE = QuarterVehicle()
P0 = VEHICLE.static_load

skip_without_compiler()


@pytest.fixture(scope="module")
def green():
    return cheap_green()


@pytest.fixture(scope="module")
def green_file(green, tmp_path_factory):
    path = tmp_path_factory.mktemp("ssp") / "g.npz"
    green.save(path)
    return path


def run_libcosim(path, n):
    """Step the archive n times in libcosim; return the track's contact force after each."""
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(path))
    slaves = {i.name.decode(): i.index for i in ex.slave_infos()}
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(slaves["track"])}
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    force = []
    for _ in range(n):
        assert ex.step()
        force.append(observer.last_real_values(slaves["track"], [refs["contact_force"]])[0])
    return np.array(force)


def test_archive_layout(green_file, tmp_path, capsys):
    out = tmp_path / "smooth.ssp"
    assert cli_ssp.main(["--green", str(green_file), "--duration", "0.01", "-o", str(out)]) == 0
    assert "SSP 1.0 archive written" in capsys.readouterr().out
    with zipfile.ZipFile(out) as zf:
        assert set(zf.namelist()) == {"SystemStructure.ssd", "resources/WheelRailTrack.fmu",
                                      "resources/QuarterVehicle.fmu"}  # fmt: skip
        ssd = ET.fromstring(zf.read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}  # fmt: skip
    assert ssd.get("version") == "1.0"
    pairs = {(c.get("startConnector"), c.get("endConnector"))
             for c in ssd.iterfind(".//ssd:Connection", ns)}  # fmt: skip
    assert pairs == {("wheel_displacement_out", "wheel_displacement_in"),
                     ("wheel_velocity", "wheel_velocity_in"), ("wheel_load", "static_load")}
    names = {p.get("name") for p in ssd.iterfind(".//ssv:Parameter", ns)}
    assert {"wheel_inside", "preloaded", "initial_displacement", "stiffness"} <= names
    assert float(ssd.find("ssd:DefaultExperiment", ns).get("stopTime")) == 0.01


def test_libcosim_runs_the_flat_like_the_fmi_master(green, green_file, tmp_path):
    out = tmp_path / "flat.ssp"
    assert cli_ssp.main(["--green", str(green_file), "--case", "flat", "--coupling", "wheel",
                         "--step", str(STEP), "--duration", str(DURATION), "-o", str(out),
                         "-q"]) == 0  # fmt: skip
    n = round(DURATION / STEP)
    force = run_libcosim(out, n)
    flat = Indentation(FLAT_DEPTH, FLAT_LENGTH, FLAT_BAYS * green.track.sleeper.spacing)
    ref = master.cosimulate_fmi(green, VEHICLE, DURATION, STEP, coupling="wheel",
                                order="jacobi", excitation=flat)  # fmt: skip
    assert ref.stable and np.all(np.isfinite(force))
    assert ref.force.max() > 1.8 * P0 and ref.force.min() < 0.5 * P0  # impact and rebound
    assert abs(force.max() - ref.force.max()) <= 5e-3 * P0
    assert abs(force.min() - ref.force.min()) <= 5e-3 * P0
    assert np.max(np.abs(force - ref.force[1:])) <= 2e-2 * P0  # the whole run, shape too


def test_cli_bad_input_exit_2(green_file, tmp_path, capsys):
    out = str(tmp_path / "x.ssp")
    assert cli_ssp.main(["--green", str(green_file), "--step", "1.5e-4", "-o", out]) == 2
    assert "multiple of dt" in capsys.readouterr().err
    assert cli_ssp.main(["--green", str(green_file), "--duration", "0.00015", "-o", out]) == 2
    assert cli_ssp.main(["--green", str(green_file), "--coupling", "rigid", "-o", out]) == 2
    assert cli_ssp.main(["--green", str(tmp_path / "none.npz"), "-o", out]) == 2
