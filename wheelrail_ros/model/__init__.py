"""The physics: parameters, track receptance, Green functions and matrix, stepper.

Data flows one way through these modules: :mod:`.parameters` ->
:mod:`.beam` / :mod:`.track` (receptance) -> :mod:`.impulse` (Green functions)
-> :mod:`.green_matrix` (the checked matrix file) -> :mod:`.stepper` ->
:mod:`.simulation`, :mod:`.harmonic`, :mod:`.coupling`. Nothing here imports
ROS, FMI, the command line or plotting.
"""

import hashlib as _hashlib
import os as _os
import sys as _sys
from pathlib import Path as _Path


def numba_cache_key(directory: str | _Path) -> str:
    """Return a key that changes whenever a ``*.py`` file in ``directory`` changes (size, time)."""
    stamp = _hashlib.sha256()
    with _os.scandir(directory) as entries:
        files = sorted((e.name, e.stat()) for e in entries if e.name.endswith(".py"))
    for name, st in files:
        stamp.update(f"{name} {st.st_size} {st.st_mtime_ns}\n".encode())
    return stamp.hexdigest()[:16]


def _key_numba_cache() -> None:
    """Key numba's on-disk kernel cache by every source file of this package.

    numba checks a cached kernel against its own file's size and time stamp only,
    not against the files of the jitted functions it calls and inlines (the
    coupled solve in the vehicle kernel, the history sums in both kernels), so an
    edit or an upgrade of one of those would load the old machine code: a
    silently wrong number. Under a directory named by all the model sources'
    sizes and time stamps such a kernel is simply absent and is compiled again.
    A ``NUMBA_CACHE_DIR`` set by the user is kept as the base; an unwritable
    directory makes numba fall back to its default place.
    """
    here = _Path(__file__).parent
    base = _os.environ.get("WHEELRAIL_NUMBA_CACHE_BASE") or _os.environ.get("NUMBA_CACHE_DIR")
    if base is None:
        base = str(here / "__pycache__")
    _os.environ["WHEELRAIL_NUMBA_CACHE_BASE"] = base  # child processes key from the same base
    keyed = str(_Path(base) / f"numba-{numba_cache_key(here)}")
    _os.environ["NUMBA_CACHE_DIR"] = keyed
    if "numba" in _sys.modules:  # imported before us: its config was read already
        _sys.modules["numba"].config.CACHE_DIR = keyed


_key_numba_cache()
