"""The input contract, case by case: numbers are exact, finite and in range; every reading failure is one
line and exit status 2 naming the file (and column, line or option); no manifest entry leaves its dataset
folder and no command writes over a file it reads. Real files in tmp_path, real `olistvrp` processes where
the case is about the command line."""

from __future__ import annotations

import json
import os
import pickle
import resource
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from olistvrp.core.errors import InputError
from olistvrp.core.instance import Instance
from olistvrp.core.io import sha256_file
from olistvrp.core.numbers import integers
from olistvrp.etl.pools.orders import CLIP_ML, order_demands
from olistvrp.etl.raw import TABLE_FILES, RawTableError, read_raw
from olistvrp.evaluation.stats import read_best_known
from olistvrp.evaluation.store import META_KEY, read_results
from olistvrp.formats import load_any
from olistvrp.formats.cvrplib import read_cvrplib_solution
from olistvrp.formats.earli_pickle import write_pickle
from olistvrp.formats.native import write_native
from olistvrp.instances.manifest import MANIFEST, file_table, update_manifest
from olistvrp.instances.verify import verify_dataset
from tests.conftest import make_random_instance
from tests.olist_tables import corrupt, make_tables, write_raw

ROOT = Path(__file__).resolve().parents[2]


def _cli(*args: str, preexec=None) -> tuple[int, str]:
    """Run `olistvrp ARGS` as a process; its exit status and its stderr, checked to hold no traceback."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "olistvrp", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=300,
        preexec_fn=preexec,
    )
    assert "Traceback" not in done.stderr, done.stderr
    return done.returncode, done.stderr.strip()


def _evaluate(dataset: Path, *options: str) -> tuple[int, str]:
    """`olistvrp evaluate` of one solver and initializer at a 0.1 s budget on `dataset`, plus `options`."""
    return _cli(
        "evaluate",
        "--dataset",
        str(dataset),
        "--solvers",
        "pyvrp",
        "--initializers",
        "random",
        "--budgets",
        "0.1",
        *options,
    )


def _one_error_line(err: str, command: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith(f"olistvrp {command}: error: ")]
    assert len(lines) == 1, err
    return lines[0]


def _main(capsys, argv: list[str]) -> tuple[int, str]:
    from olistvrp.cli import main

    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's own exit for a rejected option
        code = stop.code
    return code, capsys.readouterr().err.strip()


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    folder = tmp_path / "ds"
    write_native(folder, [make_random_instance(8, s) for s in range(2)])
    return folder


def _rewrite_npz(path: Path, **changes) -> Path:
    """The native file at `path` with some entries replaced (as a hostile writer would)."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    arrays.update(changes)
    np.savez(path, **arrays)
    return path


# -- family 1: numbers that overflow or get truncated ------------------------------------------------------------


def test_huge_product_sides_give_a_clipped_demand_not_an_overflow(tmp_path):
    tables = make_tables()
    product = tables["items"]["product_id"].iloc[0]
    tables["products"].loc[tables["products"]["product_id"] == product, "product_length_cm"] = 3_000_000
    tables["products"].loc[tables["products"]["product_id"] == product, "product_height_cm"] = 3_000_000
    tables["products"].loc[tables["products"]["product_id"] == product, "product_width_cm"] = 3_000_000
    raw = read_raw(write_raw(tmp_path / "raw", tables))
    frame, stats = order_demands(raw.orders, raw.items, raw.products)
    order = tables["items"]["order_id"].iloc[0]
    assert int(frame.loc[frame["order_id"] == order, "demand"].iloc[0]) == CLIP_ML  # 100 L, not 1 mL
    assert stats.clipped_high >= 1 and (frame["demand"] >= 1).all()


