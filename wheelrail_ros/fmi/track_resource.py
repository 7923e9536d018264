"""The WheelRailTrack FMU's resource file and its per-wheel model description.

``resources/green.bin`` (little-endian; the full layout is in ``docs/fmu.md``):
format version 5: the weight rows of the stepper (a rail stack, and for one wheel at
one speed a sleeper stack) in their representation, with the row provider's tables
(N wheels: the distinct rail matrices of a
:class:`~wheelrail_ros.model.vehicle_green.VehicleGreen` and its pair tables, which
matrix and which row shift every receiver/source pair reads). A 112-byte header, a
CRC-32 of everything but the CRC field.

An FMU for N > 1 wheels has one set of inputs, outputs and wheel parameters per
wheel, named ``wheel_<i>.<name>`` (``wheel_0.static_load``, ...) with the value
reference of the single-wheel variable plus ``100 i``; the shared variables keep
their single-wheel names. :func:`wheel_model_description` expands the single-wheel
model description into that.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import struct
import xml.etree.ElementTree as ET
import zlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..model.green_matrix import GreenMatrix
from ..model.green_rows import PeriodicRows
from ..model.parameters import Contact, Wheel
from ..model.stepper import Stepper
from ..model.vehicle_green import VehicleGreen

MODEL_IDENTIFIER = "WheelRailTrack"
RESOURCE_VERSION = 5
HASH_LEN = 64
MAX_WHEELS = 9  # value references of wheel i are below 100 (i + 1); FMI 3's time is 1000
WHEEL_STRIDE = 100
# Single-wheel value references that exist once per wheel, and the one-wheel-only output.
PER_WHEEL_VRS = frozenset({0, 1, 2, 10, 11, 12, 14, 15, 20, 21, 22, 50})
SLEEPER_VR = 13
SPEED_VR = 30
SPEED_IN_VR = 5
OFFSET_VR = 16

_HEADER = np.dtype([
    ("magic", "S4"), ("version", "<u4"), ("n_g", "<u4"), ("n_t", "<u4"),
    ("speed", "<f8"), ("dt", "<f8"), ("spacing", "<f8"), ("hash", f"S{HASH_LEN}"),
])  # fmt: skip


def wheel_name(i: int, name: str, n_wheels: int) -> str:
    """Return wheel ``i``'s FMU variable: ``name`` for one wheel, ``wheel_<i>.name`` for several."""
    return name if n_wheels == 1 else f"wheel_{i}.{name}"


