import pytest

import olistvrp


def test_empty_folder_and_missing_path_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no dataset files here"):
        olistvrp.load(tmp_path)
    with pytest.raises(FileNotFoundError, match="no such dataset"):
        olistvrp.load(tmp_path / "missing.npz")
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(ValueError, match="unknown dataset file type"):
        olistvrp.load(tmp_path / "x.txt")
