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

import contextlib
import json
import os
import sys
import zipfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from olistvrp.core.errors import InputError, reading
from olistvrp.core.instance import Instance
from olistvrp.core.io import atomic_path, safe_file_name
from olistvrp.core.numbers import QUANTITY_MAX, integer, integers, numbers

FORMAT = "olistvrp-native"
VERSION = 1
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def native_stem(split: str, size: int) -> str:
    return f"instances-{safe_file_name(split, 'split')}-n{int(size)}"


def _cost_dtype(instances: Sequence[Instance]) -> np.dtype:
    """int32 when every cost fits (road seconds do), else int64: halves the files."""
    top = max(int(inst.cost.max()) for inst in instances)
    return np.dtype(np.int32) if top <= np.iinfo(np.int32).max else np.dtype(np.int64)


def _chmod_readable(path: Path) -> None:
    # mkstemp creates 0600 files; datasets are meant to be shared, so use the umask's default.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def _zip_info(name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    return info


class NativeWriter:
    """Streams one native file: the (B, N, N) cost entry is written instance by
    instance, so a large train set never needs a stacked copy in memory; the
    small per-instance fields are kept and written on close.

        with NativeWriter(folder, stem, n=B, size=N) as writer:
            for chunk in chunks:
                writer.add(chunk)
    """

    def __init__(
        self,
        folder: str | Path,
        stem: str,
        *,
        n: int,
        size: int,
        cost_dtype: Any = np.int32,
        meta: dict[str, Any] | None = None,
        compresslevel: int = 1,
    ) -> None:
        if n < 1:
            raise ValueError("no instances to write")
        self.folder, self.stem, self.n, self.size = Path(folder), stem, int(n), int(size)
        self.cost_dtype = np.dtype(cost_dtype)
        self.meta = dict(meta or {})
        self.compresslevel = compresslevel
        self.path = self.folder / f"{stem}.npz"
        self.records: list[dict[str, Any]] = []
        self._names: set[str] = set()

    def __enter__(self) -> NativeWriter:
        self._stack = contextlib.ExitStack()
        self._tmp = self._stack.enter_context(atomic_path(self.path))
        self._zip = self._stack.enter_context(
            zipfile.ZipFile(self._tmp, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=self.compresslevel)
        )
        self._cost = self._zip.open(_zip_info("cost.npy"), "w", force_zip64=True)
        header = {
            "descr": np.lib.format.dtype_to_descr(self.cost_dtype),
            "fortran_order": False,
            "shape": (self.n, self.size, self.size),
        }
        np.lib.format.write_array_header_2_0(self._cost, header)
        return self

    def add(self, instances: Iterable[Instance]) -> None:
        limit = np.iinfo(self.cost_dtype).max
        for inst in instances:
            if inst.size != self.size:
                raise ValueError(f"one native file holds one instance size; got {inst.size} in a file of {self.size}")
            if inst.name in self._names:
                raise ValueError(f"instance names must be unique within a file; {inst.name!r} repeats")
            if len(self.records) >= self.n:
                raise ValueError(f"more than the announced {self.n} instances")
            if int(inst.cost.max()) > limit:
                raise ValueError(f"{inst.name}: a cost of {int(inst.cost.max())} does not fit {self.cost_dtype}")
            self._names.add(inst.name)
            self._cost.write(np.ascontiguousarray(inst.cost, dtype=self.cost_dtype).tobytes())
            self.records.append(
                {
                    "name": inst.name,
                    "demand": inst.demand,
                    "capacity": inst.capacity,
                    "fleet": inst.fleet,
                    "fleet_lower_bound": inst.fleet_lower_bound,
                    "x": inst.x,
                    "y": inst.y,
                    "lat": inst.lat,
                    "lng": inst.lng,
                    "city": inst.city,
                    "split": inst.split,
                    "cost_unit": inst.cost_unit,
                    "seed": inst.seed,
                    "provenance": json.dumps(dict(inst.provenance), sort_keys=True),
                }
            )

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            self._cost.close()
            if exc_type is None:
                if len(self.records) != self.n:
                    raise ValueError(f"{self.path}: {len(self.records)} instances written, {self.n} announced")
                for key, array in sorted(self._small_arrays().items()):
                    with self._zip.open(_zip_info(f"{key}.npy"), "w", force_zip64=True) as handle:
                        np.lib.format.write_array(handle, array, allow_pickle=False)
                self._zip.close()
                _chmod_readable(self._tmp)
        except BaseException:
            self._stack.__exit__(*sys.exc_info())  # the temporary file is removed
            raise
        # On an exception in the block the stack discards the temporary file too.
        self._stack.__exit__(exc_type, exc, tb)
        if exc_type is None:
            with atomic_path(self.folder / f"{self.stem}.parquet") as tmp:
                self._index_table().to_parquet(tmp, index=False)
                _chmod_readable(tmp)

    def _small_arrays(self) -> dict[str, np.ndarray]:
        r = self.records
        has_coords = {rec["lat"] is not None and rec["lng"] is not None for rec in r}
        if len(has_coords) != 1:
            raise ValueError("instances of one native file must all have lat/lng or all lack them")
        demand = np.stack([rec["demand"] for rec in r])
        arrays: dict[str, np.ndarray] = {
            "demand": demand.astype(np.int32) if demand.max() <= np.iinfo(np.int32).max else demand,
            "capacity": np.array([rec["capacity"] for rec in r], dtype=np.int64),
            "fleet": np.array([rec["fleet"] for rec in r], dtype=np.int64),
            "x": np.stack([rec["x"] for rec in r]),
            "y": np.stack([rec["y"] for rec in r]),
            "name": np.array([rec["name"] for rec in r], dtype=str),
            "city": np.array([rec["city"] for rec in r], dtype=str),
            "split": np.array([rec["split"] for rec in r], dtype=str),
            "cost_unit": np.array([rec["cost_unit"] for rec in r], dtype=str),
            "seed": np.array([rec["seed"] if rec["seed"] is not None else 0 for rec in r], dtype=np.int64),
            "has_seed": np.array([rec["seed"] is not None for rec in r], dtype=bool),
            "provenance": np.array([rec["provenance"] for rec in r], dtype=str),
            "meta": np.array(
                json.dumps({"format": FORMAT, "version": VERSION, **self.meta}, sort_keys=True, default=str)
            ),
        }
        if has_coords == {True}:
            arrays["lat"] = np.stack([rec["lat"] for rec in r])
            arrays["lng"] = np.stack([rec["lng"] for rec in r])
        return arrays

    def _index_table(self):
        import pandas as pd

        r = self.records
        return pd.DataFrame(
            {
                "name": [rec["name"] for rec in r],
                "split": [rec["split"] for rec in r],
                "size": np.full(len(r), self.size, dtype=np.int64),
                "capacity": np.array([rec["capacity"] for rec in r], dtype=np.int64),
                "fleet": np.array([rec["fleet"] for rec in r], dtype=np.int64),
                "fleet_lower_bound": np.array([rec["fleet_lower_bound"] for rec in r], dtype=np.int64),
                "seed": pd.array([rec["seed"] for rec in r], dtype="Int64"),
                "provenance": [rec["provenance"] for rec in r],
                "file": self.path.name,
                "row": np.arange(len(r), dtype=np.int64),
            }
        )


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
    sizes = {inst.size for inst in instances}
    if len(sizes) != 1:
        raise ValueError(f"one native file holds one instance size; got sizes {sorted(sizes)}")
    if stem is None:
        splits = {inst.split for inst in instances}
        if len(splits) != 1:
            raise ValueError(f"one native file holds one split; got {sorted(splits)}")
        stem = native_stem(splits.pop(), instances[0].size)
    with NativeWriter(
        folder,
        stem,
        n=len(instances),
        size=instances[0].size,
        cost_dtype=_cost_dtype(instances),
        meta=meta,
        compresslevel=compresslevel,
    ) as writer:
        writer.add(instances)
    return writer.path


