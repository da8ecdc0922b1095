"""Step the FRI cycle against the fake controller by hand: deterministic, no threads."""

from __future__ import annotations

import numpy as np

from unsnap.robots.kuka.bindings import make_client
from unsnap.robots.kuka.config import FRIConfig
from unsnap.robots.kuka.cycle import FRICycle
from unsnap.robots.kuka.exchange import Exchange
from unsnap.robots.kuka.fake_fri import ESessionState, FakeFRI, FakeRobotScript
from unsnap.robots.kuka.iiwa_fri import IiwaFRI
from unsnap.robots.kuka.wrench import ExternalWrenchEstimator


class Harness:
    def __init__(self, script: FakeRobotScript, config: FRIConfig | None = None, **arm_kw):
        self.config = config or FRIConfig(
            runner="thread", sample_time=script.sample_time, stale_timeout=1.0
        )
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
        self.app = self.fri.ClientApplication(make_client(self.fri, self.cycle))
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
