"""The headless backend: the scene tree and GUI widgets held in dicts, with no server and no
browser. Tests inspect them and play the operator with `MemoryGui.click` / `change`."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from unsnap.geometry.se3 import make_transform, quat_to_matrix
from unsnap.viz.backend import IDENTITY_WXYZ, ORIGIN, RGB, SceneError


@dataclass
class Node:
    """One node of the in-memory scene tree: its kind, pose relative to its parent, props."""

    kind: str
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    wxyz: np.ndarray = field(default_factory=lambda: np.array(IDENTITY_WXYZ))
    visible: bool = True
    props: dict[str, Any] = field(default_factory=dict)
    updates: int = 0


class MemoryScene:
    """A scene tree held in a dict: name -> `Node`. What a browser would show, without one."""

    def __init__(self) -> None:
        self.nodes: dict[str, Node] = {}

    # -- inspection (tests)
    def __contains__(self, name: str) -> bool:
        return name in self.nodes

    def __getitem__(self, name: str) -> Node:
        try:
            return self.nodes[name]
        except KeyError:
            raise SceneError(f"no scene node {name!r}") from None

    def children(self, name: str) -> list[str]:
        """Direct children of `name`, sorted."""
        prefix = name.rstrip("/") + "/"
        return sorted(n for n in self.nodes if n.startswith(prefix) and "/" not in n[len(prefix) :])

    def world_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(4, 4) world transform of `name` composed through its parents; and the node's
        own (4, 4) local transform."""
        parts = name.strip("/").split("/")
        T = np.eye(4)
        local = np.eye(4)
        for i in range(1, len(parts) + 1):
            n = "/" + "/".join(parts[:i])
            node = self.nodes.get(n)
            if node is None:
                continue
            local = make_transform(quat_to_matrix(node.wxyz), node.position)
            T = T @ local
        return T, local

    # -- SceneBackend
    def _add(
        self, name: str, kind: str, position: ArrayLike, wxyz: ArrayLike, **props: Any
    ) -> None:
        self.remove(name)
        self.nodes[name] = Node(
            kind,
            np.asarray(position, float).copy(),
            np.asarray(wxyz, float).copy(),
            props=props,
        )

    def add_frame(
        self,
        name: str,
        *,
        axes: bool = False,
        axes_length: float = 0.1,
        position: ArrayLike = ORIGIN,
        wxyz: ArrayLike = IDENTITY_WXYZ,
    ) -> None:
        self._add(name, "frame", position, wxyz, axes=axes, axes_length=axes_length)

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
    ) -> None:
        self._add(
            name,
            "mesh",
            position,
            wxyz,
            vertices=np.asarray(vertices, float),
            faces=np.asarray(faces, int),
            color=tuple(color),
            opacity=opacity,
        )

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
    ) -> None:
        self._add(
            name,
            "batched_mesh",
            ORIGIN,
            IDENTITY_WXYZ,
            vertices=np.asarray(vertices, float),
            faces=np.asarray(faces, int),
            batched_positions=np.asarray(positions, float),
            batched_wxyzs=np.asarray(wxyzs, float),
            batched_scales=np.asarray(scales, float),
            batched_colors=np.asarray(colors, int),
            opacity=opacity,
        )

    def add_arrows(
        self,
        name: str,
        points: ArrayLike,
        colors: ArrayLike,
        *,
        shaft_radius: float,
        head_radius: float,
        head_length: float,
    ) -> None:
        self._add(
            name,
            "arrows",
            ORIGIN,
            IDENTITY_WXYZ,
            points=np.asarray(points, float),
            colors=np.asarray(colors, int),
            shaft_radius=shaft_radius,
            head_radius=head_radius,
            head_length=head_length,
        )

    def add_points(
        self, name: str, points: ArrayLike, colors: ArrayLike, *, point_size: float
    ) -> None:
        self._add(
            name,
            "points",
            ORIGIN,
            IDENTITY_WXYZ,
            points=np.asarray(points, float),
            colors=np.asarray(colors, int),
            point_size=point_size,
        )

    def add_segments(self, name: str, points: ArrayLike, colors: ArrayLike) -> None:
        self._add(
            name,
            "segments",
            ORIGIN,
            IDENTITY_WXYZ,
            points=np.asarray(points, float),
            colors=np.asarray(colors, int),
        )

    def add_label(self, name: str, text: str, *, position: ArrayLike = ORIGIN) -> None:
        self._add(name, "label", position, IDENTITY_WXYZ, text=text)

    def set_pose(self, name: str, position: ArrayLike, wxyz: ArrayLike) -> None:
        node = self[name]
        node.position = np.asarray(position, float).copy()
        node.wxyz = np.asarray(wxyz, float).copy()
        node.updates += 1

    def set_visible(self, name: str, visible: bool) -> None:
        node = self[name]
        node.visible = bool(visible)
        node.updates += 1

    def set_props(self, name: str, **props: Any) -> None:
        node = self[name]
        node.props.update(props)
        node.updates += 1

    def remove(self, name: str) -> None:
        prefix = name.rstrip("/") + "/"
        for n in [n for n in self.nodes if n == name or n.startswith(prefix)]:
            del self.nodes[n]

    def atomic(self) -> contextlib.AbstractContextManager[None]:
        return contextlib.nullcontext()


