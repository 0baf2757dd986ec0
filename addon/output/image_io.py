# SPDX-License-Identifier: GPL-3.0-or-later
"""Writing baked frames: multi-channel float EXR, or 8-bit PNG through the
scene's colour management (Blender's own OCIO config, applied by OpenImageIO).
Where OpenImageIO is not installed, Blender's image API writes them instead
(EXR with RGBA only), and the first write says so.

Files are written to a temporary name beside the target and renamed into
place, so a failed write never leaves a partial file; they get the mode the
user's umask gives a normally created file.
"""
from __future__ import annotations

import os
import sys
import tempfile
from dataclasses import dataclass
from typing import Optional

import numpy as np

SUPPORTED_EXTENSIONS = (".exr", ".png")


class OutputError(RuntimeError):
    """The image could not be written; the message names the path."""


@dataclass
class DisplayTransform:
    """The scene's colour management, for display-referred (PNG) output."""

    config: str  # path of the OCIO config (Blender's datafiles/colormanagement)
    display: str = "sRGB"
    view: str = "Standard"
    look: str = ""
    exposure: float = 0.0
    gamma: float = 1.0


def _last_rows_problem(oiio, path: str, height: int) -> str:
    """'' when the image's last row reads back, else why not (cheap: one
    compressed block)."""
    inp = oiio.ImageInput.open(path)
    if inp is None:
        return oiio.geterror() or "it does not open"
    try:
        spec = inp.spec()
        rows = inp.read_scanlines(0, 0, height - 1, height, 0, 0, spec.nchannels, oiio.FLOAT)
        return "" if rows is not None else (inp.geterror() or "its last rows do not read")
    finally:
        inp.close()


