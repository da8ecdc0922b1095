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


def _no_bus(*args, **kwargs):
    raise AssertionError("the link was opened before the arguments were checked")


def test_an_error_with_brackets_comes_out_whole(monkeypatch):
    """Rich would read '[zenoh]' in an install hint as markup and drop it."""
    from unsnap.errors import MissingDependencyError
    from unsnap.teleop.transport import bus

    def missing(*args, **kwargs):
        raise MissingDependencyError("eclipse-zenoh", "zenoh", "The teleoperation link")

    monkeypatch.setattr(bus, "ZenohBus", missing)
    for cmd in ("operator", "controller"):
        r = runner.invoke(app, [cmd], env={"COLUMNS": "200"})
        assert r.exit_code == 3, r.output
        assert "pip install 'unsnap[zenoh]'" in _flat(r.output), r.output
        assert "Traceback" not in r.output


@pytest.mark.parametrize("flag", ["--record", "--json"])
def test_controller_checks_its_destinations_before_the_link(tmp_path, monkeypatch, flag):
    from unsnap.teleop.transport import bus

    monkeypatch.setattr(bus, "ZenohBus", _no_bus)
    (tmp_path / "file").write_text("not a folder")
    dest = tmp_path / "file" / "ep0"
    r = runner.invoke(app, ["controller", flag, str(dest)], env={"COLUMNS": "200"})
    assert r.exit_code == 2, r.output
    out = _flat(r.output)
    assert f"{flag}: cannot write" in out and "is a file, not a folder" in out, r.output
    assert "Traceback" not in r.output


class _Remote:
    def __init__(self):
        self.events = []


class _Session:
    """What `_LinkWatch` reads of a session: its time, phase log and notes; `abort`."""

    def __init__(self):
        from unsnap.teleop.phases import Phase, PhaseLog

        self.t = 0.0
        self.log = PhaseLog(Phase.DISASSEMBLY_GRASP)
        self.log.go(0.5, Phase.PULL, "hybrid")
        self.notes = []
        self.aborted = None

    @property
    def phase(self):
        return self.log.phase

    def abort(self, reason, note=""):
        self.aborted = (reason, note)
        self.log.fail(self.t, reason, note)


def test_the_controller_prints_a_loss_and_a_resume_when_they_happen():
    from io import StringIO

    from rich.console import Console

    from unsnap.teleop.phases import Failure
    from unsnap.teleop.transport.freshness import HoldReason, LinkEvent
    from unsnap.teleop.transport_cli import _LinkWatch

    buf = StringIO()
    remote, session = _Remote(), _Session()
    watch = _LinkWatch(remote, 3.0, Console(file=buf, width=200))
    remote.events.append(LinkEvent(1.0, "lost", HoldReason.LOST.value, 0.3))
    session.t = 1.0
    watch(session)
    lines = buf.getvalue().splitlines()
    assert lines == [
        "t=0.500 s: phase pull (hybrid)",
        "t=1.000 s, phase pull: operator link lost: hand-command stream lost",
    ]
    remote.events.append(LinkEvent(2.0, "resumed"))
    session.t = 2.0
    watch(session)
    assert buf.getvalue().splitlines()[-1] == "t=2.000 s, phase pull: operator link resumed"
    assert session.aborted is None
    remote.events.append(LinkEvent(2.5, "lost", HoldReason.LOST.value, 0.3))
    session.t = 5.4  # 2.9 s after the loss: not yet
    watch(session)
    assert session.aborted is None
    session.t = 5.6
    watch(session)
    # Gone for --lost-timeout: the session ends as operator_lost, not as an e-stop.
    assert session.aborted is not None and session.aborted[0] is Failure.OPERATOR_LOST
    assert session.log.failure is Failure.OPERATOR_LOST
    assert "operator gone for 3 s (since t=2.500 s)" in session.aborted[1]
    assert buf.getvalue().splitlines()[-1].startswith("t=5.600 s: operator gone for 3 s")
    # The notes hold the link lines (the phases are in the report's transitions already).
    assert session.notes == buf.getvalue().splitlines()[1:]


def test_the_link_table_says_lost_once():
    from unsnap.teleop.transport_cli import _event_text

    assert _event_text("lost", "hand-command stream lost") == "hand-command stream lost"
    assert _event_text("lost", "hand commands answer views that are too old") == (
        "lost: hand commands answer views that are too old"
    )
    assert _event_text("resumed", "") == "resumed"
