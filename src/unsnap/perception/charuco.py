"""A printed ChArUco board (OpenCV `cv2.aruco`): its definition, an image to print, and its
pose in the camera from one image.

Board frame: origin at the board's top-left outer chessboard corner as printed, x along the
`squares_x` direction (right on the print), y along `squares_y` (down on the print),
z = x cross y, into the board. Measure T_world_board where the board lies to calibrate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from unsnap.perception.intrinsics import CameraIntrinsics

F64 = NDArray[np.float64]

DICTIONARIES = tuple(
    name for name in dir(cv2.aruco) if name.startswith("DICT_") and name.upper() == name
)


class CharucoBoardConfig(BaseModel):
    """ChArUco board geometry; lengths as printed (measure the print) [m]."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    squares_x: int = Field(default=7, ge=3, le=40)
    squares_y: int = Field(default=5, ge=3, le=40)
    square_length_m: float = Field(default=0.04, gt=0.0, le=1.0)
    marker_length_m: float = Field(default=0.03, gt=0.0, le=1.0)
    dictionary: str = "DICT_5X5_100"

    @model_validator(mode="after")
    def _check(self) -> CharucoBoardConfig:
        if self.marker_length_m >= self.square_length_m:
            raise ValueError(
                f"marker_length_m ({self.marker_length_m}) must be smaller than square_length_m "
                f"({self.square_length_m})"
            )
        if self.dictionary not in DICTIONARIES:
            raise ValueError(
                f"unknown ArUco dictionary {self.dictionary!r}; e.g. DICT_4X4_50, DICT_5X5_100"
            )
        markers = (self.squares_x * self.squares_y) // 2
        size = (
            int(self.dictionary.split("_")[-1])
            if self.dictionary.split("_")[-1].isdigit()
            else None
        )
        if size is not None and markers > size:
            raise ValueError(f"the board needs {markers} markers but {self.dictionary} has {size}")
        return self

    @property
    def size_m(self) -> tuple[float, float]:
        """Printed board size (width, height) [m]."""
        return self.squares_x * self.square_length_m, self.squares_y * self.square_length_m


def make_board(config: CharucoBoardConfig) -> Any:
    """The `cv2.aruco.CharucoBoard` for `config`."""
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, config.dictionary))
    return cv2.aruco.CharucoBoard(
        (config.squares_x, config.squares_y),
        config.square_length_m,
        config.marker_length_m,
        dictionary,
    )


def render_board(
    config: CharucoBoardConfig, *, pixels_per_square: int = 100, margin_px: int = 0
) -> NDArray[np.uint8]:
    """(h, w) uint8 image of the board to print (add `margin_px` of white around it)."""
    board = make_board(config)
    w = config.squares_x * pixels_per_square + 2 * margin_px
    h = config.squares_y * pixels_per_square + 2 * margin_px
    img: NDArray[np.uint8] = board.generateImage((w, h), marginSize=margin_px, borderBits=1)
    return img


@dataclass(frozen=True)
class BoardObservation:
    """T_cam_board: (4, 4) board pose in the camera frame. corner_ids: (k,) ChArUco corners
    used. reprojection_rms_px: of those corners after the fit [px]. corners_board: (k, 3)
    and corners_cam: (k, 3) the same corners in the board and camera frames [m]."""

    T_cam_board: F64
    corner_ids: NDArray[np.int32]
    reprojection_rms_px: float
    corners_board: F64
    corners_cam: F64


def detect_board(
    image: NDArray[np.uint8],
    intrinsics: CameraIntrinsics,
    config: CharucoBoardConfig,
    *,
    min_corners: int = 6,
) -> BoardObservation | None:
    """The board's pose from one (h, w, 3) RGB or (h, w) grey image, or None if fewer than
    `min_corners` ChArUco corners are found."""
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
    board = make_board(config)
    detector = cv2.aruco.CharucoDetector(board)
    corners, ids, _, _ = detector.detectBoard(gray)
    if ids is None or len(ids) < min_corners:
        return None
    obj, img = board.matchImagePoints(corners, ids)
    obj = obj.reshape(-1, 3).astype(np.float64)
    img = img.reshape(-1, 2).astype(np.float64)
    K, dist = intrinsics.K, intrinsics.opencv_distortion
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            return None
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))
    R, _ = cv2.Rodrigues(rvec)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = tvec.reshape(3)
    return BoardObservation(
        T_cam_board=T,
        corner_ids=ids.reshape(-1).astype(np.int32),
        reprojection_rms_px=rms,
        corners_board=obj,
        corners_cam=obj @ R.T + T[:3, 3],
    )