def read_native_meta(path: str | Path) -> dict[str, Any]:
    """The `meta` entry of a native file (cheap: does not read the matrices)."""
    with reading(path, "native instance file"), np.load(path, allow_pickle=False) as data:
        return _meta(_entry(data, "meta", Path(path)), Path(path))


def _meta(entry: np.ndarray, path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(str(entry[()]))
    except (json.JSONDecodeError, ValueError, TypeError, IndexError) as error:
        raise InputError(f"{path}: damaged meta.npy ({error})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        meta = meta if isinstance(meta, dict) else {}
        raise InputError(f"{path}: not an olistvrp native file (format {meta.get('format')!r})")
    version = integer(meta.get("version", 0), f"{path}: meta.npy version", low=0)
    if version > VERSION:
        raise InputError(f"{path}: written by a newer olistvrp (format version {version} > {VERSION})")
    return meta


_REQUIRED = (
    "cost",
    "demand",
    "capacity",
    "fleet",
    "x",
    "y",
    "name",
    "city",
    "split",
    "cost_unit",
    "seed",
    "has_seed",
    "provenance",
    "meta",
)


def _read_npz(path: Path) -> list[Instance]:
    with reading(path, "native instance file"):
        try:
            data = np.load(path, allow_pickle=False)
        except (zipfile.BadZipFile, OSError, ValueError, EOFError) as error:
            raise InputError(f"{path}: not a readable native instance file ({error})") from None
        with data:
            missing = set(_REQUIRED) - set(data.files)
            if missing:
                raise InputError(f"{path}: missing entries {sorted(e + '.npy' for e in missing)}")
            arrays = {key: _entry(data, key, path) for key in data.files}
            _meta(arrays["meta"], path)
        _check_shapes(arrays, path)
        return _instances(arrays, path)


def _instances(arrays: dict[str, np.ndarray], path: Path) -> list[Instance]:
    def row(index: tuple[int, ...]) -> str:
        return f"instance row {index[0]}"

    # Checked as whole entries first, so that a refusal names the entry and the row (never truncated by int()).
    capacity = integers(arrays["capacity"], f"{path}: capacity.npy", low=1, high=QUANTITY_MAX, label=row)
    fleet = integers(arrays["fleet"], f"{path}: fleet.npy", low=1, high=QUANTITY_MAX, label=row)
    seed = integers(arrays["seed"], f"{path}: seed.npy", label=row)
    if arrays["has_seed"].dtype != np.bool_:
        raise InputError(f"{path}: entry has_seed.npy holds {arrays['has_seed'].dtype}, expected true/false values")
    coords = {
        key: numbers(arrays[key], f"{path}: {key}.npy", label=lambda i: f"instance row {i[0]}, node {i[1]}")
        for key in ("x", "y", "lat", "lng")
        if key in arrays
    }
    out = []
    for i in range(len(arrays["name"])):
        try:
            out.append(
                Instance(
                    name=str(arrays["name"][i]),
                    cost=arrays["cost"][i],
                    demand=arrays["demand"][i],
                    capacity=int(capacity[i]),
                    fleet=int(fleet[i]),
                    x=coords["x"][i],
                    y=coords["y"][i],
                    lat=coords["lat"][i] if "lat" in coords else None,
                    lng=coords["lng"][i] if "lng" in coords else None,
                    city=str(arrays["city"][i]),
                    split=str(arrays["split"][i]),
                    cost_unit=str(arrays["cost_unit"][i]),
                    seed=int(seed[i]) if bool(arrays["has_seed"][i]) else None,
                    provenance=_provenance(arrays["provenance"][i]),
                ).check_fleet()
            )
        except (ValueError, TypeError) as error:  # json.JSONDecodeError is a ValueError
            raise InputError(f"{path}: instance row {i} ({arrays['name'][i]}): {error}") from None
    return out


def _provenance(text: Any) -> dict[str, Any]:
    value = json.loads(str(text))
    if not isinstance(value, dict):
        raise ValueError(f"provenance is a JSON {type(value).__name__}, expected an object")
    return value


def _entry(data: Any, key: str, path: Path) -> np.ndarray:
    """One entry of the npz; a damaged one (bad CRC, truncated deflate stream) names the file and entry."""
    try:
        return data[key]
    except Exception as error:  # zlib.error, BadZipFile, EOFError, ValueError: all mean damage here
        raise ValueError(
            f"{path}: damaged entry {key}.npy ({type(error).__name__}: {error}); rebuild or re-download this file"
        ) from None


# The leading dimensions every entry must have, in units of (B instances, N nodes).
_SHAPES = {
    "cost": ("B", "N", "N"),
    "demand": ("B", "N"),
    "x": ("B", "N"),
    "y": ("B", "N"),
    "lat": ("B", "N"),
    "lng": ("B", "N"),
    "capacity": ("B",),
    "fleet": ("B",),
    "name": ("B",),
    "city": ("B",),
    "split": ("B",),
    "cost_unit": ("B",),
    "seed": ("B",),
    "has_seed": ("B",),
    "provenance": ("B",),
}


def _check_shapes(arrays: dict[str, np.ndarray], path: Path) -> None:
    """Entries of different lengths would load silently truncated by the row loop: refuse them."""
    if arrays["name"].ndim != 1:
        raise InputError(f"{path}: entry name.npy has shape {arrays['name'].shape}, expected one name per instance")
    dims = {"B": len(arrays["name"]), "N": arrays["demand"].shape[1] if arrays["demand"].ndim == 2 else -1}
    for key, expected in _SHAPES.items():
        if key in arrays:
            want = tuple(dims[d] for d in expected)
            if arrays[key].shape != want:
                raise ValueError(
                    f"{path}: entry {key}.npy has shape {arrays[key].shape}, expected {want} "
                    f"({dims['B']} instances of {dims['N']} nodes)"
                )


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