def _user_files(tmp_path: Path, demand: object = None, lat: object = None) -> tuple[Path, Path]:
    rng = np.random.default_rng(0)
    orders = pd.DataFrame(
        {
            "order_id": [f"A{k:03d}" for k in range(40)],
            "lat": -30.03 + rng.normal(0, 0.01, 40),
            "lng": -51.21 + rng.normal(0, 0.01, 40),
            "demand": rng.integers(100, 20_000, 40),
        }
    )
    orders = orders.astype({"demand": object, "lat": object})
    if demand is not None:
        orders.loc[2, "demand"] = demand
    if lat is not None:
        orders.loc[2, "lat"] = lat
    depots = pd.DataFrame({"depot_id": ["D1"], "lat": [-30.03], "lng": [-51.21]})
    o, d = tmp_path / "orders.csv", tmp_path / "depots.csv"
    orders.to_csv(o, index=False)
    depots.to_csv(d, index=False)
    return o, d


def test_a_user_demand_of_1e30_is_refused_naming_the_users_file_and_line(tmp_path):
    o, d = _user_files(tmp_path, demand="1e30")
    out = tmp_path / "out"
    code, err = _cli("build", "--orders", str(o), "--depots", str(d), "--stage", "pools", "--out", str(out))
    line = _one_error_line(err, "build")
    assert code == 2 and "orders.csv: column 'demand'" in line and "line 4: '1e30'" in line
    assert not list(out.glob("pool-*.parquet"))


CVRPLIB = """NAME : t-n4-k1
TYPE : CVRP
DIMENSION : {dimension}
CAPACITY : {capacity}
EDGE_WEIGHT_TYPE : EUC_2D
NODE_COORD_SECTION
1 0 0
2 {x} 0
3 0 10
4 10 10
DEMAND_SECTION
1 0
2 {demand}
3 2
4 3
DEPOT_SECTION
1
-1
EOF
"""


@pytest.mark.parametrize(
    "dimension,capacity,demand,says",
    [
        (4, 10, "1.5", "DEMAND_SECTION: node 2: 1.5 is not a whole number"),
        (4, "206.9", 1, "CAPACITY: 206.9 is not a whole number"),
        (5, 10, 1, "DIMENSION 5"),
        (3, 10, 1, "DIMENSION 3"),
    ],
)
def test_vrplib_fractions_and_a_dimension_that_disagrees_are_refused(tmp_path, dimension, capacity, demand, says):
    path = tmp_path / "t.vrp"
    path.write_text(CVRPLIB.format(dimension=dimension, capacity=capacity, demand=demand, x=10))
    with pytest.raises(InputError, match="t.vrp: ") as caught:
        load_any(path)
    assert says in str(caught.value) and "\n" not in str(caught.value)


def test_an_olistvrp_vrplib_export_whose_dimension_disagrees_is_refused(tmp_path):
    from olistvrp.formats.vrplib import write_vrplib

    path = write_vrplib(tmp_path / "one.vrp", make_random_instance(6, 0))
    path.write_text(path.read_text().replace("DIMENSION: 6", "DIMENSION: 7"))
    with pytest.raises(InputError, match=r"one.vrp: .*DIMENSION 7"):
        load_any(path)


def test_a_native_fractional_capacity_and_a_nan_coordinate_are_refused(dataset):
    npz = next(dataset.glob("*.npz"))
    original = npz.read_bytes()
    _rewrite_npz(npz, capacity=np.array([160000.5, 50.0]))
    with pytest.raises(InputError, match=r"capacity.npy: instance row 0: 160000.5 is not a whole number"):
        load_any(npz)
    npz.write_bytes(original)
    with np.load(npz) as data:
        x = data["x"].copy()
    x[1, 3] = np.nan
    _rewrite_npz(npz, x=x)
    with pytest.raises(InputError, match=r"x.npy: instance row 1, node 3: nan is not a finite number"):
        load_any(npz)


def test_a_sol_cost_with_a_fraction_is_refused(tmp_path):
    path = tmp_path / "x.sol"
    path.write_text("Route #1: 1 2\nRoute #2: 3\nCost 27591.7\n")
    with pytest.raises(InputError, match=r"x.sol: Cost: 27591.7 is not a whole number"):
        read_cvrplib_solution(path)