@dataclasses.dataclass(frozen=True)
class Stack:
    """A stack of weight rows as ``model/_history.py``'s ``WeightRows`` (C: ``Rows``).

    Lag m of row r weighs ``head[r, m]`` below ``split[r]``, ``scale[r] * body[r, m]``
    (int16) or ``tail[r, m]`` (float32) up to ``n_lags - last.shape[1]``, and
    ``last[r, m - (n_lags - last.shape[1])]`` after: convolution weights, m/N.
    ``decimation`` D > 1 (``"decimated"``): ``tail[r, k - first]`` are the float32
    coefficients c_k of the lags from ``split`` on, on a grid D steps apart, summed
    against the force filtered by ``kernel`` (``model/_weights.py``, ``docs/fmu.md``).
    """

    head: np.ndarray
    body: np.ndarray
    scale: np.ndarray
    tail: np.ndarray
    last: np.ndarray
    split: np.ndarray
    kernel: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    decimation: int = 1
    first: int = 0

    @classmethod
    def from_split(cls, w64: np.ndarray, w32: np.ndarray, split: np.ndarray, n_lags: int) -> Stack:
        """Make the stack held as float64 ``w64[r, :split[r]]``, float32 ``w32[r, split[r]:]``."""
        w64 = np.ascontiguousarray(w64, dtype="<f8")
        rows = w64.shape[0]
        split = np.ascontiguousarray(np.broadcast_to(split, (rows,)), dtype="<i8")
        tail = (np.ascontiguousarray(w32, dtype="<f4") if np.any(split < n_lags)
                else np.zeros((rows, 0), "<f4"))  # fmt: skip
        if tail.shape[1] not in (0, n_lags):
            raise ValueError(f"a float32 tail of {tail.shape[1]} lags for {n_lags}")
        return cls(w64, np.zeros((rows, 0), "<i2"), np.ones(rows), tail,
                   np.zeros((rows, 0)), split)  # fmt: skip

    @classmethod
    def from_rows(cls, rows: object) -> Stack:
        """Make the stack of a ``WeightRows`` of ``model/_history.py`` (any representation)."""
        arrays = (getattr(rows, name) for name in ("head", "body", "scale", "tail", "last",
                                                   "split"))  # fmt: skip
        kernel = np.asarray(getattr(rows, "kernel", np.zeros(0)), dtype=float)
        return cls(*arrays, kernel, int(getattr(rows, "decimation", 1)),  # type: ignore[call-arg]
                   int(getattr(rows, "first", 0)))  # fmt: skip

    def to_bytes(self, n_lags: int) -> bytes:
        """Return the stack's dimensions, then its arrays, each padded to 8 bytes."""
        rows = self.head.shape[0]
        arrays = [
            np.ascontiguousarray(self.head, "<f8"), np.ascontiguousarray(self.body, "<i2"),
            np.ascontiguousarray(np.broadcast_to(self.scale, (rows,)), "<f8"),
            np.ascontiguousarray(self.tail, "<f4"), np.ascontiguousarray(self.last, "<f8"),
            np.ascontiguousarray(self.split, "<i8"), np.ascontiguousarray(self.kernel, "<f8"),
        ]  # fmt: skip
        for a in arrays[:5] + arrays[6:]:
            if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                raise ValueError("the Green matrix holds non-finite values")
        dims = struct.pack("<8I", rows, arrays[0].shape[1], arrays[1].shape[1],
                           arrays[3].shape[1], arrays[4].shape[1], arrays[6].size,
                           self.decimation, self.first)  # fmt: skip
        return dims + b"".join(_padded(a.tobytes()) for a in arrays)


def _padded(data: bytes) -> bytes:
    return data + b"\0" * (-len(data) % 8)


@dataclasses.dataclass(frozen=True)
class TrackRows:
    """Everything ``resources/green.bin`` holds: the row provider's tables and weight rows.

    ``kind`` 0: periodic rows at one speed (``pair_index``: the matrix of a pair,
    ``pair_shift``: its row shift; rows per matrix ``n_rows`` = N_g); 1: varying-speed
    rows (``pair_index``: the Delta key, ``speeds``: the grid, ``mid``: each lag block's
    lag; ``n_rows`` = N_p of the position grid). ``stacks``: the rail rows (and, one
    wheel at one speed, the sleeper rows). ``speed``: of the matrix, or the initial speed.
    """

    kind: int
    offsets: tuple[float, ...]
    n_rows: int
    n_lags: int
    speed: float
    dt: float
    spacing: float
    pair_index: np.ndarray
    pair_shift: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    stacks: tuple[Stack, ...]
    mid: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))
    speeds: np.ndarray | None = None

    @property
    def n_wheels(self) -> int:
        """N, the wheels."""
        return len(self.offsets)

    def body(self) -> bytes:
        """Return the resource after its 108-byte header and CRC (layout in ``docs/fmu.md``)."""
        n = self.n_wheels
        speeds = [self.speed] if self.speeds is None else list(self.speeds)
        tables = b"".join([
            struct.pack("<I", n),
            struct.pack("<6I", self.kind, len(self.stacks), len(self.lo), len(speeds),
                        len(self.mid), 0),
            np.asarray(self.offsets, "<f8").tobytes(),
            np.ascontiguousarray(np.asarray(self.pair_index).reshape(n, n), "<i8").tobytes(),
            np.ascontiguousarray(np.asarray(self.pair_shift).reshape(n, n), "<i8").tobytes(),
            np.asarray(self.lo, "<i8").tobytes(), np.asarray(self.hi, "<i8").tobytes(),
            np.asarray(self.mid, "<i8").tobytes(), np.asarray(speeds, "<f8").tobytes(),
        ])  # fmt: skip
        return tables + b"".join(st.to_bytes(self.n_lags) for st in self.stacks)


