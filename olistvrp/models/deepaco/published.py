"""Optional fidelity check: the published DeepACO CVRP weights in our GNN.

Our `HeatmapGNN` follows the published network's description layer by layer,
so the published state dict loads into it after renaming keys (below); only
the inputs differ. The published model reads unit-square Euclidean distances
on a graph where each customer's k nearest customers include itself (its
distance matrix has 1e-10 on the diagonal), and demand / capacity as the one
node feature. `published_heatmap` builds exactly those inputs from an
instance's coordinates, so it only makes sense for uniform unit-square
instances (olistvrp.instances.synthetic). The weights are read from where they lie
(e.g. /work/shared/reference/deepaco-pretrained/); they are not shipped.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import torch

from olistvrp.core.instance import Instance
from olistvrp.models.deepaco.gnn import GNNConfig, GraphBatch, HeatmapGNN

_RENAMES = (
    (r"^emb_net\.v_lin0\.", "node_in."),
    (r"^emb_net\.e_lin0\.", "edge_in."),
    (r"^emb_net\.v_lins1\.", "node_self."),
    (r"^emb_net\.v_lins2\.", "node_msg."),
    (r"^emb_net\.v_lins3\.", "edge_from_src."),
    (r"^emb_net\.v_lins4\.", "edge_from_dst."),
    (r"^emb_net\.e_lins0\.", "edge_self."),
    (r"^emb_net\.v_bns\.(\d+)\.module\.", r"node_norm.\1."),
    (r"^emb_net\.e_bns\.(\d+)\.module\.", r"edge_norm.\1."),
    (r"^par_net_heu\.lins\.0\.", "head.0."),
    (r"^par_net_heu\.lins\.1\.", "head.2."),
    (r"^par_net_heu\.lins\.2\.", "head.4."),
)


def rename_state_dict(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    out = {}
    for key, value in state.items():
        if key == "par_net_heu._dummy":
            continue  # an empty placeholder tensor
        new = key
        for pattern, repl in _RENAMES:
            new, n = re.subn(pattern, repl, new)
            if n:
                break
        else:
            raise ValueError(f"unexpected key {key!r} in a published DeepACO state dict")
        out[new] = value
    return out


def load_published(path: str | Path) -> HeatmapGNN:
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: published DeepACO weights not found")
    state = torch.load(path, map_location="cpu", weights_only=True)
    n_layers = 1 + max(int(k.split(".")[2]) for k in state if k.startswith("emb_net.v_lins1."))
    model = HeatmapGNN(GNNConfig(width=32, depth=n_layers, node_features=1, edge_features=1))
    model.load_state_dict(rename_state_dict(state), strict=True)
    return model.eval()


def published_batch(instance: Instance) -> GraphBatch:
    """The published model's inputs: Euclidean kNN graph with self loops, distance, demand / capacity."""
    n = instance.size
    xy = instance.coords
    dist = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    k = min(max(n // 5, 4), n - 1)
    sub = dist[1:, 1:] + np.eye(n - 1) * 1e-10
    nearest = np.argsort(sub, axis=1, kind="stable")[:, :k] + 1
    customers = np.arange(1, n)
    src = np.concatenate([np.repeat(customers, k), np.zeros(n - 1, np.int64), customers])
    dst = np.concatenate([nearest.reshape(-1), customers, np.zeros(n - 1, np.int64)])
    node_x = (instance.demand / instance.capacity).astype(np.float32)[:, None]
    edge_x = dist[src, dst].astype(np.float32)[:, None]
    t = torch.from_numpy
    return GraphBatch(
        n_graphs=1,
        n=n,
        node_x=t(node_x),
        edge_x=t(edge_x),
        src=t(src),
        dst=t(dst),
        graph_of_edge=torch.zeros(src.shape[0], dtype=torch.int64),
        local_src=t(src),
        local_dst=t(dst),
    )


def published_heatmap(model: HeatmapGNN, instance: Instance) -> torch.Tensor:
    """(1, n, n) heatmap of the published network (self-loop entries zeroed: ants never take them)."""
    with torch.no_grad():
        heat = model(published_batch(instance)).clone()
    idx = torch.arange(instance.size)
    heat[0, idx, idx] = 0.0
    return heat
