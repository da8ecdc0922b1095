"""Recorded RGB-D sequences on disk: the writer behind `unsnap record-camera` and a camera
source that plays them back.

Format (version 1) of a recording folder::

    camera.yaml     format: unsnap-rgbd-recording, version: 1,
                    intrinsics: {width, height, fx, fy, cx, cy, model, coeffs},
                    depth_unit_m: 0.001, color_encoding: png | jpg, has_depth: true | false,
                    frame_count: N (written when the writer closes)
    frames.csv      header "index,timestamp_s,color,depth"; one row per frame, the timestamp
                    [s] written with Python's repr (round-trips exactly), file names relative
                    to the folder, depth empty for a colour-only recording
    color/000000.png   8-bit colour (PNG lossless; JPEG lossy, smaller)
    depth/000000.png   16-bit single-channel PNG, depth along the optical axis in units of
                       depth_unit_m (millimetres by default); 0 means no depth

PNG colour and depth on the millimetre grid round-trip exactly. Depth is rounded to the
nearest unit; depths that are not finite, not positive or beyond 65535 units become 0.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml
from numpy.typing import NDArray

from unsnap.errors import ConfigError, UnsnapError, check_range
from unsnap.perception.camera import CameraSource
from unsnap.perception.closing import ClosesOnExit
from unsnap.perception.frame import CameraFrame, FrameError
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.validation import read_yaml_mapping

FORMAT_NAME = "unsnap-rgbd-recording"
FORMAT_VERSION = 1
META_FILE = "camera.yaml"
INDEX_FILE = "frames.csv"
_INDEX_HEADER = ["index", "timestamp_s", "color", "depth"]
_ENCODINGS = {"png": ".png", "jpg": ".jpg"}
_UINT16_MAX = 65535


def depth_to_units(depth_m: NDArray[np.floating], unit_m: float) -> NDArray[np.uint16]:
    """(h, w) depth [m] -> uint16 in `unit_m`; holes, non-finite and out-of-range -> 0."""
    with np.errstate(invalid="ignore", over="ignore"):
        q = np.rint(depth_m.astype(np.float64) / unit_m)
    bad = ~np.isfinite(q) | (q <= 0) | (q > _UINT16_MAX)
    q[bad] = 0
    return q.astype(np.uint16)


def units_to_depth(raw: NDArray[np.uint16], unit_m: float) -> NDArray[np.float32]:
    """uint16 depth in `unit_m` -> float32 [m] (0 stays 0: no depth)."""
    return raw.astype(np.float32) * np.float32(unit_m)


class RecordingWriter(ClosesOnExit):
    """Write `CameraFrame`s to a recording folder (see the module docstring for the format).

    Args:
        path: folder to create; must be empty or absent unless `overwrite`.
        intrinsics: of every frame to be written.
        has_depth: store depth images (frames must then carry depth).
        color_encoding: ``png`` (lossless, default) or ``jpg``.
        jpeg_quality: 1-100, for ``jpg``.
        depth_unit_m: depth quantum [m], default 1 mm.
    """

    def __init__(
        self,
        path: str | Path,
        intrinsics: CameraIntrinsics,
        *,
        has_depth: bool = True,
        color_encoding: str = "png",
        jpeg_quality: int = 95,
        depth_unit_m: float = 0.001,
        overwrite: bool = False,
    ) -> None:
        if color_encoding not in _ENCODINGS:
            raise ConfigError(
                f"must be one of {sorted(_ENCODINGS)}, got {color_encoding!r}",
                field="color_encoding",
            )
        self.jpeg_quality = int(check_range(jpeg_quality, field="jpeg_quality", low=1, high=100))
        self.depth_unit_m = check_range(
            depth_unit_m, field="depth_unit_m", low=1e-6, high=0.1, unit="m"
        )
        self.path = Path(path)
        if self.path.exists() and any(self.path.iterdir()) and not overwrite:
            raise ConfigError(
                "folder exists and is not empty (pass overwrite=True)", source=str(self.path)
            )
        (self.path / "color").mkdir(parents=True, exist_ok=True)
        if has_depth:
            (self.path / "depth").mkdir(exist_ok=True)
        self.intrinsics = intrinsics
        self.has_depth = has_depth
        self.color_encoding = color_encoding
        self.count = 0
        self._closed = False
        self._index = open(self.path / INDEX_FILE, "w", newline="", encoding="utf-8")  # noqa: SIM115
        self._csv = csv.writer(self._index)
        self._csv.writerow(_INDEX_HEADER)
        self._write_meta(frame_count=None)

    def _write_meta(self, frame_count: int | None) -> None:
        meta: dict[str, Any] = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "intrinsics": self.intrinsics.to_dict(),
            "depth_unit_m": self.depth_unit_m,
            "color_encoding": self.color_encoding,
            "has_depth": self.has_depth,
            "frame_count": frame_count,
        }
        (self.path / META_FILE).write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")

    def write(self, frame: CameraFrame) -> None:
        """Append one frame (its intrinsics must equal the recording's)."""
        if self._closed:
            raise UnsnapError("write() on a closed RecordingWriter")
        if frame.intrinsics != self.intrinsics:
            raise FrameError("frame intrinsics differ from the recording's")
        if self.has_depth and frame.depth_m is None:
            raise FrameError("this recording stores depth but the frame has none")
        i = self.count
        color_name = f"color/{i:06d}{_ENCODINGS[self.color_encoding]}"
        bgr = cv2.cvtColor(frame.color, cv2.COLOR_RGB2BGR)
        params = (
            [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality] if self.color_encoding == "jpg" else []
        )
        if not cv2.imwrite(str(self.path / color_name), bgr, params):
            raise UnsnapError(f"could not write {self.path / color_name}")
        depth_name = ""
        if self.has_depth and frame.depth_m is not None:
            depth_name = f"depth/{i:06d}.png"
            raw = depth_to_units(frame.depth_m, self.depth_unit_m)
            if not cv2.imwrite(str(self.path / depth_name), raw):
                raise UnsnapError(f"could not write {self.path / depth_name}")
        self._csv.writerow([i, repr(float(frame.timestamp_s)), color_name, depth_name])
        self.count += 1

    def close(self) -> None:
        """Finish the index and record the frame count. Safe to call twice."""
        if not self._closed:
            self._closed = True
            self._index.close()
            self._write_meta(frame_count=self.count)


class RecordedCamera(CameraSource):
    """Play back a recording folder as a camera source.

    Args:
        path: the recording folder.
        loop: start again after the last frame; timestamps keep increasing (each pass is
            shifted by the recording's length plus one median frame period).
        realtime: sleep so frames come out at the recorded pace (for live-like replays).
        clock: the clock [s] that pace follows (default: the wall clock); give a simulation's
            clock to replay at the pace of simulated time however fast the machine runs it.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        loop: bool = False,
        realtime: bool = False,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__()
        self.path = Path(path)
        self.loop = loop
        self.realtime = realtime
        self.clock = clock
        meta_path = self.path / META_FILE
        meta = read_yaml_mapping(meta_path)
        src = str(meta_path)
        if meta.get("format") != FORMAT_NAME:
            raise ConfigError(
                f"expected {FORMAT_NAME!r}, got {meta.get('format')!r}", source=src, field="format"
            )
        if meta.get("version") != FORMAT_VERSION:
            raise ConfigError(
                f"unsupported version {meta.get('version')!r}; this reader reads {FORMAT_VERSION}",
                source=src,
                field="version",
            )
        self._intrinsics = CameraIntrinsics.from_dict(meta.get("intrinsics"), source=src)
        self.depth_unit_m = check_range(
            meta.get("depth_unit_m", 0.001),
            field="depth_unit_m",
            low=1e-6,
            high=0.1,
            unit="m",
            source=src,
        )
        self.has_depth = bool(meta.get("has_depth", True))
        self._rows = self._read_index()
        if not self._rows:
            raise ConfigError("the recording has no frames", source=str(self.path / INDEX_FILE))
        ts = [t for t, _, _ in self._rows]
        period = float(np.median(np.diff(ts))) if len(ts) > 1 else 1.0 / 30.0
        self._loop_length_s = ts[-1] - ts[0] + max(period, 1e-6)
        self._next = 0
        self._pass = 0
        self._t0 = 0.0

    def _read_index(self) -> list[tuple[float, str, str]]:
        idx = self.path / INDEX_FILE
        src = str(idx)
        try:
            with open(idx, newline="", encoding="utf-8") as f:
                reader = csv.reader(f)
                header = next(reader, None)
                if header != _INDEX_HEADER:
                    raise ConfigError(
                        f"header must be {','.join(_INDEX_HEADER)}", source=src, field="header"
                    )
                rows = []
                for line_no, row in enumerate(reader, start=2):
                    if len(row) != 4:
                        raise ConfigError("expected 4 columns", source=src, field=f"line {line_no}")
                    try:
                        t = float(row[1])
                    except ValueError:
                        raise ConfigError(
                            f"timestamp_s {row[1]!r} is not a number",
                            source=src,
                            field=f"line {line_no}",
                        ) from None
                    if not math.isfinite(t):
                        raise ConfigError(
                            "timestamp_s must be finite", source=src, field=f"line {line_no}"
                        )
                    if self.has_depth and not row[3]:
                        raise ConfigError(
                            "depth file missing in a recording with depth",
                            source=src,
                            field=f"line {line_no}",
                        )
                    rows.append((t, row[2], row[3]))
        except FileNotFoundError:
            raise ConfigError("file not found", source=src) from None
        return rows

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    def _start(self) -> None:
        self._next = 0
        self._pass = 0
        self._t0 = self.clock()

    def _stop(self) -> None:
        pass

    def _load(self, name: str, flags: int) -> NDArray[Any]:
        img = cv2.imread(str(self.path / name), flags)
        if img is None:
            raise ConfigError("missing or unreadable image", source=str(self.path / name))
        return img

    def _read(self) -> CameraFrame | None:
        if self._next >= len(self._rows):
            if not self.loop:
                return None
            self._next = 0
            self._pass += 1
        t, color_name, depth_name = self._rows[self._next]
        self._next += 1
        t_out = t + self._pass * self._loop_length_s
        if self.realtime:
            due = self._t0 + (t_out - self._rows[0][0])
            while (wait := due - self.clock()) > 0:
                # Another clock may run at any pace: look at it again every 2 ms.
                time.sleep(wait if self.clock is time.monotonic else min(wait, 0.002))
        color: NDArray[np.uint8] = np.ascontiguousarray(
            cv2.cvtColor(self._load(color_name, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB),
            dtype=np.uint8,
        )
        depth = None
        if self.has_depth:
            raw = self._load(depth_name, cv2.IMREAD_UNCHANGED)
            if raw.dtype != np.uint16 or raw.ndim != 2:
                raise ConfigError(
                    f"expected a 16-bit single-channel PNG, got {raw.dtype} {raw.shape}",
                    source=str(self.path / depth_name),
                )
            depth = units_to_depth(raw, self.depth_unit_m)
        try:
            return CameraFrame(
                timestamp_s=t_out, color=color, depth_m=depth, intrinsics=self._intrinsics
            )
        except FrameError as e:
            raise ConfigError(str(e), source=str(self.path / color_name)) from None