@pytest.mark.parametrize(
    "option,value",
    [
        ("--capacity", "99999999999999999999"),
        ("--capacity", "160000.5"),
        ("--days", "1000000000000"),
        ("--start", "99999-01-01"),
        ("--max-snap-m", "inf"),
        ("--max-snap-m", "nan"),
        ("--fleet-time-cap", "nan"),
        ("--fleet-time-cap", "-1"),
        ("--fleet-time-cap", "0"),
        ("--fleet-time-cap", "inf"),
    ],
)
def test_build_options_out_of_range_are_refused_naming_the_option(tmp_path, capsys, option, value):
    out = tmp_path / "b"
    code, err = _main(capsys, ["build", option, value, "--out", str(out), "--stage", "pools"])
    assert code == 2 and f"argument {option}: expected" in err.splitlines()[-1] and repr(value) in err
    assert not out.exists()


def test_nan_never_reaches_a_manifest(tmp_path):
    update_manifest(tmp_path, "pools", {"parameters": {"days": 540}})
    before = (tmp_path / MANIFEST).read_bytes()
    with pytest.raises(InputError, match=r"section 'matrices': parameters.max_snap_m = nan is not a finite number"):
        update_manifest(tmp_path, "matrices", {"parameters": {"max_snap_m": float("nan")}})
    with pytest.raises(InputError, match=r"splits.1 = inf"):
        update_manifest(tmp_path, "instances", {"splits": [1.0, float("inf")]})
    assert (tmp_path / MANIFEST).read_bytes() == before
    json.loads(before, parse_constant=lambda c: pytest.fail(f"{c} in the manifest"))


def test_booleans_inside_integer_lists_are_refused():
    with pytest.raises(InputError, match="true/false"):
        integers([1, True, 3], "demands")
    inst = make_random_instance(4, 0)
    with pytest.raises(InputError, match="Instance.demand: true/false"):
        Instance(name="b", cost=inst.cost, demand=[0, True, 2, 1], capacity=5, fleet=3, x=inst.x, y=inst.y)
    with pytest.raises(InputError, match="Instance.capacity: True"):
        Instance(name="b", cost=inst.cost, demand=inst.demand, capacity=True, fleet=3, x=inst.x, y=inst.y)


# -- family 2: one line instead of a traceback ----------------------------------------------------------------


def _pools(raw: Path, out: Path) -> tuple[int, str]:
    return _cli("build", "--city", "sao-paulo", "--raw-dir", str(raw), "--stage", "pools", "--out", str(out))


def test_header_only_order_items_are_one_line(tmp_path):
    tables = make_tables()
    tables["items"] = tables["items"].iloc[:0]
    code, err = _pools(write_raw(tmp_path / "raw", tables), tmp_path / "out")
    line = _one_error_line(err, "build")
    assert code == 2 and f"{TABLE_FILES['items']}: holds no data rows" in line


def _patch_member(
    zpath: Path, member: str, *, flag: int | None = None, method: int | None = None, garble: bool = False
) -> None:
    """Rewrite one member's local and central headers (encryption flag, compression method) or its data."""
    data = bytearray(zpath.read_bytes())
    with zipfile.ZipFile(zpath) as archive:
        info = archive.getinfo(member)
    local = info.header_offset
    central = next(
        i
        for i in range(len(data))
        if data[i : i + 4] == b"PK\x01\x02" and data[i + 46 : i + 46 + len(member)] == member.encode()
    )
    if flag is not None:
        data[local + 6] |= flag
        data[central + 8] |= flag
    if method is not None:
        data[local + 8 : local + 10] = method.to_bytes(2, "little")
        data[central + 10 : central + 12] = method.to_bytes(2, "little")
    if garble:
        start = local + 30 + len(member) + int.from_bytes(data[local + 28 : local + 30], "little")
        data[start + 8 : start + 40] = bytes(range(7, 39))
    zpath.write_bytes(bytes(data))


