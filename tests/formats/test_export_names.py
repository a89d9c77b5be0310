"""Names read from a dataset never become paths outside the export folder."""

from __future__ import annotations

import dataclasses

import pytest

from olistvrp.cli import main
from olistvrp.formats.native import write_native
from tests.conftest import make_random_instance

CRAFTED = ["../evil", "/tmp/olistvrp-evil", "a/../../evil", ".hidden", "bad\x00name"]


def _crafted_dataset(tmp_path, name=None, split=None):
    inst = make_random_instance(8, 1)
    inst = dataclasses.replace(inst, name=name or inst.name, split=split or inst.split)
    folder = tmp_path / "data"
    write_native(folder, [inst], stem="instances-crafted-n8")
    return folder


@pytest.mark.parametrize("crafted", CRAFTED)
@pytest.mark.parametrize("fmt,field", [("vrplib", "name"), ("pickle", "split"), ("native", "split")])
def test_export_refuses_a_name_that_is_not_one_file_name(tmp_path, capsys, crafted, fmt, field):
    data = _crafted_dataset(tmp_path, **{field: crafted})
    out = tmp_path / "out" / "deep"
    assert main(["export", "--format", fmt, "--dataset", str(data), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "cannot be a file name" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "evil").exists() and not (tmp_path / "out" / "evil").exists()
    assert not list(tmp_path.glob("**/evil*")) and not list((tmp_path / "out").glob("**/*.*"))


def test_export_of_ordinary_names_still_works(tmp_path):
    data = _crafted_dataset(tmp_path)
    for fmt in ("vrplib", "pickle", "native"):
        assert main(["export", "--format", fmt, "--dataset", str(data), "--out", str(tmp_path / fmt)]) == 0
        assert any((tmp_path / fmt).iterdir())
