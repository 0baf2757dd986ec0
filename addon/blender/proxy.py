# SPDX-License-Identifier: GPL-3.0-or-later
"""The live mesh proxy (scene.sdf.mesh_proxy): a low-resolution mesh of the
SDF scene that follows edits, so SDF shapes show in Solid view, EEVEE and
Cycles. An edit marks the scene; a timer re-meshes it in steps
(meshing.mesh_scene_steps), each tick doing a few milliseconds of work, so
no redraw waits for the whole mesh; an edit during a re-mesh starts it
again. A re-mesh whose scene reads as the proxy was made from (its
field's fingerprint) stops after the read: the proxy's own updates, a
selection or a lamp change nothing."""
from __future__ import annotations

import time

import bpy

from . import meshing

PROXY_KEY = "sdf_proxy"  # the custom property that marks a scene's proxy object
TICK_SECONDS = 0.02  # work a timer tick does before handing the interface back
DEBOUNCE_SECONDS = 0.25  # a re-mesh waits this long after an edit

_jobs: dict[str, object] = {}  # scene name -> its re-mesh in progress (a generator)
_dirty: set[str] = set()
_applied: dict[str, str] = {}  # scene name -> the fingerprint its proxy was meshed from
problems: dict[str, str] = {}  # scene name -> why its proxy could not be made (shown in the panel)


def proxy_object(scene):
    """The scene's proxy object, or None."""
    return next((o for o in scene.objects if o.get(PROXY_KEY)), None)


def request(scene) -> None:
    """Re-mesh the scene's proxy soon (after DEBOUNCE_SECONDS, in steps)."""
    _dirty.add(scene.name)
    if not bpy.app.timers.is_registered(tick):
        bpy.app.timers.register(tick, first_interval=DEBOUNCE_SECONDS)


def on_update(scene, depsgraph) -> None:
    """depsgraph_update_post: an update marks the scene; the re-mesh reads
    it and stops at once where the field is unchanged (the proxy's own
    updates, a selection, a lamp)."""
    if scene.sdf.mesh_proxy and any(not _own(u.id) for u in depsgraph.updates):
        request(scene)


def _own(idb) -> bool:
    return isinstance(idb, (bpy.types.Object, bpy.types.Mesh)) and bool(idb.get(PROXY_KEY))


def _apply(scene, mesh) -> None:
    obj = proxy_object(scene)
    if len(mesh.triangles) == 0:
        if obj is not None:
            remove(scene)
        return
    data = meshing.mesh_data(mesh, f"{scene.name} SDF Proxy", smooth=False)
    data[PROXY_KEY] = True
    if obj is None:
        obj = bpy.data.objects.new(data.name, data)
        scene.collection.objects.link(obj)
        obj[PROXY_KEY] = True
        obj.hide_select = True  # clicks go to the SDF objects it shows
        return
    # keep the object (its name, visibility and any edits to it); swap its mesh
    old = obj.data
    obj.data = data
    if old.users == 0:
        bpy.data.meshes.remove(old)


def remove(scene) -> None:
    """Delete the scene's proxy object and mesh."""
    obj = proxy_object(scene)
    if obj is None:
        return
    data = obj.data
    bpy.data.objects.remove(obj)
    if data is not None and data.users == 0:
        bpy.data.meshes.remove(data)


def tick():
    """The timer: start, continue or restart each marked scene's re-mesh
    for TICK_SECONDS; returns the next interval, or None when all is done."""
    end = time.perf_counter() + TICK_SECONDS
    for name in list(_dirty | set(_jobs)):
        scene = bpy.data.scenes.get(name)
        if scene is None or not scene.sdf.mesh_proxy:
            _dirty.discard(name)
            _jobs.pop(name, None)
            continue
        if name in _dirty:
            _dirty.discard(name)
            unless = _applied.get(name) if proxy_object(scene) is not None else None
            _jobs[name] = meshing.mesh_scene_steps(scene, resolution=scene.sdf.proxy_resolution,
                                                   unless=unless or "")
        job = _jobs[name]
        try:
            while True:
                next(job)
                if time.perf_counter() > end:
                    break
        except StopIteration as done:
            _jobs.pop(name, None)
            problems.pop(name, None)
            if done.value is not None:  # None: the field is as the proxy shows it
                _applied[name] = done.value.stats["fingerprint"]
                _apply(scene, done.value)
        except meshing.MeshingError as exc:
            _jobs.pop(name, None)
            problems[name] = f"Live mesh proxy: {exc}"
        if time.perf_counter() > end:
            break
    return 0.01 if (_dirty or _jobs) else None


def on_toggle(settings, context) -> None:
    """scene.sdf.mesh_proxy switched or its resolution changed: make the
    proxy again, or remove it."""
    scene = settings.id_data
    if settings.mesh_proxy:
        _applied.pop(scene.name, None)  # switched on, or a new resolution: mesh again whatever the field
        request(scene)
    else:
        _jobs.pop(scene.name, None)
        _dirty.discard(scene.name)
        problems.pop(scene.name, None)
        _applied.pop(scene.name, None)
        remove(scene)


def register() -> None:
    bpy.app.handlers.depsgraph_update_post.append(on_update)


def unregister() -> None:
    if on_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(on_update)
    if bpy.app.timers.is_registered(tick):
        bpy.app.timers.unregister(tick)
    _jobs.clear()
    _dirty.clear()
    _applied.clear()