def write_resource(path: str | Path, hash_: str, rows: TrackRows, body: bytes) -> None:
    """Write ``resources/green.bin`` (format version 5): the header, its CRC-32, ``body``."""
    if len(hash_) != HASH_LEN or not hash_.isascii():
        raise ValueError(f"the parameter hash must be {HASH_LEN} ASCII characters")
    header = np.zeros(1, dtype=_HEADER)
    header[0] = (b"WRGM", RESOURCE_VERSION, rows.n_rows, rows.n_lags, rows.speed, rows.dt,
                 rows.spacing, hash_.encode())  # fmt: skip
    head = header.tobytes()
    with open(path, "wb") as fh:
        fh.write(head)
        fh.write(struct.pack("<I", zlib.crc32(body, zlib.crc32(head))))
        fh.write(body)


def resource_hash(body: bytes, identity: dict) -> str:
    """SHA-256 identity of an FMU: its resource's content and its start values."""
    content = hashlib.sha256(body).hexdigest()
    data = {"format": f"{MODEL_IDENTIFIER}/{RESOURCE_VERSION}", "content": content, **identity}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def single_wheel_rows(green: GreenMatrix, weights: str, tail_float32_after: float | None
                      ) -> TrackRows:  # fmt: skip
    """Return the rows of ``Stepper(green, ..., sleeper=True, weights=...)``: its own arrays."""
    s = green.settings
    stepper = Stepper(green, Wheel(1.0, 1.0), Contact(1e10, None), sleeper=True,
                      weights=weights, tail_float32_after=tail_float32_after)  # fmt: skip
    n_rows, n_lags = green.rail.shape
    stacks = (Stack.from_rows(stepper.rail_rows), Stack.from_rows(stepper.sleeper_rows))
    return TrackRows(0, (0.0,), n_rows, n_lags, s.speed, s.dt, green.track.sleeper.spacing,
                     np.zeros((1, 1), np.int64), np.zeros((1, 1), np.int64), np.array([0]),
                     np.array([n_lags]), stacks)  # fmt: skip


def _provider_stack(provider: object) -> Stack:
    """Return the provider's static stack: its ``weights`` (WeightRows) or ``w64, w32, split``."""
    rows = getattr(provider, "weights", None)
    if rows is not None and hasattr(rows, "head"):
        return Stack.from_rows(rows)
    return Stack.from_split(provider.w64, provider.w32, provider.split,  # type: ignore[attr-defined]
                            int(provider.n_lags))  # type: ignore[attr-defined]  # fmt: skip


def vehicle_rows(green: VehicleGreen, precision: str) -> TrackRows:
    """Return the rows of ``VehicleStepper(green, ...)`` in ``precision`` (``PeriodicRows``)."""
    if precision == "mixed":
        rows = PeriodicRows(green, "mixed")
    else:
        rows = PeriodicRows(green, weights={"float64": "exact"}.get(precision, precision))
    s = green.settings
    n_rows, n_lags = green.shape
    return TrackRows(0, tuple(green.offsets), n_rows, n_lags, s.speed, s.dt,
                     green.track.sleeper.spacing, np.asarray(green.pair_index),
                     np.asarray(green.pair_shift), rows.lo, rows.hi,
                     (_provider_stack(rows),))  # fmt: skip


def speed_rows(rows: object, initial_speed: float) -> TrackRows:
    """Return the rows of a varying-speed provider (``model.speed_rows.SpeedRows``)."""
    r = rows  # duck-typed: the provider's arrays
    n = len(r.offsets)  # type: ignore[attr-defined]
    return TrackRows(
        1, tuple(r.offsets), int(r.rows_per_bay), int(r.n_lags), float(initial_speed),  # type: ignore[attr-defined]
        float(r.dt), float(r.spacing), np.asarray(r._index), np.zeros((n, n), np.int64),  # type: ignore[attr-defined]
        np.asarray(r.lo), np.asarray(r.hi), (_provider_stack(r),), np.asarray(r._mid),  # type: ignore[attr-defined]
        np.asarray(r.speeds, dtype=float),  # type: ignore[attr-defined]
    )  # fmt: skip


# ------------------------------------------------------------------ model description

def _start(vr: int, wheel: Wheel, contact: Contact) -> str | None:
    if vr == 1:
        return repr(float(wheel.static_load))
    if vr == 20:
        return repr(float(wheel.mass))
    if vr == 21:
        return repr(float(contact.hertz_constant))
    if vr == 22:
        return repr(float(contact.linear_stiffness or 0.0))
    return None


