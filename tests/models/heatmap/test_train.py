import json

import numpy as np
import pytest

from olistvrp.api import train
from olistvrp.models.heatmap import model as heatmap_model
from olistvrp.models.heatmap.options import HeatmapConfig
from olistvrp.models.heatmap.train import BETAS

TINY = HeatmapConfig(train_instances=4, val_instances=3, expert_seconds_per_100=0.5, batch=2, depth=2, width=8, k=4)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("heat")
    made = train(out, model="heat-savings", sizes=(15,), epochs=(6,), seed=3, heat_savings=TINY, progress=False)
    return out, made


def test_trains_on_expert_labels_fits_beta_and_writes_its_files(run):
    out, made = run
    (path,) = made.checkpoints
    assert path == out / "heat-savings-synthetic.pt"
    loaded = heatmap_model.load(path)
    fit = loaded.metadata["beta_fit"]
    assert [r["beta"] for r in fit] == list(BETAS) and fit[0]["vs_savings_pct"] == 0.0
    assert loaded.beta == min(fit, key=lambda r: (r["mean_cost"], r["beta"]))["beta"]
    assert loaded.k == 4 and loaded.metadata["sources"] == [{"dataset": "synthetic", "size": 15}]
    labels = (out / "labels-synthetic-15-train.jsonl").read_text().splitlines()
    assert len(labels) == 4 and len((out / "labels-synthetic-15-val.jsonl").read_text().splitlines()) == 3
    history = json.loads((out / "heat-savings-synthetic-history.json").read_text())["history"]
    assert [h["epoch"] for h in history] == list(range(7))
    # Six passes over four instances lower the training loss (the labels are learnable).
    assert history[-1]["train_loss"] < history[1]["train_loss"]
    assert (out / "heat-savings-synthetic-curve.png").stat().st_size > 0
    assert not (out / "heat-savings-synthetic-unfitted.pt").exists()


def test_a_rerun_reuses_the_labels_and_gives_the_same_bytes(run, tmp_path):
    out, made = run
    again = tmp_path / "again"
    again.mkdir()
    for name in ("labels-synthetic-15-train.jsonl", "labels-synthetic-15-val.jsonl"):
        (again / name).write_bytes((out / name).read_bytes())
    (path,) = train(
        again, model="heat-savings", sizes=(15,), epochs=(6,), seed=3, heat_savings=TINY, progress=False
    ).checkpoints
    assert path.read_bytes() == made.checkpoints[0].read_bytes()


def test_one_epoch_count_only(tmp_path):
    with pytest.raises(ValueError, match="one epoch count"):
        train(tmp_path, model="heat-savings", sizes=(15, 20), epochs=(2, 3), heat_savings=TINY, progress=False)


def test_the_heat_is_a_probability_on_graph_edges_and_the_floor_elsewhere(run):
    loaded = heatmap_model.load(run[1].checkpoints[0])
    rng = np.random.default_rng(0)
    cost = rng.integers(1, 100, (12, 12))
    np.fill_diagonal(cost, 0)
    heat = heatmap_model.dense_heat(cost, np.r_[0, np.ones(11, int)], 5, loaded)
    assert heat.shape == (12, 12) and (heat >= loaded.floor).all() and (heat < 1).all()
    assert (heat > loaded.floor).sum() >= 11 * 4  # at least the graph's customer edges carry heat
