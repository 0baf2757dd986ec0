# SPDX-License-Identifier: GPL-3.0-or-later
"""Turning ``gpu.types.Buffer`` read-backs into numpy arrays without a slow copy."""
from __future__ import annotations

import numpy as np


def buffer_to_array(buf, height: int, width: int, channels: int) -> np.ndarray:
    """Pixels of a framebuffer read-back as a (height, width, channels) float32
    array, bottom row first (OpenGL order).

    The Buffer's buffer protocol reports shape (h, w, c) with Fortran-order
    strides although its memory is C-ordered rows; transposing that view
    restores the memory order. A test pins this against ``Buffer.to_list()``.
    """
    a = np.asarray(buf)
    if a.shape == (height, width, channels) and not a.flags.c_contiguous:
        a = a.T.reshape(height, width, channels)
    else:
        a = a.reshape(height, width, channels)
    return np.array(a, dtype=np.float32, copy=True)
