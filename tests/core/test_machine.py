"""Machine facts: read from the real /proc and os, and a given cpuinfo file."""

from __future__ import annotations

import json
import os

from olistvrp.core import machine


def test_machine_facts_are_real_and_json_ready():
    facts = machine.machine_facts()
    assert json.loads(json.dumps(facts)) == facts
    assert facts["logical_cores"] == os.cpu_count() and 1 <= facts["usable_cores"] <= facts["logical_cores"]
    assert len(facts["load_average_1_5_15"]) == 3 and all(x >= 0 for x in facts["load_average_1_5_15"])
    assert facts["cpu_model"] and facts["cpu_model"] != "unknown"
    import torch

    assert facts["torch_threads"] == torch.get_num_threads()
    line = machine.describe(facts)
    assert facts["cpu_model"] in line and f"{facts['usable_cores']} of {facts['logical_cores']} cores" in line


def test_cpu_model_from_cpuinfo(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nvendor_id\t: GenuineIntel\nmodel name\t: Test CPU @ 2.00GHz\n")
    assert machine.cpu_model(info) == "Test CPU @ 2.00GHz"
    assert machine.cpu_model(tmp_path / "missing")  # falls back to the platform's answer, never empty


def test_describe_without_load_or_torch():
    line = machine.describe(
        {"cpu_model": "X", "usable_cores": 1, "logical_cores": 4, "load_average_1_5_15": None, "torch_threads": None}
    )
    assert line == "X, 1 of 4 cores, load unknown, torch threads: no torch"
