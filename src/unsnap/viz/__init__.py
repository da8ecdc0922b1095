"""The virtual environment (DESIGN §4.7): a browser 3D view of the cell (viser) with the
affordances, the operator's hand, a HUD and controls; headless for tests.

The session fills a `ViewerFrame` per tick and calls `Viewer.submit`; operator actions come
back as commands on `Viewer.commands`.
"""

from unsnap.viz.controls import (
    Command,
    CommandQueue,
    EStop,
    ImpedanceParams,
    Pause,
    Reset,
    SetImpedance,
    Start,
    SwitchArm,
)
from unsnap.viz.frame import (
    ArmStatus,
    BodyPoses,
    CameraView,
    DirectionView,
    GraspCandidates,
    HandView,
    HookView,
    ViewerFrame,
)
from unsnap.viz.viewer import Viewer

__all__ = [
    "ArmStatus",
    "BodyPoses",
    "CameraView",
    "Command",
    "CommandQueue",
    "DirectionView",
    "EStop",
    "GraspCandidates",
    "HandView",
    "HookView",
    "ImpedanceParams",
    "Pause",
    "Reset",
    "SetImpedance",
    "Start",
    "SwitchArm",
    "Viewer",
    "ViewerFrame",
]
