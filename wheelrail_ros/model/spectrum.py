"""The spectrum of a run's contact force (the sleeper-passing harmonics, the paper's Fig. 22).

Re-exported by :mod:`~.simulation` (``simulation.force_spectrum``), whose results it reads.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

Real = npt.NDArray[np.float64]


def force_spectrum(
    result: Any, window: tuple[float, float] | None = None
) -> tuple[Real, Real]:
    """One-sided amplitude spectrum of P - mean over the window (the paper's Fig. 22).

    ``result`` is a :class:`~.simulation.SimulationResult` (or one wheel's of a
    :class:`~.vehicle_simulation.VehicleResult`); ``window`` as its ``summary``.

    With N samples in the window, bin k is at ``k / (N dt)`` Hz and its
    amplitude is ``2 |X_k| / N`` (``|X_k| / N`` at 0 and Nyquist), so a force
    ``A cos(2 pi f t)`` with f on a bin gives amplitude A. Over a whole number
    of bays (the automatic window) the sleeper-passing harmonics ``k V / d``
    fall on bins and a periodic steady state has no leakage.

    Returns
    -------
    (frequency_hz, amplitude_n) : ndarray, ndarray
        Bins 0 .. N/2 (bin 0 is 0: the mean is removed).
    """
    sl, _, _ = result.window_slice(window)
    p = result.force_n[sl]
    n = p.size
    spec = np.abs(np.fft.rfft(p - p.mean())) / n
    spec[1 : (n + 1) // 2] *= 2.0  # every bin but 0 and (for even n) Nyquist
    return np.fft.rfftfreq(n, result.dt_s), spec
