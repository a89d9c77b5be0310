"""One torch thread in these tests: the CI machine has 2 cores, and torch's
default thread pool makes small tensor loops slower there, not faster."""

from __future__ import annotations

import pytest
import torch


@pytest.fixture(autouse=True)
def one_torch_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
