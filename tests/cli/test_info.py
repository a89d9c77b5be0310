import json

import numpy as np

from olistvrp.cli import main
from olistvrp.formats.native import write_native
from olistvrp.instances.statistics import group_stats
from tests.conftest import make_random_instance


def test_group_stats_values():
    insts = [make_random_instance(12, seed=s, asymmetric=True) for s in range(3)]
    tight = insts[0].replace(fleet=insts[0].fleet_lower_bound)
    stats = group_stats([tight, *insts[1:]])
    assert stats["instances"] == 3 and stats["size"] == 12
    assert stats["fleet"]["at_lower_bound"] == 1 and abs(stats["fleet"]["tightness"] - 1 / 3) < 1e-12
    demands = np.concatenate([i.demand[1:] for i in insts])
    assert stats["demand"]["mean"] == demands.mean() and stats["demand"]["max"] == demands.max()
    assert stats["asymmetry"]["mean_abs_c_minus_ct_over_mean_c"] > 0.01
    sym = make_random_instance(12, asymmetric=False)
    assert group_stats([sym])["asymmetry"]["mean_abs_c_minus_ct_over_mean_c"] == 0


def test_info_prints_and_plots(tmp_path, capsys):
    write_native(tmp_path, [make_random_instance(10, seed=s).replace(name=f"i{s}") for s in range(2)])
    assert main(["info", "--dataset", str(tmp_path), "--json", "--plot", str(tmp_path / "info.png")]) == 0
    out = capsys.readouterr().out
    stats = json.loads(out[: out.rindex("}") + 1])
    assert stats["test/n10"]["instances"] == 2
    assert (tmp_path / "info.png").stat().st_size > 1000
    assert main(["info", "--dataset", str(tmp_path)]) == 0
    assert "fleet = lower bound in" in capsys.readouterr().out


def test_cost_statistics_are_exact_on_small_sets():
    insts = [make_random_instance(9, seed=s) for s in range(4)]
    off = np.concatenate([i.cost[~np.eye(9, dtype=bool)] for i in insts])
    cost = group_stats(insts)["cost"]
    assert cost["mean"] == off.mean() and cost["median"] == np.median(off) and cost["median_exact"]
    assert cost["max"] == off.max() and cost["min_off_diagonal"] == off.min()
