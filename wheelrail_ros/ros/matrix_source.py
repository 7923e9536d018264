"""Where track_node's Green matrix comes from: a file, or the cache (with clear messages).

A matrix file is checked before numpy sees it (a non-npz file is named as such);
the cache (:mod:`wheelrail_ros.model.cache`) checks its directory before use (an
unusable one names ``WHEELRAIL_CACHE_DIR``) and says whether the matrix was found,
computed, or recomputed and why; its log records go to the node's log.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..model import cache, matrix_file
from ..model.green_matrix import (
    GreenMatrix,
    GreenMatrixFileError,
    GreenMatrixSettings,
    cached_green_matrix,
    load_green_matrix,
)
from ..model.vehicle_green import VehicleGreen, cached_vehicle_green, load_vehicle_green
from .runtime import StartupError


def green_matrix_for(p: dict[str, Any], track: Any, log: Any) -> GreenMatrix:
    """Return the Green matrix that ``p`` asks for (green_matrix_file or the cache)."""
    if p["green_matrix_file"]:
        return _load_file(p, track, log)
    return _cached(p, track, log)


def vehicle_green_for(
    p: dict[str, Any], offsets: list[float], track: Any, log: Any
) -> VehicleGreen:
    """Return the cross Green matrices of ``offsets`` that ``p`` asks for (file or cache)."""
    path = p["green_matrix_file"]
    if path:
        _check_npz(path)
        try:
            vehicle = load_vehicle_green(path, track=track, offsets=offsets)
        except GreenMatrixFileError as exc:
            raise StartupError(
                f"{exc} (wheel_offsets of {len(offsets)} wheels need a vehicle file from "
                f"`wheelrail precompute --wheels {','.join(f'{a:g}' for a in offsets)}`)"
            ) from None
        check_settings(p, vehicle.settings, path)
        log.info(f"vehicle Green matrices loaded from {path}")
        return vehicle
    settings = _settings(p)
    _ensure_cache()
    with _cache_log(log):
        vehicle, path = cached_vehicle_green(
            track, settings, offsets, progress=_progress(log)
        )
    log.info(f"vehicle Green matrices for offsets {offsets} m: {path}")
    return vehicle


def _check_npz(path: str) -> None:
    if Path(path).is_file() and not matrix_file.is_matrix_file(path):
        raise StartupError(
            f"green_matrix_file {path} is not a Green matrix file (a file written by "
            "`wheelrail precompute`)"
        )


def _load_file(p: dict[str, Any], track: Any, log: Any) -> GreenMatrix:
    path = p["green_matrix_file"]
    _check_npz(path)
    green = load_green_matrix(path, track=track)
    check_settings(p, green.settings, path)
    log.info(f"Green matrix loaded from {path}")
    return green


def check_settings(p: dict[str, Any], s: GreenMatrixSettings, path: str) -> None:
    """Refuse a matrix file whose speed, dt or memory differ from the parameters (0: any)."""
    for name, have in (("speed", s.speed), ("dt", s.dt), ("memory", s.memory)):
        want = p[name]
        if want and abs(want - have) > 1e-9 * abs(have):
            raise StartupError(
                f"parameter {name} = {want:g} does not match the Green matrix "
                f"{path} ({have:g}); set it to {have:g} or 0"
            )


class _ToNodeLog(logging.Handler):
    """Forward the cache's log records (standard logging) to the node's rclpy logger."""

    def __init__(self, log: Any) -> None:
        super().__init__(logging.INFO)
        self.log = log

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()  # already names what it is about ("green matrix: ...")
        if record.levelno >= logging.WARNING:
            self.log.warning(text)
        else:
            self.log.info(text)


def _settings(p: dict[str, Any]) -> GreenMatrixSettings:
    return GreenMatrixSettings(
        speed=p["speed"] or 24.0, dt=p["dt"] or 25e-6, memory=p["memory"] or 0.1
    )


def _ensure_cache() -> None:
    try:
        cache.ensure_writable()  # before any computing: names WHEELRAIL_CACHE_DIR
    except cache.CacheDirError as exc:
        raise StartupError(
            f"{exc}, or set green_matrix_file to a matrix from `wheelrail precompute`"
        ) from None


def _progress(log: Any) -> Any:
    stages: list[str] = []

    def progress(stage: str, fraction: float) -> None:  # noqa: ARG001
        if not stages:
            log.info("Green matrix: computing it (about 15 s on 2 cores, once)")
        if not stages or stage != stages[-1]:
            stages.append(stage)
            log.info(f"Green matrix: computing, stage {stage}")

    return progress


@contextlib.contextmanager
def _cache_log(log: Any) -> Iterator[None]:
    """Send the cache's log (hit, miss, why recomputed; model/cache.py) to ``log``."""
    handler = _ToNodeLog(log)
    logger = cache.logger
    saved = logger.level, logger.propagate
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False  # once, in the node's log format
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(saved[0])
        logger.propagate = saved[1]


def _cached(p: dict[str, Any], track: Any, log: Any) -> GreenMatrix:
    settings = _settings(p)
    _ensure_cache()
    with _cache_log(log):
        green, _ = cached_green_matrix(track, settings, progress=_progress(log))
    return green


def speed_rows_for(
    p: dict[str, Any], offsets: list[float], vrange: tuple[float, float], track: Any, log: Any
) -> tuple[Any, GreenMatrixSettings]:
    """Return the row provider of a varying speed in ``vrange`` for ``offsets``, and its settings.

    Its matrices are built from the cached, speed-independent Green-function table
    with the settings (dt, memory, band, nodes) of ``green_matrix_file`` if one is
    given (any matrix file of the track: its speed does not matter), else of the
    parameters with the default band.
    """
    from ..model import speed_simulation

    settings = _settings(p)
    if p["green_matrix_file"]:
        path = p["green_matrix_file"]
        _check_npz(path)
        settings = load_green_matrix(path, track=track).settings
        for name in ("dt", "memory"):
            want, have = p[name], getattr(settings, name)
            if want and abs(want - have) > 1e-9 * abs(have):
                raise StartupError(
                    f"parameter {name} = {want:g} does not match the Green matrix "
                    f"{path} ({have:g}); set it to {have:g} or 0"
                )
    _ensure_cache()
    with _cache_log(log):
        rows = speed_simulation.speed_rows(
            track, settings, offsets=tuple(offsets), speed_range=vrange, progress=_progress(log)
        )
    log.info(
        f"Green matrices at {len(rows.speeds)} speeds in [{vrange[0]:g}, {vrange[1]:g}] m/s "
        f"for offsets {offsets} m: {rows.nbytes / 1e6:.0f} MB"
    )
    return rows, settings
