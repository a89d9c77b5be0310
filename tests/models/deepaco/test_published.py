from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from olistvrp.instances.synthetic import generate
from olistvrp.models.deepaco.published import load_published, published_heatmap, rename_state_dict

WEIGHTS = Path(__file__).resolve().parents[4] / "shared" / "reference" / "deepaco-pretrained" / "cvrp100_nls.pt"


def test_unknown_keys_are_refused():
    with pytest.raises(ValueError, match="unexpected key"):
        rename_state_dict({"emb_net.something.weight": torch.zeros(1)})


@pytest.mark.skipif(not WEIGHTS.exists(), reason=f"published weights not found at {WEIGHTS}")
def test_published_weights_load_strictly_and_give_a_sensible_heatmap():
    model = load_published(WEIGHTS)  # strict: every published tensor has its place in our network
    assert model.config.depth == 12
    inst = generate(100, 1, seed=0, split="val")[0]
    heat = published_heatmap(model, inst)[0].numpy()
    assert heat.shape == (100, 100) and np.all(np.diag(heat) == 0)
    assert np.count_nonzero(heat) == 99 * 19 + 2 * 99  # 20 nearest incl. itself, minus the self loop
    on = heat > 0
    # Shorter edges get more heat: the network reads distances as published.
    assert np.corrcoef(heat[on], inst.cost[on])[0, 1] < -0.2
