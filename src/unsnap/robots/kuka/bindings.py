"""Glue to an FRI client library with pyFRI's API (lbr-stack/pyfri: `LBRClient`,
`ClientApplication(client)`, `connect(port, host)`, `step()`), and the FRI loop that runs
our `FRICycle` inside it, in a thread or a child process.

KUKA's FRI client SDK may only be used with KUKA robots and is never vendored; pyFRI wraps it
and is built from source by the user, so it is imported lazily and only here.
"""

from __future__ import annotations

import importlib
import logging
import traceback
from typing import Any, Protocol

from numpy.typing import ArrayLike

from unsnap.errors import MissingDependencyError, UnsnapError
from unsnap.robots.kuka.config import FRIConfig
from unsnap.robots.kuka.cycle import FRICycle
from unsnap.robots.kuka.exchange import ERR_BINDINGS_MISSING, Exchange
from unsnap.robots.kuka.guard import GuardLimits
from unsnap.robots.kuka.session import SessionState
from unsnap.robots.kuka.wrench import ExternalWrenchEstimator

log = logging.getLogger(__name__)

PYFRI_MODULES = ("pyfri", "pyFRI")  # the package's name in current and older releases


class FRIBindingsMissingError(MissingDependencyError):
    """pyFRI is not importable. It is not on PyPI: it wraps KUKA's FRI client SDK, which the
    user builds from source with their own copy of the SDK."""

    def __init__(self) -> None:
        UnsnapError.__init__(
            self,
            "The KUKA iiwa FRI adapter needs the Python FRI bindings (pyFRI, module 'pyfri'), "
            "which are not installed. They are not on PyPI: build them from source with the "
            "FRI client SDK of your Sunrise version (see https://github.com/lbr-stack/pyfri: "
            "clone it with its submodules, then `pip install .` in this environment). "
            "Use `--robot sim` to run without the robot.",
        )
        self.package = "pyfri"
        self.extra = ""


class FRISource(Protocol):
    """Where the FRI loop gets its bindings from (picklable, for the process runner).
    for_tests: a test double, which the thread runner accepts (the real bindings hold the GIL
    while they wait for a packet)."""

    for_tests: bool

    def load(self) -> Any: ...


class PyFRISource:
    """The real pyFRI bindings."""

    for_tests = False

    def load(self) -> Any:
        return import_pyfri()


def import_pyfri() -> Any:
    for name in PYFRI_MODULES:
        try:
            return importlib.import_module(name)
        except ImportError:
            continue
    raise FRIBindingsMissingError()


def make_client(fri: Any, cycle: FRICycle) -> Any:
    """An instance of a subclass of `fri.LBRClient` whose callbacks call `cycle`."""

    class _Client(fri.LBRClient):
        def __init__(self) -> None:
            super().__init__()  # pybind11 needs the base constructed

        def onStateChange(self, old_state: Any, new_state: Any) -> None:
            cycle.on_state_change(self, old_state, new_state)

        def monitor(self) -> None:
            cycle.monitor(self)

        def waitForCommand(self) -> None:
            cycle.wait_for_command(self)

        def command(self) -> None:
            cycle.command(self)

    return _Client()


def make_application(fri: Any, client: Any, config: FRIConfig) -> tuple[Any, Any]:
    """(app, connection): `fri.ClientApplication` on a UDP connection that gives up after
    `config.receive_timeout`. Bindings that expose `UdpConnection(receiveTimeout [ms])` get
    `ClientApplication(connection, client)`, the SDK's constructor; pyFRI builds whose
    `ClientApplication(client)` makes its own connection (SDK default: wait forever) are used
    as they are, with a warning: then only the process runner's front end (`connect_timeout`,
    `stale_timeout`, terminating the child) ends a wait on a silent robot. Keep `connection`
    referenced while `app` lives."""
    udp = getattr(fri, "UdpConnection", None)
    if udp is None:
        log.warning(
            "these FRI bindings take no UDP receive timeout (no UdpConnection): a silent "
            "robot blocks the FRI loop until the front end gives up"
        )
        return fri.ClientApplication(client), None
    connection = udp(config.receive_timeout_ms())
    return fri.ClientApplication(connection, client), connection


def silence_message(config: FRIConfig) -> str:
    """What a failed `step()` means, for the error record."""
    return (
        f"no FRI packet within the receive timeout ({config.receive_timeout:g} s), or the "
        "FRI connection failed (step() returned False): is the Sunrise application's FRI "
        f"session running, and is {config.host or 'the robot'} the controller's KONI address?"
    )


def _raise_priority(priority: int) -> None:
    """SCHED_FIFO for the calling thread (Linux); a warning where that is not allowed."""
    import os

    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        log.info("FRI loop runs with SCHED_FIFO priority %d", priority)
    except (AttributeError, OSError) as exc:
        log.warning("cannot set SCHED_FIFO priority %d for the FRI loop: %s", priority, exc)


def run_fri_loop(
    config: FRIConfig,
    exchange: Exchange,
    source: FRISource,
    limits: GuardLimits,
    R_world_base: ArrayLike | None = None,
    cycle_out: list[FRICycle] | None = None,
) -> None:
    """Connect, then step FRI until the front end asks to stop, the connection drops, or the
    robot ends the session (IDLE). Errors end up in `exchange.error()`; never raises."""
    app = None
    try:
        if config.realtime_priority is not None:
            _raise_priority(config.realtime_priority)
        fri = source.load()
        estimator = ExternalWrenchEstimator(
            config.wrench, dt=config.sample_time, R_world_base=R_world_base
        )
        cycle = FRICycle(config, exchange, limits=limits, estimator=estimator)
        if cycle_out is not None:
            cycle_out.append(cycle)
        client = make_client(fri, cycle)
        app, _connection = make_application(fri, client, config)
        if not app.connect(config.port, config.host):
            exchange.set_error(f"FRI could not open UDP port {config.port} for {config.host}")
            return
        seen_session = False
        while not exchange.stop_requested:
            if not app.step():
                if not exchange.stop_requested:
                    exchange.set_error(silence_message(config))
                break
            state = SessionState.of(client.robotState().getSessionState())
            if state != SessionState.IDLE:
                seen_session = True
            elif seen_session:
                exchange.set_error("the robot ended the FRI session (IDLE)")
                break
    except FRIBindingsMissingError as exc:
        exchange.set_error(str(exc), ERR_BINDINGS_MISSING)
    except Exception as exc:
        log.error("FRI loop failed: %s", traceback.format_exc())
        exchange.set_error(f"FRI loop failed: {type(exc).__name__}: {exc}")
    finally:
        if app is not None:
            try:
                app.disconnect()
            except Exception as exc:
                log.warning("FRI disconnect failed: %s", exc)
        exchange.set(exited=1.0)