def _umask() -> int:
    """The process's file-creation mask (reading it means setting it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def check_writable(path: str, extensions: tuple[str, ...] = SUPPORTED_EXTENSIONS) -> None:
    """Fail early, before rendering, if ``path`` cannot be written."""
    ext = os.path.splitext(path)[1].lower()
    if ext not in extensions:
        raise OutputError(f"unsupported output format {ext or '(none)'!r} for {path}: use "
                          + " or ".join(extensions))
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        above = folder
        while not os.path.exists(above):
            above = os.path.dirname(above)
        if not os.path.isdir(above):
            raise OutputError(f"cannot write {path}: {above} is a file, not a folder")
        raise OutputError(f"cannot write {path}: folder {folder} does not exist")
    if os.path.isdir(path):
        raise OutputError(f"cannot write {path}: it is a folder")
    if not os.access(folder, os.W_OK):
        raise OutputError(f"cannot write {path}: no permission to write in {folder}")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".sdf-check-")
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror}") from exc
    os.close(fd)
    os.remove(tmp)


def _oiio():
    """The OpenImageIO module, or None where it is not installed (a Blender
    without the extension's bundled wheel)."""
    try:
        import OpenImageIO
    except ImportError:
        return None
    return OpenImageIO


FALLBACK_NOTE = ("sdf: OpenImageIO is not installed here, so images are written through Blender's own image "
                 "API: EXR files hold R, G, B, A only (no Z, normal, steps or albedo channels). The extension's "
                 "build for your platform bundles OpenImageIO (README, Installing).")
_fallback_noted = False


def _note_fallback() -> None:
    global _fallback_noted
    if not _fallback_noted:
        _fallback_noted = True
        print(FALLBACK_NOTE, file=sys.stderr, flush=True)


def _write_with_blender(tmp: str, path: str, channels: dict[str, np.ndarray], display: Optional[DisplayTransform],
                        ext: str, exr_depth: str = "float", exr_codec: str = "zip") -> None:
    """The fallback writer: Blender's image API (float RGBA, scene-linear
    premultiplied), with the display transform applied by Blender for PNG."""
    import bpy

    rgba = np.stack([channels[n] for n in ("R", "G", "B", "A")], axis=-1).astype(np.float32)
    h, w = rgba.shape[:2]
    image = bpy.data.images.new(".sdf-write", w, h, alpha=True, float_buffer=True)
    scene = bpy.data.scenes.new(".sdf-write")
    try:
        image.pixels.foreach_set(np.ascontiguousarray(rgba[::-1]).ravel())  # Blender's rows run bottom to top
        settings = scene.render.image_settings
        settings.file_format = "OPEN_EXR" if ext == ".exr" else "PNG"
        settings.color_mode = "RGBA"
        settings.color_depth = ("32" if exr_depth == "float" else "16") if ext == ".exr" else "8"
        if ext == ".exr":
            settings.exr_codec = exr_codec.upper()
        else:
            scene.display_settings.display_device = display.display
            view = scene.view_settings
            view.view_transform = display.view
            view.look = display.look or "None"
            view.exposure, view.gamma = display.exposure, display.gamma
        try:
            image.save_render(tmp, scene=scene)
        except RuntimeError as exc:
            raise OutputError(f"cannot write {path}: {str(exc).strip()}") from exc
    finally:
        bpy.data.images.remove(image)
        bpy.data.scenes.remove(scene)
    written = bpy.data.images.load(tmp, check_existing=False)
    try:
        whole = tuple(written.size) == (w, h) and len(written.pixels) == w * h * written.channels
    except RuntimeError:
        whole = False
    finally:
        bpy.data.images.remove(written)
    if not whole:
        raise OutputError(f"cannot write {path}: the file came out cut short (is the disk full?)")


def _display_pixels(rgba: np.ndarray, display: DisplayTransform) -> np.ndarray:
    """Scene-linear premultiplied RGBA -> display-referred RGBA in [0, 1]."""
    oiio = _oiio()
    h, w, _ = rgba.shape
    pix = rgba.astype(np.float32).copy()
    a = pix[..., 3:4]
    pix[..., :3] = np.where(a > 0.0, pix[..., :3] / np.maximum(a, 1e-8), pix[..., :3])
    pix[..., :3] *= np.float32(2.0 ** display.exposure)
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, 4, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, 4), pix)
    if display.look:
        # ociodisplay's own looks argument has no effect with Blender's config
        # (OIIO 3.0); the look transform goes scene-linear -> its process space
        # -> look -> scene-linear, before the view, as Blender applies it
        buf = oiio.ImageBufAlgo.ociolook(buf, display.look, "scene_linear", "scene_linear", False,
                                         colorconfig=display.config)
        if buf.has_error:
            raise OutputError(f"colour management failed (look {display.look!r}): {buf.geterror()}")
    out = oiio.ImageBufAlgo.ociodisplay(
        buf, display.display, display.view, "scene_linear", "", False, colorconfig=display.config
    )
    if out.has_error:
        raise OutputError(f"colour management failed ({display.display} / {display.view}): {out.geterror()}")
    res = out.get_pixels(oiio.FLOAT).reshape(h, w, 4)
    res[..., 3] = pix[..., 3]
    if display.gamma != 1.0:
        res[..., :3] = np.power(np.clip(res[..., :3], 0.0, None), 1.0 / display.gamma)
    return np.clip(res, 0.0, 1.0)


# Rows an EXR is interleaved and handed to OpenImageIO in (a multiple of
# the 16-row blocks of its ZIP compression).
EXR_STRIP = 64


EXR_CODECS = ("zip", "piz", "dwaa", "none")
EXR_DEPTHS = ("float", "half")
# channels kept as 32-bit float in a half EXR: depth needs its precision
FULL_FLOAT_CHANNELS = ("Z",)


