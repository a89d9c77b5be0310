import olistvrp
from olistvrp.cli import main
from olistvrp.core.instance import instance_differences


def test_export_vrplib_pickle_native_round_trips(tmp_path):
    src = tmp_path / "src"
    assert main(["synth", "--size", "20,25", "--n", "2", "--seed", "8", "--out", str(src)]) == 0
    original = olistvrp.load(src)
    assert main(["export", "--format", "vrplib", str(src), str(tmp_path / "vrp")]) == 0
    assert olistvrp.load(tmp_path / "vrp") == original
    assert main(["export", "--format", "native", str(tmp_path / "vrp"), str(tmp_path / "nat")]) == 0
    assert olistvrp.load(tmp_path / "nat") == original
    assert main(["export", "--format", "pickle", str(src), str(tmp_path / "pkl")]) == 0
    back = olistvrp.load(tmp_path / "pkl" / "test-n20.pkl") + olistvrp.load(tmp_path / "pkl" / "test-n25.pkl")
    for a, b in zip(original, back, strict=False):
        assert set(instance_differences(a, b)) <= {"name", "city", "split", "cost_unit", "seed", "provenance"}


def test_export_pickle_to_one_file_needs_one_group(tmp_path, capsys):
    src = tmp_path / "src"
    assert main(["synth", "--size", "20,25", "--n", "1", "--seed", "8", "--out", str(src)]) == 0
    assert main(["export", "--format", "pickle", str(src), str(tmp_path / "all.pkl")]) == 2
    assert "2 (split, size) groups" in capsys.readouterr().err
    assert main(["export", "--format", "pickle", str(src / "instances-test-n20.npz"), str(tmp_path / "one.pkl")]) == 0
    assert len(olistvrp.load(tmp_path / "one.pkl")) == 1


def test_export_missing_dataset(tmp_path, capsys):
    assert main(["export", "--format", "vrplib", str(tmp_path / "nope"), str(tmp_path / "out")]) == 2
    assert "no such dataset" in capsys.readouterr().err
