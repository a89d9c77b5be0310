"""`olistvrp build --stage instances` on matrices-stage files made here (no OSRM needed)."""

import hashlib
import json

import numpy as np
import pandas as pd

import olistvrp
from olistvrp.cli import main

SPLITS = ("train", "val", "test")


def _write_matrices_stage(folder, n_customers=(60, 40, 45), n_depots=5, seed=0):
    rng = np.random.default_rng(seed)
    for split, nc in zip(SPLITS, n_customers, strict=False):
        m = nc + n_depots
        xy = rng.random((m, 2)) * 8000
        cost = np.rint(np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)) / 8 * (1 + 0.2 * rng.random((m, m))))
        np.fill_diagonal(cost, 0)
        kind = ["customer"] * nc + ["depot"] * n_depots
        ids = [f"{split}-order-{i:03d}" for i in range(nc)] + [f"seller-{i:02d}" for i in range(n_depots)]
        pd.DataFrame(
            {
                "kind": kind,
                "id": ids,
                "lat": -23.55 + xy[:, 1] / 110574,
                "lng": -46.63 + xy[:, 0] / 102000,
                "x": xy[:, 0],
                "y": xy[:, 1],
                "demand": np.concatenate([rng.integers(500, 60_000, nc), np.zeros(n_depots, dtype=np.int64)]),
                "snap_m": np.zeros(m),
            }
        ).to_parquet(folder / f"nodes-{split}.parquet")
        np.save(folder / f"cost-{split}.npy", cost.astype(np.int32))
    (folder / "manifest.json").write_text(
        json.dumps({"pools": {"parameters": {"city": {"name": "sao-paulo"}}}, "matrices": {"cost_unit": "s"}})
    )


def _build(folder, *extra):
    return main(
        [
            "build",
            "--stage",
            "instances",
            "--city",
            "sao-paulo",
            "--out",
            str(folder),
            "--seed",
            "3",
            "--sizes",
            "20,30",
            "--n-train",
            "5",
            "--n-val",
            "3",
            "--n-test",
            "4",
            *extra,
        ]
    )


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("instances-*"))}


def test_builds_every_split_and_size_with_real_node_ids(tmp_path, capsys):
    _write_matrices_stage(tmp_path)
    assert _build(tmp_path) == 0
    names = sorted(p.name for p in tmp_path.glob("instances-*.npz"))
    assert names == [f"instances-{s}-n{n}.npz" for s in ("test", "train", "val") for n in (20, 30)]
    nodes = pd.read_parquet(tmp_path / "nodes-test.parquet")
    cost = np.load(tmp_path / "cost-test.npy")
    insts = olistvrp.load(tmp_path / "instances-test-n30.npz")
    assert [i.name for i in insts] == [f"sao-paulo-test-n30-{k:04d}" for k in range(4)]
    for inst in insts:
        rows = inst.provenance["pool_rows"]
        assert len(set(rows[1:])) == 29 and nodes["kind"].iloc[rows[0]] == "depot"
        assert not set(nodes["kind"].iloc[rows[1:]]) - {"customer"}
        assert inst.provenance["customer_ids"] == nodes["id"].iloc[rows[1:]].tolist()
        assert inst.provenance["depot_id"] == nodes["id"].iloc[rows[0]]
        np.testing.assert_array_equal(inst.cost, cost[np.ix_(rows, rows)])
        np.testing.assert_allclose(inst.lat, nodes["lat"].to_numpy()[rows])
        assert inst.capacity == 160_000 and inst.demand.max() <= inst.capacity
        assert inst.fleet >= inst.fleet_lower_bound and inst.provenance["fleet_method"]
        assert inst.city == "sao-paulo" and inst.cost_unit == "s" and inst.seed == 3
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert set(manifest["instances"]["files"]) == set(names)
    assert "fleet = bound" in capsys.readouterr().out


def test_same_seed_same_bytes_and_rerun_keeps_files(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder in (a, b):
        folder.mkdir()
        _write_matrices_stage(folder)
        assert _build(folder) == 0
    assert _digests(a) == _digests(b)
    capsys.readouterr()
    assert _build(a) == 0
    assert capsys.readouterr().out.count("kept from an earlier run") == 6
    assert _digests(a) == _digests(b)
    assert _build(a, "--capacity", "150000") == 0  # a parameter changed: rebuilt
    assert "kept" not in capsys.readouterr().out
    assert _digests(a) != _digests(b)


def test_size_larger_than_pool_fails_with_pool_size(tmp_path, capsys):
    _write_matrices_stage(tmp_path)
    assert _build(tmp_path, "--sizes", "20,42") == 2
    err = capsys.readouterr().err
    assert "val pool has only 40" in err and "pool size 40" in err
    assert not list(tmp_path.glob("instances-*"))  # nothing half-written


def test_missing_matrices_stage_is_named(tmp_path, capsys):
    assert _build(tmp_path) == 2
    assert "nodes-train.parquet: missing" in capsys.readouterr().err


def test_sets_larger_than_a_chunk_are_streamed(tmp_path, monkeypatch):
    import olistvrp.instances.sets as instance_sets

    monkeypatch.setattr(instance_sets, "CHUNK", 2)
    _write_matrices_stage(tmp_path)
    assert _build(tmp_path) == 0
    insts = olistvrp.load(tmp_path / "instances-train-n20.npz")
    assert [i.name for i in insts] == [f"sao-paulo-train-n20-{k:04d}" for k in range(5)]
    assert [i.provenance["index"] for i in insts] == list(range(5))
    index = pd.read_parquet(tmp_path / "instances-train-n20.parquet")
    assert index["fleet"].tolist() == [i.fleet for i in insts]


def test_files_of_an_earlier_build_are_flagged_not_deleted(tmp_path, capsys):
    _write_matrices_stage(tmp_path)
    assert _build(tmp_path) == 0
    assert _build(tmp_path, "--sizes", "20") == 0
    assert "instances-test-n30.npz" in capsys.readouterr().err
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert "instances-test-n30.npz" in manifest["instances"]["stale_files"]
    assert (tmp_path / "instances-test-n30.npz").exists()


def test_fleet_search_none_is_recorded(tmp_path):
    _write_matrices_stage(tmp_path)
    assert _build(tmp_path, "--fleet-search", "none", "--capacity", "65000") == 0
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["instances"]["parameters"]["fleet_search"] == "none"
    methods = {m for f in manifest["instances"]["files"].values() for m in f["fleet_methods"]}
    assert methods <= {"ffd = lower bound", "ffd = L2 bound", "ffd (no exact search)"}
