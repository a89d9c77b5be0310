"""olistvrp: a reproducible benchmark and toolkit for repeated VRP on real delivery data."""

__version__ = "0.1.0"

from olistvrp.instance import Instance, Solution, check_solution, solution_cost  # noqa: E402


def load(path):
    """Read a dataset (native file or folder, VRPLIB / CVRPLIB files, or the published pickle) as a list of Instances."""
    from olistvrp.formats import load_any

    return load_any(path)


__all__ = ["Instance", "Solution", "check_solution", "solution_cost", "load", "__version__"]