def wheel_model_description(
    text: str,
    fmi_version: int,
    offsets: Sequence[float],
    wheels: Sequence[Wheel],
    contacts: Sequence[Contact],
    *,
    speed_range: tuple[float, float] | None = None,
) -> str:
    """Expand a filled single-wheel model description into one for ``len(offsets)`` wheels.

    Every per-wheel variable is repeated as ``wheel_<i>.<name>`` at value reference
    ``vr + 100 i`` with wheel i's start value; ``sleeper_displacement`` (a one-wheel
    output) is dropped, ``wheel_<i>.offset`` (constant, m) added. With ``speed_range``
    (a varying-speed FMU) the constant ``speed`` becomes an input (value reference 5)
    with the constants ``speed_min``, ``speed_max`` and the output
    ``speed_rejections``. The model structure lists the outputs.
    """
    n = len(offsets)
    varying_speed = speed_range is not None
    root = ET.fromstring(text)
    variables = root.find("ModelVariables")
    structure = root.find("ModelStructure")
    assert variables is not None and structure is not None
    old = list(variables)
    for child in old:
        variables.remove(child)
    new: list[ET.Element] = []

    def attrs_of(var: ET.Element) -> ET.Element:
        """Return the element with start/unit (FMI 2: the typed child; FMI 3: the variable)."""
        return var[0] if fmi_version == 2 else var

    for var in old:
        vr = int(var.get("valueReference", "-1"))
        if vr == SLEEPER_VR and (n > 1 or varying_speed):
            continue
        if vr == SPEED_VR and varying_speed:
            new.extend(_speed_variables(var, fmi_version, speed_range))  # type: ignore[arg-type]
            continue
        if vr not in PER_WHEEL_VRS or n == 1:
            new.append(var)
            continue
        for i in range(n):
            copy = ET.fromstring(ET.tostring(var))
            copy.set("name", wheel_name(i, var.get("name", ""), n))
            copy.set("valueReference", str(vr + WHEEL_STRIDE * i))
            where = "leading wheel" if i == 0 else f"{offsets[i]:g} m behind the leading wheel"
            copy.set("description", f"wheel {i} ({where}): {var.get('description', '')}")
            start = _start(vr, wheels[i], contacts[i])
            if start is not None:
                attrs_of(copy).set("start", start)
            new.append(copy)
            if vr == 15:  # after the wheel velocity: the wheel's offset
                new.append(_offset_variable(i, offsets[i], fmi_version, n))
    variables.extend(new)
    for child in list(structure):
        structure.remove(child)
    outputs = [(k + 1, v) for k, v in enumerate(new) if v.get("causality") == "output"]
    if fmi_version == 2:
        out_el = ET.SubElement(structure, "Outputs")
        init_el = ET.SubElement(structure, "InitialUnknowns")
        for index, _ in outputs:
            ET.SubElement(out_el, "Unknown", index=str(index), dependencies="")
            ET.SubElement(init_el, "Unknown", index=str(index))
    else:
        for _, v in outputs:
            ET.SubElement(structure, "Output", valueReference=v.get("valueReference", ""),
                          dependencies="")  # fmt: skip
        for _, v in outputs:
            ET.SubElement(structure, "InitialUnknown", valueReference=v.get("valueReference", ""))
    ET.indent(root, "  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _speed_variables(
    constant: ET.Element, fmi_version: int, speed_range: tuple[float, float]
) -> list[ET.Element]:
    """Return the speed input, its range and the rejection count (for the constant speed)."""
    typed = constant[0] if fmi_version == 2 else constant
    v0 = typed.get("start", "0")
    lo, hi = repr(float(speed_range[0])), repr(float(speed_range[1]))
    spec = [
        ("speed", SPEED_IN_VR, "input", "continuous", None,
         f"wheel speed V(t), m/s, in [{lo}, {hi}] (the range of the Green matrices); a value "
         "outside is refused (a warning, counted in speed_rejections) and the last one kept; "
         "integrated by the trapezoidal rule per sub-step into the contact position",
         {"quantity": "Velocity", "unit": "m/s", "min": lo, "max": hi, "start": v0}),
        ("speed_min", 33, "local", "constant", "exact", "lowest speed of the range, m/s",
         {"quantity": "Velocity", "unit": "m/s", "start": lo}),
        ("speed_max", 34, "local", "constant", "exact", "highest speed of the range, m/s",
         {"quantity": "Velocity", "unit": "m/s", "start": hi}),
    ]  # fmt: skip
    out = []
    for name, vr, causality, variability, initial, description, attrs in spec:
        head = {"name": name, "valueReference": str(vr), "causality": causality,
                "variability": variability, "description": description}  # fmt: skip
        if initial:
            head["initial"] = initial
        if fmi_version == 2:
            var = ET.Element("ScalarVariable", head)
            ET.SubElement(var, "Real", attrs)
        else:
            var = ET.Element("Float64", {**head, **attrs})
        out.append(var)
    head = {"name": "speed_rejections", "valueReference": "45", "causality": "output",
            "variability": "discrete",
            "description": "speed inputs refused (outside speed_min .. speed_max)"}  # fmt: skip
    if fmi_version == 2:
        var = ET.Element("ScalarVariable", head)
        ET.SubElement(var, "Integer")
    else:
        var = ET.Element("Int32", head)
    out.append(var)
    return out