@dataclass
class Widget:
    """One in-memory GUI widget: its kind, label, folder, properties and callback."""

    kind: str
    label: str
    folder: str
    props: dict[str, Any] = field(default_factory=dict)
    callback: Callable[..., None] | None = None


class MemoryGui:
    """GUI widgets held in a dict: key -> `Widget`; `click` and `change` play the operator."""

    def __init__(self) -> None:
        self.widgets: dict[str, Widget] = {}
        self.modals: dict[str, tuple[str, str]] = {}  # key -> (title, content) while open
        self.modal_buttons: dict[str, dict[str, Callable[[], None]]] = {}
        self._folders: list[str] = []

    def __getitem__(self, key: str) -> Widget:
        try:
            return self.widgets[key]
        except KeyError:
            raise SceneError(f"no GUI widget {key!r}") from None

    def __contains__(self, key: str) -> bool:
        return key in self.widgets

    # -- the operator
    def click(self, key: str) -> None:
        w = self[key]
        if w.kind != "button" or w.callback is None:
            raise SceneError(f"GUI widget {key!r} is a {w.kind}, not a button")
        if not w.props.get("disabled", False):
            w.callback()

    def change(self, key: str, value: Any) -> None:
        w = self[key]
        if w.kind not in ("slider", "dropdown") or w.callback is None:
            raise SceneError(f"GUI widget {key!r} is a {w.kind}, not an input")
        w.props["value"] = value
        w.callback(value)

    # -- GuiBackend
    @contextlib.contextmanager
    def folder(self, label: str, key: str | None = None) -> Iterator[None]:
        if key is not None:
            self._add(key, "folder", label, None)
        self._folders.append(label)
        try:
            yield
        finally:
            self._folders.pop()

    def _add(
        self, key: str, kind: str, label: str, cb: Callable[..., None] | None, **props: Any
    ) -> None:
        self.widgets[key] = Widget(kind, label, "/".join(self._folders), props, cb)

    def add_button(
        self, key: str, label: str, *, on_click: Callable[[], None], color: str | None = None
    ) -> None:
        self._add(key, "button", label, on_click, color=color)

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
    ) -> None:
        self._add(key, "slider", label, on_change, low=low, high=high, step=step, value=value)

    def add_dropdown(
        self,
        key: str,
        label: str,
        *,
        options: tuple[str, ...],
        value: str,
        on_change: Callable[[str], None],
    ) -> None:
        self._add(key, "dropdown", label, on_change, options=tuple(options), value=value)

    def add_markdown(self, key: str, content: str) -> None:
        self._add(key, "markdown", "", None, content=content)

    def add_progress(self, key: str, value: float, *, color: str | None = None) -> None:
        self._add(key, "progress", "", None, value=float(value), color=color)

    def add_image(self, key: str, image: np.ndarray, *, label: str | None = None) -> None:
        self._add(key, "image", label or "", None, image=np.asarray(image))

    def set(self, key: str, **props: Any) -> None:
        self[key].props.update(props)

    def value(self, key: str) -> Any:
        return self[key].props.get("value")

    def show_modal(
        self,
        key: str,
        title: str,
        content: str,
        *,
        buttons: Sequence[tuple[str, Callable[[], None]]] = (),
    ) -> None:
        self.modals[key] = (title, content)
        self.modal_buttons[key] = dict(buttons)

    def close_modal(self, key: str) -> None:
        self.modals.pop(key, None)
        self.modal_buttons.pop(key, None)

    def click_modal(self, key: str, label: str) -> None:
        """Press the button `label` of the open window `key`."""
        try:
            fn = self.modal_buttons[key][label]
        except KeyError:
            raise SceneError(f"no button {label!r} in an open window {key!r}") from None
        fn()
