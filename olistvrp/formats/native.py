"""The native dataset files: one `instances-<split>-n<size>.npz` per (dataset,
split, size) with stacked arrays, plus a parquet index beside it.

The npz is self-contained (it is what `load_native` reads); the parquet index
(one row per instance: name, split, size, capacity, fleet, seed, provenance
JSON, file, row) is for browsing with pandas and for `olistvrp info`.

Entries of the npz (all plain .npy, no pickles):
  cost (B,N,N) int32 (int64 when a value needs it), demand (B,N) int32/int64,
  capacity (B,), fleet (B,), x (B,N), y (B,N), [lat (B,N), lng (B,N)],
  name, city, split, cost_unit (B,) str, seed (B,) int64, has_seed (B,) bool,
  provenance (B,) str (JSON, sorted keys), meta () str (JSON: format version,
  parameters of the writer).

Byte-identical for identical inputs: entries are written in a fixed order with
a fixed zip timestamp (1980-01-01) and fixed permissions; the parquet index is
written without pandas' index metadata.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from olistvrp.instance import Instance
from olistvrp.io import atomic_path

FORMAT = "olistvrp-native"
VERSION = 1
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def native_stem(split: str, size: int) -> str:
    return f"instances-{split}-n{size}"


def _compact_int(array: np.ndarray) -> np.ndarray:
    """int32 when every value fits (road seconds do), else int64: halves the files."""
    info = np.iinfo(np.int32)
    if array.size == 0 or (array.min() >= info.min and array.max() <= info.max):
        return array.astype(np.int32)
    return array.astype(np.int64)


def _arrays(instances: Sequence[Instance], meta: dict[str, Any]) -> dict[str, np.ndarray]:
    sizes = {inst.size for inst in instances}
    if len(sizes) != 1:
        raise ValueError(f"one native file holds one instance size; got sizes {sorted(sizes)}")
    has_coords = {inst.lat is not None and inst.lng is not None for inst in instances}
    if len(has_coords) != 1:
        raise ValueError("instances of one native file must all have lat/lng or all lack them")
    arrays: dict[str, np.ndarray] = {
        "cost": _compact_int(np.stack([inst.cost for inst in instances])),
        "demand": _compact_int(np.stack([inst.demand for inst in instances])),
        "capacity": np.array([inst.capacity for inst in instances], dtype=np.int64),
        "fleet": np.array([inst.fleet for inst in instances], dtype=np.int64),
        "x": np.stack([inst.x for inst in instances]),
        "y": np.stack([inst.y for inst in instances]),
        "name": np.array([inst.name for inst in instances], dtype=str),
        "city": np.array([inst.city for inst in instances], dtype=str),
        "split": np.array([inst.split for inst in instances], dtype=str),
        "cost_unit": np.array([inst.cost_unit for inst in instances], dtype=str),
        "seed": np.array([inst.seed if inst.seed is not None else 0 for inst in instances], dtype=np.int64),
        "has_seed": np.array([inst.seed is not None for inst in instances], dtype=bool),
        "provenance": np.array([json.dumps(dict(inst.provenance), sort_keys=True) for inst in instances], dtype=str),
        "meta": np.array(json.dumps({"format": FORMAT, "version": VERSION, **meta}, sort_keys=True, default=str)),
    }
    if has_coords == {True}:
        arrays["lat"] = np.stack([inst.lat for inst in instances])
        arrays["lng"] = np.stack([inst.lng for inst in instances])
    return arrays


def _write_npz(path: Path, arrays: dict[str, np.ndarray], compresslevel: int) -> None:
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=compresslevel) as zf:
            for key in sorted(arrays):
                info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                array = arrays[key] if arrays[key].flags.c_contiguous else arrays[key].copy()  # keeps 0-d
                with zf.open(info, "w", force_zip64=True) as handle:
                    np.lib.format.write_array(handle, array, allow_pickle=False)
        _chmod_readable(tmp)


def _chmod_readable(path: Path) -> None:
    # mkstemp creates 0600 files; datasets are meant to be shared, so use the umask's default.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def _index_table(instances: Sequence[Instance], file_name: str):
    import pandas as pd

    return pd.DataFrame({
        "name": [inst.name for inst in instances],
        "split": [inst.split for inst in instances],
        "size": np.array([inst.size for inst in instances], dtype=np.int64),
        "capacity": np.array([inst.capacity for inst in instances], dtype=np.int64),
        "fleet": np.array([inst.fleet for inst in instances], dtype=np.int64),
        "fleet_lower_bound": np.array([inst.fleet_lower_bound for inst in instances], dtype=np.int64),
        "seed": pd.array([inst.seed for inst in instances], dtype="Int64"),
        "provenance": [json.dumps(dict(inst.provenance), sort_keys=True) for inst in instances],
        "file": file_name,
        "row": np.arange(len(instances), dtype=np.int64),
    })


def write_native(
    folder: str | Path,
    instances: Sequence[Instance],
    *,
    stem: str | None = None,
    meta: dict[str, Any] | None = None,
    compresslevel: int = 1,
) -> Path:
    """Write one (split, size) group as `<stem>.npz` + `<stem>.parquet`; return the npz path."""
    instances = list(instances)
    if not instances:
        raise ValueError("no instances to write")
    if stem is None:
        splits = {inst.split for inst in instances}
        if len(splits) != 1:
            raise ValueError(f"one native file holds one split; got {sorted(splits)}")
        stem = native_stem(splits.pop(), instances[0].size)
    names = [inst.name for inst in instances]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ValueError(f"instance names must be unique within a file; {dup!r} repeats")
    folder = Path(folder)
    npz_path = folder / f"{stem}.npz"
    _write_npz(npz_path, _arrays(instances, dict(meta or {})), compresslevel)
    with atomic_path(folder / f"{stem}.parquet") as tmp:
        _index_table(instances, npz_path.name).to_parquet(tmp, index=False)
        _chmod_readable(tmp)
    return npz_path


def read_native_meta(path: str | Path) -> dict[str, Any]:
    """The `meta` entry of a native file (cheap: does not read the matrices)."""
    with np.load(path, allow_pickle=False) as data:
        return json.loads(str(data["meta"][()]))


def _read_npz(path: Path) -> list[Instance]:
    try:
        data = np.load(path, allow_pickle=False)
    except (zipfile.BadZipFile, OSError, ValueError) as error:
        raise ValueError(f"{path}: not a readable native instance file ({error})") from None
    with data:
        required = {"cost", "demand", "capacity", "fleet", "x", "y", "name", "city", "split",
                    "cost_unit", "seed", "has_seed", "provenance", "meta"}
        missing = required - set(data.files)
        if missing:
            raise ValueError(f"{path}: missing entries {sorted(e + '.npy' for e in missing)}")
        meta = json.loads(str(data["meta"][()]))
        if meta.get("format") != FORMAT:
            raise ValueError(f"{path}: not an olistvrp native file (format {meta.get('format')!r})")
        if int(meta.get("version", 0)) > VERSION:
            raise ValueError(f"{path}: written by a newer olistvrp (format version {meta['version']} > {VERSION})")
        arrays = {key: data[key] for key in data.files}
    lat, lng = arrays.get("lat"), arrays.get("lng")
    out = []
    for i in range(len(arrays["name"])):
        try:
            out.append(Instance(
                name=str(arrays["name"][i]), cost=arrays["cost"][i], demand=arrays["demand"][i],
                capacity=int(arrays["capacity"][i]), fleet=int(arrays["fleet"][i]),
                x=arrays["x"][i], y=arrays["y"][i],
                lat=None if lat is None else lat[i], lng=None if lng is None else lng[i],
                city=str(arrays["city"][i]), split=str(arrays["split"][i]),
                cost_unit=str(arrays["cost_unit"][i]),
                seed=int(arrays["seed"][i]) if bool(arrays["has_seed"][i]) else None,
                provenance=json.loads(str(arrays["provenance"][i])),
            ))
        except ValueError as error:
            raise ValueError(f"{path}: instance row {i} ({arrays['name'][i]}): {error}") from None
    return out


def native_files(folder: str | Path) -> list[Path]:
    return sorted(Path(folder).glob("instances-*.npz"))


def load_native(path: str | Path) -> list[Instance]:
    """Instances of a native `.npz` file, of its `.parquet` index, or of every such file in a folder (sorted)."""
    path = Path(path)
    if path.is_dir():
        files = native_files(path)
        if not files:
            raise FileNotFoundError(f"{path}: no instances-*.npz files (nor .vrp files) in this folder")
        return [inst for f in files for inst in _read_npz(f)]
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such native instance file")
    if path.suffix == ".parquet":
        npz = path.with_suffix(".npz")
        if not npz.exists():
            raise FileNotFoundError(f"{path}: index without its data file {npz.name}")
        return _read_npz(npz)
    if path.suffix != ".npz":
        raise ValueError(f"{path}: unknown dataset file type (expected .npz, .parquet, .vrp, .pkl or a folder)")
    return _read_npz(path)


def group_by_split_size(instances: Iterable[Instance]) -> dict[tuple[str, int], list[Instance]]:
    groups: dict[tuple[str, int], list[Instance]] = {}
    for inst in instances:
        groups.setdefault((inst.split, inst.size), []).append(inst)
    return groups
