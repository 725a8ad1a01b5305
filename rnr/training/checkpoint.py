"""Checkpoints that resume a killed run exactly.

A checkpoint holds the step, the model and optimiser state, the loss history and the
configuration it was made under, and a content hash of the rest (``integrity``,
:func:`rnr.io.atomic.with_integrity`: every tensor, the step, the history); it is written atomically and read with
``torch.load(weights_only=True)`` (no code can run on load).  Randomness is derived from
``(seed, step)`` (:func:`step_rng`), so a resumed run draws exactly what the uninterrupted run
would have drawn, with no generator state to save.

A checkpoint of another configuration is a legitimate param change: the trainer says so and starts afresh
(:class:`CheckpointMismatch`).  A damaged one (unreadable, its hash not matching, a NaN or inf tensor) is an
error: resuming from it would train on garbage, and starting afresh would silently throw a run away.

One writer per checkpoint: a trainer holds :func:`checkpoint_lock` (``<checkpoint>.lock``) for its whole run.
"""

from __future__ import annotations

import contextlib
import io
import os
import socket
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rnr.config import ConfigError, differing_keys, section_from_dict, to_dict
from rnr.errors import DataError
from rnr.io.atomic import atomic_write_bytes
from rnr.io.tensor_files import check_integrity, with_integrity

try:
    import fcntl
except ImportError:  # not POSIX: no lock (the project runs on Linux and macOS)
    fcntl = None  # type: ignore[assignment]


UNHASHED = ("config",)
"""Left out of a checkpoint's content hash: its configuration, which :func:`load_checkpoint` compares anyway."""


class CheckpointMismatch(DataError):
    """A readable, intact checkpoint made under another configuration (the trainer starts afresh)."""


def step_rng(seed: int, step: int, stream: int = 0) -> tuple[np.random.Generator, torch.Generator]:
    """Independent numpy and torch generators for one training step."""
    state = np.random.SeedSequence([seed, stream, step]).generate_state(2)
    gen = torch.Generator().manual_seed(int(state[1]))
    return np.random.default_rng(int(state[0])), gen


def save_checkpoint(path: Path | str, step: int, modules: dict[str, torch.nn.Module],
                    optimizer: torch.optim.Optimizer, history: list[dict[str, float]], config: dict[str, Any]) -> None:
    """Write a checkpoint atomically (temp file, then rename)."""
    blob = {
        "step": int(step),
        "modules": {name: m.state_dict() for name, m in modules.items()},
        "optimizer": optimizer.state_dict(),
        "history": history,
        "config": config,
    }
    buf = io.BytesIO()
    torch.save(with_integrity(blob, UNHASHED), buf)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: Path | str, config: dict[str, Any],
                    sections: dict[str, type] | None = None) -> dict[str, Any]:
    """Read a checkpoint safely; one made under another configuration is refused, naming the keys.

    ``sections`` maps keys of ``config`` to their config classes (``{"model": ModelConfig}``): the saved
    value of each is read through :func:`rnr.config.section_from_dict` before the comparison, so a
    checkpoint saved before a key existed resumes when the key is at its default (what that run used),
    and an unknown saved key is a clear refusal.

    The content is checked before the configuration (:func:`rnr.io.atomic.check_integrity`): a damaged file
    raises :class:`~rnr.errors.DataError`, an intact one of another configuration :class:`CheckpointMismatch`.
    A checkpoint written before checkpoints carried a hash is accepted on its tensors being finite."""
    path = Path(path)
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # unpickling errors come in many types
        raise DataError(f"{path}: not a readable checkpoint ({err})") from None
    if not isinstance(blob, dict) or "step" not in blob:
        raise DataError(f"{path}: not a checkpoint of this project")
    check_integrity(path, blob, UNHASHED)
    saved = normalised_sections(path, blob.get("config") or {}, sections or {})
    if saved != config:
        keys = differing_keys(saved, config)
        raise CheckpointMismatch(f"{path}: made with a different configuration (differs in: {', '.join(keys)})")
    return blob


def resumable_checkpoint(path: Path, config: dict[str, Any], sections: dict[str, type], who: str,
                         say: Callable[[str], Any] = print) -> dict[str, Any] | None:
    """The checkpoint at ``path`` to resume from, or None: there is none, or it was made under another
    configuration (``say`` tells why, and the run starts afresh).  A damaged checkpoint is neither resumed
    nor silently replaced: :class:`~rnr.errors.DataError` naming it and how to start afresh."""
    if not path.exists():
        return None
    try:
        return load_checkpoint(path, config, sections)
    except CheckpointMismatch as err:
        say(f"{who}: starting afresh: {err}")
        return None
    except DataError as err:
        raise DataError(f"{who}: will not resume from a damaged checkpoint: {err}; delete {path} to train this "
                        "run afresh") from None


def normalised_sections(path: Path, saved: dict[str, Any], sections: dict[str, type]) -> dict[str, Any]:
    """``saved`` with each key of ``sections`` rebuilt from its class: missing keys at their defaults."""
    out = dict(saved)
    for key, cls in sections.items():
        if isinstance(out.get(key), dict):
            try:
                out[key] = to_dict(section_from_dict(cls, out[key], key))
            except ConfigError as err:
                raise CheckpointMismatch(f"{path}: made with a configuration this version cannot read ({err})"
                                         ) from None
    return out


def restore(blob: dict[str, Any], modules: dict[str, torch.nn.Module], optimizer: torch.optim.Optimizer) -> None:
    """Load module and optimiser state from a checkpoint dictionary."""
    for name, module in modules.items():
        module.load_state_dict(blob["modules"][name])
    optimizer.load_state_dict(blob["optimizer"])


def lock_path(checkpoint: Path | str) -> Path:
    """``<checkpoint>.lock``: the lock file of a checkpoint."""
    return Path(f"{checkpoint}.lock")


@contextlib.contextmanager
def checkpoint_lock(checkpoint: Path | str, enabled: bool = True) -> Iterator[Path | None]:
    """Hold ``<checkpoint>.lock`` (``fcntl.flock``, exclusive, non-blocking) while the block runs: the one
    writer of ``checkpoint``.  The file holds the holder's ``<pid> <host>``; while another process holds it,
    :class:`~rnr.errors.DataError` names the lock file and that PID.  A lock file left by a dead holder (the
    kernel releases a flock when its process dies, SIGKILL included) is simply taken.  The file is removed on
    release.  ``enabled=False`` (ranks other than 0 under torchrun, which write nothing) holds nothing."""
    if not enabled or fcntl is None:
        yield None
        return
    lock = lock_path(checkpoint)
    lock.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # BlockingIOError: held
            holder = os.pread(fd, 200, 0).decode(errors="replace").split()
            os.close(fd)
            pid = holder[0] if holder else "unknown"
            host = f" on {holder[1]}" if len(holder) > 1 else ""
            raise DataError(f"{lock}: held by process {pid}{host}, another run training {checkpoint}; wait for it "
                            f"to end or stop it (a second writer would train the same checkpoint twice)") from None
        # its last holder may have removed the file between our open and our flock: then we hold a lock on
        # a name nobody sees, and must lock the file that is there now
        try:
            same = os.path.samestat(os.stat(lock), os.fstat(fd))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} {socket.gethostname()}\n".encode(), 0)
        yield lock
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock)  # while still holding it: a process that opened it will retry on the new file
        os.close(fd)
