"""Step the FRI cycle against the fake controller by hand: deterministic, no threads. The
application is built by the same glue as the FRI loop (`make_application`), so it has the
loop's UDP receive timeout: a step past the end of the script returns False after it."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from unsnap.robots.kuka.bindings import make_application, make_client
from unsnap.robots.kuka.config import FRIConfig
from unsnap.robots.kuka.cycle import FRICycle
from unsnap.robots.kuka.exchange import Exchange
from unsnap.robots.kuka.fake_fri import ESessionState, FakeFRI, FakeRobotScript
from unsnap.robots.kuka.iiwa_fri import IiwaFRI
from unsnap.robots.kuka.wrench import ExternalWrenchEstimator

RECEIVE_TIMEOUT = 0.05  # [s] short: the end of every script is a silent robot


def wait_until(cond: Callable[[], bool], timeout: float = 30.0) -> bool:
    """Poll `cond` until true; a generous deadline, so a loaded machine only makes it slower."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.002)
    return True


def harness_config(sample_time: float, **kw) -> FRIConfig:
    fields = {
        "runner": "thread",
        "sample_time": sample_time,
        "stale_timeout": 1.0,
        "receive_timeout": max(RECEIVE_TIMEOUT, 5 * sample_time),
        **kw,
    }
    return FRIConfig(**fields)


class Harness:
    def __init__(self, script: FakeRobotScript, config: FRIConfig | None = None, **arm_kw):
        self.config = config or harness_config(script.sample_time)
        self.arm = IiwaFRI(self.config, **arm_kw)
        lim = self.arm._guard_limits
        # the fake checks against the guard's own (tighter) limits
        script = FakeRobotScript(
            **{
                **script.__dict__,
                "check_velocity": tuple(lim.velocity),
                "check_lower": tuple(lim.lower),
                "check_upper": tuple(lim.upper),
            }
        )
        self.fri = FakeFRI(script)
        self.robot = self.fri.robot
        self.ex = Exchange()
        est = ExternalWrenchEstimator(self.config.wrench, dt=self.config.sample_time)
        self.cycle = FRICycle(self.config, self.ex, limits=lim, estimator=est)
        self.app, self.connection = make_application(
            self.fri, make_client(self.fri, self.cycle), self.config
        )
        self.app.connect(self.config.port, self.config.host)
        self.arm.attach(self.ex)

    def step(self, n: int = 1) -> bool:
        return all(self.app.step() for _ in range(n))

    def run_until(self, state: ESessionState, limit: int = 10_000) -> None:
        for _ in range(limit):
            if self.robot.state == state:
                return
            if not self.step():
                break
        raise AssertionError(f"never reached {state.name}")

    def commanded(self) -> np.ndarray:
        return np.array([c.q for c in self.robot.commands])
