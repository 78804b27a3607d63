"""How many intra-op torch threads the learners run with."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch


@contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with ``n`` intra-op torch threads, then restore the previous number.

    The learners' networks are small (64-wide MLPs, minibatches of 256): more threads only add
    synchronisation, and where the other cores are busy (a second cell, the simulation) a
    multi-threaded matrix op waits for a core.
    """
    if n < 1:
        raise ValueError(f"algo.torch_threads={n!r} is not allowed: it must be >= 1")
    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)
