"""`SceneBackend` and `GuiBackend` on a running `viser.ViserServer` (viser >= 1.0).

Each method maps to one viser call; the handles are kept by name/key so that updates are
property assignments (`handle.position = ...`), which viser turns into small messages.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from unsnap.viz.backend import IDENTITY_WXYZ, ORIGIN, RGB, SceneError


def _u8(colors: ArrayLike) -> np.ndarray:
    return np.clip(np.asarray(colors), 0, 255).astype(np.uint8)


class ViserScene:
    """The scene of a viser server, addressed by node name."""

    def __init__(self, server: Any) -> None:
        self._server = server
        self._scene = server.scene
        self._handles: dict[str, Any] = {}

    def _keep(self, name: str, handle: Any) -> None:
        self._handles[name] = handle

    def _get(self, name: str) -> Any:
        try:
            return self._handles[name]
        except KeyError:
            raise SceneError(f"no scene node {name!r}") from None

    def add_frame(
        self,
        name: str,
        *,
        axes: bool = False,
        axes_length: float = 0.1,
        position: ArrayLike = ORIGIN,
        wxyz: ArrayLike = IDENTITY_WXYZ,
    ) -> None:
        h = self._scene.add_frame(
            name,
            show_axes=axes,
            axes_length=axes_length,
            axes_radius=axes_length * 0.05,
            origin_radius=axes_length * 0.08,
            position=np.asarray(position, float),
            wxyz=np.asarray(wxyz, float),
        )
        self._keep(name, h)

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
        h = self._scene.add_mesh_simple(
            name,
            np.asarray(vertices, np.float32),
            np.asarray(faces, np.uint32),
            color=tuple(int(c) for c in color),
            opacity=opacity,
            # A translucent shell must not hide what is inside it from either side.
            side="double" if opacity is not None else "front",
            flat_shading=True,
            position=np.asarray(position, float),
            wxyz=np.asarray(wxyz, float),
        )
        self._keep(name, h)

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
        h = self._scene.add_batched_meshes_simple(
            name,
            np.asarray(vertices, np.float32),
            np.asarray(faces, np.uint32),
            batched_wxyzs=np.asarray(wxyzs, np.float32).reshape(-1, 4),
            batched_positions=np.asarray(positions, np.float32).reshape(-1, 3),
            batched_scales=np.asarray(scales, np.float32).reshape(-1, 3),
            batched_colors=_u8(colors),
            opacity=opacity,
            flat_shading=True,
            lod="off",
            cast_shadow=False,
            receive_shadow=False,
        )
        self._keep(name, h)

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
        h = self._scene.add_arrows(
            name,
            np.asarray(points, np.float32).reshape(-1, 2, 3),
            _u8(colors),
            shaft_radius=shaft_radius,
            head_radius=head_radius,
            head_length=head_length,
        )
        self._keep(name, h)

    def add_points(
        self, name: str, points: ArrayLike, colors: ArrayLike, *, point_size: float
    ) -> None:
        h = self._scene.add_point_cloud(
            name,
            np.asarray(points, np.float32).reshape(-1, 3),
            _u8(colors),
            point_size=point_size,
            point_shape="circle",
            precision="float32",
        )
        self._keep(name, h)

    def add_segments(self, name: str, points: ArrayLike, colors: ArrayLike) -> None:
        h = self._scene.add_line_segments(
            name,
            np.asarray(points, np.float32).reshape(-1, 2, 3),
            _u8(colors),
            thickness=2.0,
            thickness_units="screen",
        )
        self._keep(name, h)

    def add_label(self, name: str, text: str, *, position: ArrayLike = ORIGIN) -> None:
        h = self._scene.add_label(
            name, text, position=np.asarray(position, float), font_screen_scale=0.8
        )
        self._keep(name, h)

    def set_pose(self, name: str, position: ArrayLike, wxyz: ArrayLike) -> None:
        h = self._get(name)
        h.position = np.asarray(position, float)
        h.wxyz = np.asarray(wxyz, float)

    def set_visible(self, name: str, visible: bool) -> None:
        self._get(name).visible = bool(visible)

    def set_props(self, name: str, **props: Any) -> None:
        h = self._get(name)
        for key, value in props.items():
            if key in ("colors", "batched_colors"):
                value = _u8(value)
            elif key in ("points", "batched_positions", "batched_wxyzs", "batched_scales"):
                value = np.asarray(value, np.float32)
            setattr(h, key, value)

    def remove(self, name: str) -> None:
        prefix = name.rstrip("/") + "/"
        removed: list[str] = []
        for n in sorted((n for n in self._handles if n == name or n.startswith(prefix)), key=len):
            h = self._handles.pop(n)
            # viser removes a node's children with it; removing them again only warns.
            if not any(n.startswith(r + "/") for r in removed):
                h.remove()
                removed.append(n)

    def atomic(self) -> contextlib.AbstractContextManager[None]:
        ctx: contextlib.AbstractContextManager[None] = self._server.atomic()
        return ctx


class ViserGui:
    """The GUI panel of a viser server, addressed by widget key.

    Callbacks run in viser's threads; they must only enqueue work (see `controls`).
    """

    def __init__(self, server: Any) -> None:
        self._gui = server.gui
        self._handles: dict[str, Any] = {}
        self._modals: dict[str, Any] = {}

    def _get(self, key: str) -> Any:
        try:
            return self._handles[key]
        except KeyError:
            raise SceneError(f"no GUI widget {key!r}") from None

    @contextlib.contextmanager
    def folder(self, label: str, key: str | None = None) -> Iterator[None]:
        """Widgets added inside go into a folder; with `key` it can be hidden by `set`."""
        with self._gui.add_folder(label) as h:
            if key is not None:
                self._handles[key] = h
            yield

    def add_button(
        self, key: str, label: str, *, on_click: Callable[[], None], color: str | None = None
    ) -> None:
        h = self._gui.add_button(label, color=color)
        h.on_click(lambda _event: on_click())
        self._handles[key] = h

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
        h = self._gui.add_slider(label, float(low), float(high), float(step), float(value))
        h.on_update(lambda event: on_change(float(event.target.value)))
        self._handles[key] = h

    def add_dropdown(
        self,
        key: str,
        label: str,
        *,
        options: tuple[str, ...],
        value: str,
        on_change: Callable[[str], None],
    ) -> None:
        h = self._gui.add_dropdown(label, tuple(options), initial_value=value)
        h.on_update(lambda event: on_change(str(event.target.value)))
        self._handles[key] = h

    def add_markdown(self, key: str, content: str) -> None:
        self._handles[key] = self._gui.add_markdown(content)

    def add_progress(self, key: str, value: float, *, color: str | None = None) -> None:
        self._handles[key] = self._gui.add_progress_bar(float(value), color=color)

    def add_image(self, key: str, image: np.ndarray, *, label: str | None = None) -> None:
        self._handles[key] = self._gui.add_image(image, label=label, format="jpeg", jpeg_quality=80)

    def set(self, key: str, **props: Any) -> None:
        h = self._get(key)
        for name, value in props.items():
            setattr(h, name, value)

    def value(self, key: str) -> Any:
        return self._get(key).value

    def show_modal(
        self,
        key: str,
        title: str,
        content: str,
        *,
        buttons: Sequence[tuple[str, Callable[[], None]]] = (),
    ) -> None:
        self.close_modal(key)
        modal = self._gui.add_modal(title)
        with modal:
            self._gui.add_markdown(content)
            for label, on_click in buttons:
                b = self._gui.add_button(label)
                b.on_click(lambda _event, fn=on_click: fn())
        self._modals[key] = modal

    def close_modal(self, key: str) -> None:
        modal = self._modals.pop(key, None)
        if modal is not None:
            modal.close()
