"""The instances stage: kept files are checked, damaged ones rebuilt to the same bytes."""

from olistvrp.instances.sets import build_instance_sets
from tests.instances.test_sampling import _manifest, write_dataset


def test_a_damaged_instance_file_is_rebuilt_not_kept(tmp_path, capsys):
    import json

    from olistvrp.formats.native import load_native

    for split in ("train", "val", "test"):
        write_dataset(tmp_path, split=split, n_customers=40, n_depots=3)
    _manifest(tmp_path, {"complete": True, "cost_unit": "s"})
    counts = {"train": 0, "val": 0, "test": 3}
    section, _ = build_instance_sets(tmp_path, [10], counts, seed=1, progress=False)
    path = tmp_path / "instances-test-n10.npz"
    good = path.read_bytes()
    damaged = bytearray(good)
    middle = len(damaged) // 3
    damaged[middle : middle + 64] = bytes(64)
    path.write_bytes(bytes(damaged))
    section2, results = build_instance_sets(tmp_path, [10], counts, seed=1, progress=False)
    assert "is damaged" in capsys.readouterr().err and not results[0].reused
    assert path.read_bytes() == good
    assert section2["files"][path.name]["sha256"] == section["files"][path.name]["sha256"]
    assert len(load_native(path)) == 3
    assert json.loads((tmp_path / "manifest.json").read_text())["instances"]["files"][path.name]["sha256"]
