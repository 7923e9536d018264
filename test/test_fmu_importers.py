"""What every FMI importer needs of the FMUs (issue: libcosim, SSP, strict C, integrity).

Initialization-mode outputs, configuration by Boolean parameters and build options,
divergence reported by doStep, the resource and state checksums, input ranges, shared
weights, Windows paths, the modelDescription attributes, strict C and the CLI. The FMUs
are built from a cheap Green matrix (250 x 501, dt = 0.1 ms).
"""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from _fmu_helpers import CHEAP, cheap_green, skip_without_compiler  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from wheelrail_ros.fmi import build as fmu_build  # noqa: E402
from wheelrail_ros.fmi.master import _Slave  # noqa: E402
from wheelrail_ros.model.parameters import Contact, Wheel  # noqa: E402
from wheelrail_ros.model.stepper import Stepper  # noqa: E402

DT = CHEAP.dt
MASS, P0, CH = 550.0, 100e3, 11.86e10

skip_without_compiler()


@pytest.fixture(scope="module")
def green():
    return cheap_green()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("importers")


@pytest.fixture(scope="module")
def unzipped(green, workdir):
    path = fmu_build.build_fmu(green, workdir / "WheelRailTrack.fmu")
    return Path(extract(str(path), unzipdir=str(workdir / "track")))


def _slave(unzipdir, name="t", **params):
    s = _Slave(str(unzipdir), name)
    s.set(**params)
    return s


def _preloaded(green, p0=P0, coupling="wheel"):
    st = Stepper(green, Wheel(MASS, p0), Contact(CH, None), coupling=coupling, initial="preloaded")
    st.reset("preloaded")
    return st


# ------------------------------------------------------------------ initialization


def test_outputs_valid_in_initialization_mode(unzipped, green):
    s = _slave(unzipped)
    s.fmu.enterInitializationMode()
    p, z = s.get("contact_force", "wheel_displacement_out")
    ref = _preloaded(green)
    assert p == P0 and z == pytest.approx(ref.wheel_displacement, rel=1e-12) and z > 0.0
    assert not s.lost()  # a preloaded start is in contact at t = 0
    # an input set in initialization mode changes the initial state at once
    s.set(static_load=80e3)
    p, z = s.get("contact_force", "wheel_displacement_out")
    assert p == 80e3 and z == pytest.approx(_preloaded(green, 80e3).wheel_displacement, rel=1e-12)
    s.fmu.exitInitializationMode()
    assert s.get("contact_force")[0] == 80e3
    s.close()


def test_rest_start_reads_zero_and_contact_loss(unzipped):
    s = _slave(unzipped, preloaded=False)
    s.fmu.enterInitializationMode()
    assert s.get("contact_force", "wheel_displacement_out") == [0.0, 0.0]
    assert s.lost()
    s.fmu.freeInstance()


def test_boolean_twins_of_the_enumerations(unzipped):
    s = _slave(unzipped, wheel_inside=False, preloaded=False, linear_contact=True)
    assert list(s.fmu.getInteger([s.vr["coupling"], s.vr["initial_state"],
                                  s.vr["contact_law"]])) == [1, 0, 1]  # fmt: skip
    s.set(coupling=0)
    assert s.fmu.getBoolean([s.vr["wheel_inside"]]) == [True]
    s.fmu.freeInstance()


@pytest.mark.parametrize("coupling,initial,law", [("displacement", "rest", "linear"),
                                                  ("wheel", "preloaded", "hertz")])
def test_build_options_are_the_start_values(green, workdir, coupling, initial, law):
    path = fmu_build.build_fmu(green, workdir / f"{coupling}.fmu", coupling=coupling,
                               initial=initial, contact_law=law)  # fmt: skip
    md = read_model_description(str(path))
    v = {x.name: x for x in md.modelVariables}
    assert int(v["coupling"].start) == fmu_build.COUPLINGS.index(coupling)
    assert int(v["initial_state"].start) == fmu_build.INITIAL_STATES.index(initial)
    assert int(v["contact_law"].start) == fmu_build.CONTACT_LAWS.index(law)
    assert v["wheel_inside"].start == str(coupling == "wheel").lower()  # fmpy keeps the text
    assert v["preloaded"].start == str(initial == "preloaded").lower()
    assert validate_fmu(str(path)) == []
    # nothing set: the FMU runs the setup it was built with, like the Python stepper
    s = _slave(extract(str(path), unzipdir=str(workdir / f"u-{coupling}")))
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    st = Stepper(green, Wheel(MASS, P0), Contact(CH, None), coupling=coupling,
                 contact_law=law, initial=initial)  # fmt: skip
    st.reset(initial)
    zw = np.full(20, 8e-4) if coupling == "displacement" else None
    p0 = None if zw is not None else np.full(20, P0)
    out = st.advance(roughness=np.zeros(20), static_load=p0, wheel_displacement=zw)["force"]
    got = []
    for k in range(20):
        s.set(wheel_displacement=8e-4)
        s.fmu.doStep(k * DT, DT)
        got.append(s.get("contact_force")[0])
    np.testing.assert_allclose(got, out, rtol=1e-12, atol=1e-12 * P0)
    s.close()


