# SPDX-License-Identifier: GPL-3.0-or-later
"""core/image_meta.py: the EXR header's camera matrices as OpenEXR defines
them, checked on a camera built from first principles (a turned, moved
camera and a symmetric frustum of known field of view)."""
from __future__ import annotations

import numpy as np

from addon.core.image_meta import camera_matrices


def _turn(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation about a unit axis."""
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _perspective(half_w: float, half_h: float, near: float = 0.1, far: float = 100.0) -> np.ndarray:
    """An OpenGL frustum whose image plane at unit depth spans +-half_w, +-half_h."""
    return np.array([[1 / half_w, 0, 0, 0], [0, 1 / half_h, 0, 0],
                     [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)], [0, 0, -1, 0]])


def _apply(row_matrix: np.ndarray, p) -> np.ndarray:
    q = np.append(np.asarray(p, dtype=np.float64), 1.0) @ row_matrix
    return q


def test_world_to_camera_puts_the_view_on_plus_z_and_world_to_ndc_spans_the_image():
    rot = _turn(np.array([0.3, -0.5, 0.8]), 1.1)
    eye = np.array([2.0, -3.0, 1.5])
    c2w = np.eye(4)
    c2w[:3, :3], c2w[:3, 3] = rot, eye
    right, up, back = rot[:, 0], rot[:, 1], rot[:, 2]  # Blender's camera looks down its -Z
    half_w, half_h = 0.6, 0.45
    m = camera_matrices(c2w, _perspective(half_w, half_h))
    to_cam, to_ndc = m["worldToCamera"], m["worldToNDC"]
    np.testing.assert_allclose(_apply(to_cam, eye), [0, 0, 0, 1], atol=1e-12)
    # a point 4 units in front, 1 right and 0.5 up: camera coordinates (1, 0.5, 4), left-handed
    p = eye - 4.0 * back + 1.0 * right + 0.5 * up
    np.testing.assert_allclose(_apply(to_cam, p), [1.0, 0.5, 4.0, 1.0], atol=1e-12)
    # the image: the axis at the centre; the frustum's upper-left edge at (0, 0), lower-right at (1, 1)
    for depth in (0.5, 3.0, 40.0):
        for (x, y), want in (((0.0, 0.0), (0.5, 0.5)), ((-half_w, half_h), (0.0, 0.0)), ((half_w, -half_h), (1.0, 1.0)),
                             ((half_w / 2, 0.0), (0.75, 0.5))):
            q = _apply(to_ndc, eye + depth * (-back + x * right + y * up))
            np.testing.assert_allclose(q[:2] / q[3], want, atol=1e-9)
    # Imath's layout: row vectors, so the translation is the last row
    assert np.allclose(to_cam[:3, 3], 0.0) and not np.allclose(to_cam[3, :3], 0.0)


def test_an_orthographic_camera_maps_affinely():
    c2w = np.eye(4)
    c2w[:3, 3] = (0.0, 0.0, 5.0)
    ortho = np.diag([1 / 2.0, 1 / 1.5, -0.02, 1.0])  # a 4 x 3 unit window
    ortho[2, 3] = -1.0
    to_ndc = camera_matrices(c2w, ortho)["worldToNDC"]
    for z in (-1.0, 2.0):
        q = _apply(to_ndc, (2.0, -1.5, z))  # the lower-right corner, at any depth
        assert abs(q[3] - 1.0) < 1e-12
        np.testing.assert_allclose(q[:2], [1.0, 1.0], atol=1e-12)
