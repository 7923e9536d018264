"""What the node tests share at module level (their fixtures are in conftest.py).

``NEEDS_AMENT``: the mark that skips a module run outside ``./scripts/test.sh``, which
sets AMENT_PREFIX_PATH so that the installed executables are found as ``ros2 run``
finds them. ``CHEAP``: the small Green matrix the nodes run on (dt 0.1 ms, 50 ms of
memory, a 2 kHz band), and ``MODEL``, the default track and wheel.
"""

import os

import pytest

from wheelrail_ros.model import parameters
from wheelrail_ros.model.green_matrix import GreenMatrixSettings

NEEDS_AMENT = pytest.mark.skipif(
    not os.environ.get("AMENT_PREFIX_PATH"),
    reason="AMENT_PREFIX_PATH is unset (run through ./scripts/test.sh)",
)
CHEAP = GreenMatrixSettings(speed=24.0, dt=1e-4, memory=0.05, fmax_hz=2000.0, df_hz=4.0, nodes=10)
MODEL = parameters.preset("uic60")
