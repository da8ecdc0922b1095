"""The shared checks of `unsnap.errors`: ranges and output destinations."""

from __future__ import annotations

import pytest

from unsnap.errors import ConfigError, check_output_dir, check_output_file


def test_an_output_file_in_a_folder_yet_to_be_made_passes_and_makes_nothing(tmp_path):
    p = tmp_path / "a" / "b" / "out.json"
    assert check_output_file(p, field="--out") == p
    assert list(tmp_path.iterdir()) == []


def test_an_output_file_under_a_file_names_the_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(
        ConfigError, match=r"--out: cannot write '.*out.json': '.*f' is a file, not a folder"
    ):
        check_output_file(tmp_path / "f" / "out.json", field="--out")


def test_an_output_file_that_is_a_folder_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="is a folder; give a file name"):
        check_output_file(tmp_path, field="--out")


def test_an_output_folder_in_proc_is_refused():
    with pytest.raises(
        ConfigError,
        match=r"--record: cannot write '/proc/unsnap/x': cannot create a file in '/proc'",
    ):
        check_output_dir("/proc/unsnap/x", field="--record")
