# SPDX-License-Identifier: GPL-3.0-or-later
"""The camera matrices an EXR header carries, in OpenEXR's standard
attributes (ImfStandardAttributes.h), so compositing and tracking tools can
rebuild the camera:

- ``worldToCamera`` takes world points to the renderer's camera space, which
  OpenEXR defines left-handed: +x right, +y up, +z the viewing direction
  (points in front have positive z, their planar depth).
- ``worldToNDC`` takes world points to the image plane: (0, 0) the display
  window's upper-left corner, (1, 1) its lower-right; x and y after the
  homogeneous divide, z discarded.

Both are stored as Imath stores a matrix: for row vectors (p' = p M), so the
translation is the last row."""
from __future__ import annotations

import numpy as np

# Blender's camera looks down its local -Z with +Y up; OpenEXR's looks down +z.
_FLIP_Z = np.diag([1.0, 1.0, -1.0, 1.0])
# OpenGL clip space (x right, y up, both -1..1 after the divide) to OpenEXR's
# NDC (x right, y down, both 0..1), applied before the divide.
_CLIP_TO_NDC = np.array([[0.5, 0.0, 0.0, 0.5],
                         [0.0, -0.5, 0.0, 0.5],
                         [0.0, 0.0, 1.0, 0.0],
                         [0.0, 0.0, 0.0, 1.0]])


def camera_matrices(cam_to_world: np.ndarray, projection: np.ndarray) -> dict[str, np.ndarray]:
    """``worldToCamera`` and ``worldToNDC`` (4x4 float64, row-vector layout)
    from the camera's unit-scale world matrix and its OpenGL projection (both
    for column vectors, as Blender gives them)."""
    world_to_view = np.linalg.inv(np.asarray(cam_to_world, dtype=np.float64))
    to_camera = _FLIP_Z @ world_to_view
    to_ndc = _CLIP_TO_NDC @ np.asarray(projection, dtype=np.float64) @ world_to_view
    return {"worldToCamera": to_camera.T.copy(), "worldToNDC": to_ndc.T.copy()}