def test_default_experiment(unzipped):
    md = read_model_description(str(unzipped))
    assert float(md.defaultExperiment.stopTime) > 0.0
    v = {x.name: x for x in md.modelVariables}
    assert int(v["initial_state"].start) == 1 and v["preloaded"].start == "true"


# ------------------------------------------------------------------ divergence, ranges


def test_non_finite_state_is_an_error(unzipped):
    s = _slave(unzipped)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    s.set(irregularity=-1e300)  # outside the range: a warning, then a runaway
    assert any("outside its range" in m for m in s.messages)
    with pytest.raises(FMICallException):
        s.fmu.doStep(0.0, DT)
    assert any("diverged" in m for m in s.messages), s.messages
    with pytest.raises(FMICallException):  # and it stays refused until a reset
        s.fmu.doStep(DT, DT)
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    s.fmu.doStep(0.0, DT)
    assert s.get("contact_force")[0] > 0.9 * P0
    s.close()


def test_runaway_force_is_an_error(unzipped):
    s = _slave(unzipped, wheel_inside=False)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    s.set(wheel_displacement=0.02)  # 2 cm into the rail: far above 20 P0
    with pytest.raises(FMICallException):
        s.fmu.doStep(0.0, DT)
    assert any("exceeds 20 P0" in m for m in s.messages), s.messages
    s.close()


def test_absurd_finite_inputs_warn(unzipped):
    s = _slave(unzipped)
    s.set(static_load=1e12)  # fmi2Warning: fmpy does not raise
    assert any("static_load = 1e+12 is outside its range" in m for m in s.messages)
    s.set(static_load=90e3)
    assert s.fmu.getStatus(0) == 0  # fmi2DoStepStatus kind 0 is read as the last status
    s.fmu.freeInstance()


# ------------------------------------------------------------------ integrity


def test_flipped_bit_in_the_matrix_is_refused(unzipped, tmp_path):
    target = tmp_path / "copy"
    shutil.copytree(unzipped, target)
    path = target / "resources" / "green.bin"
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0x10
    path.write_bytes(bytes(raw))
    s = None
    with pytest.raises(Exception, match="instantiate"):
        s = _Slave(str(target), "flip")
    assert s is None


def test_flipped_bit_message(unzipped, tmp_path):
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    target = tmp_path / "copy"
    shutil.copytree(unzipped, target)
    path = target / "resources" / "green.bin"
    raw = bytearray(path.read_bytes())
    raw[200] ^= 0x01
    path.write_bytes(bytes(raw))
    messages = []
    md = read_model_description(str(target))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(target), modelIdentifier="WheelRailTrack")
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, c, m: messages.append(m.decode()))
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(callbacks=callbacks)
    assert any("green.bin" in m and "checksum" in m for m in messages), messages


def test_serialized_state_carries_version_and_checksum(unzipped):
    s = _slave(unzipped)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    s.fmu.doStep(0.0, 3 * DT)
    state = s.fmu.getFMUstate()
    blob = bytearray(s.fmu.serializeFMUstate(state))
    assert blob[:4] == b"WRFS" and int.from_bytes(blob[4:8], "little") == 1
    s.fmu.freeFMUstate(state)
    for offset in (len(blob) - 3, 40, 5):  # the history, the state struct, the version
        damaged = bytearray(blob)
        damaged[offset] ^= 0x04
        with pytest.raises(FMICallException):
            s.fmu.deSerializeFMUstate(bytes(damaged))
    assert any("checksum" in m for m in s.messages) and any("version" in m for m in s.messages)
    restored = s.fmu.deSerializeFMUstate(bytes(blob))  # the intact one still loads
    s.fmu.setFMUstate(restored)
    s.fmu.freeFMUstate(restored)
    s.close()


def test_instances_share_the_weights(unzipped):
    a = _slave(unzipped, "a")
    a.fmu.setDebugLogging(True, [])
    b = _Slave(str(unzipped), "b")
    assert not any("sharing" in m for m in a.messages)
    b.fmu.freeInstance()
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    messages = []
    md = read_model_description(str(unzipped))
    c = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="WheelRailTrack")
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, cat, m: messages.append(m.decode()))
    c.instantiate(callbacks=callbacks, loggingOn=True)
    assert any("sharing the weights" in m for m in messages), messages
    c.freeInstance()
    a.fmu.freeInstance()


@pytest.mark.parametrize("path", [r"C:\no\such\dir\rail.csv", "D:/no/such/rail.csv",
                                  r"\\server\share\rail.csv"])  # fmt: skip
def test_windows_absolute_profile_path(unzipped, path):
    s = _slave(unzipped, profile_file=path)
    s.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    opened = [m for m in s.messages if "cannot open" in m]
    assert opened and path in opened[0] and "resources" not in opened[0], s.messages
    s.fmu.freeInstance()


