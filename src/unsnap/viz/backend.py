"""The few scene and GUI operations the viewer layers use.

Layers talk to a `SceneBackend` and a `GuiBackend` by node name / widget key, never to
viser directly. `memory` implements them as plain dicts (the headless viewer and the
tests), `viser_backend` on a running `viser.ViserServer`.

Scene names are `/parent/child`; a node's pose is relative to its parent (as in viser).
Colours are RGB tuples of ints in [0, 255].
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from unsnap.errors import UnsnapError

RGB = tuple[int, int, int]
IDENTITY_WXYZ = (1.0, 0.0, 0.0, 0.0)
ORIGIN = (0.0, 0.0, 0.0)


class SceneError(UnsnapError, KeyError):
    """A scene node or GUI widget that does not exist was addressed."""


class SceneBackend(Protocol):
    def add_frame(
        self,
        name: str,
        *,
        axes: bool = False,
        axes_length: float = 0.1,
        position: ArrayLike = ORIGIN,
        wxyz: ArrayLike = IDENTITY_WXYZ,
    ) -> None: ...

    def add_mesh(
        self,
        name: str,
        vertices: ArrayLike,
        faces: ArrayLike,
        *,
        color: RGB,
        opacity: float | None = None,
        position: ArrayLike = ORIGIN,
        wxyz: ArrayLike = IDENTITY_WXYZ,
    ) -> None: ...

    def add_batched_mesh(
        self,
        name: str,
        vertices: ArrayLike,
        faces: ArrayLike,
        *,
        positions: ArrayLike,
        wxyzs: ArrayLike,
        scales: ArrayLike,
        colors: ArrayLike,
        opacity: float | None = None,
    ) -> None: ...

    def add_arrows(
        self,
        name: str,
        points: ArrayLike,
        colors: ArrayLike,
        *,
        shaft_radius: float,
        head_radius: float,
        head_length: float,
    ) -> None: ...

    def add_points(
        self, name: str, points: ArrayLike, colors: ArrayLike, *, point_size: float
    ) -> None: ...

    def add_segments(self, name: str, points: ArrayLike, colors: ArrayLike) -> None: ...

    def add_label(self, name: str, text: str, *, position: ArrayLike = ORIGIN) -> None: ...

    def set_pose(self, name: str, position: ArrayLike, wxyz: ArrayLike) -> None: ...

    def set_visible(self, name: str, visible: bool) -> None: ...

    def set_props(self, name: str, **props: Any) -> None:
        """Change node properties by viser's handle attribute names (color, opacity, points,
        colors, text, batched_positions, batched_wxyzs, batched_scales, batched_colors)."""
        ...

    def remove(self, name: str) -> None:
        """Remove the node and its children; unknown names are ignored."""
        ...

    def atomic(self) -> contextlib.AbstractContextManager[None]:
        """Group the updates inside so a client applies them together."""
        ...


class GuiBackend(Protocol):
    def folder(
        self, label: str, key: str | None = None
    ) -> contextlib.AbstractContextManager[None]: ...

    def add_button(
        self, key: str, label: str, *, on_click: Callable[[], None], color: str | None = None
    ) -> None: ...

    def add_slider(
        self,
        key: str,
        label: str,
        *,
        low: float,
        high: float,
        step: float,
        value: float,
        on_change: Callable[[float], None],
    ) -> None: ...

    def add_dropdown(
        self,
        key: str,
        label: str,
        *,
        options: tuple[str, ...],
        value: str,
        on_change: Callable[[str], None],
    ) -> None: ...

    def add_markdown(self, key: str, content: str) -> None: ...

    def add_progress(self, key: str, value: float, *, color: str | None = None) -> None:
        """A bar with `value` in [0, 100]."""
        ...

    def add_image(self, key: str, image: np.ndarray, *, label: str | None = None) -> None: ...

    def set(self, key: str, **props: Any) -> None:
        """Change widget properties: content (markdown), value, color, image, visible."""
        ...

    def show_modal(
        self,
        key: str,
        title: str,
        content: str,
        *,
        buttons: Sequence[tuple[str, Callable[[], None]]] = (),
    ) -> None:
        """A window over the page (every client) with `title`, markdown `content` and one
        button per (label, on_click); replaces an open one of the same key."""
        ...

    def close_modal(self, key: str) -> None:
        """Close the window `key`; unknown or closed keys are ignored."""
        ...

    def value(self, key: str) -> Any: ...
