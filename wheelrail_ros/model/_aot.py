"""The one-wheel step kernel compiled ahead of time: a run without importing numba.

Importing numba and loading its cached kernels costs about 0.5-1 s per process,
more than a whole short ``wheelrail simulate`` needs. :func:`build` compiles the
*same* Python source as the JIT path (:func:`._stepper_kernel._advance` and
:func:`._weights.shape_rows`, with their numba flags) once, with ``numba.pycc``,
into an extension module in the cache directory (``kernels/``); :func:`load`
imports it with numpy alone. The module's name carries a hash of the kernel
sources, the numba, llvmlite and numpy versions, the Python version and the CPU,
so a changed kernel or machine never loads a stale one: it is simply absent, and
the stepper takes the numba JIT path as before (same results, bit for bit;
``test/test_stepper.py`` holds it).

``wheelrail precompute`` builds it (a few tens of seconds, once per install and
machine); ``python -m wheelrail_ros.model._aot`` does too. ``WHEELRAIL_AOT=0``
turns its use off.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import platform
import sys
import sysconfig
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

from . import cache

SOURCES = (
    "_aot.py", "_layout.py", "_weights.py", "_decimation.py", "_history.py", "_stepper_kernel.py",
)
ENV_VAR = "WHEELRAIL_AOT"
_LOADED: dict[str, ModuleType | None] = {}
_NAME: list[str] = []

# Argument types of the exported functions (C-contiguous arrays).
_ROWS = "float64[:, ::1], int16[:, ::1], float64[::1], float32[:, ::1], float64[:, ::1], int64[::1]"
ADVANCE_SIGNATURE = (
    f"void({_ROWS}, {_ROWS}, float64[::1], int64, float64[:, :, ::1], int64[::1], "
    "float64[::1], int64[::1], float64[::1], float64[::1], float64, "
    "float64[::1], float64[::1], float64[::1], float64[:, ::1])"
)
SHAPE_ROWS_SIGNATURE = "void(float64[:, ::1], int64, float64[::1], int16[:, ::1], float64[:, ::1])"
WEIGHTS_SIGNATURE = "void(float64[:, ::1], float64, float64[:, ::1])"
SHAPE_GREEN_SIGNATURE = (
    "void(float64[:, ::1], float64, int64, float64[::1], float64[:, ::1], int16[:, ::1], "
    "float64[:, ::1])"
)


def _versions() -> bytes:
    """Identify the installed numba, llvmlite and numpy without importing them."""
    out = []
    for name in ("numba", "llvmlite", "numpy"):
        spec = importlib.util.find_spec(name)
        origin = Path(spec.origin) if spec is not None and spec.origin else None
        if origin is None:
            out.append(f"{name} -")
            continue
        # The version file of each (numba, llvmlite: _version.py; numpy: version.py).
        for version in ("_version.py", "version.py", "__init__.py"):
            f = origin.parent / version
            if f.is_file():
                st = f.stat()
                out.append(f"{name} {f} {st.st_size} {st.st_mtime_ns}")
                break
    return "; ".join(out).encode()


def _cpu() -> bytes:
    """Describe the CPU the module is compiled for (its model and feature flags)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return f"{platform.machine()} {platform.processor()}".encode()
    keep = [ln for ln in text.splitlines() if ln.startswith(("model name", "flags", "Features"))]
    return "\n".join(sorted(set(keep))).encode()


def hashed_name(prefix: str, sources: tuple[str, ...]) -> str:
    """``prefix`` and a hash of ``sources`` (modules here), the versions, Python and CPU."""
    h = hashlib.sha256()
    here = Path(__file__).parent
    for name in sources:
        h.update((here / name).read_bytes())
    h.update(_versions())
    h.update(sys.version.encode())
    h.update(_cpu())
    return f"{prefix}_{h.hexdigest()[:16]}"


