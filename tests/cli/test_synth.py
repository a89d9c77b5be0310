import hashlib
import json

import olistvrp
from olistvrp.cli import main


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_synth_writes_native_files_and_manifest(tmp_path, capsys):
    out = tmp_path / "syn"
    assert main(["synth", "--sizes", "30,40", "--count", "3", "--seed", "4", "--out", str(out)]) == 0
    insts = olistvrp.load(out)
    assert [i.size for i in insts] == [30] * 3 + [40] * 3
    assert all(i.split == "test" and i.capacity == 50 for i in insts)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["instances"]["files"]["instances-test-n30.npz"]["sha256"] == _sha(out / "instances-test-n30.npz")
    assert "fleet = lower bound in" in capsys.readouterr().out


def test_synth_same_seed_byte_identical_and_distortion(tmp_path):
    for name in ("a", "b"):
        assert (
            main(
                [
                    "synth",
                    "--size",
                    "25",
                    "--n",
                    "2",
                    "--seed",
                    "1",
                    "--out",
                    str(tmp_path / name),
                    "--split",
                    "val",
                    "--distortion",
                    "pincushion",
                    "--alpha",
                    "0.3",
                ]
            )
            == 0
        )
    assert _sha(tmp_path / "a" / "instances-val-n25.npz") == _sha(tmp_path / "b" / "instances-val-n25.npz")
    inst = olistvrp.load(tmp_path / "a")[0]
    assert inst.provenance["distortion"] == "pincushion" and inst.provenance["alpha"] == 0.3


def test_synth_bad_arguments(tmp_path, capsys):
    assert (
        main(["synth", "--sizes", "25", "--count", "2", "--seed", "1", "--out", str(tmp_path), "--alpha", "0.3"]) == 2
    )
    assert "--distortion and --alpha go together" in capsys.readouterr().err
    assert (
        main(
            [
                "synth",
                "--sizes",
                "25",
                "--count",
                "2",
                "--seed",
                "1",
                "--out",
                str(tmp_path),
                "--distortion",
                "barrel",
                "--alpha",
                "0.9",
            ]
        )
        == 2
    )
    assert "barrel alpha must be <= 0.5" in capsys.readouterr().err


def test_synth_old_spellings_still_work_with_a_warning(tmp_path, capsys):
    assert main(["synth", "--size", "12", "--n", "2", "--seed", "1", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "--size is deprecated" in err and "use --sizes" in err and "--n is deprecated" in err
    assert [i.size for i in olistvrp.load(tmp_path)] == [12, 12]


def test_synth_required_options_are_required_in_either_spelling(capsys):
    import pytest

    with pytest.raises(SystemExit):
        main(["synth", "--sizes", "12", "--seed", "1", "--out", "x"])
    assert "required: --count" in capsys.readouterr().err