def _offset_variable(i: int, offset: float, fmi_version: int, n: int) -> ET.Element:
    attrs = {
        "name": wheel_name(i, "offset", n),
        "valueReference": str(OFFSET_VR + WHEEL_STRIDE * i),
        "causality": "local",
        "variability": "constant",
        "initial": "exact",
        "description": f"wheel {i}: offset a_{i} behind the leading wheel, m",
    }
    typed = {"quantity": "Length", "unit": "m", "start": repr(float(offset))}
    if fmi_version == 2:
        var = ET.Element("ScalarVariable", attrs)
        ET.SubElement(var, "Real", typed)
        return var
    return ET.Element("Float64", {**attrs, **typed})


def read_resource(data: bytes) -> tuple[dict, TrackRows]:
    """Parse a ``resources/green.bin`` (version 5); return its header fields and rows.

    The CRC-32 is checked (a ``ValueError`` if it does not match); for tests and tools.
    """
    header = np.frombuffer(data, dtype=_HEADER, count=1)[0]
    (crc,) = struct.unpack_from("<I", data, 104)
    if crc != zlib.crc32(data[108:], zlib.crc32(data[:104])):
        raise ValueError("green.bin: CRC-32 mismatch")
    (n,) = struct.unpack_from("<I", data, 108)
    kind, n_stacks, n_slots, n_speeds, n_blocks, _ = struct.unpack_from("<6I", data, 112)
    at = 136

    def take(dtype: str, count: int) -> np.ndarray:
        nonlocal at
        a = np.frombuffer(data, dtype=dtype, count=count, offset=at)
        at += -(-a.nbytes // 8) * 8
        return a

    offsets = take("<f8", n)
    index, shift = take("<i8", n * n).reshape(n, n), take("<i8", n * n).reshape(n, n)
    lo, hi, mid = take("<i8", n_slots), take("<i8", n_slots), take("<i8", n_blocks)
    speeds = take("<f8", n_speeds)
    stacks = []
    for _ in range(n_stacks):
        r, hw, bw, tw, lw, kw, dec, first = struct.unpack_from("<8I", data, at)
        at += 32
        stacks.append(Stack(take("<f8", r * hw).reshape(r, hw), take("<i2", r * bw).reshape(r, bw),
                            take("<f8", r), take("<f4", r * tw).reshape(r, tw),
                            take("<f8", r * lw).reshape(r, lw), take("<i8", r), take("<f8", kw),
                            dec, first))  # fmt: skip
    if at != len(data):
        raise ValueError("green.bin: size does not match its tables")
    fields = {name: header[name] for name in _HEADER.names}
    rows = TrackRows(kind, tuple(offsets), int(header["n_g"]), int(header["n_t"]),
                     float(header["speed"]), float(header["dt"]), float(header["spacing"]),
                     index, shift, lo, hi, tuple(stacks), mid, speeds)  # fmt: skip
    return fields, rows
