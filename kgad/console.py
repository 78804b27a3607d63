"""Console plumbing shared by the command-line tools (``kgad.tools.probe``, ``kgad.kg``, ...)."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

__all__ = ["stdout_to_stderr"]


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send everything written to file descriptor 1 (also by C code such as pybullet) to stderr.

    The tools print their one JSON result line on stdout after the block, so logs and stray output
    of the work inside it (libraries, C extensions) cannot corrupt that line.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
