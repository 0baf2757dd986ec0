# SPDX-License-Identifier: GPL-3.0-or-later
"""Turning ``gpu.types.Buffer`` read-backs into numpy arrays without a slow copy."""
from __future__ import annotations

import numpy as np


def buffer_view(buf, height: int, width: int, channels: int) -> np.ndarray:
    """Pixels of a framebuffer read-back as a (height, width, channels) view
    of the Buffer's memory (valid while ``buf`` lives), bottom row first
    (OpenGL order).

    The Buffer's buffer protocol reports shape (h, w, c) with Fortran-order
    strides although its memory is C-ordered rows; transposing that view
    restores the memory order. A test pins this against ``Buffer.to_list()``.
    """
    a = np.asarray(buf)
    if a.shape == (height, width, channels) and not a.flags.c_contiguous:
        return a.T.reshape(height, width, channels)
    return a.reshape(height, width, channels)


def buffer_to_array(buf, height: int, width: int, channels: int) -> np.ndarray:
    """:func:`buffer_view` copied into a float32 array of its own."""
    return np.array(buffer_view(buf, height, width, channels), dtype=np.float32, copy=True)
