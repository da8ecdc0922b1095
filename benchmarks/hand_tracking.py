"""Hand tracking speed and noise at 640x480.

1. speed: MediaPipe Hands alone vs the whole pipeline (landmarks + depth + hand frame +
   filter + grip) on the same frames, interleaved frame by frame so both see the same load;
   per-frame medians, their ratio, the pipeline's own added time (measured inside the
   tracker) and the frame rate. By default pinned to one CPU core.
2. noise (--noise): the wrist position and hand orientation jitter of the pipeline on a
   still hand (a real photo, re-noised each frame: sensor noise on the colour image and a
   new depth-noise draw), raw and after the One Euro filter; the filter's lag on a 0.3 m/s
   ramp and its 90 % step-response time. These figures back the constants in
   `unsnap.perception.noise_model`. --recording DIR measures the same on a recording of a
   real still hand (`unsnap record-camera`), which is what a real camera adds.

Frames: Debian opencv-doc's handDst.jpg and handSrc.jpg (zoomed out so its wrist is in
view) with synthetic aligned depth (`unsnap.perception.synthetic_hand.photo_depth`).

Run: python benchmarks/hand_tracking.py [--frames 150] [--cores 1] [--noise] [--recording DIR]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from unsnap.geometry.se3 import matrix_to_quat, quat_angle
from unsnap.perception.config import FilterConfig, HandTrackerConfig
from unsnap.perception.frame import CameraFrame
from unsnap.perception.hand_tracker import HandTracker
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.one_euro import OneEuroFilter
from unsnap.perception.synthetic_hand import photo_depth, zoom_out

PHOTOS = Path("/usr/share/doc/opencv-doc/opencv4/html")
K = CameraIntrinsics(width=640, height=480, fx=1400.0, fy=1400.0, cx=319.5, cy=239.5)
FPS = 30.0


def _photos() -> list[tuple[np.ndarray, float]]:
    out = []
    for name, scale in (("handDst.jpg", 1.0), ("handSrc.jpg", 0.8)):
        bgr = cv2.imread(str(PHOTOS / name))
        if bgr is None:
            sys.exit(f"{PHOTOS / name} missing: apt-get install opencv-doc")
        rgb = np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
        out.append((zoom_out(rgb, scale) if scale != 1 else rgb, 0.45 / scale))
    return out


def _frames(n: int, seed: int = 0) -> list[CameraFrame]:
    """`n` frames alternating between the photos in runs of 30 (so MediaPipe both tracks
    and re-detects), each with fresh colour noise (sigma 2 grey levels) and depth noise."""
    rng = np.random.default_rng(seed)
    photos = _photos()
    frames = []
    for i in range(n):
        rgb, z = photos[(i // 30) % len(photos)]
        noisy = np.clip(
            rgb.astype(np.int16) + rng.normal(0, 2.0, rgb.shape).astype(np.int16), 0, 255
        )
        depth = photo_depth(rgb, hand_depth_m=z, rng=rng)
        frames.append(
            CameraFrame(
                timestamp_s=i / FPS, color=noisy.astype(np.uint8), depth_m=depth, intrinsics=K
            )
        )
    return frames


def speed(n: int) -> None:
    from mediapipe.python.solutions import hands as mp_hands

    frames = _frames(n)
    cfg = HandTrackerConfig()
    c = cfg.landmarks
    mp = mp_hands.Hands(
        static_image_mode=False,
        max_num_hands=c.max_num_hands,
        model_complexity=c.model_complexity,
        min_detection_confidence=c.min_detection_confidence,
        min_tracking_confidence=c.min_tracking_confidence,
    )
    tracker = HandTracker(cfg)
    for f in frames[:5]:  # warm up both graphs
        mp.process(f.color)
        tracker.process(f)
    t_mp, t_pipe, t_added, statuses = [], [], [], []
    for f in frames:
        t0 = time.perf_counter()
        mp.process(f.color)
        t1 = time.perf_counter()
        res = tracker.process(f)
        t2 = time.perf_counter()
        t_mp.append(t1 - t0)
        t_pipe.append(t2 - t1)
        t_added.append(res.timings_s["pose"])
        statuses.append(res.status)
    mp.close()
    tracker.close()
    a, b, d = (np.array(x) * 1e3 for x in (t_mp, t_pipe, t_added))
    ok = statuses.count("ok") / len(statuses)
    print(
        f"hand tracking speed, {n} frames of 640x480, {len(os.sched_getaffinity(0))} core(s), poses on {ok:.0%}"
    )
    print(
        f"  MediaPipe alone      median {np.median(a):6.2f} ms  mean {a.mean():6.2f} ms  p95 {np.percentile(a, 95):6.2f} ms"
    )
    print(
        f"  whole pipeline       median {np.median(b):6.2f} ms  mean {b.mean():6.2f} ms  p95 {np.percentile(b, 95):6.2f} ms"
    )
    print(
        f"  added by pipeline    median {np.median(d):6.3f} ms  mean {d.mean():6.3f} ms  (measured inside the tracker)"
    )
    print(f"  ratio pipeline / MediaPipe (medians)          {np.median(b) / np.median(a):6.3f}")
    print(
        f"  ratio (MediaPipe + added) / MediaPipe (medians) {1 + np.median(d) / np.median(a):6.3f}  (target <= 1.10)"
    )
    print(
        f"  pipeline frame rate  {1e3 / np.median(b):6.1f} fps median, {1e3 / b.mean():6.1f} fps mean  (target >= 30)"
    )


def _jitter(poses: list) -> tuple[np.ndarray, float]:
    P = np.array([p[:3, 3] for p in poses])
    qs = [matrix_to_quat(p[:3, :3]) for p in poses]
    q_mean = qs[len(qs) // 2]
    ang = np.array([quat_angle(q, q_mean) for q in qs])
    return P.std(axis=0), float(np.sqrt(np.mean(ang**2)))


def _still_frames(n: int, color_noise: float, seed: int = 1) -> list[CameraFrame]:
    rng = np.random.default_rng(seed)
    rgb, z = _photos()[0]
    out = []
    for i in range(n):
        noisy = np.clip(
            rgb.astype(np.int16) + rng.normal(0, color_noise, rgb.shape).astype(np.int16), 0, 255
        )
        depth = photo_depth(rgb, hand_depth_m=z, rng=rng)
        out.append(
            CameraFrame(
                timestamp_s=i / FPS, color=noisy.astype(np.uint8), depth_m=depth, intrinsics=K
            )
        )
    return out


def noise(frames: list[CameraFrame], label: str) -> None:
    tracker = HandTracker(HandTrackerConfig())
    raw, filt, uv, lat = [], [], [], []
    for i, f in enumerate(frames):
        t0 = time.perf_counter()
        res = tracker.process(f)
        lat.append(time.perf_counter() - t0)
        if res.pose is not None and i >= 10:
            raw.append(res.pose.T_cam_hand_raw)
            filt.append(res.pose.T_cam_hand)
            uv.append(res.hands[0].landmarks.uv[0])
    tracker.close()
    if len(raw) < 10:
        print(f"{label}: too few poses ({len(raw)}) to measure noise")
        return
    sr, ar = _jitter(raw)
    sf, af = _jitter(filt)
    su = np.array(uv).std(axis=0)
    lat_ms = np.array(lat[10:]) * 1e3
    z = float(np.median([p[2, 3] for p in raw]))
    print(f"hand tracking noise, still hand, {label}: {len(raw)} poses, wrist at {z:.2f} m")
    print(f"  wrist pixel std (MediaPipe)  u {su[0]:5.2f}  v {su[1]:5.2f} px")
    print(
        f"  wrist std raw       x {sr[0] * 1e3:5.2f}  y {sr[1] * 1e3:5.2f}  z {sr[2] * 1e3:5.2f} mm   orientation rms {math.degrees(ar):5.2f} deg"
    )
    print(
        f"  wrist std filtered  x {sf[0] * 1e3:5.2f}  y {sf[1] * 1e3:5.2f}  z {sf[2] * 1e3:5.2f} mm   orientation rms {math.degrees(af):5.2f} deg"
    )
    print(
        f"  processing latency per frame  median {np.median(lat_ms):5.2f} ms  p95 {np.percentile(lat_ms, 95):5.2f} ms"
    )


def filter_lag() -> None:
    from unsnap.geometry.se3 import quat_from_axis_angle
    from unsnap.perception.one_euro import OneEuroQuaternionFilter

    pos, rot = FilterConfig().position, FilterConfig().orientation
    t = np.arange(120) / FPS
    print(
        f"One Euro filter lag at {FPS:.0f} fps (defaults: position {pos.min_cutoff_hz} Hz / beta {pos.beta} s/m, "
        f"orientation {rot.min_cutoff_hz} Hz / beta {rot.beta} s/rad)"
    )
    for v in (0.1, 0.3, 1.0):
        f = OneEuroFilter(pos)
        out = [f(ti, [v * ti, 0.0, 0.0])[0] for ti in t]
        lag = v * t[-1] - out[-1]
        print(f"  position ramp {v:4.1f} m/s: lag {lag * 1e3:5.1f} mm = {lag / v * 1e3:5.1f} ms")
    for w in (0.5, 2.0):
        fq = OneEuroQuaternionFilter(rot)
        for ti in t:
            q = fq(ti, quat_from_axis_angle([0, 0, 1], w * ti))
        lag = quat_angle(q, quat_from_axis_angle([0, 0, 1], w * t[-1]))
        print(
            f"  rotation ramp {w:4.1f} rad/s: lag {math.degrees(lag):5.2f} deg = {lag / w * 1e3:5.1f} ms"
        )
    f = OneEuroFilter(pos)
    f(0.0, [0.0])
    t90 = next(k / FPS for k in range(1, 300) if f(k / FPS, [0.1])[0] >= 0.09)
    print(f"  10 cm position step: 90 % after {t90 * 1e3:5.0f} ms")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument(
        "--cores", type=int, default=1, help="pin to this many CPU cores (0 = no pinning)"
    )
    ap.add_argument(
        "--noise", action="store_true", help="also measure jitter, latency and filter lag"
    )
    ap.add_argument(
        "--recording", type=Path, help="measure noise on this recording of a still hand too"
    )
    args = ap.parse_args()
    if args.cores > 0:
        os.sched_setaffinity(0, set(sorted(os.sched_getaffinity(0))[: args.cores]))
    speed(args.frames)
    if args.noise:
        for sigma in (2.0, 6.0):
            noise(
                _still_frames(args.frames, sigma),
                f"photo + colour noise {sigma:g}/255 + depth noise 2 mm",
            )
        filter_lag()
    if args.recording is not None:
        from unsnap.perception.sources.recorded import RecordedCamera

        with RecordedCamera(args.recording) as cam:
            noise(list(cam.frames()), f"recording {args.recording}")


if __name__ == "__main__":
    main()
