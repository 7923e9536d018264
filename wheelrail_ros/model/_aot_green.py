"""The Green table's kernels compiled ahead of time: a new speed or dt without numba.

In a fresh process, importing numba and loading its first cached kernel cost
0.6-0.9 s here, more than assembling a whole Green matrix for a new speed on a
cached track. :func:`build` compiles the *same* Python source as the JIT path
(:mod:`._green_kernels`: the row assembly, the resampling in time, the Filon rows),
with their numba flags but serial (``numba.pycc`` cannot compile ``parallel=True``
loops: ``prange`` is then ``range``), into an extension module beside the stepper's
(:mod:`._aot`: ``<cache>/kernels/``, named by a hash of the kernel sources, the
numba, llvmlite, numpy and Python versions and the CPU). Its functions release the
GIL; :func:`kernel` runs one in :func:`threads` threads over independent parts of
the call (rows, bay pairs or lags), or returns the numba dispatcher where the module
is not built (same values to round-off: ``test/test_green_table.py`` holds them
within 1e-14); ``WHEELRAIL_AOT=0`` turns it off.

The compiled functions check nothing of their arguments' types (numba's unboxing
only compares the item size), so :func:`kernel` wraps each in a check of every
array's dtype, dimensions and C order: arguments of any other type go to the JIT
kernel (which takes any layout), never to compiled code that would misread them.

``wheelrail precompute --kernel`` builds it with the stepper's module;
``python -m wheelrail_ros.model._aot_green`` alone (10-20 s, once per install and
machine; a C compiler is needed).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from . import _aot

SOURCES = ("_aot_green.py", "_green_kernels.py")
# Per kernel: its argument types, in numba's notation and as (dtype, ndim) for the check
# (None: a scalar). The tables are C-contiguous: mapped files or arrays made here.
_ARGS = {
    "rail_rows": ("float64[:, :, :, ::1]", "float64[::1]", "float64[::1]", "float64",
                  "float64[::1]", "float64", "float64", "boolean", "float64[:, ::1]"),
    "sleeper_rows": ("float64[:, :, ::1]", "float64[::1]", "float64[::1]", "float64",
                     "float64[::1]", "float64", "float64", "boolean", "float64[:, ::1]"),
    "resample_lags": ("float64[:, :, ::1]", "int64[::1]", "float64[:, ::1]",
                      "float64[:, :, ::1]"),
    "filon_rows": ("float64[::1]", "float64[::1]", "int64[::1]", "float64[:, ::1]", "int64",
                   "float64[::1]", "float64[::1]", "float64[::1]", "float64[::1]",
                   "float64[::1]", "float64[::1]", "float64", "float64[:, ::1]"),
}  # fmt: skip
_NAME: list[str] = []
_LOADED: dict[str, ModuleType | None] = {}


def _kind(text: str) -> tuple[np.dtype, int] | None:
    if "[" not in text:
        return None
    return np.dtype(text.split("[")[0]), text.count(",") + 1


def module_name() -> str:
    """Name of the compiled module for these sources, versions and CPU."""
    if not _NAME:
        _NAME.append(_aot.hashed_name("wheelrail_green", SOURCES))
    return _NAME[0]


def module_path(directory: str | Path | None = None) -> Path:
    """Where the compiled module lives (it may not exist)."""
    return _aot.kernel_path(module_name(), directory)


def load(directory: str | Path | None = None) -> ModuleType | None:
    """Return the compiled module if it was built (and is not turned off), else None."""
    if os.environ.get(_aot.ENV_VAR, "1") == "0":
        return None
    path = module_path(directory)
    key = str(path)
    if key not in _LOADED:
        _LOADED[key] = _aot.import_extension(path, module_name())
    return _LOADED[key]


# Per kernel, the arguments split along their first axis into independent parts, one
# per thread (rows of the matrix, bay pairs of the table, lags of the Filon rows).
_SPLIT = {"rail_rows": (4, 8), "sleeper_rows": (4, 8), "resample_lags": (0, 3),
          "filon_rows": (1, 2, 3, 12)}  # fmt: skip


def threads() -> int:
    """Threads the compiled kernels use: this process's CPUs, at most ``NUMBA_NUM_THREADS``.

    The same limit as numba's JIT kernels where that variable is set.
    """
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    limit = os.environ.get("NUMBA_NUM_THREADS", "").strip()
    if limit.isdigit() and int(limit) > 0:
        n = min(n, int(limit))
    return max(1, n)


def _parallel(name: str, func: Callable[..., None], args: tuple) -> None:
    """Run ``func`` on :func:`threads` parts of ``args`` at once (it releases the GIL)."""
    split = _SPLIT[name]
    n = args[split[0]].shape[0]
    parts = max(1, min(threads(), n))  # an empty call runs once, as the JIT kernel would
    bounds = [n * k // parts for k in range(parts + 1)]
    errors: list[BaseException] = []

    def run(k: int) -> None:
        part = list(args)
        for i in split:
            part[i] = args[i][bounds[k] : bounds[k + 1]]
        try:
            func(*part)
        except BaseException as exc:  # noqa: BLE001 - raised again in the caller
            errors.append(exc)

    others = [threading.Thread(target=run, args=(k,)) for k in range(1, parts)]
    for t in others:
        t.start()
    run(0)
    for t in others:
        t.join()
    if errors:
        raise errors[0]


def _checked(name: str, func: Callable[..., None]) -> Callable[..., None]:
    """``func`` where every array argument has the exported type, else the JIT kernel."""
    kinds = [_kind(t) for t in _ARGS[name]]

    def call(*args: Any) -> None:
        if len(args) == len(kinds) and all(
            kind is None or (isinstance(a, np.ndarray) and a.dtype == kind[0]
                             and a.ndim == kind[1] and a.flags.c_contiguous)
            for a, kind in zip(args, kinds, strict=True)
        ):  # fmt: skip
            _parallel(name, func, args)
        else:  # e.g. a strided view: numba's dispatcher takes any layout
            _jit(name)(*args)

    return call


def _jit(name: str) -> Callable[..., None]:
    from . import _green_kernels

    return getattr(_green_kernels, f"_{name}")


def kernel(name: str) -> Callable[..., None]:
    """Return kernel ``name`` (of :data:`_ARGS`): compiled ahead of time if built, else JIT."""
    module = load()
    if module is not None and hasattr(module, name):
        return _checked(name, getattr(module, name))
    return _jit(name)


def build(directory: str | Path | None = None, *, force: bool = False) -> tuple[Path, float]:
    """Compile the Green kernels (unless built, or ``force``) into ``directory/kernels``.

    ``directory`` defaults to the cache. Returns (the module's path, seconds taken).
    """

    def export(cc: Any) -> None:  # noqa: ANN401 - numba.pycc.CC
        from . import _green_kernels

        for name, serial in _serial(_green_kernels).items():
            cc.export(name, f"void({', '.join(_ARGS[name])})")(serial)

    path = module_path(directory)
    if path.is_file() and not force:  # reused: numba.pycc not even imported
        return path, 0.0
    with _releasing_the_gil():
        seconds = _aot.compile_module(module_name(), path, export, "the Green kernels", force)
    _LOADED.pop(str(path), None)
    return path, seconds


@contextlib.contextmanager
def _releasing_the_gil() -> Iterator[None]:
    """Make pycc's exported functions release the GIL, as ``nogil=True`` does for the JIT.

    pycc compiles its exports with default flags (the GIL held); the kernels touch no
    Python object, so their wrappers may release it, and :func:`_parallel` run parts of
    one call in threads.
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numba.pycc announces its deprecation
        from numba.pycc import compiler

    plain = compiler.Flags

    class Flags(plain):  # type: ignore[misc, valid-type]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.release_gil = True

    compiler.Flags = Flags
    try:
        yield
    finally:
        compiler.Flags = plain


def _serial(kernels: ModuleType) -> dict[str, Callable[..., None]]:
    """Per kernel, a function of its arguments calling its source compiled serially.

    The JIT kernel's own Python source and numba flags, without ``parallel``; pycc
    compiles only the call (its own flags would not be the kernel's).
    """
    from numba import njit

    def serial(name: str) -> Callable[..., None]:
        jit = getattr(kernels, f"_{name}")
        options = {k: v for k, v in jit.targetoptions.items() if k not in ("parallel", "cache")}
        return njit(**options)(jit.py_func)

    rail, sleeper = serial("rail_rows"), serial("sleeper_rows")
    resample, filon = serial("resample_lags"), serial("filon_rows")

    def rail_rows(table, nodes, weights, d, positions, offset, step, grid, out):  # noqa: ANN001, ANN202
        rail(table, nodes, weights, d, positions, offset, step, grid, out)

    def sleeper_rows(table, nodes, weights, d, positions, offset, step, grid, out):  # noqa: ANN001, ANN202
        sleeper(table, nodes, weights, d, positions, offset, step, grid, out)

    def resample_lags(src, start, weights, out):  # noqa: ANN001, ANN202
        resample(src, start, weights, out)

    def filon_rows(omega, t, lags, coef, n_fft, cos_table, sin_table, sub, upper, inv_diag, z,  # noqa: ANN001, ANN202, E501
                   scale, out):  # fmt: skip
        filon(omega, t, lags, coef, n_fft, cos_table, sin_table, sub, upper, inv_diag, z, scale,
              out)  # fmt: skip

    return {"rail_rows": rail_rows, "sleeper_rows": sleeper_rows,
            "resample_lags": resample_lags, "filon_rows": filon_rows}  # fmt: skip


def main() -> int:
    """``python -m wheelrail_ros.model._aot_green``: build the module into the cache directory."""
    try:
        path, seconds = build()
    except OSError as exc:  # no C compiler, an unwritable cache: one line, the JIT still works
        print(f"wheelrail_ros: {exc}", file=sys.stderr)
        return 1
    print(f"Green kernels compiled ahead of time: {path} ({seconds:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