@pytest.mark.parametrize(
    "damage", [{"flag": 1}, {"method": 99}, {"garble": True}], ids=["encrypted", "unknown-method", "corrupt-deflate"]
)
def test_a_damaged_zip_member_is_one_line_naming_it(tmp_path, damage):
    raw = write_raw(tmp_path / "raw", kind="zip")
    zpath = raw / "brazilian-ecommerce.zip"
    _patch_member(zpath, TABLE_FILES["orders"], **damage)
    code, err = _pools(raw, tmp_path / "out")
    line = _one_error_line(err, "build")
    assert code == 2 and f"brazilian-ecommerce.zip:{TABLE_FILES['orders']}: cannot be read as CSV" in line


def test_a_parquet_list_column_is_one_line_naming_it(tmp_path):
    o, d = _user_files(tmp_path)
    frame = pd.read_csv(o)
    table = pa.table(
        {
            "order_id": frame["order_id"],
            "lat": pa.array([[v] for v in frame["lat"]]),
            "lng": frame["lng"],
            "demand": frame["demand"],
        }
    )
    pq.write_table(table, tmp_path / "orders.parquet")
    code, err = _cli(
        "build",
        "--orders",
        str(tmp_path / "orders.parquet"),
        "--depots",
        str(d),
        "--stage",
        "pools",
        "--out",
        str(tmp_path / "out"),
    )
    line = _one_error_line(err, "build")
    assert code == 2 and "orders.parquet: column 'lat': holds list<" in line


