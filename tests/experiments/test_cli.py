"""`unsnap experiment`: bad arguments and destinations exit 2 naming what is wrong, before
any trial runs, and an error message comes out whole."""

import re

import pytest
import typer
from typer.testing import CliRunner

from unsnap.errors import ConfigError, UnsnapError
from unsnap.experiments import methods, pipeline
from unsnap.experiments.cli import experiment

app = typer.Typer()
app.command()(experiment)
runner = CliRunner()
ENV = {"COLUMNS": "200"}
HINT = "Install it with: pip install 'unsnap[zenoh]'"


def _flat(text: str) -> str:
    return re.sub(r"[\s│]+", " ", text)


@pytest.fixture
def no_trials(monkeypatch):
    def run_and_write(*args, **kwargs):
        raise AssertionError("trials ran before the arguments were checked")

    monkeypatch.setattr(pipeline, "run_and_write", run_and_write)


def test_help_has_an_example():
    r = runner.invoke(app, ["--help"], env=ENV)
    assert r.exit_code == 0, r.output
    assert "Example: unsnap experiment --methods" in _flat(r.output)


def test_an_unknown_method_is_named_with_the_known_ones(no_trials, tmp_path):
    r = runner.invoke(app, ["--methods", "baseline,nope", "--out", str(tmp_path)], env=ENV)
    assert r.exit_code == 2, r.output
    out = _flat(r.output)
    assert "methods: unknown method 'nope'; known methods: baseline, comparison, proposed" in out
    assert "single-no_affordance-position" in out and "Traceback" not in r.output


def test_out_is_checked_before_the_trials(no_trials, tmp_path):
    (tmp_path / "file").write_text("not a folder")
    r = runner.invoke(app, ["--out", str(tmp_path / "file" / "runs")], env=ENV)
    assert r.exit_code == 2, r.output
    out = _flat(r.output)
    assert "--out: cannot write" in out and "is a file, not a folder" in out, r.output
    assert "Traceback" not in r.output


def test_an_argument_error_with_brackets_comes_out_whole(monkeypatch, no_trials, tmp_path):
    def resolve(*args, **kwargs):
        raise ConfigError(HINT, field="methods")

    monkeypatch.setattr(methods, "resolve_methods", resolve)
    r = runner.invoke(app, ["--out", str(tmp_path)], env=ENV)
    assert r.exit_code == 2, r.output
    assert HINT in _flat(r.output), r.output


def test_an_error_during_the_run_with_brackets_comes_out_whole(monkeypatch, tmp_path):
    def run_and_write(*args, **kwargs):
        raise UnsnapError(HINT)

    monkeypatch.setattr(pipeline, "run_and_write", run_and_write)
    r = runner.invoke(app, ["--trials", "1", "--workers", "1", "--out", str(tmp_path)], env=ENV)
    assert r.exit_code == 2, r.output
    assert HINT in _flat(r.output), r.output
    assert list(tmp_path.iterdir()) == []
