"""Process-level settings that make seeded CPU runs give the same bits in every process.

MKL's vector math (torch's CPU sin, cos, exp, ... hand each thread's chunk to it) initialises itself on
its first call in a process.  When that first call is split across two threads, the two threads race
through the initialisation, and in some fresh processes (measured: 7 of 24 for a float64 sin, 5 of 24 for
a float32 sin, 2 of 20 for an exp, 2 of 24 for a sin of an array read from disk) one thread's half of that
one result comes out less accurate (errors up to 7e-9 in float64).  Every later call in the process, of
any function and dtype, gave the usual bits (24 of 24 and 20 of 20), as did a first two-thread call made
after a one-thread call (24 of 24).  So warming the library up once on one thread changes no normal
result; it only removes the odd one.  A stage's first sin is the positional encoding's or the renderer's,
so before this the odd bits reached trained models and maps now and then.  (A first fix ran only the
positional encoding's sin/cos on one thread; this one covers every function and replaced it.)
"""

from __future__ import annotations

import torch


def warm_up_vector_math() -> None:
    """Run one tiny sin on the calling thread, so that MKL's lazy start-up never races between threads.

    Called when ``rnr`` is imported; calling it again is harmless.  A tensor of 8 elements is below
    torch's grain size, so the call runs on this one thread whatever ``torch.get_num_threads()`` says.
    """
    torch.sin(torch.zeros(8, dtype=torch.float64))
