r"""Checked array files: the container of Green matrix format v2, and the reader of v1.

Format v2 (``wheelrail_ros/green-matrix`` version 2) is a memory-mappable
container, read without pickle and without copying the arrays::

    offset 0    magic           8 bytes, MAGIC = b"\x89WRGM\r\n\x1a"
    offset 8    header length   uint64, little-endian
    offset 16   header SHA-256  32 bytes (of the header bytes)
    offset 48   header          UTF-8 JSON (sorted keys)
    ...         zero padding to the first multiple of ALIGN (4096 bytes)
    arrays      raw little-endian C-order, each at a multiple of ALIGN

The header carries the format name and version, every parameter the arrays
depend on (the caller's metadata: track, settings, their hash), the layout of
each array (``arrays``: name -> dtype, shape, offset, nbytes), the file size and
``content_sha256``, a SHA-256 over every array's name, dtype, shape and bytes.

Checks. The header is always verified (its hash, format, version, layout, the
file size: a truncated file is refused by name). The content checksum needs
every byte of the arrays, which a mapped file otherwise never reads whole
(64 MB at the defaults: ~35 ms here), so it is verified **once per file and
recorded**: a stamp in ``<cache dir>/verified/`` holds the file's device, inode,
size, mtime and ctime (ns) with the checksum it matched. While they all match,
the file is taken as verified; any write to the file changes its ctime (which no
tool can set back), so a modified file is verified again, and refused if its
bytes no longer match. ``verify="always"`` checks the bytes on every load.
Where no stamp can be written (a read-only cache) every load verifies.

Version 1 (``np.savez`` with ``metadata_json``, ``metadata_sha256`` and
``content_sha256`` members) is still read, by :func:`read_checked_npz`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import mmap
import os
import struct
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import cache

MAGIC = b"\x89WRGM\r\n\x1a"
"""First 8 bytes of a v2 file (a high byte and CR LF catch text-mode mangling, as in PNG)."""
ALIGN = 4096
_PREFIX = struct.Struct("<8sQ32s")
_MAX_HEADER = 1 << 26
logger = logging.getLogger("wheelrail_ros.cache")
Array = npt.NDArray[Any]


class MatrixFileError(ValueError):
    """A matrix file that cannot be used: unreadable, corrupt, foreign or stale."""


def sha256_hex(data: bytes) -> str:
    """Return the SHA-256 of ``data`` as hex."""
    return hashlib.sha256(data).hexdigest()


def content_sha256(arrays: Mapping[str, Array]) -> str:
    """SHA-256 over the names, dtypes, shapes and bytes of ``arrays`` (in name order)."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        a = a.astype(a.dtype.newbyteorder("<"), copy=False)
        h.update(f"{name}:{a.dtype.str}:{list(a.shape)}".encode())
        h.update(memoryview(a).cast("B"))
    return h.hexdigest()


