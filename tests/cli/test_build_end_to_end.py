"""`olistvrp build` from the real Olist sample to instance files, one command (pools -> matrices -> instances)."""

import numpy as np
import pandas as pd
import pytest

import olistvrp
from olistvrp.cli import main


def _check(out, sizes, counts, cost_unit):
    for split, n in counts.items():
        pool_ids = set(pd.read_parquet(out / f"pool-{split}.parquet")["order_id"])
        depot_ids = set(pd.read_parquet(out / "depots.parquet")["seller_id"])
        for size in sizes:
            insts = olistvrp.load(out / f"instances-{split}-n{size}.npz")
            assert len(insts) == n
            for inst in insts:
                ids = inst.provenance["customer_ids"]
                assert len(set(ids)) == size - 1 and set(ids) <= pool_ids
                assert inst.provenance["depot_id"] in depot_ids
                assert inst.cost_unit == cost_unit and inst.split == split and inst.city == "sao-paulo"
                assert inst.demand.max() <= inst.capacity and inst.fleet >= inst.fleet_lower_bound
                assert np.all(np.diag(inst.cost) == 0)


@pytest.mark.realdata
@pytest.mark.osrm
@pytest.mark.slow
def test_centro_extract_builds_size_20_with_osrm(olist_dir, centro_pbf, tmp_path):
    from olistvrp.roads import osrm

    osrm.install(quiet=True)  # a no-op after `make setup`; the build prepares the graph in the user cache
    out = tmp_path / "sp"
    # About 90 orders of the sample snap onto the centro extract: even splits leave ~30 per split.
    code = main(["build", "--city", "sao-paulo", "--raw-dir", str(olist_dir), "--osm", str(centro_pbf),
                 "--split-fractions", "0.34,0.33,0.33", "--sizes", "20", "--n-train", "3", "--n-val", "2",
                 "--n-test", "3", "--seed", "0", "--out", str(out)])
    assert code == 0
    _check(out, [20], {"train": 3, "val": 2, "test": 3}, "s")


@pytest.mark.realdata
@pytest.mark.slow
def test_haversine_box_builds_sizes_100_and_200(olist_dir, tmp_path):
    out = tmp_path / "sp"
    code = main(["build", "--city", "sao-paulo", "--raw-dir", str(olist_dir), "--metric", "haversine",
                 "--sizes", "100,200", "--n-train", "2", "--n-val", "2", "--n-test", "2", "--seed", "0",
                 "--out", str(out)])
    assert code == 0
    _check(out, [100, 200], {"train": 2, "val": 2, "test": 2}, "m")
