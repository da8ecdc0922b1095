"""`unsnap view`: help text, and a short headless-browserless run on the built-in unit."""

from __future__ import annotations

import pytest
import typer
from typer.testing import CliRunner

from unsnap.viz.cli import view

app = typer.Typer()
app.command()(view)


@app.command()
def _other() -> None:  # a second command keeps typer from collapsing the app into `view`
    pass


def test_help_has_an_example() -> None:
    r = CliRunner().invoke(app, ["view", "--help"])
    assert r.exit_code == 0, r.output
    assert "Example: unsnap view" in r.output


@pytest.mark.slow
def test_view_serves_the_builtin_unit_and_prints_the_url(free_port: int) -> None:
    pytest.importorskip("unsnap.assembly.builtin")
    pytest.importorskip("unsnap.affordance.directions")
    r = CliRunner().invoke(app, ["view", "--port", str(free_port), "--seconds", "0.2", "--no-cell"])
    assert r.exit_code == 0, r.output
    assert f"http://127.0.0.1:{free_port}" in r.output
    assert "grasp candidates" in r.output and "pull, peak" in r.output


def test_a_bad_assembly_file_names_it(tmp_path: object, free_port: int) -> None:
    pytest.importorskip("unsnap.assembly.loader")
    r = CliRunner().invoke(app, ["view", "/nonexistent/unit.yaml", "--port", str(free_port)])
    assert r.exit_code == 2
    assert "/nonexistent/unit.yaml" in r.output


def test_an_error_is_printed_verbatim_not_as_markup(tmp_path) -> None:
    r = CliRunner().invoke(app, ["view", str(tmp_path / "cover[dataset].yaml"), "--no-cell"])
    assert r.exit_code == 2, r.output
    assert "cover[dataset].yaml" in "".join(r.output.split())  # rich wraps long paths
