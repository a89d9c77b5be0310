"""Statistics of a dataset per (split, size) group, and their figure (`olistvrp info`, `olistvrp.info`).

Pure functions over loaded instances; the only I/O is the figure file.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from olistvrp.core.instance import Instance
from olistvrp.core.plotting import save_figure


def group_stats(instances: Sequence[Instance]) -> dict[str, Any]:
    """Statistics of one (split, size) group (pure; no I/O).

    Parameters
    ----------
    instances
        Instances of one split and size.

    Returns
    -------
    dict
        instances, size, city, cost_unit, capacity, demand, fleet (bound tightness, fill, methods), cost
        (exact mean and max; the median of a strided sample above ~1e6 entries, said in `median_exact`) and
        asymmetry.
    """
    caps = np.array([i.capacity for i in instances])
    demands = np.concatenate([i.demand[1:] for i in instances])
    fill = np.array([i.demand.sum() / (i.capacity * i.fleet) for i in instances])
    fleet = np.array([i.fleet for i in instances])
    bound = np.array([i.fleet_lower_bound for i in instances])
    # Exact sum / max / min per instance; the median from an evenly strided sample of at
    # most ~1e6 entries, so a 1000 x 500 x 500 train set never needs a 2 GB float copy.
    per = max(1, 1_000_000 // len(instances))
    total = count = 0
    top, low = -np.inf, np.inf
    sample = []
    for i in instances:
        off = i.cost[~np.eye(i.size, dtype=bool)]
        total += int(off.sum())
        count += off.size
        top, low = max(top, int(off.max())), min(low, int(off.min()))
        sample.append(off[:: max(1, off.size // per)])
    median = float(np.median(np.concatenate(sample)))
    exact_median = all(len(x) == i.size * (i.size - 1) for x, i in zip(sample, instances, strict=False))
    asym = [float(np.abs(i.cost - i.cost.T).mean() / max(i.cost.mean(), 1e-12)) for i in instances]
    methods: dict[str, int] = {}
    for i in instances:
        key = str(i.provenance.get("fleet_method", "unknown"))
        methods[key] = methods.get(key, 0) + 1
    return {
        "instances": len(instances),
        "size": instances[0].size,
        "city": sorted({i.city for i in instances}),
        "cost_unit": sorted({i.cost_unit for i in instances}),
        "capacity": {"min": int(caps.min()), "mean": float(caps.mean()), "max": int(caps.max())},
        "demand": {
            "min": int(demands.min()),
            "mean": float(demands.mean()),
            "median": float(np.median(demands)),
            "max": int(demands.max()),
            "max_over_capacity": float(max(i.demand.max() / i.capacity for i in instances)),
        },
        "fleet": {
            "mean": float(fleet.mean()),
            "lower_bound_mean": float(bound.mean()),
            "at_lower_bound": int((fleet == bound).sum()),
            "tightness": float((fleet == bound).mean()),
            "mean_fill": float(fill.mean()),
            "methods": methods,
        },
        "cost": {
            "mean": total / count,
            "median": median,
            "median_exact": exact_median,
            "max": float(top),
            "min_off_diagonal": float(low),
        },
        "asymmetry": {"mean_abs_c_minus_ct_over_mean_c": float(np.mean(asym))},
    }


def dataset_stats(instances: Sequence[Instance]) -> dict[str, dict[str, Any]]:
    """`group_stats` of each (split, size) group.

    Parameters
    ----------
    instances
        Any loaded dataset.

    Returns
    -------
    dict
        `split/n<size>` -> that group's statistics, in sorted order.
    """
    from olistvrp.formats.native import group_by_split_size

    groups = group_by_split_size(instances)
    return {f"{split}/n{size}": group_stats(g) for (split, size), g in sorted(groups.items())}


def plot_dataset(instances: Sequence[Instance], path: Path) -> Path:
    """A figure per (split, size) group: the demand histogram and the first instance's customers and depot.

    Parameters
    ----------
    instances
        Any loaded dataset.
    path
        The image file written (atomically; PNG, or the format its suffix names).

    Returns
    -------
    Path
        `path`.
    """
    from olistvrp.core.plotting import pyplot

    plt = pyplot()

    from olistvrp.formats.native import group_by_split_size

    groups = sorted(group_by_split_size(instances).items())
    fig, axes = plt.subplots(len(groups), 2, figsize=(9, 3.6 * len(groups)), squeeze=False)
    for row, ((split, size), group) in enumerate(groups):
        demand = np.concatenate([i.demand[1:] / i.capacity for i in group])
        axes[row, 0].hist(demand, bins=40, color="tab:blue")
        axes[row, 0].set(title=f"{split} n{size}: demand / capacity", xlabel="share of capacity", ylabel="customers")
        first = group[0]
        axes[row, 1].scatter(first.x[1:], first.y[1:], s=6 + 60 * first.demand[1:] / first.capacity, alpha=0.6)
        axes[row, 1].scatter(first.x[:1], first.y[:1], marker="s", color="red", label="depot")
        axes[row, 1].set(title=first.name, aspect="equal")
        axes[row, 1].legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return path
