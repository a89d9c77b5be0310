import pytest

import olistvrp
from olistvrp.formats.export import export_instances, export_targets


def test_api_export_writes_what_it_reports(tmp_path):
    src = tmp_path / "src"
    olistvrp.synth(src, sizes=(20, 25), count=2, seed=3)
    made = olistvrp.export(src, "pickle", tmp_path / "pkl")
    assert [(m.path.name, m.n) for m in made] == [("test-n20.pkl", 2), ("test-n25.pkl", 2)]
    assert all(m.path.is_file() for m in made)
    (vrp,) = olistvrp.export(src, "vrplib", tmp_path / "vrp")
    assert vrp.n == 4 and len(list((tmp_path / "vrp").glob("*.vrp"))) == 4


def test_a_target_that_is_an_input_is_refused_before_anything_is_written(tmp_path):
    src = tmp_path / "src"
    olistvrp.synth(src, sizes=(20,), count=1, seed=3)
    instances = olistvrp.load(src)
    before = {p.name: p.read_bytes() for p in src.iterdir()}
    with pytest.raises(ValueError, match="is a file of the dataset being exported"):
        export_instances(instances, "native", src, read_from=list(src.iterdir()), source=str(src))
    assert {p.name: p.read_bytes() for p in src.iterdir()} == before


def test_targets_and_unknown_format(tmp_path):
    instances = olistvrp.synth(tmp_path / "s", sizes=(20,), count=2, seed=1) and olistvrp.load(tmp_path / "s")
    assert export_targets(instances, "pickle", tmp_path / "one.pkl") == [tmp_path / "one.pkl"]
    assert [p.suffix for p in export_targets(instances, "native", tmp_path)] == [".npz", ".parquet"]
    with pytest.raises(ValueError, match="format must be one of"):
        export_instances(instances, "csv", tmp_path)