def _hostile_native(folder: Path, kind: str) -> Path:
    npz = next(folder.glob("*.npz"))
    with np.load(npz, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"][()]))
    changes = {
        "inf-capacity": {"capacity": np.array([np.inf, 50.0])},
        "inf-fleet": {"fleet": np.array([3.0, np.inf])},
        "scalar-name": {"name": np.array("one")},
        "list-version": {"meta": np.array(json.dumps({**meta, "version": [1]}))},
    }[kind]
    return _rewrite_npz(npz, **changes)


def _hostile_pickle(folder: Path, kind: str) -> Path:
    insts = [make_random_instance(6, s) for s in range(2)]
    path = write_pickle(folder / "p.pkl", insts)
    payload = pickle.loads(path.read_bytes())
    if kind == "zero-capacity":
        payload["capacities"] = np.array([0, 50])
    else:
        payload["positions"] = {"x": 1.0}
    path.write_bytes(pickle.dumps(payload))
    return path


@pytest.mark.parametrize(
    "kind", ["inf-capacity", "inf-fleet", "scalar-name", "list-version", "zero-capacity", "dict-positions"]
)
def test_info_on_a_hostile_file_is_one_line_naming_it(tmp_path, dataset, kind):
    path = (
        _hostile_native(dataset, kind)
        if "pickle" not in kind and kind in ("inf-capacity", "inf-fleet", "scalar-name", "list-version")
        else _hostile_pickle(tmp_path, kind)
    )
    code, err = _cli("info", "--dataset", str(path))
    line = _one_error_line(err, "info")
    assert code == 2 and str(path) in line


def _manifested(folder: Path, files: object = None, top: object = None) -> Path:
    if top is not None:
        (folder / MANIFEST).write_text(json.dumps(top))
        return folder
    listed = file_table(folder) if files is None else files
    (folder / MANIFEST).write_text(json.dumps({"dataset": {"key": "t@1", "files": listed}}))
    return folder


@pytest.mark.parametrize(
    "manifest,says",
    [
        ({"files": {"instances-test-n8.npz": "0123abcd"}}, "dataset.files['instances-test-n8.npz'] is a JSON str"),
        ({"top": [1, 2]}, "the top level is a JSON list"),
        ({"files": ["instances-test-n8.npz"]}, "dataset.files is a JSON list"),
    ],
)
def test_verify_on_a_hostile_manifest_is_one_line(dataset, manifest, says):
    _manifested(dataset, **manifest)
    code, err = _cli("verify", "--dataset", str(dataset))
    line = _one_error_line(err, "verify")
    assert code == 2 and f"{dataset / MANIFEST}: " in line and says in line


@pytest.mark.parametrize("raw,says", [(b"[1, 2]", "a JSON list"), (b"{not json", "damaged results metadata")])
def test_store_metadata_that_is_a_list_or_damaged_is_one_line(tmp_path, dataset, raw, says):
    results = tmp_path / "r.parquet"
    code, _ = _evaluate(dataset, "--results", str(results), "--no-progress")
    assert code == 0
    table = pq.read_table(results)
    pq.write_table(table.replace_schema_metadata({META_KEY: raw}), results)
    with pytest.raises(InputError, match=f"{results}: damaged results metadata"):
        read_results(results)
    code, err = _cli("report", "--results", str(results), "--out", str(tmp_path / "rep"))
    line = _one_error_line(err, "report")
    assert code == 2 and str(results) in line and says in line


@pytest.mark.parametrize(
    "table,column,value,says",
    [
        ("orders", "order_purchase_timestamp", "9999-01-01 00:00:00", "outside 1677-09-21 .. 2262-04-11"),
        ("customers", "customer_zip_code_prefix", "\u0661\u0662\u0663", "not zip code prefixes"),
    ],
)
def test_out_of_range_dates_and_foreign_digits_name_file_column_and_line(tmp_path, table, column, value, says):
    raw = write_raw(tmp_path / "raw")
    corrupt(raw, table, 3, column, value)
    with pytest.raises(RawTableError) as caught:
        read_raw(raw)
    message = str(caught.value)
    assert message.startswith(f"{TABLE_FILES[table]}: column {column!r}: 1 ") and says in message
    assert f"line 5: {value!r}" in message


def test_a_quoted_newline_does_not_shift_the_reported_line(tmp_path):
    raw = write_raw(tmp_path / "raw")
    corrupt(raw, "products", 0, "product_category_name", "two\nlines")  # row 0 spans lines 2 and 3
    corrupt(raw, "products", 5, "product_length_cm", "-1")
    with pytest.raises(RawTableError) as caught:
        read_raw(raw)
    assert "column 'product_length_cm': 1 negative value(s): line 8: '-1'" in str(caught.value)


def test_an_empty_best_known_csv_and_a_row_with_extra_fields_name_the_file(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(InputError, match=f"{empty}: empty best-known CSV"):
        read_best_known(empty)
    extra = tmp_path / "extra.csv"
    extra.write_text("name,cost\na,10\nb,20,30\n")
    with pytest.raises(InputError, match=f"{extra}: line 3: 3 fields where the header has 2"):
        read_best_known(extra)


def _file_size_limit() -> None:
    # A file-size limit makes write() fail with no file name, as a full disk (ENOSPC) does.
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (600, 600))


def test_a_write_that_the_disk_refuses_names_the_output(tmp_path, dataset):
    out = tmp_path / "out"
    code, err = _cli(
        "export", "--format", "native", "--dataset", str(dataset), "--out", str(out), preexec=_file_size_limit
    )
    line = _one_error_line(err, "export")
    assert code == 2 and f"{out / 'instances-test-n8.npz'}: File too large" in line
    assert not list(out.glob("*.npz")) and not list(out.glob(".*.tmp"))


def test_a_full_disk_names_the_output(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"a 64 KiB tmpfs cannot be mounted here (needs root): {mounted.stderr.decode().strip()}")
    try:
        write_native(tmp_path / "big", [make_random_instance(60, s) for s in range(20)])  # about 180 KB
        out = disk / "out"
        code, err = _cli("export", "--format", "native", "--dataset", str(tmp_path / "big"), "--out", str(out))
        line = _one_error_line(err, "export")
        assert code == 2 and f"{out / 'instances-test-n60.npz'}: No space left on device" in line
        assert not list(out.iterdir())
    finally:
        subprocess.run(["umount", str(disk)], check=True)


# -- containment ------------------------------------------------------------------------------------------------


def test_verify_refuses_entries_that_leave_the_dataset_folder(tmp_path, dataset):
    outside = tmp_path / "outside.txt"
    outside.write_text("not part of the dataset")
    entry = {"sha256": sha256_file(outside), "bytes": outside.stat().st_size}
    (dataset / "link.txt").symlink_to(outside)
    files = {
        **file_table(dataset, skip=(MANIFEST, "link.txt")),
        "../outside.txt": entry,
        str(outside): entry,
        "sub\\..\\..\\outside.txt": entry,
        "x\x01.txt": entry,
        "link.txt": entry,
    }
    _manifested(dataset, files=files)
    verdict = verify_dataset(dataset)
    assert not verdict.ok
    said = "\n".join(verdict.problems)
    for name, why in [
        ("../outside.txt", "leaves the dataset folder"),
        (str(outside), "an absolute path"),
        ("sub\\..\\..\\outside.txt", "a backslash"),
        ("x\x01.txt", "a control character"),
        ("link.txt", "a link to outside the dataset folder"),
    ]:
        assert f"{name!r}: " in said and why in said
    assert len(verdict.problems) == 5
    code, err = _cli("verify", "--dataset", str(dataset))
    assert code == 1 and "Traceback" not in err


def test_export_refuses_to_write_over_the_dataset_it_reads(tmp_path, dataset):
    before = {p.name: p.read_bytes() for p in dataset.iterdir()}
    code, err = _cli("export", "--format", "native", "--dataset", str(dataset), "--out", str(dataset))
    line = _one_error_line(err, "export")
    assert code == 2 and "is a file of the dataset being exported" in line
    assert {p.name: p.read_bytes() for p in dataset.iterdir()} == before
    pkl = write_pickle(tmp_path / "p.pkl", load_any(dataset))
    code, err = _cli("export", "--format", "pickle", "--dataset", str(pkl), "--out", str(pkl))
    assert code == 2 and "is a file of the dataset being exported" in _one_error_line(err, "export")


def test_evaluate_refuses_a_results_file_that_it_reads(tmp_path, dataset):
    index = next(dataset.glob("*.parquet"))
    before = index.read_bytes()
    code, err = _evaluate(dataset, "--results", str(index), "--no-progress")
    line = _one_error_line(err, "evaluate")
    assert code == 2 and "would be written over a file this grid reads" in line
    assert index.read_bytes() == before and not list(dataset.glob("*.parts"))


# -- grid and build options ---------------------------------------------------------------------------------------


def test_a_negative_n_init_is_refused_before_the_grid_starts(tmp_path, dataset):
    results = tmp_path / "r.parquet"
    code, err = _evaluate(dataset, "--n-init", "-5", "--results", str(results), "--no-progress")
    assert code == 2 and "argument --n-init: expected a whole number in [0, 10000], got '-5'" in err
    assert not list(tmp_path.glob("r.parquet*"))


def test_a_stray_unreadable_zip_does_not_stop_a_build_that_does_not_need_it(tmp_path):
    raw = write_raw(tmp_path / "raw")
    (raw / "notes.zip").write_bytes(b"this is no zip file")
    tables = read_raw(raw)
    assert len(tables.orders) > 0 and all(p.suffix == ".csv" for p in tables.input_files())
    (raw / TABLE_FILES["sellers"]).unlink()  # now the zip would be needed: it is named
    with pytest.raises(RawTableError, match=r"notes.zip: not a readable zip file .*needed for olist_sellers"):
        read_raw(raw)