def kernel_path(name: str, directory: str | Path | None = None) -> Path:
    """Where the compiled module ``name`` lives in ``directory/kernels`` (default: the cache)."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    base = Path(directory) if directory is not None else cache.cache_dir()
    return base / "kernels" / f"{name}{suffix}"


def module_name() -> str:
    """Name of the compiled module for these sources, versions and CPU."""
    if not _NAME:
        _NAME.append(hashed_name("wheelrail_stepper", SOURCES))
    return _NAME[0]


def module_path(directory: str | Path | None = None) -> Path:
    """Where the compiled module lives (it may not exist)."""
    return kernel_path(module_name(), directory)


def load(directory: str | Path | None = None) -> ModuleType | None:
    """Return the compiled module if it was built (and is not turned off), else None."""
    if os.environ.get(ENV_VAR, "1") == "0":
        return None
    path = module_path(directory)
    key = str(path)
    if key not in _LOADED:
        _LOADED[key] = import_extension(path, module_name())
    return _LOADED[key]


def import_extension(path: Path, name: str) -> ModuleType | None:
    """Import the extension module ``name`` from ``path``; None if absent or broken."""
    if not path.is_file():
        return None
    try:
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is not None and spec.loader is not None:
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            return module
    except (ImportError, OSError):  # a broken file: the JIT path still works
        pass
    return None


def compile_module(
    name: str, path: Path, export: Callable[[Any], None], what: str, force: bool = False
) -> float:
    """Compile the ``numba.pycc`` module ``name`` into ``path``; ``export(cc)`` declares it.

    Built in a temporary directory beside ``path``, then renamed into place; nothing is
    done when ``path`` exists (unless ``force``). Returns the seconds taken (0 if reused).
    Raises OSError (naming ``what``) without a C compiler or when the compile fails.
    """
    import contextlib
    import tempfile
    import warnings

    if path.is_file() and not force:
        return 0.0
    start = time.perf_counter()
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numba.pycc announces its deprecation
        from numba.pycc import CC

        with tempfile.TemporaryDirectory(dir=path.parent, prefix=".build-") as tmp:
            try:
                cc = CC(name)
            except RuntimeError as exc:  # no C compiler
                raise OSError(f"cannot compile {what} ahead of time: no C compiler found "
                              "(numba.pycc needs one)") from exc  # fmt: skip
            cc.output_dir = tmp
            cc.target_cpu = "host"
            cc.verbose = False
            export(cc)
            try:
                with contextlib.redirect_stdout(sys.stderr):
                    cc.compile()
            except Exception as exc:  # distutils and numba raise their own kinds
                raise OSError(f"could not compile {what} ahead of time: {exc}") from exc
            built = [p for p in Path(tmp).iterdir() if p.name.startswith(name)]
            if not built:
                raise OSError(f"numba.pycc wrote no module {name} into {tmp}")
            os.replace(built[0], path)
    return time.perf_counter() - start


def build(directory: str | Path | None = None, *, force: bool = False) -> tuple[Path, float]:
    """Compile the module into ``directory/kernels`` (default: the cache); (path, seconds).

    Nothing is done when it exists (unless ``force``). Needs numba and a C compiler.
    """
    path = module_path(directory)
    seconds = compile_module(module_name(), path, _export, "the stepper kernel", force)
    _LOADED.pop(str(path), None)
    return path, seconds


def _export(cc: Any) -> None:  # noqa: ANN401 - numba.pycc.CC
    """Declare the exported functions of the stepper's module on ``cc``."""
    from numba import types

    from . import _history, _weights
    from . import _stepper_kernel as kernel

    advance = kernel._advance

    @cc.export("advance", ADVANCE_SIGNATURE)
    def _advance_flat(  # noqa: ANN202
        h, b, s, t, la, sp, h2, b2, s2, t2, la2, sp2, kern, first, qbuf, qhead,
        buf, istate, fstate, params, dt, zr, p0, zw, out,
    ):  # fmt: skip
        advance(
            (h, b, s, t, la, sp), (h2, b2, s2, t2, la2, sp2), kern, first, qbuf, qhead,
            buf, istate, fstate, params, dt, zr, p0, zw, out,
        )  # fmt: skip

    cc.export("shape_rows", SHAPE_ROWS_SIGNATURE)(_weights.shape_rows)
    shape_green = _weights.make_shape_green(_history._shape_rows, _history._weight_row)
    weights = _weights.make_weights(_history._weight_row)
    cc.export("shape_green", SHAPE_GREEN_SIGNATURE)(shape_green)
    cc.export("conv_weights", WEIGHTS_SIGNATURE)(weights)
    # The same for a read-only (memory-mapped) Green matrix.
    read_only = types.Array(types.float64, 2, "C", readonly=True)
    sig = types.void(
        read_only, types.float64, types.int64, types.float64[::1], types.float64[:, ::1],
        types.int16[:, ::1], types.float64[:, ::1],
    )  # fmt: skip
    cc.export("shape_green_ro", sig)(shape_green)
    sig = types.void(read_only, types.float64, types.float64[:, ::1])
    cc.export("conv_weights_ro", sig)(weights)
    # The fit of "decimated" rows, through its dispatcher (keeping its numba flags).
    decimate = _history._decimate_green

    def _decimate_flat(g, dt, from_green, h, d, first, ridge, head, coef, last):  # noqa: ANN001, ANN202
        decimate(g, dt, from_green, h, d, first, ridge, head, coef, last)

    for suffix, green_type in (("", types.float64[:, ::1]), ("_ro", read_only)):
        sig = types.void(
            green_type, types.float64, types.boolean, types.float64[::1], types.int64,
            types.int64, types.float64, types.float64[:, ::1], types.float32[:, ::1],
            types.float64[:, ::1],
        )  # fmt: skip
        cc.export("decimate_green" + suffix, sig)(_decimate_flat)


def main() -> int:
    """``python -m wheelrail_ros.model._aot``: build the module into the cache directory."""
    path, seconds = build()
    print(f"stepper kernel compiled ahead of time: {path} ({seconds:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
