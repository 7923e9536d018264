"""Compile, describe and zip an FMU folder: the platform C compiler and the archive.

Kept apart from :mod:`~wheelrail_ros.fmi.build` (the FMUs' contents) so that each module
stays short; ``build`` re-exports ``CFLAGS``, ``compile_sources`` and ``zip_fmu``.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import zipfile
from collections.abc import Sequence
from pathlib import Path

from .. import __version__
from .track_resource import MODEL_IDENTIFIER

__all__ = ["CFLAGS", "FMUBuildError", "compile_sources", "readme", "zip_fmu"]


class FMUBuildError(RuntimeError):
    """The FMU could not be built: no compiler, a compile error, or missing sources."""


CFLAGS = (  # strict C: the sources build with -Werror too (the tests add it)
    "-std=c11",
    "-pedantic",
    "-O3",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-ffp-contract=off",  # no fused multiply-add: the same rounding as the Python stepper
    "-Wall",
    "-Wextra",
    "-pthread",  # the weights shared between instances are guarded by a mutex
)


def compile_sources(
    cc: str, headers: Path, root: Path, sources: Sequence[str], library: Path, what: str
) -> None:
    """Compile ``root/sources/<sources>`` into the shared ``library`` (CFLAGS, libm).

    ``$WHEELRAIL_FMU_CFLAGS`` adds flags (the strict-C test adds ``-Werror``).
    """
    extra = os.environ.get("WHEELRAIL_FMU_CFLAGS", "").split()  # e.g. -Werror
    cmd = [cc, *CFLAGS, *extra, f"-I{root / 'sources'}", f"-I{headers}", "-o", str(library)]
    cmd += [str(root / "sources" / n) for n in sources] + ["-lm"]
    try:
        result = subprocess.run(cmd, capture_output=True, text=True, check=False)
    except OSError as exc:
        raise FMUBuildError(f"cannot run the C compiler {cc}: {exc}") from None
    if result.returncode != 0:
        raise FMUBuildError(f"compiling {what} failed ({' '.join(cmd)}):\n{result.stderr.strip()}")


def zip_fmu(root: Path, output: Path) -> None:
    """Zip the FMU folder ``root`` into ``output``, atomically, honouring the umask."""
    fd, partial = tempfile.mkstemp(dir=output.parent, prefix=output.name, suffix=".tmp")
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(partial, 0o666 & ~umask)  # mkstemp's 0600 would survive os.replace
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(root).as_posix())
        os.replace(partial, output)
    finally:
        if os.path.exists(partial):
            os.unlink(partial)


def readme(model_identifier: str, fmi_version: int, sources: tuple[str, ...]) -> str:
    return (
        f"{model_identifier} FMU sources (FMI {fmi_version}.0 Co-Simulation), wheelrail_ros "
        f"{__version__}.\n\n"
        "model.c: the model, behind model.h; cosimulation.c/.h and "
        f"fmi{fmi_version}Functions.c: the FMI glue, common to every wheelrail_ros FMU; "
        "config.h: this FMU's instantiation token and start values.\n"
        + ("The Green matrix is read at run time from resources/green.bin.\n"
           if model_identifier == MODEL_IDENTIFIER else "")
        + f"Build (the FMI {fmi_version} headers fmi{fmi_version}Functions.h etc. on the "
        "include path):\n\n"
        f"  cc {' '.join(CFLAGS)} -I. -I<fmi-headers> -o {model_identifier}.so "
        f"{' '.join(sources)} -lm\n"
        + (
            "\nbuildDescription.xml describes the same build (FMI 3.0).\n"
            if fmi_version == 3
            else ""
        )
    )