# ------------------------------------------------------------------ modelDescription


def _md(path):
    with zipfile.ZipFile(path) as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


@pytest.mark.parametrize("version", [2, 3])
def test_model_description_attributes(green, workdir, version):
    path = fmu_build.build_fmu(green, workdir / f"md{version}.fmu", fmi_version=version)
    root = _md(path)
    assert root.get("generationDateAndTime", "").endswith("Z")
    units = {u.get("name"): u for u in root.iter("Unit")}
    for name, unit in units.items():
        if name != "N/m1.5":  # FMI base-unit exponents are integers: kg m^-0.5 s^-2 has none
            assert unit.find("BaseUnit") is not None, name
    md = read_model_description(str(path))
    v = {x.name: x for x in md.modelVariables}
    for name in ("irregularity", "static_load", "wheel_displacement"):
        assert v[name].min is not None and v[name].max is not None, name
    assert v["contact_force"].quantity == "Force" and v["position"].quantity == "Length"
    assert all(u.dependencies == [] for u in md.outputs)  # no direct feedthrough


def test_vehicle_model_description(workdir):
    path = fmu_build.build_vehicle_fmu(workdir / "QV.fmu")
    root = _md(path)
    assert root.get("generationDateAndTime")
    assert all(u.find("BaseUnit") is not None for u in root.iter("Unit"))
    md = read_model_description(str(path))
    v = {x.name: x for x in md.modelVariables}
    assert v["wheel_inside"].type == "Boolean" and v["wheel_inside"].start == "false"
    assert float(v["contact_force"].max) > 0 and v["wheel_load"].quantity == "Force"
    assert md.coSimulation.canGetAndSetFMUstate


# ------------------------------------------------------------------ strict C, the CLI


def test_both_fmus_build_as_strict_c(green, workdir, monkeypatch):
    """-std=c11 -pedantic -Wall -Wextra (CFLAGS) and -Werror: no warning at all."""
    assert {"-std=c11", "-pedantic", "-Wall", "-Wextra"} <= set(fmu_build.CFLAGS)
    monkeypatch.setenv("WHEELRAIL_FMU_CFLAGS", "-Werror")
    for version in (2, 3):
        path = fmu_build.build_fmu(green, workdir / f"strict{version}.fmu", fmi_version=version)
        assert validate_fmu(str(path)) == []
    path = fmu_build.build_vehicle_fmu(workdir / "strict-vehicle.fmu")
    assert validate_fmu(str(path)) == []


def test_cli_fmu_options_and_vehicle(green, tmp_path, capsys):
    from wheelrail_ros import cli

    g = tmp_path / "g.npz"
    green.save(g)
    out = tmp_path / "t.fmu"
    assert cli.main(["fmu", "--green", str(g), "--coupling", "displacement", "--initial",
                     "rest", "--contact", "linear", "-o", str(out)]) == 0  # fmt: skip
    v = {x.name: x for x in read_model_description(str(out)).modelVariables}
    assert (int(v["coupling"].start), int(v["initial_state"].start),
            int(v["contact_law"].start)) == (1, 0, 1)  # fmt: skip
    qv = tmp_path / "QuarterVehicle.fmu"
    assert cli.main(["fmu", "--vehicle", "-o", str(qv)]) == 0
    assert "QuarterVehicle" in capsys.readouterr().out
    assert read_model_description(str(qv)).coSimulation.modelIdentifier == "QuarterVehicle"
    assert validate_fmu(str(qv)) == []
    assert cli.main(["fmu", "--vehicle", "--green", str(g), "-o", str(qv)]) == 2
    assert "track option" in capsys.readouterr().err
    assert cli.main(["fmu", "--vehicle", "--fmi-version", "3", "-o", str(qv)]) == 2


def test_vehicle_fmu_state_through_the_shared_glue(workdir):
    """The vehicle gets FMU state from the common glue: save, step, restore, the same."""
    path = fmu_build.build_vehicle_fmu(workdir / "QV-state.fmu")
    s = _Slave(extract(str(path), unzipdir=str(workdir / "qv-state")), "qv")
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()

    def run(t0, n):
        out = []
        for k in range(n):
            s.set(contact_force=P0 * (1.0 + 0.1 * np.sin(k)))
            s.fmu.doStep(t0 + k * 1e-3, 1e-3)
            out.append(s.get("wheel_displacement", "sprung_displacement"))
        return np.array(out)

    run(0.0, 5)
    saved = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(saved)
    s.fmu.freeFMUstate(saved)
    first = run(5e-3, 10)
    state = s.fmu.deSerializeFMUstate(blob)
    s.fmu.setFMUstate(state)
    np.testing.assert_array_equal(run(5e-3, 10), first)
    s.fmu.freeFMUstate(state)
    damaged = bytearray(blob)
    damaged[-1] ^= 0x01
    with pytest.raises(FMICallException):
        s.fmu.deSerializeFMUstate(bytes(damaged))
    s.close()
