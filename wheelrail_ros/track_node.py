"""ROS 2 node publishing the wheel/rail contact state (placeholder).

The node itself is not implemented in this release. This module only exists so
that the ``track_node`` executable is installed where ``ros2 run`` looks for it
and fails loudly and honestly instead of being missing.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

NOT_IMPLEMENTED_MESSAGE = (
    "track_node: the ROS 2 node is not implemented yet in this release "
    "(tracked as the node issue); use the `wheelrail` CLI"
)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the track node (placeholder that always fails).

    Parameters
    ----------
    argv : Sequence[str] or None, optional
        Command-line arguments (without the program name). Ignored for now;
        defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: always 2, because the node is not implemented yet.
    """
    del argv  # unused until the node exists
    print(NOT_IMPLEMENTED_MESSAGE, file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
