"""Build the co-simulation FMUs: ``WheelRailTrack`` (FMI 2.0 or 3.0) and ``QuarterVehicle``.

The layout of the Modelica Reference-FMUs: one FMI glue for every model
(``fmu/src/fmi2Functions.c``, ``fmi3Functions.c``, ``cosimulation.c``, behind the
interface ``fmu/src/model.h``) and one model file per FMU (``fmu/track/model.c``, a port
of :mod:`wheelrail_ros.model.stepper`; ``fmu/vehicle/model.c``, the quarter vehicle of
:mod:`wheelrail_ros.model.vehicle`), each with its ``config.h.in`` and model description
templates. The models have no FMI types in them. The sources are compiled here with
the platform C compiler against the FMI headers that fmpy ships. The track's weight
rows, in the Python stepper's own representation, go into ``resources/green.bin``
(:mod:`.track_resource`; the layout is in ``docs/fmu.md``) with a parameter hash that
covers them, the wheel/contact defaults, the profile and the configuration; the GUID
is made from it and compiled into the binary with the defaults (``config.h``), and the
binary refuses a resource with another hash. It checks the CRC-32 when it loads the
file (once per process: instances of one FMU that open the same file share its
weights, read-only) and refuses a damaged file by name.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import re
import shutil
import sys
import tempfile
import time
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from xml.sax.saxutils import escape

from .. import __version__
from ..model.coupling import MAX_FORCE_RATIO, MAX_SEPARATION
from ..model.green_matrix import GreenMatrix, load_green_matrix
from ..model.parameters import Contact, Wheel
from ..model.vehicle import QuarterVehicle
from ..model.vehicle_green import VehicleGreen
from ._compile import CFLAGS as CFLAGS
from ._compile import FMUBuildError, compile_sources, readme, zip_fmu
from .track_resource import (
    MAX_WHEELS,
    MODEL_IDENTIFIER,
    resource_hash,
    single_wheel_rows,
    speed_rows,
    vehicle_rows,
    wheel_model_description,
    write_resource,
)

COUPLINGS = ("wheel", "displacement")  # the track's coupling enumeration, in value order
INITIAL_STATES = ("rest", "preloaded")
CONTACT_LAWS = ("hertz", "linear")
# Input ranges of the modelDescription (min/max; outside: a logged warning).
MAX_IRREGULARITY = 0.05  # m, |z_r|
MAX_STATIC_LOAD = 1e6  # N
MAX_DISPLACEMENT = 0.05  # m, |z_w|
MAX_CONTACT_FORCE = 1e7  # N, the vehicle's input
MAX_WHEEL_VELOCITY = 10.0  # m/s, the vehicle's input
FMI_VERSIONS = (2, 3)
PRECISIONS = ("float64", "mixed", "shaped16", "decimated")
_WEIGHTS = {"float64": "exact", "mixed": "mixed", "shaped16": "shaped16",
            "decimated": "decimated"}  # Stepper(weights=)  # fmt: skip
MIXED_TAIL_AFTER_S = 0.01  # lags from 10 ms on are stored as float32 with precision="mixed"
VEHICLE_MODEL_IDENTIFIER = "QuarterVehicle"
VEHICLE_COUPLINGS = {"displacement": 0, "wheel": 1}
# Per FMU: the model's folder fmu/<model>/ holds model.c, config.h.in and the templates.
_MODELS = {MODEL_IDENTIFIER: "track", VEHICLE_MODEL_IDENTIFIER: "vehicle",
           "BogieVehicle": "bogie"}  # fmi/bogie.py builds the bogie (h-bogie)
_GLUE_HEADERS = ("model.h", "cosimulation.h", "expm.h", "vehicle_fmu.h")


def _c_sources(fmi_version: int) -> tuple[str, ...]:
    """Return the C files compiled into an FMU (the model's first, then the glue)."""
    return ("model.c", "cosimulation.c", f"fmi{fmi_version}Functions.c")

_DEFAULT_WHEEL = Wheel(mass=550.0, static_load=100e3)
_DEFAULT_CONTACT = Contact(hertz_constant=11.86e10, linear_stiffness=None)


def fmu_source_dir() -> Path:
    """Return the folder of the C sources and templates (``fmu/``).

    ``$WHEELRAIL_FMU_SOURCES``, else the source tree's ``fmu/``, else
    ``<prefix>/share/wheelrail_ros/fmu`` of an installation (``sys.prefix`` or
    ``$AMENT_PREFIX_PATH``).
    """
    candidates = []
    env = os.environ.get("WHEELRAIL_FMU_SOURCES")
    if env:
        candidates.append(Path(env))
    candidates.append(Path(__file__).resolve().parents[2] / "fmu")
    prefixes = [sys.prefix] + os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    candidates += [Path(p) / "share" / "wheelrail_ros" / "fmu" for p in prefixes if p]
    for path in candidates:
        if (path / "src" / "cosimulation.c").is_file():
            return path
    raise FMUBuildError(
        "the FMU C sources (fmu/src/cosimulation.c) were not found in "
        + ", ".join(str(c) for c in candidates)
        + "; set WHEELRAIL_FMU_SOURCES to the fmu/ folder"
    )


def fmi_headers_dir(fmi_version: int = 2) -> Path:
    """Return fmpy's copy of the FMI 2 or 3 C headers (``fmpy/c-code``)."""
    try:
        import fmpy
    except ImportError:  # pragma: no cover - fmpy is a dependency
        raise FMUBuildError("fmpy is needed for the FMI headers: pip install fmpy") from None
    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / f"fmi{fmi_version}Functions.h").is_file():
        raise FMUBuildError(f"the FMI {fmi_version} headers were not found in {path}")
    return path


