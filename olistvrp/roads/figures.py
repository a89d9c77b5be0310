"""`matrices.png`: where the kept and dropped points are, how far they snapped, and the costs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from olistvrp.core.plotting import save_figure
from olistvrp.etl.splits import SPLITS

COLOURS = {"train": "tab:blue", "val": "tab:orange", "test": "tab:green"}


def plot_matrices(
    out_dir: str | Path, max_snap_m: float | None, cost_unit: str, path: str | Path | None = None
) -> Path:
    """Three panels: map of kept / dropped points, snap distances (osrm only), cost histogram per split."""
    from olistvrp.core.plotting import pyplot

    plt = pyplot()

    out_dir = Path(out_dir)
    nodes = {s: pd.read_parquet(out_dir / f"nodes-{s}.parquet") for s in SPLITS}
    dropped = {s: pd.read_parquet(out_dir / f"dropped-{s}.parquet") for s in SPLITS}
    fig, (ax_map, ax_snap, ax_cost) = plt.subplots(1, 3, figsize=(16, 5))

    gone = pd.concat(dropped.values(), ignore_index=True).drop_duplicates(["kind", "id"])
    off = gone[gone["reason"].str.startswith("off-network")]
    bad = gone[gone["reason"].str.startswith("unroutable")]
    ax_map.scatter(off["x"] / 1000, off["y"] / 1000, s=2, c="lightgray", label=f"off-network ({len(off):,})")
    ax_map.scatter(bad["x"] / 1000, bad["y"] / 1000, s=12, c="red", marker="x", label=f"unroutable ({len(bad):,})")
    for split, frame in nodes.items():
        cust = frame[frame["kind"] == "customer"]
        ax_map.scatter(
            cust["x"] / 1000, cust["y"] / 1000, s=4, c=COLOURS[split], label=f"{split} customers ({len(cust):,})"
        )
    depots = nodes["train"][nodes["train"]["kind"] == "depot"]
    ax_map.scatter(
        depots["x"] / 1000, depots["y"] / 1000, s=10, marker="^", c="black", label=f"depots ({len(depots):,})"
    )
    ax_map.set(xlabel="x (km east of the centre)", ylabel="y (km north)", title="points kept and dropped")
    ax_map.set_aspect("equal")
    ax_map.legend(markerscale=2, fontsize=7)

    if max_snap_m is not None:
        snaps = np.concatenate([pd.concat([nodes[s], dropped[s]])["snap_m"].to_numpy() for s in SPLITS])
        bins = np.logspace(-1, np.log10(max(snaps.max(), max_snap_m) * 1.5), 50)
        ax_snap.hist(np.clip(snaps, 0.1, None), bins=bins, color="tab:gray")
        ax_snap.axvline(max_snap_m, c="red", ls="--", label=f"max snap {max_snap_m:g} m")
        ax_snap.set_xscale("log")
        ax_snap.set(xlabel="distance to the road network (m)", ylabel="points (all splits)", title="snapping")
        ax_snap.legend(fontsize=8)
    else:
        ax_snap.axis("off")
        ax_snap.text(0.5, 0.5, "straight-line metric:\nno road network", ha="center", va="center")

    for split in SPLITS:
        cost = np.load(out_dir / f"cost-{split}.npy", mmap_mode="r")
        values = np.asarray(cost)[~np.eye(len(cost), dtype=bool)]
        if values.size:
            ax_cost.hist(
                values,
                bins=50,
                histtype="step",
                color=COLOURS[split],
                density=True,
                label=f"{split} (median {np.median(values):,.0f} {cost_unit})",
            )
    ax_cost.set(xlabel=f"cost ({cost_unit})", ylabel="density of pairs", title="matrix entries (off-diagonal)")
    ax_cost.legend(fontsize=8)
    fig.tight_layout()
    target = Path(path) if path is not None else out_dir / "matrices.png"
    save_figure(fig, target, dpi=100)
    return target
