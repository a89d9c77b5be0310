import hashlib
import zipfile

import numpy as np
import pandas as pd
import pytest

import olistvrp
from olistvrp.core.instance import instance_differences
from olistvrp.formats.native import load_native, read_native_meta, write_native
from olistvrp.instances import synthetic
from tests.conftest import make_random_instance


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _city_instances(n=3, size=12):
    out = []
    for i in range(n):
        inst = make_random_instance(size, seed=i)
        out.append(
            inst.replace(
                name=f"sao-paulo-test-n{size}-{i:04d}",
                city="sao-paulo",
                cost_unit="s",
                seed=None if i == 1 else 5,
                lat=-23.5 + inst.y / 100,
                lng=-46.6 + inst.x / 100,
                provenance={"dataset": "sao-paulo", "customer_ids": [f"o{j}" for j in range(size - 1)], "note": None},
            )
        )
    return out


def test_round_trip_equal_instances_with_lat_lng_and_missing_seed(tmp_path):
    insts = _city_instances()
    path = write_native(tmp_path, insts, meta={"stage": "test"})
    assert path.name == "instances-test-n12.npz"
    back = load_native(path)
    assert [instance_differences(a, b) for a, b in zip(insts, back, strict=False)] == [[], [], []]
    assert back[1].seed is None and back[0].lat is not None
    assert read_native_meta(path)["stage"] == "test"
    index = pd.read_parquet(tmp_path / "instances-test-n12.parquet")
    assert index["name"].tolist() == [i.name for i in insts]
    assert index["fleet"].tolist() == [i.fleet for i in insts] and index["row"].tolist() == [0, 1, 2]


def test_folder_loads_every_file_sorted_and_load_dispatches(tmp_path):
    write_native(tmp_path, synthetic.generate(30, 2, seed=1, split="val"))
    write_native(tmp_path, synthetic.generate(20, 3, seed=1, split="test"))
    names = [i.name for i in olistvrp.load(tmp_path)]
    assert names == [f"synthetic-test-n20-{i:04d}" for i in range(3)] + [f"synthetic-val-n30-{i:04d}" for i in range(2)]
    assert len(olistvrp.load(tmp_path / "instances-val-n30.parquet")) == 2


def test_same_seed_gives_byte_identical_files(tmp_path):
    a = write_native(tmp_path / "a", synthetic.generate(40, 5, seed=9))
    b = write_native(tmp_path / "b", synthetic.generate(40, 5, seed=9))
    c = write_native(tmp_path / "c", synthetic.generate(40, 5, seed=10))
    assert _sha(a) == _sha(b) and _sha(a.with_suffix(".parquet")) == _sha(b.with_suffix(".parquet"))
    assert _sha(a) != _sha(c)
    with zipfile.ZipFile(a) as zf:
        assert {info.date_time for info in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_costs_needing_int64_survive(tmp_path):
    inst = make_random_instance(5)
    big = inst.cost.copy()
    big[1, 2] = 2**40
    inst = inst.replace(cost=big)
    assert load_native(write_native(tmp_path, [inst]))[0] == inst


def test_bad_inputs_fail_clearly(tmp_path):
    with pytest.raises(ValueError, match="one instance size"):
        write_native(tmp_path, [make_random_instance(5), make_random_instance(6)])
    with pytest.raises(ValueError, match="unique"):
        write_native(tmp_path, [make_random_instance(5), make_random_instance(5)])
    with pytest.raises(FileNotFoundError, match="no instances-"):
        load_native(tmp_path)
    bad = tmp_path / "instances-test-n5.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable native instance file"):
        load_native(bad)
    other = tmp_path / "other.npz"
    np.savez(other, cost=np.zeros((1, 2, 2)))
    with pytest.raises(ValueError, match="missing entries"):
        load_native(other)


def test_streaming_writer_checks_counts_and_leaves_nothing_on_failure(tmp_path):
    from olistvrp.formats.native import NativeWriter

    insts = synthetic.generate(15, 3, seed=2)
    with NativeWriter(tmp_path, "chunked", n=3, size=15, cost_dtype=np.int32) as writer:
        writer.add(insts[:2])
        writer.add(insts[2:])
    assert load_native(writer.path) == insts
    assert _sha(writer.path) == _sha(write_native(tmp_path / "whole", insts, stem="chunked"))
    with (
        pytest.raises(ValueError, match="2 instances written, 3 announced"),
        NativeWriter(tmp_path, "short", n=3, size=15) as writer,
    ):
        writer.add(insts[:2])
    with pytest.raises(RuntimeError), NativeWriter(tmp_path, "boom", n=3, size=15) as writer:
        writer.add(insts[:1])
        raise RuntimeError("killed")
    big = insts[0].replace(cost=insts[0].cost * 10**6)
    with (
        pytest.raises(ValueError, match="does not fit int32"),
        NativeWriter(tmp_path, "big", n=1, size=15, cost_dtype=np.int32) as writer,
    ):
        writer.add([big])
    leftovers = sorted(p.name for p in tmp_path.iterdir() if p.is_file())
    assert leftovers == ["chunked.npz", "chunked.parquet"]  # no partial or temporary files


def _damage_entry(path, entry):
    """Zero bytes inside one entry's deflate stream (the zip directory stays intact)."""
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo(entry)
    data = bytearray(path.read_bytes())
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    for i in range(start + 2, start + min(info.compress_size, 40)):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def test_a_damaged_entry_names_the_file_and_entry(tmp_path):
    path = write_native(tmp_path, [make_random_instance(12, s) for s in range(3)])
    _damage_entry(path, "cost.npy")
    with pytest.raises(ValueError, match=r"instances-test-n12.npz: damaged entry cost.npy"):
        load_native(path)


def test_entries_of_different_lengths_are_refused_not_truncated(tmp_path):
    path = write_native(tmp_path, [make_random_instance(12, s) for s in range(3)])
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["name"] = arrays["name"][:2]
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=r"entry cost.npy has shape \(3, 12, 12\), expected \(2, 12, 12\)"):
        load_native(path)
    arrays["name"] = np.array(["a", "b", "c"])
    arrays["demand"] = arrays["demand"][:, :11]
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=r"entry cost.npy has shape \(3, 12, 12\), expected \(3, 11, 11\)"):
        load_native(path)