_FMI3_ARCHITECTURES = {"x86_64": "x86_64", "amd64": "x86_64", "aarch64": "aarch64",
                       "arm64": "aarch64", "i386": "x86", "i686": "x86"}  # fmt: skip


def _platform(fmi_version: int = 2) -> tuple[str, str]:
    """(platform folder under ``binaries/``, shared library suffix).

    FMI 2: ``linux64``, ``darwin64``; FMI 3: the platform tuple ``<arch>-<os>``,
    e.g. ``x86_64-linux``, ``aarch64-darwin``.
    """
    system = sys.platform
    if system.startswith("linux"):
        os_name, suffix = "linux", ".so"
    elif system == "darwin":
        os_name, suffix = "darwin", ".dylib"
    else:
        raise FMUBuildError(f"building the FMU on {system} is not supported (Linux or macOS only)")
    if fmi_version == 2:
        return f"{os_name}{'64' if sys.maxsize > 2**32 else '32'}", suffix
    machine = platform.machine().lower()
    arch = _FMI3_ARCHITECTURES.get(machine)
    if arch is None:
        raise FMUBuildError(f"no FMI 3 platform tuple for the architecture {machine!r}")
    if arch == "x86_64" and sys.maxsize <= 2**32:
        arch = "x86"
    return f"{arch}-{os_name}", suffix


def _compiler() -> str:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)  # type: ignore[return-value]
    raise FMUBuildError("no C compiler found (tried $CC, cc, gcc, clang): install gcc or set CC")


def _num(value: float) -> str:
    """Format a float so that C and XML read back the same double."""
    return repr(float(value))


def _bool(value: bool) -> str:
    return "true" if value else "false"


