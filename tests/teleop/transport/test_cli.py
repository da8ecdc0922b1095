"""`unsnap operator` / `unsnap controller`: help with an example, clear errors and exit codes
for bad endpoints, an unreachable controller and a missing operator."""

import re

import pytest
import typer
from typer.testing import CliRunner

from unsnap.teleop.transport_cli import controller, operator

from .ports import free_port

app = typer.Typer()
app.command("operator")(operator)
app.command("controller")(controller)
runner = CliRunner()


def _flat(text: str) -> str:
    return re.sub(r"[\s│]+", " ", text)


@pytest.mark.parametrize("cmd", ["operator", "controller"])
def test_help_has_an_example(cmd):
    r = runner.invoke(app, [cmd, "--help"], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    assert f"Example: unsnap {cmd} " in _flat(r.output)


def test_bad_endpoint_is_a_usage_error_naming_the_field():
    r = runner.invoke(app, ["operator", "--connect", "127.0.0.1:7447"])
    assert r.exit_code == 2
    assert "transport.connect[0]" in r.output and "PROTO/HOST:PORT" in _flat(r.output)
    r = runner.invoke(app, ["controller", "--listen", "tcp/127.0.0.1:99999"])
    assert r.exit_code == 2 and "transport.listen[0]" in r.output


def test_unknown_source_is_a_usage_error():
    r = runner.invoke(app, ["operator", "--source", "telepathy"])
    assert r.exit_code == 2 and "unknown operator source 'telepathy'" in r.output


def test_unreachable_controller_fails_fast_with_a_clear_message():
    ep = f"tcp/127.0.0.1:{free_port()}"
    r = runner.invoke(app, ["operator", "--connect", ep, "--connect-timeout", "0.3"])
    assert r.exit_code == 3, r.output
    assert f"no zenoh peer answered at {ep} within 0.3 s" in _flat(r.output)


@pytest.mark.slow
def test_controller_without_an_operator_gives_up_and_writes_nothing(tmp_path):
    ep = f"tcp/127.0.0.1:{free_port()}"
    r = runner.invoke(
        app,
        ["controller", "--listen", ep, "--wait-operator", "0.5", "--record", str(tmp_path / "ep")],
    )
    assert r.exit_code == 3, r.output
    assert "no operator sent hand commands" in _flat(r.output)
    assert list(tmp_path.iterdir()) == []
