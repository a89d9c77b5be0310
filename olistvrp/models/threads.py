"""One torch thread for the length of a call (`with one_thread(): ...`).

The harness gives every job one core; torch's default pool spins on the other
cores and, on a loaded machine, makes a small network pass 50x slower
(measured: 1.27 s instead of 23 ms for the savings heatmap at N=100, load 2.5).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def one_thread() -> Iterator[None]:
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)
