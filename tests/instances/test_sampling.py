import numpy as np
import pandas as pd
import pytest

from olistvrp.instances.sampling import PoolSampler, SampledBatch


def make_pool(n_customers=300, n_depots=7, seed=0):
    rng = np.random.default_rng(seed)
    m = n_customers + n_depots
    xy = rng.random((m, 2)) * 5000
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    cost = np.rint(d * (1 + 0.3 * rng.random((m, m)))).astype(np.int32)
    np.fill_diagonal(cost, 0)
    demand = np.concatenate([rng.integers(1, 100_001, n_customers), np.zeros(n_depots, dtype=np.int64)])
    is_depot = np.arange(m) >= n_customers
    ids = np.array([f"o{i:05d}" for i in range(n_customers)] + [f"s{i:03d}" for i in range(n_depots)], dtype=object)
    return cost, demand, xy, is_depot, ids


def write_dataset(folder, split="test", **kw):
    cost, demand, xy, is_depot, ids = make_pool(**kw)
    nodes = pd.DataFrame(
        {
            "kind": np.where(is_depot, "depot", "customer"),
            "id": ids,
            "lat": -23.5 + xy[:, 1] / 110574,
            "lng": -46.6 + xy[:, 0] / 102000,
            "x": xy[:, 0],
            "y": xy[:, 1],
            "demand": demand,
            "snap_m": np.zeros(len(ids)),
        }
    )
    nodes.to_parquet(folder / f"nodes-{split}.parquet")
    np.save(folder / f"cost-{split}.npy", cost)
    return cost, nodes


def test_sample_shapes_distinct_customers_and_cut_costs():
    cost, demand, xy, is_depot, ids = make_pool()
    sampler = PoolSampler(cost, demand, xy, is_depot, 160_000, ids=ids)
    batch = sampler.sample(50, 40, np.random.default_rng(1))
    assert isinstance(batch, SampledBatch)
    assert batch.nodes.shape == (50, 40) and batch.cost.shape == (50, 40, 40)
    assert batch.cost.dtype == np.int64 and batch.demand.dtype == np.int64 and batch.xy.shape == (50, 40, 2)
    assert np.all(is_depot[batch.nodes[:, 0]]) and not np.any(is_depot[batch.nodes[:, 1:]])
    for row in batch.nodes:
        assert len(set(row[1:].tolist())) == 39  # no repeated customer
    b = 7
    np.testing.assert_array_equal(batch.cost[b], cost[np.ix_(batch.nodes[b], batch.nodes[b])])
    np.testing.assert_array_equal(batch.demand, demand[batch.nodes])
    assert np.all(batch.demand[:, 0] == 0) and np.all(batch.demand <= batch.capacity[:, None])


def test_same_seed_same_batch_and_different_seed_differs():
    cost, demand, xy, is_depot, _ = make_pool()
    sampler = PoolSampler(cost, demand, xy, is_depot)
    a = sampler.sample(10, 30, np.random.default_rng(5))
    b = sampler.sample(10, 30, np.random.default_rng(5))
    c = sampler.sample(10, 30, np.random.default_rng(6))
    np.testing.assert_array_equal(a.nodes, b.nodes)
    assert not np.array_equal(a.nodes, c.nodes)


def test_whole_pool_can_be_sampled_and_one_more_fails_with_pool_size():
    cost, demand, xy, is_depot, _ = make_pool(n_customers=25, n_depots=2)
    sampler = PoolSampler(cost, demand, xy, is_depot, split="val")
    batch = sampler.sample(3, 26, np.random.default_rng(0))
    assert sorted(batch.nodes[0, 1:].tolist()) == list(range(25))
    with pytest.raises(ValueError, match=r"only 25 customers \(pool size 25\)"):
        sampler.sample(1, 27, np.random.default_rng(0))


def test_instances_have_fleet_budgets_and_provenance():
    cost, demand, xy, is_depot, ids = make_pool()
    sampler = PoolSampler(
        cost, demand, xy, is_depot, ids=ids, city="sao-paulo", split="test", cost_unit="s", dataset="sao-paulo"
    )
    insts = sampler.sample(5, 20, np.random.default_rng(2)).instances(seed=2)
    for i, inst in enumerate(insts):
        assert inst.name == f"sao-paulo-test-n20-{i:04d}"
        assert inst.fleet >= inst.fleet_lower_bound
        assert inst.provenance["fleet_method"]
        assert inst.provenance["depot_id"].startswith("s")
        assert len(set(inst.provenance["customer_ids"])) == 19
        assert inst.seed == 2 and inst.cost_unit == "s" and inst.city == "sao-paulo"


