"""What the FMU tests share: the cheap matrix, the strict-C build, an fmpy slave, libcosim.

Imported as ``from _fmu_helpers import ...`` (test/conftest.py puts test/ on sys.path).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from wheelrail_ros.model import parameters
from wheelrail_ros.model.green_matrix import GreenMatrix, GreenMatrixSettings, compute_green_matrix

# The cheap matrix of the FMU tests: UIC60 at 24 m/s, 250 x 501 (dt 0.1 ms, memory 50 ms).
CHEAP = GreenMatrixSettings(speed=24, dt=1e-4, memory=0.05, fmax_hz=2000, df_hz=4, nodes=10)


def cheap_green() -> GreenMatrix:
    """The UIC60 track's Green matrix on :data:`CHEAP`."""
    return compute_green_matrix(parameters.preset("uic60").track, CHEAP)


def skip_without_compiler() -> None:
    """Skip the calling test module when there is no C compiler (call at module level)."""
    if shutil.which("cc") is None and shutil.which("gcc") is None:  # pragma: no cover
        pytest.skip("no C compiler", allow_module_level=True)


@contextmanager
def strict_c() -> Iterator[None]:
    """FMUs built inside are compiled with -Werror on top of the strict C flags."""
    old = os.environ.get("WHEELRAIL_FMU_CFLAGS")
    os.environ["WHEELRAIL_FMU_CFLAGS"] = "-Werror"  # strict C: no warning at all
    try:
        yield
    finally:
        if old is None:
            del os.environ["WHEELRAIL_FMU_CFLAGS"]
        else:
            os.environ["WHEELRAIL_FMU_CFLAGS"] = old


def strict_build(build: Callable[..., Path], *args: Any, **kwargs: Any) -> Path:
    """``build(*args, **kwargs)`` (an FMU builder) inside :func:`strict_c`."""
    with strict_c():
        return build(*args, **kwargs)


class FMUSlave:
    """An FMI 2 (FMU2Slave) or FMI 3 (FMU3Slave) instance, variables by name.

    ``params`` are set in initialization mode (Booleans with setBoolean, the rest as
    reals); the time starts at 0 and advances with :meth:`step`.
    """

    def __init__(self, version: int, unzipdir: Path, instance: str = "test", **params: Any):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        self.md = read_model_description(str(unzipdir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.version = version
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=str(unzipdir), instanceName=instance,
                       modelIdentifier=self.md.coSimulation.modelIdentifier)  # fmt: skip
        self.fmu.instantiate()
        if version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        for name, value in params.items():
            if isinstance(value, bool):
                self.fmu.setBoolean([self.vr[name]], [value])
            else:
                self.set(**{name: value})
        self.fmu.exitInitializationMode()
        self.time = 0.0

    def set(self, **values: float) -> None:
        """Set reals by name."""
        setter = self.fmu.setReal if self.version == 2 else self.fmu.setFloat64
        for name, value in values.items():
            setter([self.vr[name]], [value])

    def get(self, *names: str) -> list[float]:
        """Get reals by name."""
        getter = self.fmu.getReal if self.version == 2 else self.fmu.getFloat64
        return getter([self.vr[n] for n in names])

    def boolean(self, name: str) -> bool:
        """Get a Boolean by name."""
        return self.fmu.getBoolean([self.vr[name]])[0]

    def integer(self, name: str) -> int:
        """Get an Integer (FMI 2) or Int32 (FMI 3) by name."""
        getter = self.fmu.getInteger if self.version == 2 else self.fmu.getInt32
        return getter([self.vr[name]])[0]

    def step(self, h: float) -> None:
        """Advance by h from the slave's time."""
        self.fmu.doStep(self.time, h)
        self.time += h

    def close(self) -> None:
        """Terminate and free the instance."""
        self.fmu.terminate()
        self.fmu.freeInstance()


def libcosim_run(
    path: Path, step: float, n: int, outputs: Sequence[str], initial: dict | None = None
) -> np.ndarray:
    """Run the FMU alone in OSP libcosim: n steps of ``step`` s, the outputs after each.

    ``initial``: real initial values by name. Returns an (n, len(outputs)) array.
    """
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(step_size=int(round(step * 1e9)))
    slave = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="track"))
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(slave)}
    for name, value in (initial or {}).items():
        assert ex.real_initial_value(slave, refs[name], value)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    values = []
    for _ in range(n):
        assert ex.step()
        values.append(observer.last_real_values(slave, [refs[o] for o in outputs]))
    return np.array(values)
