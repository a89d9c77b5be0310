import argparse
import json
import shutil

import pytest

from olistvrp.perf import solvers as bench


def _args(tmp_path, data, **kw):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    args = parser.parse_args([])
    for k, v in dict(data=data, solvers="pyvrp", budgets="0.3", seeds=1, out=tmp_path / "out", **kw).items():
        setattr(args, k, v)
    return args


@pytest.mark.realdata
def test_gap_table_on_an_x_instance(tmp_path, cvrplib_dir, capsys):
    data = tmp_path / "x"
    data.mkdir()
    for ext in ("vrp", "sol"):
        shutil.copy(cvrplib_dir / f"X-n101-k25.{ext}", data)
    assert bench.run(_args(tmp_path, data)) == 0
    out = json.loads((tmp_path / "out" / "bench-solvers.json").read_text())
    [row] = out["rows"]
    assert row["instance"] == "X-n101-k25" and row["bks"] == 27591
    assert row["unverified"] == 0 and 0 <= row["mean_gap_pct"] < 15
    assert "X-n101-k25" in capsys.readouterr().out
    assert (tmp_path / "out" / "bench-solvers.png").exists()


@pytest.mark.realdata
def test_a_best_known_file_that_lies_is_refused(tmp_path, cvrplib_dir):
    data = tmp_path / "x"
    data.mkdir()
    shutil.copy(cvrplib_dir / "X-n101-k25.vrp", data)
    text = (cvrplib_dir / "X-n101-k25.sol").read_text().replace("27591", "27000")
    (data / "X-n101-k25.sol").write_text(text)
    with pytest.raises(ValueError, match="X-n101-k25.sol: stated cost 27000"):
        bench.run(_args(tmp_path, data))


def test_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such CVRPLIB folder"):
        bench.run(_args(tmp_path, tmp_path / "nope"))
