"""The dataset card and identity of a built dataset folder.

A built dataset is named `olist-<city>-<metric>-v<MAJOR>` and versioned by a
content hash: the sha256 of the instance stage's inputs (the nodes and cost
matrices, whose hashes cover every earlier stage) and of the parameters that
decide an instance's content (seed, capacity, fleet rule). The same inputs and
seed give the same identity on any machine; the identity does not depend on
how many instances were drawn, because instance k of a (split, size) is the
same whatever the counts (olistvrp.instances.sets draws per (seed, split, size)).

`write_card` runs at the end of `olistvrp build`: it writes `DATASET.md`
(licences, provenance, funnel, statistics, how to cite) and the manifest's
`dataset` section (identity and the sha256 of every file, for
`olistvrp verify`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from olistvrp.core.io import write_bytes_atomic
from olistvrp.core.version import __version__
from olistvrp.instances.manifest import MANIFEST, file_table, format_funnel, portable, read_manifest, update_manifest

CARD = "DATASET.md"
MAJOR = 1
# What decides an instance's content besides the input files (olistvrp.instances.sets).
IDENTITY_PARAMETERS = ("seed", "capacity", "fleet_search")

LICENCES = {
    "olist": (
        'Olist e-commerce orders: CC BY-NC-SA 4.0, Olist, Kaggle dataset "olistbr/brazilian-ecommerce" '
        "(https://www.kaggle.com/datasets/olistbr/brazilian-ecommerce, "
        "https://creativecommons.org/licenses/by-nc-sa/4.0/)"
    ),
    "osm": (
        "Road network: (c) OpenStreetMap contributors, ODbL 1.0 "
        "(https://www.openstreetmap.org/copyright, https://opendatacommons.org/licenses/odbl/1-0/)"
    ),
}


@dataclass(frozen=True)
class DatasetIdentity:
    id: str  # e.g. olist-sao-paulo-osrm-v1
    version: str  # 12 hex digits of the content hash

    @property
    def key(self) -> str:
        """How results name the dataset: `<id>@<version>`."""
        return f"{self.id}@{self.version}"


def dataset_identity(
    city: str, metric: str, inputs: Mapping[str, str], parameters: Mapping[str, Any], locations: str = "orders"
) -> DatasetIdentity:
    """The identity of instances built from `inputs` (file name -> sha256) with `parameters`;
    `locations` (orders, geolocation, user) is part of the id, so that an order benchmark and a
    geolocation-point benchmark of one city are never confused."""
    payload = {
        "inputs": dict(sorted(inputs.items())),
        "parameters": {k: parameters.get(k) for k in IDENTITY_PARAMETERS},
        "major": MAJOR,
    }
    digest = hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()
    source = {"orders": "olist", "geolocation": "olist-geo", "user": "user"}.get(locations, locations)
    return DatasetIdentity(f"{source}-{city}-{metric}-v{MAJOR}", digest[:12])


def identity_of_manifest(manifest: Mapping[str, Any]) -> DatasetIdentity:
    """The identity of a dataset folder's manifest (after its instances stage)."""
    instances = manifest.get("instances")
    if not instances:
        raise ValueError("the manifest has no instances section: run `olistvrp build` to the end first")
    return dataset_identity(
        _city(manifest),
        _metric(manifest),
        instances.get("inputs", {}),
        instances.get("parameters", {}),
        _locations(manifest),
    )


def dataset_key(typed: str, instances: Sequence[Any]) -> str:
    """What result rows call a dataset: `<id>@<version>` when every instance carries the same
    identity in its provenance, else the name as typed (synthetic sets, external files)."""
    keys = {(i.provenance.get("dataset_id"), i.provenance.get("dataset_version")) for i in instances}
    if len(keys) == 1:
        ident, version = keys.pop()
        if ident and version:
            return f"{ident}@{version}"
    return typed


def _city(manifest: Mapping[str, Any]) -> str:
    return str(((manifest.get("pools", {}).get("parameters", {}) or {}).get("city") or {}).get("name", "unknown"))


def _locations(manifest: Mapping[str, Any]) -> str:
    return str(manifest.get("pools", {}).get("locations") or "orders")


def _metric(manifest: Mapping[str, Any]) -> str:
    return str(manifest.get("matrices", {}).get("metric", "unknown"))


# -- the card ------------------------------------------------------------------------


def write_card(folder: str | Path) -> DatasetIdentity:
    """Write DATASET.md and the manifest's `dataset` section (identity, every file's sha256)."""
    folder = Path(folder)
    manifest = portable(read_manifest(folder), folder)
    identity = identity_of_manifest(manifest)
    write_bytes_atomic(folder / CARD, card_text(manifest, identity, folder).encode())
    files = file_table(folder, skip=(MANIFEST,))
    update_manifest(
        folder,
        "dataset",
        {"id": identity.id, "version": identity.version, "key": identity.key, "card": CARD, "files": files},
    )
    return identity


