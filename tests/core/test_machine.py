"""Machine facts: read from the real /proc and os, and a given cpuinfo file."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from olistvrp.core import machine


def test_machine_facts_are_real_and_json_ready():
    facts = machine.machine_facts()
    assert json.loads(json.dumps(facts)) == facts
    assert facts["logical_cores"] == os.cpu_count() and 1 <= facts["usable_cores"] <= facts["logical_cores"]
    assert len(facts["load_average_1_5_15"]) == 3 and all(x >= 0 for x in facts["load_average_1_5_15"])
    assert facts["cpu_model"] and facts["cpu_model"] != "unknown"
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


def test_machine_facts_import_no_torch():
    code = "import sys; from olistvrp.core import machine; machine.machine_facts(); print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr


@pytest.mark.parametrize(
    "env",
    [
        {},
        {"OMP_NUM_THREADS": "1"},
        {"OMP_NUM_THREADS": "64"},
        {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "2"},
        machine.WORKER_THREAD_ENV,
    ],
    ids=["default", "omp", "omp-above-the-cpus", "mkl-first", "worker"],
)
def test_torch_threads_without_torch_match_a_real_torch(env):
    pytest.importorskip("torch")
    clean = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    clean.update(env)
    code = "import torch; print(torch.get_num_threads())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=clean, check=True)
    assert machine.torch_threads(clean) == int(out.stdout.strip())


def test_physical_cores_count_hyperthreads_once(tmp_path):
    for cpu, core in enumerate([0, 0, 1, 1]):  # two cores with two hyper-threads each
        topology = tmp_path / f"cpu{cpu}" / "topology"
        topology.mkdir(parents=True)
        (topology / "physical_package_id").write_text("0\n")
        (topology / "core_id").write_text(f"{core}\n")
    assert machine.physical_cores([0, 1, 2, 3], sysfs=tmp_path) == 2
    assert machine.physical_cores([0, 1], sysfs=tmp_path) == 1
    assert machine.physical_cores([0, 7], sysfs=tmp_path) == 2  # cpu7 unreadable: counted as its own core
