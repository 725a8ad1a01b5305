"""rnr.determinism: MKL's vector math is started on one thread when rnr is imported, so the first sin of
a process gives the same bits as every later one."""

import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

CALLS_AT_IMPORT = """
import torch
calls = []
sin = torch.sin
torch.sin = lambda x, *a, **k: (calls.append((x.numel(), x.dtype)), sin(x, *a, **k))[1]
import rnr  # noqa: F401
print(calls)
"""

FIRST_SIN = """
import hashlib, sys
import numpy as np
import torch
import rnr  # noqa: F401
torch.set_num_threads(2)
x = torch.from_numpy(np.load(sys.argv[1]))
print(hashlib.md5(torch.sin(x).numpy().tobytes()).hexdigest())
"""


def test_importing_rnr_runs_one_sin_small_enough_for_one_thread():
    """The warm-up is a sin below torch's parallel grain size (32 768 elements), made at import."""
    out = subprocess.run([sys.executable, "-c", CALLS_AT_IMPORT], cwd=REPO, capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[(8, torch.float64)]"


def test_the_first_two_thread_sin_of_fresh_processes_gives_one_result(tmp_path):
    """Without the warm-up 2 of 24 fresh processes gave this first sin different bits over one thread's half
    of the tensor (errors up to 7e-9); at that rate 16 processes would disagree about three times in four
    (the test failed in 1 of 2 runs with the warm-up removed)."""
    x = np.random.default_rng(0).uniform(-32.0, 32.0, 2_500_000)
    np.save(tmp_path / "x.npy", x)
    hashes = set()
    for _ in range(8):  # two processes at a time on the two cores
        procs = [subprocess.Popen([sys.executable, "-c", FIRST_SIN, str(tmp_path / "x.npy")], cwd=REPO,
                                  stdout=subprocess.PIPE, text=True) for _ in range(2)]
        hashes |= {p.communicate()[0].strip() for p in procs}
        assert all(p.returncode == 0 for p in procs)
    assert len(hashes) == 1, hashes