def card_text(manifest: Mapping[str, Any], identity: DatasetIdentity, folder: Path) -> str:
    pools = manifest.get("pools", {})
    matrices = manifest.get("matrices", {})
    instances = manifest.get("instances", {})
    params = pools.get("parameters", {})
    city = params.get("city") or {}
    server = matrices.get("server") or {}
    lines = [
        f"# Dataset {identity.id} (version {identity.version})",
        "",
        f"Capacitated vehicle routing instances on real delivery data: Olist orders of {city.get('name', '?')} "
        f"located on the map, sellers as depots, {matrices.get('metric', '?')} costs in "
        f"{matrices.get('cost_unit', '?')}. Built by olistvrp {manifest.get('package_version', __version__)}; "
        f"results name it `{identity.key}`. `olistvrp verify --dataset <this folder>` checks every file against "
        "the manifest.",
        *(
            [
                "",
                f"**Locations: {pools['locations']}.** {pools['locations_note']}; demand draw: "
                f"{params.get('demand_draw', 'as given')}.",
            ]
            if pools.get("locations_note")
            else []
        ),
        "",
        "## Licences",
        "",
        f"- {LICENCES['olist']}. Derived data (these instances) are shared under the same licence, "
        "non-commercial use only.",
    ]
    if matrices.get("metric") == "osrm":
        lines.append(f"- {LICENCES['osm']}. The driving times are derived from it (ODbL produced work).")
    lines += ["- Code that built it: MIT (see the olistvrp repository's LICENSE).", "", "## Provenance", ""]
    lines.append(f"- raw tables: `{params.get('raw_dir', '?')}`")
    for name, digest in sorted(pools.get("inputs", {}).items()):
        lines.append(f"  - `{name}` sha256 `{digest}`")
    lines.append(
        f"- area: {city.get('name', '?')} centre ({city.get('lat', '?')}, {city.get('lng', '?')}), "
        f"box {city.get('box_km', '?')} km; window {params.get('start', '?')} + {params.get('days', '?')} "
        f"days; seed {params.get('seed', '?')}"
    )
    if server:
        lines.append(
            f"- roads: OSRM {server.get('osrm_version', '?')} ({server.get('algorithm', '?')}, profile "
            f"{server.get('profile', '?')}) on `{server.get('pbf', '?')}` sha256 `{server.get('pbf_sha256', '?')}`; "
            f"points farther than {matrices.get('max_snap_m', '?')} m from a road dropped"
        )
    elif matrices:
        lines.append(f"- costs: {matrices.get('metric')} ({matrices.get('rounding', '')})")
    lines.append(f"- instances: {instances.get('fleet_rule', '?')}")
    lines += ["", "## Funnel", "", "```", format_funnel([tuple(r) for r in pools.get("funnel", [])], title="orders")]
    for split, info in sorted((matrices.get("splits") or {}).items()):
        lines += ["", format_funnel([tuple(r) for r in info.get("funnel", [])], title=f"nodes ({split})")]
    lines += [
        "```",
        "",
        "## Statistics",
        "",
        "| file | split | nodes N | instances | fleet = lower bound |",
        "|---|---|---|---|---|",
    ]
    for name, info in sorted(instances.get("files", {}).items()):
        lines.append(
            f"| `{name}` | {info.get('split')} | {info.get('size')} | {info.get('n')} | "
            f"{info.get('fleet_at_lower_bound')}/{info.get('n')} |"
        )
    demand = pools.get("demand") or {}
    if demand:
        lines += [
            "",
            f"Order volume median {demand.get('order_median_ml', 0):,.0f} mL; "
            f"{demand.get('orders_without_items', 0):,} orders without items given the median; "
            f"{demand.get('clipped_high', 0):,} clipped to 100 L; vehicle capacity "
            f"{(instances.get('parameters') or {}).get('capacity', 0):,} mL.",
        ]
    lines += [
        "",
        "## How to cite",
        "",
        "Cite the toolkit (CITATION.cff in the olistvrp repository), the data and the method:",
        "",
        "- Olist, *Brazilian E-Commerce Public Dataset by Olist*, Kaggle, olistbr/brazilian-ecommerce, "
        "CC BY-NC-SA 4.0.",
        "- OpenStreetMap contributors, OpenStreetMap, https://www.openstreetmap.org, ODbL.",
        "- *Accelerating Vehicle Routing via AI-Initialized Genetic Algorithms* (EARLI), arXiv:2504.06126.",
        "",
        f"State the dataset as `{identity.key}`.",
        "",
    ]
    return "\n".join(lines)


def identity_for_build(
    folder: str | Path, inputs: Mapping[str, str], seed: int, capacity: int, fleet_search: str
) -> DatasetIdentity:
    """The identity the instances stage gives its instances, before its manifest section exists
    (the same as `identity_of_manifest` reads back afterwards)."""
    manifest = read_manifest(folder)
    return dataset_identity(
        _city(manifest),
        _metric(manifest),
        inputs,
        {"seed": int(seed), "capacity": int(capacity), "fleet_search": fleet_search},
        _locations(manifest),
    )
