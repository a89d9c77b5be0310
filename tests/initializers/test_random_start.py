from __future__ import annotations

import pytest

from olistvrp.initializers.random_start import random_initializer
from tests.initializers._instances import random_instance


def test_random_is_the_solvers_own_start():
    instance = random_instance(30, 20, 0)
    result = random_initializer(instance, 8, 0, 1.0)
    assert result.name == "random"
    assert result.solutions == () and result.meets_fleet == ()
    assert result.fallback is None
    assert 0 <= result.wall_s < 0.1
    assert result.n_solutions == 0
    assert result.extra["requested"] == 8


def test_random_checks_its_arguments():
    with pytest.raises(ValueError, match="n_solutions"):
        random_initializer(random_instance(5, 10, 0), 1.5, 0, None)
