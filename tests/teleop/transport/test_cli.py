"""`unsnap operator` / `unsnap controller`: help with an example, clear errors and exit codes
for bad endpoints, an unreachable controller and a missing operator."""

import re

import pytest
import typer
from typer.testing import CliRunner

from unsnap.teleop.transport_cli import controller, link_app, operator

from .ports import free_port

app = typer.Typer()
app.command("operator")(operator)
app.command("controller")(controller)
app.add_typer(link_app, name="link")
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
    for cmd in ("operator", "controller --insecure"):
        r = runner.invoke(app, cmd.split(), env={"COLUMNS": "200"})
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
    """What `_LinkWatch` uses of a session: its notes and `abort`; and the Ticks it reads
    (time, phase, the transitions since the last one)."""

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

    def tick(self, transitions=()):
        from types import SimpleNamespace

        return SimpleNamespace(t=self.t, phase=self.phase, transitions=tuple(transitions))


def test_the_controller_prints_a_loss_and_a_resume_when_they_happen():
    from io import StringIO

    from rich.console import Console

    from unsnap.teleop.phases import Failure
    from unsnap.teleop.transport.freshness import HoldReason, LinkEvent
    from unsnap.teleop.transport_cli import _LinkWatch

    buf = StringIO()
    remote, session = _Remote(), _Session()
    watch = _LinkWatch(session, remote, 3.0, Console(file=buf, width=200))
    remote.events.append(LinkEvent(1.0, "lost", HoldReason.LOST.value, 0.3))
    session.t = 1.0
    watch(session.tick(session.log.transitions))
    lines = buf.getvalue().splitlines()
    assert lines == [
        "t=0.500 s: phase pull (hybrid)",
        "t=1.000 s, phase pull: operator link lost: hand-command stream lost",
    ]
    remote.events.append(LinkEvent(2.0, "resumed"))
    session.t = 2.0
    watch(session.tick())
    assert buf.getvalue().splitlines()[-1] == "t=2.000 s, phase pull: operator link resumed"
    assert session.aborted is None
    remote.events.append(LinkEvent(2.5, "lost", HoldReason.LOST.value, 0.3))
    session.t = 5.4  # 2.9 s after the loss: not yet
    watch(session.tick())
    assert session.aborted is None
    session.t = 5.6
    watch(session.tick())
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


def _missing_zenoh(monkeypatch):
    """The link is never opened: ZenohBus says zenoh is missing (exit 3) if it is reached."""
    from unsnap.errors import MissingDependencyError
    from unsnap.teleop.transport import bus

    def missing(*args, **kwargs):
        raise MissingDependencyError("eclipse-zenoh", "zenoh", "The teleoperation link")

    monkeypatch.setattr(bus, "ZenohBus", missing)


@pytest.mark.parametrize(
    "args", [[], ["--listen", "tcp/192.168.1.20:7447"], ["--connect", "tcp/10.0.0.5:7447"]]
)
def test_an_open_controller_others_can_reach_is_refused(monkeypatch, args):
    monkeypatch.setattr("unsnap.teleop.transport.bus.ZenohBus", _no_bus)
    r = runner.invoke(app, ["controller", *args], env={"COLUMNS": "200"})
    assert r.exit_code == 2, r.output
    out = _flat(r.output)
    assert "--credentials: the controller would apply hand commands from anyone" in out
    assert "--insecure" in out and "unsnap link make-credentials" in out
    assert "Traceback" not in r.output


@pytest.mark.parametrize(
    "args", [["--insecure"], ["--listen", "tcp/127.0.0.1:7447"], ["--listen", "tcp/localhost:9"]]
)
def test_insecure_or_loopback_gets_past_the_check(monkeypatch, args):
    _missing_zenoh(monkeypatch)
    r = runner.invoke(app, ["controller", *args], env={"COLUMNS": "200"})
    assert r.exit_code == 3 and "unsnap[zenoh]" in _flat(r.output), r.output


def test_make_credentials_writes_owner_only_files_and_the_controller_reads_them(
    tmp_path, monkeypatch
):
    import stat

    from unsnap.teleop.transport.credentials import LinkAuth

    cell = tmp_path / "cell"
    r = runner.invoke(app, ["link", "make-credentials", str(cell), "--viewer", "screen"])
    assert r.exit_code == 0, r.output
    names = sorted(p.name for p in cell.iterdir())
    assert names == [
        "controller-accepts.txt",
        "controller.json",
        "operator.json",
        "peers-accept.txt",
        "viewer-screen.json",
    ]
    assert stat.S_IMODE(cell.stat().st_mode) == 0o700
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o600 for p in cell.iterdir())
    ctrl, op = LinkAuth.load(cell / "controller.json"), LinkAuth.load(cell / "operator.json")
    assert ctrl.operators == ("operator",) and op.operators == ()
    # Each side's dictionary holds exactly the other side's credentials.
    accepted = (cell / "controller-accepts.txt").read_text().split()
    screen = LinkAuth.load(cell / "viewer-screen.json")
    assert accepted == [f"operator:{op.password}", f"screen:{screen.password}"]
    assert (cell / "peers-accept.txt").read_text().split() == [f"controller:{ctrl.password}"]
    assert len({ctrl.password, op.password, screen.password}) == 3
    # Made again: refused without --force (the old ones stay), replaced with it.
    r = runner.invoke(app, ["link", "make-credentials", str(cell)])
    assert r.exit_code == 2 and "give --force to replace them" in _flat(r.output), r.output
    assert LinkAuth.load(cell / "operator.json").password == op.password
    r = runner.invoke(app, ["link", "make-credentials", str(cell), "--force"])
    assert r.exit_code == 0 and LinkAuth.load(cell / "operator.json").password != op.password
    # With its credentials the controller passes the check on any endpoint.
    _missing_zenoh(monkeypatch)
    r = runner.invoke(app, ["controller", "--credentials", str(cell / "controller.json")])
    assert r.exit_code == 3, r.output


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--operator", "bad name"], "--operator"),
        (["--operator", "x", "--controller", "x"], "must differ"),
    ],
)
def test_make_credentials_names_a_bad_name(tmp_path, args, named):
    r = runner.invoke(app, ["link", "make-credentials", str(tmp_path / "c"), *args])
    assert r.exit_code == 2 and named in _flat(r.output), r.output
    assert not (tmp_path / "c").exists()


def test_make_credentials_has_help_with_an_example():
    r = runner.invoke(app, ["link", "make-credentials", "--help"], env={"COLUMNS": "200"})
    assert r.exit_code == 0 and "Example: unsnap link make-credentials " in _flat(r.output)


def test_a_bad_credentials_file_is_named(tmp_path):
    f = tmp_path / "c.json"
    f.write_text('{"user": "operator", "password": 3}')
    for cmd in ("operator", "controller"):
        r = runner.invoke(app, [cmd, "--credentials", str(f)], env={"COLUMNS": "200"})
        assert r.exit_code == 2, r.output
        assert f"{f}" in _flat(r.output) and "password" in r.output
        assert "Traceback" not in r.output


def test_the_unsnap_command_mounts_link():
    from unsnap.cli import _mount_subapps
    from unsnap.cli import app as unsnap_app

    _mount_subapps()
    r = runner.invoke(unsnap_app, ["link", "--help"], env={"COLUMNS": "200"})
    assert r.exit_code == 0 and "make-credentials" in r.output, r.output
