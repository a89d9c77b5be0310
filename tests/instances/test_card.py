"""Dataset identity and card: written by the build, carried by every instance."""

from __future__ import annotations

import json
from pathlib import Path

import olistvrp
from olistvrp.instances import card
from olistvrp.instances.manifest import read_manifest


def test_identity_follows_content_not_counts() -> None:
    inputs = {"nodes-test.parquet": "a" * 64, "cost-test.npy": "b" * 64}
    params = {"seed": 0, "capacity": 160000, "fleet_search": "bnb", "counts": {"test": 4}}
    first = card.dataset_identity("sao-paulo", "osrm", inputs, params)
    assert first.id == "olist-sao-paulo-osrm-v1" and len(first.version) == 12
    assert first == card.dataset_identity(
        "sao-paulo", "osrm", dict(reversed(inputs.items())), {**params, "counts": {"test": 256}}
    )
    assert first != card.dataset_identity("sao-paulo", "osrm", inputs, {**params, "seed": 1})
    assert first != card.dataset_identity("sao-paulo", "osrm", {**inputs, "cost-test.npy": "c" * 64}, params)
    assert first.key == f"olist-sao-paulo-osrm-v1@{first.version}"
    geo = card.dataset_identity("sao-paulo", "osrm", inputs, params, locations="geolocation")
    assert geo.id == "olist-geo-sao-paulo-osrm-v1"  # never confused with the order benchmark
    assert card.dataset_identity("x", "haversine", inputs, params, locations="user").id == "user-x-haversine-v1"


def test_build_writes_the_card_and_every_instance_carries_the_identity(sample_dataset: Path) -> None:
    manifest = read_manifest(sample_dataset)
    section = manifest["dataset"]
    identity = card.identity_of_manifest(manifest)
    assert (section["id"], section["version"]) == (identity.id, identity.version)
    assert section["id"] == "olist-sao-paulo-haversine-v1"
    text = (sample_dataset / card.CARD).read_text()
    for needed in (
        "CC BY-NC-SA 4.0",
        "How to cite",
        "sha256",
        "olist_orders_dataset.csv.gz",
        identity.key,
        "deduplicated",
    ):
        assert needed in text
    assert card.CARD in section["files"] and "instances-test-n12.npz" in section["files"]
    # Portable: the sample's folder is named, no absolute path is stored.
    assert manifest["pools"]["parameters"]["raw_dir"] == "<sample>/olist"
    assert '"/' not in json.dumps(manifest)
    instances = olistvrp.load(sample_dataset / "instances-test-n12.npz")
    assert {(i.provenance["dataset_id"], i.provenance["dataset_version"]) for i in instances} == {
        (identity.id, identity.version)
    }
    assert card.dataset_key("typed/path", instances) == identity.key


def test_dataset_key_falls_back_to_the_typed_name(small_instance) -> None:
    assert card.dataset_key("datasets/synthetic", [small_instance]) == "datasets/synthetic"
