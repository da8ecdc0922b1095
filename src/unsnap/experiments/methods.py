"""The methods compared in the paper (Baseline, Comparison, Proposed), the full
2 x 2 x 2 ablation over dual arms, affordance and the hybrid controller, and the
impedance tuner (issue 21) as a fourth switch on every hybrid combination: `autotune` is
Proposed with the tuner; the other tuned combinations are selectable by name
(`<combination>-autotune`) but not part of `--ablation`'s eight."""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass, replace

from unsnap.errors import ConfigError
from unsnap.teleop.session_config import MonitorConfig, SessionConfig


@dataclass(frozen=True)
class MethodSpec:
    """One combination of the three switches; `name` is the session's own name for it
    (`SessionConfig.method`), so tables and session logs agree."""

    dual_arm: bool
    affordance: bool
    hybrid: bool
    autotune: bool = False

    @property
    def name(self) -> str:
        return self.session_config().method

    @property
    def label(self) -> str:
        """Human-readable switches, e.g. 'dual arm, affordance, hybrid'."""
        return ", ".join(
            (
                "dual arm" if self.dual_arm else "single arm",
                "affordance" if self.affordance else "no affordance",
                "hybrid" if self.hybrid else "position control",
                *(("autotuned impedance",) if self.autotune else ()),
            )
        )

    def session_config(
        self, *, timeout: float = 40.0, monitors: MonitorConfig | None = None
    ) -> SessionConfig:
        """The session configuration of this method; everything but the switches (and the
        timeout) is the session's default, the same for every method."""
        cfg = SessionConfig(
            dual_arm=self.dual_arm,
            affordance=self.affordance,
            hybrid=self.hybrid,
            timeout=timeout,
            autotune=self.autotune,
        )
        return cfg if monitors is None else replace(cfg, monitors=monitors)


BASELINE = MethodSpec(dual_arm=False, affordance=True, hybrid=False)
COMPARISON = MethodSpec(dual_arm=False, affordance=True, hybrid=True)
PROPOSED = MethodSpec(dual_arm=True, affordance=True, hybrid=True)

AUTOTUNE = MethodSpec(dual_arm=True, affordance=True, hybrid=True, autotune=True)

PAPER_METHODS: tuple[MethodSpec, ...] = (BASELINE, COMPARISON, PROPOSED)
"""The paper's three methods, in its order."""

ABLATION: tuple[MethodSpec, ...] = PAPER_METHODS + tuple(
    m
    for m in (
        MethodSpec(dual_arm=d, affordance=a, hybrid=h)
        for d, a, h in itertools.product((False, True), repeat=3)
    )
    if m not in PAPER_METHODS
)
"""All eight combinations, the paper's three first."""

TUNED: tuple[MethodSpec, ...] = (AUTOTUNE,) + tuple(
    replace(m, autotune=True) for m in ABLATION if m.hybrid and m != PROPOSED
)
"""The impedance tuner on every hybrid combination, `autotune` (= Proposed + tuner) first."""


def resolve_methods(
    names: Iterable[str] | None = None, *, ablation: bool = False
) -> list[MethodSpec]:
    """Methods by name (case-insensitive; items may be comma-separated lists), in the order
    given without repeats. None or empty: the paper's three, or all eight with `ablation`.

    Raises:
        ConfigError: a name that is no method; the message lists the known names.
    """
    pool = ABLATION + TUNED
    by_name = {m.name: m for m in pool}
    wanted = [
        part.strip().lower() for n in (names or ()) for part in str(n).split(",") if part.strip()
    ]
    if not wanted:
        return list(ABLATION if ablation else PAPER_METHODS)
    out: list[MethodSpec] = []
    for w in wanted:
        if w not in by_name:
            raise ConfigError(
                f"unknown method {w!r}; known methods: {', '.join(by_name)}", field="methods"
            )
        if by_name[w] not in out:
            out.append(by_name[w])
    return out
