# SPDX-License-Identifier: GPL-3.0-or-later
"""Mesh files: PLY (binary, with vertex colours), OBJ, STL (binary) and glTF
binary (.glb), written atomically beside their target with the user's
normal file mode, as images are (image_io)."""
from __future__ import annotations

import json
import os
import struct

import numpy as np

from .image_io import OutputError, _atomic, check_writable

MESH_EXTENSIONS = (".ply", ".obj", ".stl", ".glb")


def check_mesh_path(path: str) -> None:
    """Fail before meshing if ``path`` cannot be written or names no mesh format."""
    check_writable(path, MESH_EXTENSIONS)


def _face_normals(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    n = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.maximum(length, 1e-30), 0.0)


def _ply(tmp: str, v: np.ndarray, t: np.ndarray, colors: np.ndarray | None) -> None:
    head = ["ply", "format binary_little_endian 1.0", "comment SDF Render mesh", f"element vertex {len(v)}",
            "property float x", "property float y", "property float z"]
    fields = [("xyz", "<f4", (3,))]
    if colors is not None:
        head += ["property uchar red", "property uchar green", "property uchar blue"]
        fields.append(("rgb", "u1", (3,)))
    head += [f"element face {len(t)}", "property list uchar int vertex_indices", "end_header"]
    verts = np.zeros(len(v), dtype=fields)
    verts["xyz"] = v
    if colors is not None:
        verts["rgb"] = np.clip(np.round(np.asarray(colors)[:, :3] * 255.0), 0, 255)
    faces = np.zeros(len(t), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"] = 3
    faces["i"] = t
    with open(tmp, "wb") as out:
        out.write(("\n".join(head) + "\n").encode("ascii"))
        out.write(verts.tobytes())
        out.write(faces.tobytes())


def _obj(tmp: str, v: np.ndarray, t: np.ndarray, colors: np.ndarray | None) -> None:
    with open(tmp, "w", encoding="ascii") as out:
        out.write("# SDF Render mesh\n")
        if colors is not None:  # the common "v x y z r g b" extension
            rows = np.concatenate([v, np.asarray(colors)[:, :3]], axis=1)
            np.savetxt(out, rows, fmt="v %.7g %.7g %.7g %.4f %.4f %.4f")
        else:
            np.savetxt(out, v, fmt="v %.7g %.7g %.7g")
        np.savetxt(out, t + 1, fmt="f %d %d %d")


def _stl(tmp: str, v: np.ndarray, t: np.ndarray, colors: np.ndarray | None) -> None:
    rec = np.zeros(len(t), dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rec["n"] = _face_normals(v, t)
    rec["v"] = v[t]
    with open(tmp, "wb") as out:
        out.write(b"SDF Render mesh".ljust(80, b" "))
        out.write(struct.pack("<I", len(t)))
        out.write(rec.tobytes())


def _glb(tmp: str, v: np.ndarray, t: np.ndarray, colors: np.ndarray | None) -> None:
    pos = np.ascontiguousarray(v, dtype="<f4")
    idx = np.ascontiguousarray(t, dtype="<u4")
    blobs = [pos.tobytes(), idx.tobytes()]
    attributes = {"POSITION": 0}
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3",
         "min": pos.min(axis=0).tolist() if len(pos) else [0, 0, 0],
         "max": pos.max(axis=0).tolist() if len(pos) else [0, 0, 0]},
        {"bufferView": 1, "componentType": 5125, "count": idx.size, "type": "SCALAR"},
    ]
    if colors is not None:
        blobs.append(np.ascontiguousarray(np.asarray(colors)[:, :3], dtype="<f4").tobytes())
        accessors.append({"bufferView": 2, "componentType": 5126, "count": len(pos), "type": "VEC3"})
        attributes["COLOR_0"] = 2
    views, offset = [], 0
    for i, blob in enumerate(blobs):
        view = {"buffer": 0, "byteOffset": offset, "byteLength": len(blob)}
        view["target"] = 34963 if i == 1 else 34962
        views.append(view)
        offset += len(blob)  # every blob is a multiple of 4 bytes
    doc = {"asset": {"version": "2.0", "generator": "SDF Render"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": attributes, "indices": 1}]}],
           "buffers": [{"byteLength": offset}], "bufferViews": views, "accessors": accessors}
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)
    body = b"".join(blobs)
    with open(tmp, "wb") as out:
        out.write(struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(text) + 8 + len(body)))
        out.write(struct.pack("<II", len(text), 0x4E4F534A) + text)
        out.write(struct.pack("<II", len(body), 0x004E4942) + body)


_WRITERS = {".ply": _ply, ".obj": _obj, ".stl": _stl, ".glb": _glb}


def write_mesh(path: str, vertices: np.ndarray, triangles: np.ndarray, colors: np.ndarray | None = None) -> None:
    """Write a triangle mesh (vertices (V, 3), triangles (T, 3) counter-
    clockwise from outside, optional linear RGB colours (V, 3) in 0-1) to
    ``path``, whose extension picks the format. Written beside the target
    and renamed into place: a failed write leaves nothing."""
    check_mesh_path(path)
    ext = os.path.splitext(path)[1].lower()
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(t) and (t.min() < 0 or t.max() >= len(v)):
        raise OutputError(f"cannot write {path}: a triangle names a vertex the mesh does not have")
    _atomic(path, ext, lambda tmp: _WRITERS[ext](tmp, v, t, colors))
