"""Smoke tests of `unsnap affordance directions`."""

from __future__ import annotations

import json
from pathlib import Path

import yaml
from typer.testing import CliRunner

from tests.assembly.factories import one_mate_doc, with_changes
from unsnap.affordance.cli import app

runner = CliRunner()


def test_help_has_an_example() -> None:
    res = runner.invoke(app, ["directions", "--help"])
    assert res.exit_code == 0
    assert "Example: unsnap affordance directions" in res.output


def test_builtin_table_and_json(tmp_path: Path) -> None:
    out = tmp_path / "d.json"
    res = runner.invoke(app, ["directions", "--json", str(out)])
    assert res.exit_code == 0, res.output
    for word in (
        "side_tab_right_lower",
        "top_hook_centre",
        "horizontal",
        "diagonal",
        "front_cover",
    ):
        assert word in res.output
    data = json.loads(out.read_text())
    assert data["part"] == "front_cover"
    assert len(data["mates"]) == 7
    assert data["direction"]["classification"] == "diagonal"
    assert data["direction"]["peak_force_N"] < data["direction"]["straight_pull_force_N"]


def test_a_file_of_your_own(tmp_path: Path) -> None:
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(one_mate_doc()))
    res = runner.invoke(app, ["directions", str(path)])
    assert res.exit_code == 0, res.output
    assert "hook" in res.output and "plate" in res.output


def test_a_malformed_file_exits_2_naming_the_field(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(with_changes(one_mate_doc(), "mates.0.return_angle_deg", 95)))
    res = runner.invoke(app, ["directions", str(path)])
    assert res.exit_code == 2
    assert "mates[0].return_angle_deg" in res.output and "(0, 90) deg" in res.output


def test_an_unknown_part_exits_2_listing_the_parts() -> None:
    res = runner.invoke(app, ["directions", "--part", "nope"])
    assert res.exit_code == 2, res.output
    flat = " ".join(res.output.split())
    assert "--part" in flat and "no part 'nope'" in flat and "housing, front_cover" in flat


def test_json_under_a_file_is_refused_before_the_work(tmp_path: Path, monkeypatch) -> None:
    def no_work(*args, **kwargs):
        raise AssertionError("the directions were estimated: --json should have been refused")

    monkeypatch.setattr("unsnap.affordance.directions.estimate_directions", no_work)
    blocker = tmp_path / "notes"
    blocker.write_text("a file")
    res = runner.invoke(app, ["directions", "--json", str(blocker / "d.json")])
    assert res.exit_code == 2, res.output
    flat = " ".join(res.output.split())
    assert "--json" in flat and "is a file, not a folder" in flat and "snap-fits" not in flat
