import olistvrp
from olistvrp.cli import main
from olistvrp.core.instance import instance_differences


def test_export_vrplib_pickle_native_round_trips(tmp_path):
    src = tmp_path / "src"
    assert main(["synth", "--sizes", "20,25", "--count", "2", "--seed", "8", "--out", str(src)]) == 0
    original = olistvrp.load(src)
    assert main(["export", "--format", "vrplib", "--dataset", str(src), "--out", str(tmp_path / "vrp")]) == 0
    assert olistvrp.load(tmp_path / "vrp") == original
    assert (
        main(["export", "--format", "native", "--dataset", str(tmp_path / "vrp"), "--out", str(tmp_path / "nat")]) == 0
    )
    assert olistvrp.load(tmp_path / "nat") == original
    assert main(["export", "--format", "pickle", "--dataset", str(src), "--out", str(tmp_path / "pkl")]) == 0
    back = olistvrp.load(tmp_path / "pkl" / "test-n20.pkl") + olistvrp.load(tmp_path / "pkl" / "test-n25.pkl")
    for a, b in zip(original, back, strict=False):
        assert set(instance_differences(a, b)) <= {"name", "city", "split", "cost_unit", "seed", "provenance"}


def test_export_pickle_to_one_file_needs_one_group(tmp_path, capsys):
    src = tmp_path / "src"
    assert main(["synth", "--sizes", "20,25", "--count", "1", "--seed", "8", "--out", str(src)]) == 0
    assert main(["export", "--format", "pickle", "--dataset", str(src), "--out", str(tmp_path / "all.pkl")]) == 2
    assert "2 (split, size) groups" in capsys.readouterr().err
    assert (
        main(
            [
                "export",
                "--format",
                "pickle",
                "--dataset",
                str(src / "instances-test-n20.npz"),
                "--out",
                str(tmp_path / "one.pkl"),
            ]
        )
        == 0
    )
    assert len(olistvrp.load(tmp_path / "one.pkl")) == 1


def test_export_missing_dataset(tmp_path, capsys):
    assert (
        main(["export", "--format", "vrplib", "--dataset", str(tmp_path / "nope"), "--out", str(tmp_path / "out")]) == 2
    )
    assert "no such dataset" in capsys.readouterr().err


def test_export_positionals_still_work_with_a_warning(tmp_path, capsys):
    src = tmp_path / "src"
    assert main(["synth", "--sizes", "20", "--count", "1", "--seed", "8", "--out", str(src)]) == 0
    assert main(["export", "--format", "vrplib", str(src), str(tmp_path / "a")]) == 0
    assert main(["export", "--format", "vrplib", "--dataset", str(src), str(tmp_path / "b")]) == 0
    err = capsys.readouterr().err
    assert "the positional DATASET is deprecated" in err and "the positional OUT is deprecated" in err
    assert len(list((tmp_path / "a").glob("*.vrp"))) == len(list((tmp_path / "b").glob("*.vrp"))) == 1
