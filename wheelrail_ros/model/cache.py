"""The on-disk cache of computed results (Green matrices, tables): where, how safely, how loudly.

Everything that keeps a computed file for reuse goes through this module, so
that every cache entry is found, written, locked and reported the same way:

- :func:`cache_dir` resolves the directory: ``$WHEELRAIL_CACHE_DIR`` if set,
  else ``$XDG_CACHE_HOME/wheelrail_ros``, else ``~/.cache/wheelrail_ros``.
- :func:`ensure_writable` creates it and proves it writable *before* any
  computing; an unusable directory raises :class:`CacheDirError`, whose
  one-line message names the directory, the reason and ``WHEELRAIL_CACHE_DIR``.
- :func:`atomic_write` writes a file through a temporary in the same
  directory and renames it into place, so a reader never sees half a file.
  Temporaries carry the writer's host and pid; :func:`clean_stale_temporaries`
  removes those whose writer is gone (a killed run), and runs on every miss.
- :func:`locked` holds an exclusive ``flock`` on ``<entry>.lock``, so that
  concurrent processes computing the same entry compute it once.
- :func:`load_or_compute` ties these together for one entry, and logs to the
  ``wheelrail_ros.cache`` logger (standard :mod:`logging`): a hit names its
  file (INFO), a miss says it is computing (INFO), a damaged or stale entry
  says why it is recomputed (WARNING).

Example
-------
::

    from wheelrail_ros.model import cache

    path = cache.entry_path(f"table-{key}.npz")          # in cache_dir()
    value, computed = cache.load_or_compute(
        path,
        load=lambda p: read_table(p),                    # raises on a bad file
        compute=lambda: make_table(),
        save=lambda value, p: write_table(value, p),     # use atomic_write inside
        load_errors=(TableFileError,),
        what="speed-independent table",
    )

Lock files (``*.lock``, empty) stay beside their entries: removing one while
another process waits on it would let two processes compute at once.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import logging
import os
import re
import secrets
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, TypeVar

try:  # POSIX; elsewhere entries are still written atomically, only not locked
    import fcntl
except ImportError:  # pragma: no cover - not on Linux
    fcntl = None  # type: ignore[assignment]

ENV_VAR = "WHEELRAIL_CACHE_DIR"
logger = logging.getLogger("wheelrail_ros.cache")

#: A temporary whose writer cannot be checked (another host, an old name) is
#: taken as abandoned after this long without a change, s.
STALE_AFTER_S = 3600.0

T = TypeVar("T")


class CacheDirError(OSError):
    """The cache directory cannot be created or written (the message names the variable)."""


def cache_dir() -> Path:
    """Return the cache directory (not created).

    ``$WHEELRAIL_CACHE_DIR`` if set and non-empty, else
    ``$XDG_CACHE_HOME/wheelrail_ros``, else ``~/.cache/wheelrail_ros``.
    """
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "wheelrail_ros"


def entry_path(name: str, directory: str | Path | None = None) -> Path:
    """Return the path of cache entry ``name`` in ``directory`` (default :func:`cache_dir`)."""
    return Path(directory if directory is not None else cache_dir()) / name


def _dir_error(directory: Path, reason: str) -> CacheDirError:
    source = f"${ENV_VAR}" if os.environ.get(ENV_VAR) else f"the default (${ENV_VAR} unset)"
    return CacheDirError(
        f"cache directory {directory} ({source}) is unusable: {reason}; "
        f"set {ENV_VAR} to a writable directory"
    )


def ensure_writable(directory: str | Path | None = None) -> Path:
    """Create the cache directory if needed and check that files can be written in it.

    Call this before any long computation whose result goes into the cache.

    Parameters
    ----------
    directory : str or Path, optional
        Default :func:`cache_dir`.

    Returns
    -------
    Path
        The directory.

    Raises
    ------
    CacheDirError
        It cannot be created, is not a directory, or is not writable.
    """
    directory = Path(directory) if directory is not None else cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise _dir_error(directory, "it exists and is not a directory") from None
    except OSError as exc:
        raise _dir_error(directory, f"cannot create it ({exc.strerror or exc})") from None
    if not directory.is_dir():
        raise _dir_error(directory, "not a directory")
    probe = directory / f".write-test.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    try:
        with open(probe, "wb") as fh:
            fh.write(b"x")
    except OSError as exc:
        raise _dir_error(directory, f"cannot write in it ({exc.strerror or exc})") from None
    finally:
        with contextlib.suppress(OSError):
            probe.unlink()
    return directory


# --------------------------------------------------------------------------- temporaries

_HOST = hashlib.sha256(socket.gethostname().encode()).hexdigest()[:8]
_TMP = re.compile(r"\.(?P<pid>\d+)\.(?P<host>[0-9a-f]{8})\.[0-9a-f]+\.tmp$")


def _temporary_name(path: Path) -> Path:
    return path.with_name(f"{path.name}.{os.getpid()}.{_HOST}.{secrets.token_hex(4)}.tmp")


def _writer_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    except OSError:
        return False
    return True


def clean_stale_temporaries(directory: str | Path | None = None, prefix: str = "") -> list[Path]:
    """Remove the ``*.tmp`` files of writers that are gone; return what was removed.

    A temporary written by :func:`atomic_write` on this host is stale when its
    writer's process no longer exists (it was killed before it could rename or
    remove it). Any other ``*.tmp`` (another host, an older name) is stale when
    unchanged for :data:`STALE_AFTER_S`.

    Parameters
    ----------
    directory : str or Path, optional
        Default :func:`cache_dir`. A missing directory has nothing to clean.
    prefix : str, optional
        Only consider files whose name starts with this (e.g. an entry's name).
    """
    directory = Path(directory) if directory is not None else cache_dir()
    removed: list[Path] = []
    try:
        candidates = [p for p in directory.iterdir() if p.name.endswith(".tmp")]
    except OSError:
        return removed
    now = time.time()
    for path in candidates:
        if not path.name.startswith(prefix):
            continue
        match = _TMP.search(path.name)
        try:
            if match and match["host"] == _HOST:
                stale = not _writer_alive(int(match["pid"]))
            else:
                stale = now - path.stat().st_mtime > STALE_AFTER_S
            if stale:
                size = path.stat().st_size
                path.unlink()
                removed.append(path)
                logger.info("removed stale temporary %s (%.1f MB) left by a killed run",
                            path, size / 1e6)
        except OSError:
            continue  # gone already, or not ours to remove
    return removed


@contextlib.contextmanager
def atomic_write(path: str | Path, durable: bool = True) -> Iterator[IO[bytes]]:
    """Open a temporary beside ``path`` for binary writing; rename it to ``path`` on success.

    On an exception the temporary is removed and ``path`` is left as it was.
    The file gets the usual permissions (``0666 & ~umask``), not a private
    temporary's 0600. ``durable`` (the default) syncs the data to disk before the
    rename; a file that is only a hint (its loss costs a recomputation, never a
    wrong result) may skip it.

    Examples
    --------
    >>> with atomic_write(path) as fh:  # doctest: +SKIP
    ...     np.savez(fh, rail=rail)
    """
    path = Path(path)
    tmp = _temporary_name(path)
    umask = os.umask(0)
    os.umask(umask)
    # Read and write: a writer may map the file (matrix_file.create_v2).
    fd = os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666 & ~umask)
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


# --------------------------------------------------------------------------- locking


@contextlib.contextmanager
def locked(path: str | Path) -> Iterator[None]:
    """Hold an exclusive lock for cache entry ``path`` (on ``<path>.lock``).

    Blocks while another process holds it, logging once that it waits. Where
    the lock file cannot be made (no ``fcntl``, a file system without locks)
    the block runs unlocked: entries are still written atomically, at worst
    computed twice.
    """
    lock_path = Path(f"{path}.lock")
    if fcntl is None:
        yield
        return
    try:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        logger.warning("cannot create lock %s (%s); continuing unlocked", lock_path,
                       exc.strerror or exc)
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                logger.warning("cannot lock %s (%s); continuing unlocked", lock_path,
                               exc.strerror or exc)
                yield
                return
            logger.info("waiting for another process computing %s", path)
            fcntl.flock(fd, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


# --------------------------------------------------------------------------- one entry


def load_or_compute(
    path: str | Path,
    load: Callable[[Path], T],
    compute: Callable[[], T],
    save: Callable[[T, Path], None],
    load_errors: tuple[type[BaseException], ...] = (ValueError, OSError),
    what: str = "cache entry",
) -> tuple[T, bool]:
    """Return the entry at ``path``, loading it, or computing and saving it once.

    1. A file at ``path`` that ``load`` accepts is a hit (logged with its path).
    2. Otherwise the directory is checked writable (:func:`ensure_writable`)
       before any computing, the entry's lock is taken (:func:`locked`), and
       the file is looked for again: another process may have made it while
       this one waited. Still missing or bad: stale temporaries of the
       directory are removed (:func:`clean_stale_temporaries`),
       the reason for the recompute is logged, and ``compute`` then ``save``
       run under the lock.

    Parameters
    ----------
    path : str or Path
        The entry's file.
    load : callable
        ``load(path) -> value``; raises one of ``load_errors`` for a file that
        cannot be used (damaged, stale, foreign). Its message is logged.
    compute : callable
        ``compute() -> value``.
    save : callable
        ``save(value, path)``; should write through :func:`atomic_write`.
    load_errors : tuple of exception types
        What ``load`` raises for an unusable file.
    what : str
        What the entry is, for the log lines.

    Returns
    -------
    (value, computed)
        ``computed`` is True when this call computed the value.

    Raises
    ------
    CacheDirError
        The directory is unusable (found before computing).
    """
    path = Path(path)
    reason = "not in the cache"
    if path.exists():
        try:
            value = load(path)
        except load_errors as exc:
            reason = f"the cached file is unusable: {exc}"
        else:
            logger.info("%s: cache hit, %s", what, path)
            return value, False
    ensure_writable(path.parent)
    with locked(path):
        if path.exists():
            try:  # made (or remade) by another process while this one waited?
                value = load(path)
            except load_errors as exc:
                reason = f"the cached file is unusable: {exc}"
            else:
                logger.info("%s: cache hit (computed by another process), %s", what, path)
                return value, False
        clean_stale_temporaries(path.parent)
        if reason == "not in the cache":
            logger.info("%s: %s; computing %s", what, reason, path)
        else:
            logger.warning("%s: recomputing %s, %s", what, path, reason)
        value = compute()
        save(value, path)
    return value, True
