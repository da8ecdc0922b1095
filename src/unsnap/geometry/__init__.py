"""Rigid-body geometry: SE(3) and quaternion helpers (w, x, y, z order), pose distances, meshes."""