def _generation_time() -> str:
    """ISO 8601 UTC time of the build (``$SOURCE_DATE_EPOCH`` for reproducible builds)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    t = time.gmtime(int(epoch)) if epoch and epoch.isdigit() else time.gmtime()
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", t)


def _fill(template: str, values: dict[str, str]) -> str:
    values = {"GENERATION_TIME": _generation_time(), **values}
    for key, value in values.items():
        template = template.replace(f"@{key}@", value)
    left = sorted(set(re.findall(r"@[A-Z_0-9]+@", template)))
    if left:
        raise FMUBuildError(f"unfilled template fields: {', '.join(left)}")
    return template


def _template(path: Path) -> str:
    try:
        return path.read_text()
    except OSError as exc:
        raise FMUBuildError(
            f"the FMU template {path} cannot be read ({exc.strerror}): an incomplete "
            "installation? set WHEELRAIL_FMU_SOURCES to the source tree's fmu/ folder"
        ) from None


def build_fmu(
    green_path_or_matrix: GreenMatrix | VehicleGreen | str | os.PathLike[str],
    output_path: str | os.PathLike[str],
    *,
    wheel: Wheel | Sequence[Wheel] | None = None,
    contact: Contact | Sequence[Contact] | None = None,
    profile: str | os.PathLike[str] | None = None,
    fmi_version: int = 2,
    precision: str | None = None,
    coupling: str = "wheel",
    initial: str = "preloaded",
    contact_law: str = "hertz",
    initial_speed: float | None = None,
) -> Path:
    """Build ``WheelRailTrack.fmu`` (co-simulation) for a Green matrix, one wheel or N.

    Parameters
    ----------
    green_path_or_matrix : GreenMatrix, VehicleGreen or path
        The matrix, or a file written by :meth:`GreenMatrix.save` (checked on load).
        A :class:`~wheelrail_ros.model.vehicle_green.VehicleGreen` of 2 to 9 wheels
        builds one FMU for all of them, coupled through the rail (the C port of
        :class:`~wheelrail_ros.model.vehicle_stepper.VehicleStepper`), with the
        variables of wheel i named ``wheel_<i>.<name>`` (``docs/fmu.md``).
    output_path : path
        The ``.fmu`` to write (replaced atomically).
    wheel, contact : optional
        Start values of static_load, wheel_mass, hertz_constant and linear_stiffness
        (default: the uic60 preset's, 550 kg, 100 kN, 11.86e10 N/m^1.5, tangent); one
        for every wheel or a sequence of one per wheel.
    profile : path, optional
        A CSV of x, z_r (m) shipped as ``resources/profile.csv`` and made the default of
        ``profile_file``; it is added to the irregularity input at every sub-step.
    fmi_version : {2, 3}
        FMI 2.0 Co-Simulation (``fmi2Functions.c``, ``binaries/linux64``) or FMI 3.0
        Co-Simulation (``fmi3Functions.c``, ``binaries/x86_64-linux``,
        ``sources/buildDescription.xml``; FMI 3.0 has no input derivatives, so the
        inputs are held over a communication step). The same model, variables and
        results.
    precision : {"float64", "mixed", "shaped16", "decimated"}
        How the weight rows are held, as the Python stepper's ``weights``
        (``model/_history.py``): ``"float64"`` every weight a double (``"exact"``);
        ``"mixed"`` lags up to 10 ms in float64, the far tail in float32
        (:data:`MIXED_TAIL_AFTER_S`; ``Stepper(..., tail_float32_after=0.01)``, or
        ``VehicleStepper(precision="mixed")`` for several wheels); ``"shaped16"`` the
        head below 3.2 ms and the last two lags in float64, the rest int16 times a
        power of two with second-order error feedback (``Stepper(weights="shaped16")``);
        ``"decimated"`` the lags beyond the head as float32 coefficients on a grid D steps
        apart against the force filtered by a fixed kernel (``Stepper(weights=
        "decimated")``; one wheel at one speed).
        The FMU's resource holds the stepper's own weight rows, so the two stay equal.
        ``None`` (default): what the Python stepper uses by default (``Stepper``'s
        ``weights``; ``VehicleStepper``: float64). A varying-speed provider brings its
        own rows (its ``precision``).
    initial_speed : float, optional
        Varying speed (a ``SpeedRows`` provider): the start value of the ``speed``
        input, m/s (default the range's lowest).
    coupling, initial, contact_law : str
        The start values of the configuration: ``"wheel"`` (the wheel mass inside,
        input static_load) or ``"displacement"`` (input wheel_displacement);
        ``"preloaded"`` (the static deflection under P0 at t = 0, the default) or
        ``"rest"`` (the paper's start, P = 0 at t = 0); ``"hertz"`` or ``"linear"``.
        They are the start values of both the Enumeration parameters and their Boolean
        twins (wheel_inside, preloaded, linear_contact), so an importer that sets
        neither (OSP libcosim ignores FMI 2 enumerations) runs the setup built in.

    Returns
    -------
    Path
        The FMU written.

    Raises
    ------
    ValueError
        A bad matrix file, profile or argument.
    FMUBuildError (RuntimeError)
        No compiler, a compile error, sources or headers not found.
    """
    if isinstance(fmi_version, bool) or fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    if precision is not None and precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    for name, value, choices in (("coupling", coupling, COUPLINGS),
                                 ("initial", initial, INITIAL_STATES),
                                 ("contact_law", contact_law, CONTACT_LAWS)):  # fmt: skip
        if value not in choices:
            raise ValueError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    if isinstance(green_path_or_matrix, (GreenMatrix, VehicleGreen)) or hasattr(
        green_path_or_matrix, "speeds"
    ):
        green = green_path_or_matrix
    else:
        green = load_green_matrix(green_path_or_matrix)  # GreenMatrixFileError is a ValueError
    if precision is None:  # the Python stepper's own default representation
        precision = default_precision(green)
    if isinstance(green, GreenMatrix):
        tail = MIXED_TAIL_AFTER_S if precision == "mixed" else None
        rows = single_wheel_rows(green, _WEIGHTS[precision], tail)
    elif isinstance(green, VehicleGreen):
        if not 2 <= len(green.offsets) <= MAX_WHEELS:
            raise ValueError(
                f"an FMU for several wheels takes 2 to {MAX_WHEELS} wheels, got "
                f"{len(green.offsets)} (one wheel: give its GreenMatrix)"
            )
        rows = vehicle_rows(green, precision)
    else:  # a varying-speed row provider (model.speed_rows.SpeedRows)
        if len(green.offsets) > MAX_WHEELS:
            raise ValueError(f"an FMU takes up to {MAX_WHEELS} wheels, got {len(green.offsets)}")
        lo_v, hi_v = green.speed_range
        v0 = lo_v if initial_speed is None else float(initial_speed)
        if not lo_v <= v0 <= hi_v:
            raise ValueError(f"initial speed {v0:g} m/s is outside the range [{lo_v:g}, {hi_v:g}]")
        rows = speed_rows(green, v0)
    n_wheels = rows.n_wheels
    wheels = _per_wheel("wheel", wheel or _DEFAULT_WHEEL, Wheel, n_wheels)
    contacts = _per_wheel("contact", contact or _DEFAULT_CONTACT, Contact, n_wheels)
    output = Path(output_path)
    if not output.parent.is_dir():
        raise ValueError(f"cannot write {output}: no such directory {output.parent}")
    profile_bytes = None
    if profile is not None:
        from ..model.excitation import Profile

        Profile.from_csv(profile)  # an ExcitationError (ValueError) names what is wrong
        profile_bytes = Path(profile).read_bytes()
    body = rows.body()
    identity = {
        "wheels": [[w.mass, w.static_load] for w in wheels],
        "contacts": [[c.hertz_constant, c.linear_stiffness] for c in contacts],
        "profile": hashlib.sha256(profile_bytes).hexdigest() if profile_bytes else None,
        "config": [coupling, initial, contact_law],
    }
    hash_ = resource_hash(body, identity)
    n_g, n_t = rows.n_rows, rows.n_lags
    if rows.kind == 1:
        extra = (f", speeds {rows.speeds[0]:g} to {rows.speeds[-1]:g} m/s "
                 f"({len(rows.speeds)} matrices each)")  # fmt: skip
    else:
        extra = ""
    if n_wheels > 1:
        extra += f", {n_wheels} wheels at {', '.join(f'{a:g}' for a in rows.offsets)} m"
    s = getattr(green, "settings", None)
    guid = "{" + str(uuid.UUID(hash_[:32])) + "}"
    values = {
        "GUID": guid,
        "PARAMETER_HASH": hash_,
        "VERSION": __version__,
        "TRACK": escape(
            f"sleeper bay {rows.spacing:g} m, "
            + (f"V = {s.speed:g} m/s, memory {s.memory:g} s, band limit {s.fmax_hz:g} Hz, "
               if s is not None else "")
            + f"dt = {rows.dt:g} s, rows {n_g} x {n_t}{extra}"
        ),
        "N_WHEELS": str(n_wheels),
        "VARYING_SPEED": str(rows.kind),
        "INITIAL_SPEED": _num(rows.speed),
        "STATIC_LOAD": _num(wheels[0].static_load),
        "WHEEL_MASS": _num(wheels[0].mass),
        "HERTZ_CONSTANT": _num(contacts[0].hertz_constant),
        "LINEAR_STIFFNESS": _num(contacts[0].linear_stiffness or 0.0),
        "START_POSITION": _num(0.0),
        "COUPLING": str(COUPLINGS.index(coupling)),
        "CONTACT_LAW": str(CONTACT_LAWS.index(contact_law)),
        "INITIAL_STATE": str(INITIAL_STATES.index(initial)),
        "WHEEL_INSIDE": _bool(coupling == "wheel"),
        "PRELOADED": _bool(initial == "preloaded"),
        "LINEAR_CONTACT": _bool(contact_law == "linear"),
        "MAX_FORCE_RATIO": _num(MAX_FORCE_RATIO),
        "MAX_SEPARATION": _num(MAX_SEPARATION),
        "MAX_IRREGULARITY": _num(MAX_IRREGULARITY),
        "MAX_STATIC_LOAD": _num(MAX_STATIC_LOAD),
        "MAX_DISPLACEMENT": _num(MAX_DISPLACEMENT),
        "STOP_TIME": "0.1",
        "PROFILE_FILE": "profile.csv" if profile_bytes else "",
        "SPEED": _num(rows.speed),
        "DT": _num(rows.dt),
        "SPACING": _num(rows.spacing),
        "N_POSITIONS": str(n_g),
        "N_LAGS": str(n_t),
    }
    # config.h takes every per-wheel start value, as a C initializer list
    config_values = {
        "STATIC_LOAD": ", ".join(_num(w.static_load) for w in wheels),
        "WHEEL_MASS": ", ".join(_num(w.mass) for w in wheels),
        "HERTZ_CONSTANT": ", ".join(_num(c.hertz_constant) for c in contacts),
        "LINEAR_STIFFNESS": ", ".join(_num(c.linear_stiffness or 0.0) for c in contacts),
    }
    resources = {"green.bin": lambda path: write_resource(path, hash_, rows, body)}
    describe = None
    if n_wheels > 1 or rows.kind == 1:

        def describe(text: str) -> str:
            speeds = (rows.speeds[0], rows.speeds[-1]) if rows.kind == 1 else None
            return wheel_model_description(text, fmi_version, rows.offsets, wheels, contacts,
                                           speed_range=speeds)  # fmt: skip

    if profile_bytes:
        resources["profile.csv"] = lambda path: path.write_bytes(profile_bytes)
    _build(MODEL_IDENTIFIER, fmi_version, values, resources, output, config_values, describe)
    return output


def default_precision(source: object) -> str:
    """Return the precision the Python stepper for ``source`` uses by default.

    ``source``: a :class:`GreenMatrix` or a :class:`VehicleGreen` (``Stepper``'s and
    ``PeriodicRows``' ``default_weights(dt, fmax_hz, n_lags)``: ``"decimated"`` where the
    step oversamples the band) or a varying-speed provider (its own rows).
    """
    from ..model._weights import default_weights

    names = {v: k for k, v in _WEIGHTS.items()}
    if hasattr(source, "speeds"):  # a provider brings its own rows
        rows = getattr(source, "weights", None)
        return names.get(getattr(rows, "representation", "exact"), "float64")
    s = source.settings  # type: ignore[attr-defined]
    shape = source.shape if isinstance(source, VehicleGreen) else source.rail.shape  # type: ignore[attr-defined]
    return names[default_weights(s.dt, s.fmax_hz, shape[1])]  # Stepper's and PeriodicRows'


def _per_wheel(name: str, value: object, kind: type, n: int) -> list:
    """One value for every wheel, or a sequence of one per wheel (checked)."""
    items = [value] * n if isinstance(value, kind) else list(value)  # type: ignore[call-overload]
    if len(items) != n or not all(isinstance(v, kind) for v in items):
        raise ValueError(f"{name}: give one {kind.__name__} or one per wheel ({n})")
    return items


def _build(
    model_identifier: str,
    fmi_version: int,
    values: dict[str, str],
    resources: dict[str, Callable[[Path], object]],
    output: Path,
    config_values: dict[str, str] | None = None,
    describe: Callable[[str], str] | None = None,
) -> None:
    """Assemble, compile and zip one FMU: the model's sources and the common glue.

    ``config_values`` override ``values`` in ``config.h``; ``describe`` rewrites the filled
    model description (the per-wheel variables of an N-wheel track).
    """
    src_root = fmu_source_dir()
    model_dir = src_root / _MODELS[model_identifier]
    headers = fmi_headers_dir(fmi_version)
    platform_dir, suffix = _platform(fmi_version)
    cc = _compiler()
    sources = _c_sources(fmi_version)
    files = [model_dir / "model.c"] + [src_root / "src" / n for n in sources[1:] + _GLUE_HEADERS]
    with tempfile.TemporaryDirectory(prefix="wheelrail-fmu-") as tmp:
        root = Path(tmp) / "fmu"
        (root / "sources").mkdir(parents=True)
        if resources:
            (root / "resources").mkdir()
        for name, write in resources.items():
            write(root / "resources" / name)
        for path in files:
            try:
                shutil.copyfile(path, root / "sources" / path.name)
            except OSError as exc:
                raise FMUBuildError(
                    f"the FMU source {path} cannot be read ({exc.strerror}); set "
                    "WHEELRAIL_FMU_SOURCES to the fmu/ folder"
                ) from None
        config = _fill(_template(model_dir / "config.h.in"), {**values, **(config_values or {})})
        (root / "sources" / "config.h").write_text(config)
        md = _fill(_template(model_dir / f"modelDescription{fmi_version}.xml.in"), values)
        if describe is not None:
            md = describe(md)
        (root / "modelDescription.xml").write_text(md)
        if fmi_version == 3:  # required by FMI 3 for an FMU with sources
            build = _fill(_template(model_dir / "buildDescription.xml.in"), values)
            (root / "sources" / "buildDescription.xml").write_text(build)
        (root / "sources" / "README.txt").write_text(
            readme(model_identifier, fmi_version, sources)
        )
        binary_dir = root / "binaries" / platform_dir
        binary_dir.mkdir(parents=True)
        library = binary_dir / (model_identifier + suffix)
        compile_sources(cc, headers, root, sources, library, f"the {model_identifier} FMU")
        zip_fmu(root, output)


def build_vehicle_fmu(
    output_path: str | os.PathLike[str],
    vehicle: QuarterVehicle | None = None,
    *,
    coupling: str = "displacement",
) -> Path:
    """Build ``QuarterVehicle.fmu`` (FMI 2.0 CS) with ``vehicle``'s parameters as start values.

    The vehicle of :mod:`wheelrail_ros.model.vehicle`, integrated exactly over each
    ``fmi2DoStep`` with its inputs held: the hold matrices are the matrix exponential of
    the augmented system ``[[A, B], [0, 0]] h``, computed in C by a [6/6] Pade
    approximant with scaling and squaring (any communication step; cached for the last
    step size). ``coupling`` is the start value of the ``coupling`` parameter
    ("displacement" or "wheel" for wheel-inside); both can be chosen at run time.
    Raises ValueError for bad arguments and FMUBuildError (a RuntimeError) for
    compiler problems.
    """
    if coupling not in VEHICLE_COUPLINGS:
        raise ValueError(
            f"coupling must be one of {', '.join(VEHICLE_COUPLINGS)}, got {coupling!r}"
        )
    vehicle = vehicle or QuarterVehicle()
    output = Path(output_path)
    if not output.parent.is_dir():
        raise ValueError(f"cannot write {output}: no such directory {output.parent}")
    src_root = fmu_source_dir()
    files = [src_root / "vehicle" / "model.c"]
    files += [src_root / "src" / n for n in _c_sources(2)[1:] + _GLUE_HEADERS]
    identity = {
        "format": f"{VEHICLE_MODEL_IDENTIFIER}/1",
        "version": __version__,
        "vehicle": [vehicle.sprung_mass, vehicle.unsprung_mass, vehicle.stiffness,
                    vehicle.damping, vehicle.gravity],
        "coupling": coupling,
        "sources": [hashlib.sha256(p.read_bytes()).hexdigest() for p in files],
    }  # fmt: skip
    hash_ = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()
    values = {
        "GUID": "{" + str(uuid.UUID(hash_[:32])) + "}",
        "VERSION": __version__,
        "SPRUNG_MASS": _num(vehicle.sprung_mass),
        "UNSPRUNG_MASS": _num(vehicle.unsprung_mass),
        "STIFFNESS": _num(vehicle.stiffness),
        "DAMPING": _num(vehicle.damping),
        "GRAVITY": _num(vehicle.gravity),
        "STATIC_LOAD": _num(vehicle.static_load),
        "COUPLING": str(VEHICLE_COUPLINGS[coupling]),
        "WHEEL_INSIDE": _bool(coupling == "wheel"),
        "MAX_CONTACT_FORCE": _num(MAX_CONTACT_FORCE),
        "MAX_DISPLACEMENT": _num(MAX_DISPLACEMENT),
        "MAX_WHEEL_VELOCITY": _num(MAX_WHEEL_VELOCITY),
    }
    _build(VEHICLE_MODEL_IDENTIFIER, 2, values, {}, output)
    return output
