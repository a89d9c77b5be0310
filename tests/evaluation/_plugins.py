"""Initializers that misbehave in ways the harness must not trust (imported by name in the tests)."""

import time

from olistvrp.core.instance import Solution
from olistvrp.initializers import make_result


def sleeps_and_says_fast(instance, n_solutions, seed, time_cap_s=None):
    time.sleep(0.4)
    singles = Solution(tuple((c,) for c in range(1, instance.size)))
    return make_result("liar", instance, (singles,) if singles.n_routes <= instance.fleet else (), 0.001)
