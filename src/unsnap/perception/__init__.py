"""Perception: camera sources (RealSense, Orbbec, webcam, recordings, MuJoCo render), hand
tracking from RGB-D (MediaPipe landmarks -> robust 3D keypoints -> the paper's hand frame
-> One Euro filter) and camera-to-world calibration.

Import the pieces from their modules; this package imports nothing heavy (no MediaPipe,
no MuJoCo, no camera SDK) until they are used.
"""
