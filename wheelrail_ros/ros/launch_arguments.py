"""The track_node parameters the launch files expose as launch arguments.

Pure data and text, no ``launch`` and no rclpy: launch/track.launch.py and
launch/coupled.launch.py declare one argument per name of :data:`TRACK_ARGUMENTS`,
described from the node's own table (:data:`~.track_parameters.PARAMETERS`, the one
source of the defaults and descriptions, also of config/track.yaml and
``track_node --help``). An argument left empty, its launch default, keeps the value of
the parameter file (config/track.yaml holds the node's defaults); :func:`overrides`
turns the arguments that were given into parameters, typed as ``-p name:=value``
would type them.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import yaml

from .track_parameters import PARAMETERS

TRACK_ARGUMENTS = (
    "stepping_mode",
    "coupling",
    "wheel_offsets",
    "speed",
    "speed_min",
    "speed_max",
    "static_load",
    "green_matrix_file",
    "irregularity_profile",
    "support_defects",
    "defect_zone",
)
"""The track_node parameters a user sets at launch (the others: params_file)."""

TEXT_PARAMETERS = ("green_matrix_file", "irregularity_profile")
"""Taken as given, never parsed (a file name may look like a number)."""


def description(name: str) -> str:
    """Return the launch argument's description: the parameter's, its default, how to keep it."""
    default, text, read_only, _ = PARAMETERS[name]
    shown = json.dumps(default) if isinstance(default, (list, str)) else repr(default)
    restart = "" if read_only else "; settable at run time too"
    return f"{text} (node default {shown}{restart}); empty: as in params_file"


def overrides(given: Mapping[str, str]) -> dict[str, Any]:
    """Return the parameters of the launch arguments ``given`` (name: text) that are not empty.

    As ``-p name:=value``: ``100000`` an integer, ``24.0`` a double, ``[0.0, 2.5]`` a
    list of doubles, ``["0.6:voided"]`` a list of strings, ``lockstep`` a string; the
    file names stay text.
    """
    out: dict[str, Any] = {}
    for name, text in given.items():
        if name not in PARAMETERS:
            raise KeyError(f"{name!r} is not a track_node parameter")
        if text == "":
            continue
        out[name] = text if name in TEXT_PARAMETERS else yaml.safe_load(text)
    return out