def is_v2(path: str | Path) -> bool:
    """Return True if ``path`` starts with the v2 magic bytes."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def is_matrix_file(path: str | Path) -> bool:
    """Return True for a file that looks like a matrix file of either version (v2 or a zip)."""
    return is_v2(path) or (Path(path).is_file() and zipfile.is_zipfile(path))


# --------------------------------------------------------------------------- writing


def _aligned(n: int) -> int:
    return -(-n // ALIGN) * ALIGN


def _layout(
    meta: Mapping[str, Any], specs: Mapping[str, tuple[np.dtype, tuple[int, ...]]], checksum: str
) -> tuple[bytes, int, dict[str, dict[str, Any]]]:
    """(header text, start of the arrays, layout) for ``specs`` (name -> (dtype, shape))."""
    layout: dict[str, dict[str, Any]] = {}
    header = dict(meta, content_sha256=checksum)
    # The header's length decides where the arrays start: lay out until it is stable.
    start = ALIGN
    while True:
        offset = start
        for name in sorted(specs):
            dtype, shape = specs[name]
            nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
            layout[name] = {"dtype": dtype.str, "shape": list(shape), "offset": offset,
                            "nbytes": nbytes}  # fmt: skip
            offset = _aligned(offset + nbytes)
        header.update(arrays=layout, file_size=offset)
        text = json.dumps(header, sort_keys=True).encode()
        need = _aligned(_PREFIX.size + len(text))
        if need <= start:
            return text, start, layout
        start = need


def _prefix(text: bytes) -> bytes:
    return _PREFIX.pack(MAGIC, len(text), hashlib.sha256(text).digest())


def _dtype(name: str, dtype: npt.DTypeLike) -> np.dtype:
    dtype = np.dtype(dtype)
    if dtype.kind not in "fiuc":
        raise TypeError(f"array {name!r}: numeric dtype needed, got {dtype}")
    return dtype.newbyteorder("<")


def write_v2(path: str | Path, meta: Mapping[str, Any], arrays: Mapping[str, Array]) -> None:
    """Write a v2 container atomically (:func:`~wheelrail_ros.model.cache.atomic_write`).

    Parameters
    ----------
    path : str or Path
        The file.
    meta : mapping
        JSON-serialisable metadata, with ``format`` and ``version``; the keys
        ``arrays``, ``content_sha256`` and ``file_size`` are added.
    arrays : mapping of str to ndarray
        Numeric arrays, stored little-endian in C order.
    """
    data = {}
    for name, a in arrays.items():
        a = np.ascontiguousarray(a)
        data[name] = a.astype(_dtype(name, a.dtype), copy=False)
    checksum = content_sha256(data)
    text, start, _ = _layout(meta, {k: (a.dtype, a.shape) for k, a in data.items()}, checksum)
    path = Path(path)
    with cache.atomic_write(path) as fh:
        fh.write(_prefix(text))
        fh.write(text)
        fh.write(b"\0" * (start - _PREFIX.size - len(text)))
        position = start
        for name in sorted(data):
            a = data[name]
            fh.write(memoryview(a).cast("B"))
            position += a.nbytes
            pad = _aligned(position) - position
            fh.write(b"\0" * pad)
            position += pad
    # The checksum was just computed from these bytes: record it, so that the first
    # load does not read the whole file again to verify it.
    with contextlib.suppress(OSError):
        _record_verified(path, os.stat(path), checksum)


@contextlib.contextmanager
def create_v2(
    path: str | Path,
    meta: Mapping[str, Any],
    specs: Mapping[str, tuple[tuple[int, ...], npt.DTypeLike]],
) -> Iterator[dict[str, Array]]:
    """Write a v2 container whose arrays are filled in place, on the mapped file.

    The same file as :func:`write_v2` of the filled arrays, without holding them in
    memory beside the file or copying them into it: the block gets writeable views
    of the mapped temporary (``specs``: name -> (shape, dtype)); on leaving it the
    checksum is taken from the mapping, the header written, the file synced and
    renamed into place (:func:`~wheelrail_ros.model.cache.atomic_write`) and its
    verification recorded. The views stay valid, made read-only: they are the
    file's contents, as :func:`read_v2` would map them. On an exception nothing is
    left behind.
    """
    dtypes = {name: (_dtype(name, dtype), tuple(int(n) for n in shape))
              for name, (shape, dtype) in specs.items()}  # fmt: skip
    # The checksum's hex is of fixed length: the layout does not depend on its value.
    text, _, layout = _layout(meta, dtypes, "0" * 64)
    size = int(json.loads(text)["file_size"])
    path = Path(path)
    with cache.atomic_write(path) as fh:
        fh.truncate(size)
        mapping = mmap.mmap(fh.fileno(), size)
        arrays = {name: np.frombuffer(mapping, dtype, int(np.prod(shape, dtype=np.int64)),
                                      layout[name]["offset"]).reshape(shape)
                  for name, (dtype, shape) in dtypes.items()}  # fmt: skip
        yield arrays
        checksum = content_sha256(arrays)
        text, start, _ = _layout(meta, dtypes, checksum)
        head = _prefix(text) + text
        mapping[: len(head)] = head
        for a in arrays.values():
            a.flags.writeable = False
    with contextlib.suppress(OSError):
        _record_verified(path, os.stat(path), checksum)


# --------------------------------------------------------------------------- reading


def read_header(path: str | Path) -> dict[str, Any]:
    """Return the checked header of a v2 file (its hash verified), without mapping the arrays."""
    where = f"matrix file {path}"
    try:
        with open(path, "rb") as fh:
            raw = fh.read(_PREFIX.size)
            if len(raw) < _PREFIX.size or raw[: len(MAGIC)] != MAGIC:
                raise MatrixFileError(f"{where}: not a v2 matrix file")
            _, length, digest = _PREFIX.unpack(raw)
            text = fh.read(min(length, _MAX_HEADER))
    except OSError as exc:
        raise MatrixFileError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    if len(text) != length or hashlib.sha256(text).digest() != digest:
        raise MatrixFileError(f"{where}: header truncated or does not match its hash")
    try:
        meta = json.loads(text.decode())
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise MatrixFileError(f"{where}: corrupt header") from None
    if not isinstance(meta, dict):
        raise MatrixFileError(f"{where}: corrupt header")
    return meta


def read_v2(
    path: str | Path,
    *,
    what: str,
    format_name: str,
    versions: Sequence[int],
    recompute: str,
    verify: str = "once",
) -> tuple[dict[str, Any], dict[str, Array]]:
    """Map a v2 container: its checked header and read-only arrays on the mapped file.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the messages ("Green matrix file").
    format_name : str
        The ``format`` the header must name.
    versions : sequence of int
        Versions this reader accepts.
    recompute : str
        The command that makes the file again, for the message on another version.
    verify : {"once", "always"}
        Verify the content checksum once per file (recorded, module docstring) or
        on every load.

    Returns
    -------
    (dict, dict of ndarray)
        The header and the arrays (views of the mapping; not writeable).

    Raises
    ------
    MatrixFileError
        Missing, truncated, corrupt, foreign, of another version, or modified;
        the message names the file and the reason.
    """
    if verify not in ("once", "always"):
        raise ValueError(f"verify must be 'once' or 'always', got {verify!r}")
    path = Path(path)
    where = f"{what} {path}"
    try:
        fh = open(path, "rb")  # noqa: SIM115 - closed below, the mapping outlives it
    except FileNotFoundError:
        raise MatrixFileError(f"{where}: no such file") from None
    except OSError as exc:
        raise MatrixFileError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    with fh:
        st = os.fstat(fh.fileno())
        raw = fh.read(_PREFIX.size)
        if len(raw) < _PREFIX.size or raw[: len(MAGIC)] != MAGIC:
            raise MatrixFileError(f"{where}: truncated or corrupt (no {what} header)")
        _, length, digest = _PREFIX.unpack(raw)
        if length > min(_MAX_HEADER, st.st_size):
            raise MatrixFileError(f"{where}: truncated or corrupt (header length {length})")
        text = fh.read(length)
        if len(text) != length:
            raise MatrixFileError(f"{where}: truncated or corrupt (header cut short)")
        if hashlib.sha256(text).digest() != digest:
            raise MatrixFileError(f"{where}: header does not match its hash (corrupt or modified)")
        try:
            meta = json.loads(text.decode())
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise MatrixFileError(f"{where}: corrupt header") from None
        if not isinstance(meta, dict) or meta.get("format") != format_name:
            fmt = meta.get("format") if isinstance(meta, dict) else None
            raise MatrixFileError(f"{where}: foreign file (format {fmt!r})")
        if meta.get("version") not in versions:
            raise MatrixFileError(
                f"{where}: format version {meta.get('version')!r}, this release reads "
                f"{', '.join(map(str, versions))}; recompute it with `{recompute}`"
            )
        size = meta.get("file_size")
        if size != st.st_size:
            raise MatrixFileError(
                f"{where}: truncated or corrupt ({st.st_size} bytes, the header says {size})"
            )
        layout = meta.get("arrays")
        if not isinstance(layout, dict):
            raise MatrixFileError(f"{where}: corrupt header (no array layout)")
        mapping = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) if st.st_size else None
    arrays: dict[str, Array] = {}
    try:
        for name, spec in layout.items():
            dtype = np.dtype(spec["dtype"])
            shape = tuple(int(n) for n in spec["shape"])
            offset, nbytes = int(spec["offset"]), int(spec["nbytes"])
            count = int(np.prod(shape, dtype=np.int64))
            if (dtype.kind not in "fiuc" or dtype.byteorder == ">" or offset % ALIGN
                    or nbytes != count * dtype.itemsize or offset + nbytes > st.st_size):
                raise ValueError(name)  # fmt: skip
            arrays[name] = np.frombuffer(mapping, dtype, count, offset).reshape(shape)
    except (KeyError, TypeError, ValueError) as exc:
        raise MatrixFileError(f"{where}: corrupt header (array {exc})") from None
    _verify_content(path, st, meta, arrays, where, verify)
    return meta, arrays


# --------------------------------------------------------------------------- the content check


def _stamp_path(path: Path) -> Path:
    key = sha256_hex(str(path.resolve()).encode())[:24]
    return cache.cache_dir() / "verified" / f"{key}.json"


def _identity(path: Path, st: os.stat_result, checksum: str) -> dict[str, Any]:
    return {"path": str(path.resolve()), "dev": st.st_dev, "ino": st.st_ino,
            "size": st.st_size, "mtime_ns": st.st_mtime_ns, "ctime_ns": st.st_ctime_ns,
            "content_sha256": checksum}  # fmt: skip


def _verify_content(
    path: Path, st: os.stat_result, meta: dict, arrays: dict[str, Array], where: str, verify: str
) -> None:
    checksum = meta.get("content_sha256")
    stamp = _stamp_path(path)
    identity = _identity(path, st, str(checksum))
    if verify == "once":
        with contextlib.suppress(OSError, ValueError):
            if json.loads(stamp.read_text()) == identity:
                return
    if content_sha256(arrays) != checksum:
        raise MatrixFileError(f"{where}: matrix data does not match its checksum (corrupt)")
    try:
        _record_verified(path, st, str(checksum))
    except OSError as exc:
        logger.debug("cannot record the verification of %s (%s)", path, exc)


def _record_verified(path: Path, st: os.stat_result, checksum: str) -> None:
    """Write the stamp of a file whose bytes match ``checksum`` (module docstring).

    Not synced to disk: a stamp lost in a crash only costs one verification, and
    one cut short does not parse, so it is never taken for a match.
    """
    stamp = _stamp_path(path)
    stamp.parent.mkdir(parents=True, exist_ok=True)
    with cache.atomic_write(stamp, durable=False) as fh:
        fh.write(json.dumps(_identity(path, st, checksum), sort_keys=True).encode())


# --------------------------------------------------------------------------- version 1


def read_checked_npz(
    path: Path,
    *,
    what: str,
    format_name: str,
    version: int,
    arrays: Sequence[str] | None,
    recompute: str,
) -> tuple[dict[str, Any], dict[str, Array]]:
    """Read a checked v1 ``.npz`` file: its metadata and arrays, both verified against their hashes.

    No pickle; a missing, truncated, corrupt, foreign, other-version or
    modified file raises :class:`MatrixFileError` naming the file and the reason.

    Parameters
    ----------
    path : Path
        The file.
    what : str
        What the file is, for the messages ("Green matrix file").
    format_name, version : str, int
        The format this reader accepts.
    arrays : sequence of str, or None
        The arrays the file must hold; None takes every array named ``matrix_*``.
    recompute : str
        The command that makes the file again, for the message on another version.

    Returns
    -------
    (dict, dict of ndarray)
        The metadata and the arrays.
    """
    where = f"{what} {path}"
    if not path.is_file():
        raise MatrixFileError(f"{where}: no such file")
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = set(npz.files)
            need = {"metadata_json", "metadata_sha256", "content_sha256"} | set(arrays or ())
            if not need <= names:
                raise MatrixFileError(
                    f"{where}: not a wheelrail_ros {what.removesuffix(' file')} (missing "
                    f"{', '.join(sorted(need - names))})"
                )
            meta_json = str(npz["metadata_json"])
            meta_hash = str(npz["metadata_sha256"])
            content_hash = str(npz["content_sha256"])
            wanted = arrays or [n for n in npz.files if n.startswith("matrix_")]
            data = {name: npz[name] for name in wanted}
    except MatrixFileError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as exc:
        raise MatrixFileError(f"{where}: truncated or corrupt ({exc})") from None
    try:
        meta = json.loads(meta_json)
    except json.JSONDecodeError:
        raise MatrixFileError(f"{where}: corrupt metadata") from None
    if not isinstance(meta, dict) or meta.get("format") != format_name:
        fmt = meta.get("format") if isinstance(meta, dict) else None
        raise MatrixFileError(f"{where}: foreign file (format {fmt!r})")
    if meta.get("version") != version:
        raise MatrixFileError(
            f"{where}: format version {meta.get('version')!r}, this release reads "
            f"{version}; recompute it with `{recompute}`"
        )
    if sha256_hex(meta_json.encode()) != meta_hash:
        raise MatrixFileError(f"{where}: metadata does not match its hash (modified?)")
    if v1_content_hash(data) != content_hash:
        raise MatrixFileError(f"{where}: matrix data does not match its hash (corrupt)")
    return meta, data


def v1_content_hash(arrays: Mapping[str, Array]) -> str:
    """Return the v1 content hash: names, shapes and float64 little-endian bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name], dtype="<f8")
        h.update(name.encode() + str(a.shape).encode())
        h.update(memoryview(a).cast("B"))
    return h.hexdigest()