def test_instances_stack_back_into_the_batch_they_came_from():
    cost, demand, xy, is_depot, ids = make_pool()
    batch = PoolSampler(cost, demand, xy, is_depot).sample(4, 12, np.random.default_rng(3))
    again = SampledBatch.from_instances(batch.instances(fleet=[11] * 4))
    for name in ("cost", "demand", "xy", "capacity"):
        assert np.array_equal(getattr(again, name), getattr(batch, name)), name
    assert again.nodes.tolist() == [list(range(12))] * 4
    with pytest.raises(ValueError, match="one size"):
        SampledBatch.from_instances(
            batch.instances(fleet=[11] * 4)[:1]
            + PoolSampler(cost, demand, xy, is_depot).sample(1, 9, np.random.default_rng(4)).instances(fleet=[8])
        )


def test_bad_pools_are_rejected_with_row_and_column():
    cost, demand, xy, is_depot, _ = make_pool(n_customers=10, n_depots=2)
    demand = demand.copy()
    demand[3] = 200_000
    with pytest.raises(ValueError, match="row 3, column demand: 200000 exceeds capacity 160000"):
        PoolSampler(cost, demand, xy, is_depot)
    with pytest.raises(ValueError, match="expected"):
        PoolSampler(cost[:5, :5], demand, xy, is_depot)
    with pytest.raises(ValueError, match="no depot"):
        PoolSampler(cost, np.where(is_depot, 1, demand), xy, np.zeros(12, dtype=bool))
    with pytest.raises(TypeError, match="Generator"):
        PoolSampler(cost, np.minimum(demand, 1000), xy, is_depot).sample(1, 3, 0)


def test_from_dataset_memory_maps_the_matrix(tmp_path):
    cost, nodes = write_dataset(tmp_path)
    sampler = PoolSampler.from_dataset(tmp_path, "test")
    assert isinstance(sampler.cost, np.memmap)
    batch = sampler.sample(4, 30, np.random.default_rng(0))
    np.testing.assert_array_equal(batch.cost[2], cost[np.ix_(batch.nodes[2], batch.nodes[2])])
    np.testing.assert_allclose(batch.lat, nodes["lat"].to_numpy()[batch.nodes])


def test_from_dataset_reports_bad_rows(tmp_path):
    _, nodes = write_dataset(tmp_path)
    nodes.loc[4, "kind"] = "shop"
    nodes.to_parquet(tmp_path / "nodes-test.parquet")
    with pytest.raises(ValueError, match=r"nodes-test.parquet: row 4, column kind: 'shop'"):
        PoolSampler.from_dataset(tmp_path, "test")
    with pytest.raises(FileNotFoundError, match="nodes-val.parquet"):
        PoolSampler.from_dataset(tmp_path, "val")


def _manifest(folder, matrices):
    import json

    (folder / "manifest.json").write_text(json.dumps({"matrices": matrices}))


def test_matrices_built_from_other_pools_are_not_trusted(tmp_path):
    from olistvrp.core.io import sha256_file

    write_dataset(tmp_path)
    pd.DataFrame({"order_id": ["a", "b"]}).to_parquet(tmp_path / "pool-test.parquet")
    pd.DataFrame({"seller_id": ["s"]}).to_parquet(tmp_path / "depots.parquet")
    inputs = {p: sha256_file(tmp_path / p) for p in ("pool-test.parquet", "depots.parquet")}
    _manifest(tmp_path, {"complete": True, "cost_unit": "s", "inputs": inputs})
    PoolSampler.from_dataset(tmp_path, "test")  # the pools the matrices were built from: trusted
    pd.DataFrame({"order_id": ["a", "c"]}).to_parquet(tmp_path / "pool-test.parquet")  # rebuilt pools
    with pytest.raises(ValueError, match=r"pool-test.parquet: changed since the matrices were built"):
        PoolSampler.from_dataset(tmp_path, "test")


def test_take_selects_rows_in_order_with_repeats_and_keeps_provenance():
    cost, demand, xy, is_depot, ids = make_pool(n_customers=40, n_depots=2)
    sampler = PoolSampler(cost, demand, xy, is_depot, 160_000, lat=xy[:, 1], lng=xy[:, 0], ids=ids, city="c")
    batch = sampler.sample(4, 6, np.random.default_rng(0))
    sub = batch.take([2, 0, 2])
    assert len(sub) == 3 and sub.city == "c"
    for field in ("nodes", "cost", "demand", "xy", "capacity", "lat", "lng", "ids"):
        np.testing.assert_array_equal(getattr(sub, field), getattr(batch, field)[[2, 0, 2]])
    sub.meta["x"] = 1
    assert "x" not in batch.meta
