"""The WheelRailTrack FMU's resource file and its per-wheel model description.

``resources/green.bin`` (little-endian; the full layout is in ``docs/fmu.md``):
version 2 holds one wheel's rail and sleeper matrices; version 3 holds N wheels:
the distinct rail matrices of a :class:`~wheelrail_ros.model.vehicle_green.VehicleGreen`
and its pair tables (which matrix and which row shift every receiver/source pair
reads). Both start with the same 112-byte header and carry a CRC-32 of everything
but the CRC field.

An FMU for N > 1 wheels has one set of inputs, outputs and wheel parameters per
wheel, named ``wheel_<i>.<name>`` (``wheel_0.static_load``, ...) with the value
reference of the single-wheel variable plus ``100 i``; the shared variables keep
their single-wheel names. :func:`wheel_model_description` expands the single-wheel
model description into that.
"""

from __future__ import annotations

import hashlib
import json
import struct
import xml.etree.ElementTree as ET
import zlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..model.green_matrix import GreenMatrix, settings_hash
from ..model.parameters import Contact, Wheel
from ..model.vehicle_green import VehicleGreen, vehicle_hash

MODEL_IDENTIFIER = "WheelRailTrack"
RESOURCE_VERSION = 2
RESOURCE_VERSION_WHEELS = 3
HASH_LEN = 64
MAX_WHEELS = 9  # value references of wheel i are below 100 (i + 1); FMI 3's time is 1000
WHEEL_STRIDE = 100
# Single-wheel value references that exist once per wheel, and the one-wheel-only output.
PER_WHEEL_VRS = frozenset({0, 1, 2, 10, 11, 12, 14, 15, 20, 21, 22, 50})
SLEEPER_VR = 13
OFFSET_VR = 16

_HEADER = np.dtype([
    ("magic", "S4"), ("version", "<u4"), ("n_g", "<u4"), ("n_t", "<u4"),
    ("speed", "<f8"), ("dt", "<f8"), ("spacing", "<f8"), ("hash", f"S{HASH_LEN}"),
])  # fmt: skip


def wheel_name(i: int, name: str, n_wheels: int) -> str:
    """Return wheel ``i``'s FMU variable: ``name`` for one wheel, ``wheel_<i>.name`` for several."""
    return name if n_wheels == 1 else f"wheel_{i}.{name}"


def parameter_hash(
    green: GreenMatrix,
    wheel: Wheel,
    contact: Contact,
    profile_bytes: bytes | None,
    precision: str = "float64",
    config: tuple[str, str, str] = ("wheel", "preloaded", "hertz"),
) -> str:
    """SHA-256 identity of a one-wheel FMU: the matrix (track, settings, content), the defaults."""
    content = hashlib.sha256()
    for name in ("rail", "sleeper"):
        a = np.ascontiguousarray(getattr(green, name), dtype="<f8")
        content.update(name.encode() + str(a.shape).encode() + a.tobytes())
    identity = {
        "format": f"{MODEL_IDENTIFIER}/{RESOURCE_VERSION}",
        "matrix": settings_hash(green.track, green.settings),
        "content": content.hexdigest(),
        "wheel": [wheel.mass, wheel.static_load],
        "contact": [contact.hertz_constant, contact.linear_stiffness],
        "profile": hashlib.sha256(profile_bytes).hexdigest() if profile_bytes else None,
        "config": list(config),
    }
    if precision != "float64":  # the exact build keeps the identity it always had
        identity["precision"] = precision
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()


def vehicle_parameter_hash(
    green: VehicleGreen,
    wheels: Sequence[Wheel],
    contacts: Sequence[Contact],
    profile_bytes: bytes | None,
    config: tuple[str, str, str],
) -> str:
    """SHA-256 identity of an N-wheel FMU: the matrices, pair tables, offsets and defaults."""
    content = hashlib.sha256()
    for q, m in enumerate(green.matrices):
        a = np.ascontiguousarray(m, dtype="<f8")
        content.update(f"matrix_{q}{a.shape}".encode() + a.tobytes())
    content.update(np.ascontiguousarray(green.pair_index, "<i8").tobytes())
    content.update(np.ascontiguousarray(green.pair_shift, "<i8").tobytes())
    identity = {
        "format": f"{MODEL_IDENTIFIER}/{RESOURCE_VERSION_WHEELS}",
        "matrix": vehicle_hash(green.track, green.settings, green.offsets, green.reach_m),
        "content": content.hexdigest(),
        "wheels": [[w.mass, w.static_load] for w in wheels],
        "contacts": [[c.hertz_constant, c.linear_stiffness] for c in contacts],
        "profile": hashlib.sha256(profile_bytes).hexdigest() if profile_bytes else None,
        "config": list(config),
    }
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()


