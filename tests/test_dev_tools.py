# SPDX-License-Identifier: GPL-3.0-or-later
"""The dev tools that run in a Blender binary elsewhere (tools/ui_screenshot.py,
tools/backend_parity.py): the parts that can run here, against inputs built
from their formats' specifications."""
from __future__ import annotations

import importlib.util
import os
import struct

import numpy as np
import OpenImageIO as oiio

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _tool(name):
    spec = importlib.util.spec_from_file_location(f"tool_{name}", os.path.join(ROOT, "tools", f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _xwd(rgb: np.ndarray, pad: int, ncolors: int, byte_order: int) -> bytes:
    """An X Window Dump (XWDFile.h, version 7) of a 24-bit TrueColor screen at
    32 bits per pixel, rows padded by ``pad`` bytes, with a colormap."""
    h, w = rgb.shape[:2]
    name = b"xwdump\0"
    stride = w * 4 + pad
    fields = [100 + len(name), 7, 2, 24, w, h, 0, byte_order, 32, byte_order, 32, 32, stride, 4,
              0xFF0000, 0x00FF00, 0x0000FF, 8, 256, ncolors, w, h, 0, 0, 0]
    head = struct.pack(">25I", *fields) + name + b"\x07" * (12 * ncolors)
    px = np.zeros((h, stride), dtype=np.uint8)
    r, g, b = (rgb[..., i].astype(np.uint32) for i in range(3))
    value = (r << 16) | (g << 8) | b  # the masks above
    as_bytes = value.astype("<u4" if byte_order == 0 else ">u4").view(np.uint8).reshape(h, w * 4)
    px[:, :w * 4] = as_bytes
    px[:, w * 4:] = 0xAB  # padding the reader must skip
    return head + px.tobytes() + b"\xcd" * 40  # trailing bytes past the image


def test_the_screenshot_reads_xwd_rows_colors_and_padding():
    shot = _tool("ui_screenshot")
    rgb = np.random.default_rng(5).integers(0, 256, size=(7, 5, 3), dtype=np.uint8)
    for byte_order in (0, 1):  # LSBFirst (x86 Xvfb) and MSBFirst
        got = shot._xwd_pixels(_xwd(rgb, pad=12, ncolors=3, byte_order=byte_order))
        np.testing.assert_array_equal(got, rgb)


def _exr(path, pixels, names):
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], oiio.FLOAT)
    spec.channelnames = names
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), spec)
    out.write_image(pixels.astype(np.float32))
    out.close()


def test_backend_parity_passes_equal_bakes_and_fails_a_differing_pass(tmp_path, capsys):
    parity = _tool("backend_parity")
    names = ["R", "G", "B", "A", "Z"]
    rng = np.random.default_rng(2)
    px = rng.uniform(0, 1, size=(40, 50, 5))
    px[..., 4] = np.where(rng.uniform(size=(40, 50)) < 0.3, 1e10, rng.uniform(1, 900, size=(40, 50)))
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    _exr(a / "s.exr", px, names)
    same = px.copy()
    same[..., 4] = np.where(px[..., 4] < 1e9, px[..., 4] * (1 + 5e-4), 1e10)  # depth within 1e-3 of itself
    _exr(b / "s.exr", same, names)
    assert parity.compare(str(a), str(b)) == 0
    assert "Z 5.0e-04/0.00%" in capsys.readouterr().out
    worse = px.copy()
    worse[:2, :3, 1] += 0.01  # 6 of 2,000 pixels: 0.3 %, past the 0.1 % allowed
    _exr(b / "s.exr", worse, names)
    assert parity.compare(str(a), str(b)) == 1
    assert "G 1.0e-02/0.30%" in capsys.readouterr().out
    os.remove(b / "s.exr")
    assert parity.compare(str(a), str(b)) == 1
    assert "missing" in capsys.readouterr().out
