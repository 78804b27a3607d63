"""How the learners use the CPU."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch


@contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with ``n`` intra-op torch threads, then restore the previous number.

    The learners' networks are small (64-wide MLPs, minibatches of 256): more threads only add
    synchronisation, and on a 2-core machine whose other core is busy (a second cell, the
    simulation) a 2-thread matrix op waits for a core. Measured on a PPO cell of 4096 frames with
    the other core busy: learning 1.97 s with 2 threads, 0.46 s with 1; collection 10.0 s / 8.4 s.
    """
    if n < 1:
        raise ValueError(f"algo.torch_threads={n!r} is not allowed: it must be >= 1")
    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)