def _header(version: int, shape: tuple[int, int], speed: float, dt: float, spacing: float,
            hash_: str) -> bytes:  # fmt: skip
    if len(hash_) != HASH_LEN or not hash_.isascii():
        raise ValueError(f"the parameter hash must be {HASH_LEN} ASCII characters")
    header = np.zeros(1, dtype=_HEADER)
    header[0] = (b"WRGM", version, *shape, speed, dt, spacing, hash_.encode())
    return header.tobytes()


def _checked(matrix: np.ndarray, what: str) -> np.ndarray:
    a = np.ascontiguousarray(matrix, dtype="<f8")
    if a.ndim != 2 or a.shape[1] < 2:
        raise ValueError(f"bad {what} shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"the {what} holds non-finite values")
    return a


def write_green_resource(green: GreenMatrix, path: str | Path, hash_: str) -> None:
    """Write a one-wheel ``resources/green.bin`` (version 2: rail, then sleeper matrix)."""
    rail = _checked(green.rail, "Green matrix")
    sleeper = _checked(green.sleeper, "Green matrix")
    if rail.shape != sleeper.shape:
        raise ValueError(f"bad Green matrix shape {rail.shape} / {sleeper.shape}")
    s = green.settings
    head = _header(RESOURCE_VERSION, rail.shape, s.speed, s.dt, green.track.sleeper.spacing, hash_)
    crc = zlib.crc32(sleeper.data, zlib.crc32(rail.data, zlib.crc32(head)))
    with open(path, "wb") as fh:
        fh.write(head)
        fh.write(struct.pack("<II", crc, 0))
        fh.write(rail.tobytes())
        fh.write(sleeper.tobytes())


def write_vehicle_resource(green: VehicleGreen, path: str | Path, hash_: str) -> None:
    """Write an N-wheel ``resources/green.bin`` (version 3).

    After the header (whose bytes 108-111 hold N): uint32 number of matrices Q, uint32 0,
    float64 offsets[N], int64 pair_index[N][N], int64 pair_shift[N][N], then the Q rail
    matrices, row-major. The CRC-32 covers bytes 0-103 and everything from 108 on.
    """
    n = len(green.offsets)
    if not 2 <= n <= MAX_WHEELS:
        raise ValueError(f"an N-wheel resource holds 2 to {MAX_WHEELS} wheels, got {n}")
    matrices = [_checked(m, f"Green matrix {q}") for q, m in enumerate(green.matrices)]
    if any(m.shape != matrices[0].shape for m in matrices):
        raise ValueError("the vehicle's Green matrices differ in shape")
    s = green.settings
    head = _header(RESOURCE_VERSION_WHEELS, matrices[0].shape, s.speed, s.dt,
                   green.track.sleeper.spacing, hash_)  # fmt: skip
    index = np.ascontiguousarray(green.pair_index, dtype="<i8")
    shift = np.ascontiguousarray(green.pair_shift, dtype="<i8")
    if index.shape != (n, n) or shift.shape != (n, n) or index.max() >= len(matrices):
        raise ValueError("the pair tables do not match the wheels and matrices")
    body = b"".join([
        struct.pack("<I", n), struct.pack("<II", len(matrices), 0),
        np.asarray(green.offsets, dtype="<f8").tobytes(), index.tobytes(), shift.tobytes(),
    ])  # fmt: skip
    crc = zlib.crc32(body, zlib.crc32(head))
    for m in matrices:
        crc = zlib.crc32(m.data, crc)
    with open(path, "wb") as fh:
        fh.write(head)
        fh.write(struct.pack("<I", crc))
        fh.write(body)
        for m in matrices:
            fh.write(m.tobytes())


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
) -> str:
    """Expand a filled single-wheel model description into one for ``len(offsets)`` wheels.

    Every per-wheel variable is repeated as ``wheel_<i>.<name>`` at value reference
    ``vr + 100 i`` with wheel i's start value; ``sleeper_displacement`` (a one-wheel
    output) is dropped, ``wheel_<i>.offset`` (constant, m) added; the model structure
    lists the new outputs.
    """
    n = len(offsets)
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
        if vr == SLEEPER_VR:
            continue
        if vr not in PER_WHEEL_VRS:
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
