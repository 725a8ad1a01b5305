"""What every stage script shares: its command line (``--help`` prints the usage and runs nothing), strict
params, known errors turned into one clear line, and a stage that dies with its parent (``dvc``, torchrun's
agent): a trainer orphaned by a killed ``dvc`` would otherwise go on writing its checkpoint beside the next run.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import ctypes.util
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from rnr.config import ConfigError, load_params
from rnr.errors import DataError

_PARENT_AT_IMPORT = os.getppid()
"""The parent when this module was imported (:func:`die_with_parent` compares it to close a race)."""
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>

EPILOG = ("A DVC stage: run it with `dvc repro <stage>` (see dvc.yaml); it reads params.yaml in the working "
          "directory and writes the outputs dvc.yaml lists.")


def flag(text: str) -> bool:
    """``true`` / ``false`` as DVC renders a boolean matrix value in ``cmd``."""
    value = text.strip().lower()
    if value not in ("true", "false"):
        raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")
    return value == "true"


VARIANT_ARGUMENTS = (("weight", {"type": flag, "help": "weighted map (eq. 6): true | false"}),
                     ("pe", {"type": flag, "help": "positional encoding (eq. 5): true | false"}))
"""The positional arguments of a Weight x PE matrix stage (``python -m stages.build_maps true false``)."""


def paths(*names: str) -> tuple[tuple[str, dict[str, Any]], ...]:
    """Required path options ``--<name>`` (``-`` for ``_``), one per input or output of the stage: dvc.yaml's
    ``cmd`` names them, so the script repeats none of dvc.yaml's paths (``main`` gets them as ``<name>``)."""
    return tuple((f"--{n.replace('_', '-')}", {"type": Path, "required": True, "metavar": "PATH", "dest": n})
                 for n in names)


def stage_parser(name: str, doc: str | None, arguments: Sequence[tuple[str, dict[str, Any]]] = ()
                 ) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=f"python -m stages.{name}", description=doc, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    for arg, kwargs in arguments:
        parser.add_argument(arg, **kwargs)
    return parser


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that ``finally`` blocks run (temporary files of atomic writes are
    removed, a trainer's checkpoint lock is released); a BaseException, so ``except Exception`` passes it on."""


def die_with_parent() -> None:
    """On Linux, ask the kernel for SIGTERM when the parent dies (``prctl(PR_SET_PDEATHSIG)``), then exit at
    once if it already has (the parent is no longer the one this module saw at import).  No-op elsewhere.

    The signal comes when the *thread* that started this process ends: ``dvc repro`` and torchrun start stages
    from their main thread, so that is when they end."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
            return
        if os.getppid() != _PARENT_AT_IMPORT:  # died before prctl: no signal will come
            os.kill(os.getpid(), signal.SIGTERM)


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block (main thread only), SIGTERM raises :class:`Terminated` (once: a second one while it
    unwinds is ignored); the previous handler is restored after."""
    def handler(signum: int, frame: Any) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_stage(name: str, body: Callable[..., str], doc: str | None = None,
              arguments: Sequence[tuple[str, dict[str, Any]]] = (), argv: Sequence[str] | None = None) -> None:
    """Parse the command line (``--help``: usage, then exit before anything runs), then run
    ``body(params, **arguments)``; print its one-line summary, or the error that stopped it, and exit.

    The stage gets SIGTERM when its parent dies (:func:`die_with_parent`), and SIGTERM ends it cleanly: the
    exception unwinds the body (temporary files removed, locks released), then the process dies of SIGTERM
    as it would have (exit status -15 to its parent)."""
    args = stage_parser(name, doc, arguments).parse_args(argv)
    try:
        with sigterm_raises():
            die_with_parent()
            cfg = load_params()
            summary = body(cfg, **vars(args))
    except (ConfigError, DataError) as err:
        print(f"{name}: error: {err}", file=sys.stderr)
        sys.exit(2)
    except Terminated:
        print(f"{name}: terminated (SIGTERM)", file=sys.stderr)
        sys.stdout.flush()
        sys.stderr.flush()
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        os._exit(128 + signal.SIGTERM)  # only if the signal has not ended the process yet
    print(f"{name}: {summary}")
