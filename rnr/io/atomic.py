"""Atomic file output: write to a temporary file beside the target, then rename.

A process killed mid-write leaves the previous file (or nothing) in place, never a
half-written output that DVC or a later stage would accept. The final file gets the mode a plain
``open(path, "w")`` would give a new file (``0o666 & ~umask``; a directory ``0o777 & ~umask``), not the
``0o600`` / ``0o700`` of :mod:`tempfile`'s private temporary files.

Temporary names are ``.<name>.<pid>-<random>.tmp``: hidden, never a name a reader takes, and they name their
writer.  A failed write (any exception, KeyboardInterrupt and a stage's SIGTERM included, see
``stages._common.run_stage``) removes its temporary file; a SIGKILLed writer cannot, so the first atomic write
of a process into a directory removes the temporary files there whose writer's PID is no longer alive
(:func:`remove_stale_temps`; once per directory and process, so that writing thousands of files into one
folder does not list it thousands of times).

Tensor files' content hashes are :mod:`rnr.io.tensor_files`.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO

_UMASK_LOCK = threading.Lock()
_CLEANED_DIRS: set[str] = set()
"""Directories this process has already swept of stale temporary files (:func:`remove_stale_temps`)."""
_TEMP_TAIL = re.compile(r"\.(\d+)-[A-Za-z0-9_]+\.tmp$")
"""The end of a temporary name after ``.<name>``: ``.<pid>-<random>.tmp`` (neither part holds a dot)."""


def current_umask() -> int:
    """The process's umask: read from ``/proc/self/status`` where the OS has it (Linux; nothing changes), else
    by setting it to 0 and straight back (under a lock, so that two atomic writes never read each other's 0)."""
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii", errors="replace") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    with _UMASK_LOCK:
        mask = os.umask(0)
        os.umask(mask)
    return mask


def _remove(path: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)


def _temp_prefix(path: Path) -> str:
    return f".{path.name}.{os.getpid()}-"


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return True  # not a writer's PID: leave the file alone
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # PermissionError: alive, another user's
        return True
    return True


def remove_stale_temps(directory: Path | str, force: bool = False) -> list[Path]:
    """Remove the temporary files (and folders) of atomic writes in ``directory`` whose writer is dead (its PID,
    in the name, is not a live process); return them.  Done once per directory and process unless ``force``.

    A temporary file of a live writer is never touched; nor is a name of the old form ``.<name>.<random>.tmp``,
    which names no writer.  (A PID is only meaningful on this host and in this PID namespace: writers of one
    target on several hosts at once would already be racing each other.)"""
    directory = Path(directory)
    key = os.path.abspath(directory)
    if key in _CLEANED_DIRS and not force:
        return []
    _CLEANED_DIRS.add(key)
    removed = []
    with contextlib.suppress(OSError):
        with os.scandir(directory) as entries:
            for entry in entries:
                match = _TEMP_TAIL.search(entry.name)
                if not entry.name.startswith(".") or match is None or match.start() < 2:
                    continue
                if _pid_alive(int(match.group(1))):
                    continue
                with contextlib.suppress(OSError):
                    if entry.is_dir(follow_symlinks=False):
                        shutil.rmtree(entry.path)
                    else:
                        os.unlink(entry.path)
                    removed.append(Path(entry.path))
    return removed


@contextlib.contextmanager
def atomic_open(path: Path | str, mode: str = "wb", durable: bool = True) -> Iterator[BinaryIO]:
    """Open a temporary file beside ``path``; on success it is renamed onto ``path``.

    The renamed file has the mode ``open(path, "w")`` gives a new file (``0o666 & ~umask``). On any failure,
    KeyboardInterrupt included, the temporary file is removed and ``path`` keeps its old content.

    ``durable`` also fsyncs before the rename (survives a power cut, costs milliseconds); bulk
    outputs that a DVC stage rewrites whole anyway can skip it: the rename alone already
    guarantees that no half-written file ever carries the final name.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(path.parent)
    file_mode = 0o666 & ~current_umask()
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(path), suffix=".tmp", dir=path.parent)
        try:
            fh = os.fdopen(fd, mode)
        except BaseException:
            os.close(fd)
            raise
        with fh:
            yield fh
            fh.flush()
            os.chmod(tmp, file_mode)
            if durable:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if tmp is not None:
            _remove(tmp)
        raise


def atomic_write_bytes(path: Path | str, data: bytes, durable: bool = True) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_open` for ``durable``)."""
    with atomic_open(path, "wb", durable=durable) as fh:
        fh.write(data)


def atomic_write_text(path: Path | str, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: Path | str, obj: Any) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


@contextlib.contextmanager
def atomic_dir(path: Path | str) -> Iterator[Path]:
    """Build a directory under a temporary name; on success it replaces ``path`` whole.

    The directory gets the mode ``os.mkdir`` gives (``0o777 & ~umask``); on any failure it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(path.parent)
    dir_mode = 0o777 & ~current_umask()
    tmp = Path(tempfile.mkdtemp(prefix=_temp_prefix(path), suffix=".tmp", dir=path.parent))
    try:
        os.chmod(tmp, dir_mode)
        yield tmp
        if path.exists():
            old = path.with_name(f".{path.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