def write_image(
    path: str,
    channels: dict[str, np.ndarray],
    display: Optional[DisplayTransform] = None,
    exr_depth: str = "float",
    exr_codec: str = "zip",
    metadata: Optional[dict] = None,
) -> None:
    """Write an image, rows top to bottom.

    ``channels`` maps channel names to (H, W) arrays, in file order. EXR keeps
    them as 32-bit float, or with ``exr_depth`` "half" as 16-bit float but for
    depth (FULL_FLOAT_CHANNELS), compressed by ``exr_codec`` (EXR_CODECS);
    PNG takes R, G, B, A (scene-linear, premultiplied) through ``display`` to
    8-bit. ``metadata`` goes into an EXR's header: strings as they are,
    4x4 arrays as matrices (Imath's row-vector layout, as given).
    """
    if exr_depth not in EXR_DEPTHS:
        raise OutputError(f"unknown EXR depth {exr_depth!r} (use {' or '.join(EXR_DEPTHS)})")
    if exr_codec not in EXR_CODECS:
        raise OutputError(f"unknown EXR compression {exr_codec!r} (use {', '.join(EXR_CODECS)})")
    oiio = _oiio()
    check_writable(path)
    names = list(channels)
    h, w = next(iter(channels.values())).shape[:2]
    ext = os.path.splitext(path)[1].lower()
    if ext == ".png" and display is None:
        raise OutputError(f"cannot write {path}: PNG output needs the scene's colour management")
    if oiio is None:
        _note_fallback()
        _atomic(path, ext, lambda tmp: _write_with_blender(tmp, path, channels, display, ext, exr_depth, exr_codec))
        return
    if ext == ".exr":
        data = None  # interleaved strip by strip below
        spec = oiio.ImageSpec(w, h, len(names), oiio.FLOAT if exr_depth == "float" else oiio.HALF)
        spec.channelnames = tuple(names)
        if exr_depth == "half":
            spec.channelformats = tuple(oiio.TypeDesc(oiio.FLOAT if n in FULL_FLOAT_CHANNELS else oiio.HALF)
                                        for n in names)
        spec.attribute("compression", exr_codec)
        if "A" in names:
            spec.alpha_channel = names.index("A")
        if "Z" in names:
            spec.z_channel = names.index("Z")
        for key, value in (metadata or {}).items():
            if isinstance(value, str):
                spec.attribute(key, value)
            else:
                spec.attribute(key, oiio.TypeMatrix, tuple(float(v) for v in np.asarray(value).reshape(16)))
    else:
        rgba = np.stack([channels[n] for n in ("R", "G", "B", "A")], axis=-1)
        data = _display_pixels(rgba, display)
        spec = oiio.ImageSpec(w, h, 4, oiio.UINT8)
        spec.channelnames = ("R", "G", "B", "A")
        spec.alpha_channel = 3

    def write(tmp: str) -> None:
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec):
            raise OutputError(f"cannot write {path}: {oiio.geterror()}")
        if data is None:
            # interleaving all channels at once costs a copy of the whole
            # image; strips of EXR_STRIP rows reuse one small buffer
            ok = True
            strip = np.empty((min(EXR_STRIP, h), w, len(names)), dtype=np.float32)
            for y0 in range(0, h, EXR_STRIP):
                y1 = min(y0 + EXR_STRIP, h)
                part = strip[: y1 - y0]
                for i, n in enumerate(names):
                    part[..., i] = channels[n][y0:y1]
                ok = ok and out.write_scanlines(y0, y1, 0, part)
        else:
            ok = out.write_image(data.astype(np.float32))
        closed = out.close()
        if not (ok and closed):
            raise OutputError(f"cannot write {path}: {out.geterror() or oiio.geterror()}")
        # a write that fails at the end (a full disk, a file-size limit) is not
        # always reported by the writer: the last rows, read back, say whether
        # the file is whole before it takes the frame's name
        problem = _last_rows_problem(oiio, tmp, h)
        if problem:
            raise OutputError(f"cannot write {path}: the file came out cut short (is the disk full?): {problem}")

    _atomic(path, ext, write)


def _atomic(path: str, ext: str, write) -> None:
    """``write(tmp)`` a temporary file beside ``path``, then rename it into
    place; nothing is left behind when it fails."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".sdf-", suffix=ext)
    os.close(fd)
    try:
        write(tmp)
        # mkstemp creates 0600; a frame gets what the user's umask gives a
        # file made the usual way (0644 under 022), so that other users of
        # shared storage (compositing, review, a farm's other jobs) can read it
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
