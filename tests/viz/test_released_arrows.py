"""A released snap-fit's arrow is drawn by one rule in every view (viz.affordances
.DirectionLayer): once every mate a direction shows is released in the frame's hook states,
its arrows are drawn in the released hooks' grey and labelled "released"; until then in
their release class's colour with the peak force. `unsnap view`'s part direction names all
the part's mates, the session's arrows (TickFrames) all the target's hooks."""

from __future__ import annotations

import numpy as np

from unsnap.viz import DirectionView, Viewer, ViewerFrame, style
from unsnap.viz.affordances import RELEASED_LABEL
from unsnap.viz.memory import MemoryScene

D = "/affordances/directions/world"


def _direction(**kw: object) -> DirectionView:
    return DirectionView(
        mate="cover pull",
        part="world",
        origin=np.zeros(3),
        steps=np.array([[0.0, -0.1, 0.0], [0.0, 0.0, 0.1]]),
        kind="diagonal",
        peak_force=60.0,
        **kw,  # type: ignore[arg-type]
    )


def _drawn(d: DirectionView, hooks: dict[str, bool]) -> tuple[np.ndarray, str]:
    v = Viewer(None, headless=True)
    v.update(ViewerFrame(directions=(d,), hooks_engaged=hooks))
    assert isinstance(v.scene, MemoryScene)
    colors = v.scene[f"{D}/arrows"].props["colors"]
    return colors, str(v.scene[f"{D}/cover_pull"].props["text"])


def test_an_arrow_is_drawn_released_once_all_its_mates_are() -> None:
    d = _direction(mates=("left_tab", "right_tab"))
    colors, label = _drawn(d, {})
    assert (colors == style.DIAGONAL).all() and label == "60 N"
    colors, label = _drawn(d, {"left_tab": False, "right_tab": True})  # one still holds
    assert (colors == style.DIAGONAL).all() and label == "60 N"
    colors, label = _drawn(d, {"left_tab": False, "right_tab": False})
    assert (colors == style.HOOK_RELEASED).all() and label == RELEASED_LABEL
    # a direction of one mate (unsnap view's per-mate arrows): its own name
    one = DirectionView(
        mate="left_tab",
        part="world",
        origin=np.zeros(3),
        steps=np.array([[0.0, -0.1, 0.0]]),
        kind="horizontal",
    )
    assert one.released({"left_tab": False}) and not one.released({"right_tab": False})


def test_the_session_and_the_view_name_the_mates_their_arrows_release() -> None:
    from unsnap.assembly.builtin import load_builtin
    from unsnap.teleop.view import Arrow
    from unsnap.viz.sources import directions_from_report
    from unsnap.viz.tick_frames import arrows_view

    asm = load_builtin()
    hooks = tuple(m.name for m in asm.mates)
    d = arrows_view(
        (Arrow(np.zeros(3), np.array([0.0, -1.0, 0.0]), 0.05),), asm.target, 60.0, hooks
    )
    assert d.mates == hooks and d.released(dict.fromkeys(hooks, False))

    class _Report:  # the shape of a DirectionReport that directions_from_report reads
        class _Mate:
            def __init__(self, name: str) -> None:
                self.mate, self.part, self.classification = name, asm.target, "horizontal"
                self.arrows = (_A(),)
                self.peak_force = 10.0

        def __init__(self) -> None:
            self.mates = [self._Mate(n) for n in hooks]
            self.direction = self._Mate(f"{asm.target} pull")

    class _A:
        start = np.zeros(3)
        vector = np.array([0.0, -0.01, 0.0])

    rep = _Report()
    rep.direction.part = asm.target
    views = directions_from_report(rep)
    part_dir = views[-1]
    assert part_dir.mate == f"{asm.target} pull" and part_dir.mates == hooks
    assert all(v.mates == () and v.released({v.mate: False}) for v in views[:-1])
