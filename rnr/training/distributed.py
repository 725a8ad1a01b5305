"""Data-parallel training across the processes that ``torchrun --nproc_per_node=N`` starts.

torchrun sets ``RANK``, ``WORLD_SIZE``, ``LOCAL_RANK``, ``MASTER_ADDR`` and ``MASTER_PORT``;
:func:`distributed` reads them, joins the process group (``nccl`` on CUDA, ``gloo`` on the CPU)
and yields a :class:`DistContext`.  Without those variables it is a single process and touches
no process group, so the same stage script runs under plain ``python -m`` and under torchrun.

Every rank draws the *whole* step from ``(seed, step)`` (cheap index arithmetic) and then works
on its share: :func:`shard_range` splits the step's ``clips x rays`` flat ray index range into
contiguous, balanced pieces, so with as many clips as ranks each rank trains on the scenes of
its own clips, and with fewer clips the ranks split a clip's rays.  The global batch, and so
the result, does not depend on the number of processes (up to float summation order).
Only rank 0 (:attr:`DistContext.is_main`) writes checkpoints, models and metrics.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass

import torch
import torch.distributed as dist

from rnr.config import ConfigError


@dataclass(frozen=True)
class DistContext:
    """Where this process stands: ``rank`` of ``world_size`` processes, ``local_rank`` on its node,
    the ``device`` it trains on."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")

    @property
    def is_main(self) -> bool:
        """Rank 0: the one process that writes files and prints progress."""
        return self.rank == 0

    @property
    def is_distributed(self) -> bool:
        return self.world_size > 1


def env_ranks(environ: dict[str, str] | None = None) -> tuple[int, int, int]:
    """(rank, world_size, local_rank) from torchrun's variables; (0, 1, 0) without them."""
    env = os.environ if environ is None else environ
    try:
        rank, world, local = (int(env.get(k, d)) for k, d in (("RANK", "0"), ("WORLD_SIZE", "1"),
                                                               ("LOCAL_RANK", "0")))
    except ValueError as err:
        raise ConfigError(f"RANK / WORLD_SIZE / LOCAL_RANK must be integers ({err})") from None
    if world < 1 or not 0 <= rank < world or local < 0:
        raise ConfigError(f"bad torchrun environment: RANK={rank}, WORLD_SIZE={world}, LOCAL_RANK={local}")
    return rank, world, local


def resolve_device(name: str, local_rank: int = 0) -> torch.device:
    """``device`` of params.yaml (auto | cpu | cuda) -> the torch device of the process on ``local_rank``."""
    if name not in ("auto", "cpu", "cuda"):
        raise ConfigError(f"device: {name!r} is not one of auto, cpu, cuda")
    if name == "cpu" or (name == "auto" and not torch.cuda.is_available()):
        return torch.device("cpu")
    if not torch.cuda.is_available():
        raise ConfigError("device: cuda was asked for but torch sees no CUDA device")
    if local_rank >= torch.cuda.device_count():
        raise ConfigError(f"LOCAL_RANK {local_rank} but only {torch.cuda.device_count()} CUDA devices")
    return torch.device("cuda", local_rank)


@contextlib.contextmanager
def distributed(device: str = "auto") -> Iterator[DistContext]:
    """The process group of a torchrun launch (joined here, left on exit), or a single process."""
    rank, world, local = env_ranks()
    dev = resolve_device(device, local)
    if world == 1:
        yield DistContext(0, 1, local, dev)
        return
    if dev.type == "cuda":
        torch.cuda.set_device(dev)
    owner = not dist.is_initialized()
    if owner:
        dist.init_process_group(backend="nccl" if dev.type == "cuda" else "gloo", rank=rank, world_size=world)
    try:
        yield DistContext(rank, world, local, dev)
    finally:
        if owner:
            dist.destroy_process_group()


def shard_range(n: int, rank: int, world_size: int) -> tuple[int, int]:
    """The contiguous part ``[start, stop)`` of ``range(n)`` that ``rank`` takes; parts differ by at most one."""
    if world_size < 1 or not 0 <= rank < world_size:
        raise ValueError(f"rank {rank} of {world_size} processes")
    if n < world_size:
        raise ValueError(f"cannot share {n} items between {world_size} processes")
    base, extra = divmod(n, world_size)
    start = rank * base + min(rank, extra)
    return start, start + base + (1 if rank < extra else 0)


def shard_clips(clips: int, rays: int, rank: int, world_size: int) -> list[tuple[int, int, int]]:
    """The rank's share of a step of ``clips`` clips of ``rays`` rays each: ``(clip, first ray, stop ray)``
    per clip it touches, in clip order.  Over all ranks the pieces tile every clip's rays exactly once."""
    start, stop = shard_range(clips * rays, rank, world_size)
    pieces = []
    for c in range(start // rays, (stop - 1) // rays + 1):
        pieces.append((c, max(start - c * rays, 0), min(stop - c * rays, rays)))
    return pieces


def all_reduce_sum(values: torch.Tensor, ctx: DistContext) -> torch.Tensor:
    """Element-wise sum of ``values`` over all ranks (a copy; ``values`` itself on one process)."""
    if not ctx.is_distributed:
        return values
    out = values.detach().clone().to(ctx.device)
    dist.all_reduce(out, op=dist.ReduceOp.SUM)
    return out.to(values.device)


def barrier(ctx: DistContext) -> None:
    """Wait for every rank (no-op on one process)."""
    if ctx.is_distributed:
        if ctx.device.type == "cuda":
            dist.barrier(device_ids=[ctx.device.index])
        else:
            dist.barrier()
