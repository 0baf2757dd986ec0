# SPDX-License-Identifier: GPL-3.0-or-later
"""The real draw callback, as Blender calls it for a 3D view region: the
region, its RegionView3D and the scene come from the context, and it draws
into whatever framebuffer is bound. Headless Blender never calls draw
handlers itself, so these tests call the registered callback under a context
override for real regions of the startup file's screens."""
from __future__ import annotations

import math
import types
import time

import bpy
import gpu
import numpy as np
import pytest

import reference as ref
from viewport_util import to_np

SMALL_SCREENS = ("Scripting", "Animation")  # their 3D views are about 560 x 400 pixels


@pytest.fixture
def overlay(ext_mod):
    mod = ext_mod("addon.blender.overlay")
    mod.reset_states()
    yield mod
    mod.reset_states()


def _region(screen_name: str):
    screen = bpy.data.screens[screen_name]
    area = next(a for a in screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    return screen, area, region, area.spaces.active.region_3d


def _in_front(screen_name: str, distance: float = 5.0) -> tuple[float, float, float]:
    """A point ``distance`` ahead of a region's view (headless, a view's
    matrices stay as the startup file stored them)."""
    vm = to_np(_region(screen_name)[3].view_matrix)
    cam_to_world = np.linalg.inv(vm)
    return tuple(cam_to_world[:3, 3] - distance * cam_to_world[:3, 2])


class Target:
    """A framebuffer like the viewport's overlay buffer: sRGB-encoded 8-bit
    colour (the hardware encodes what the shader writes) and a depth buffer."""

    def __init__(self, width, height, srgb=True):
        self.size = (width, height)
        self.color = gpu.types.GPUTexture((width, height), format="SRGB8_A8" if srgb else "RGBA8")
        self.depth = gpu.types.GPUTexture((width, height), format="DEPTH32F_STENCIL8")
        self.fb = gpu.types.GPUFrameBuffer(color_slots=(self.color,), depth_slot=self.depth)
        with self.fb.bind():
            self.fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)

    def pixels(self):
        """Stored values in [0, 1] (sRGB-encoded for an sRGB target), rows top to bottom."""
        w, h = self.size
        with self.fb.bind():
            buf = self.fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        return np.array(buf.to_list(), dtype=np.float64).reshape(h, w, 4)[::-1]


def draw(overlay, scene, screen_name, target, redraws=1, callback=None, wait_compiles=True):
    """Call the registered draw callback (or ``callback(context)``) for a
    region, as Blender would: with the window showing ``scene``. A draw that
    announces a compile in the header is followed, as in Blender, by the
    timer's redraw after the notice (``wait_compiles``)."""
    screen, area, region, _ = _region(screen_name)
    window = bpy.context.window_manager.windows[0]
    shown = window.scene
    window.scene = scene
    try:
        with bpy.context.temp_override(window=window, screen=screen, area=area, region=region):
            for _ in range(redraws):
                while True:
                    with target.fb.bind():
                        target.fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)  # Blender redraws the region
                        overlay._draw_callback() if callback is None else callback(bpy.context)
                    state = overlay.states().get(region.as_pointer())
                    if not (wait_compiles and state is not None and state.compiling):
                        break
                    time.sleep(overlay.COMPILE_NOTICE_SECONDS)
    finally:
        window.scene = shown
    return overlay.states().get(region.as_pointer())


def _ball_scene(builder, screen_name="Scripting"):
    builder.empty("Ball", "PRIMITIVE", location=_in_front(screen_name), primitive="SPHERE", radius=1.5)
    builder.scene.sdf.viewport_samples = 1


def _until_converged(overlay, scene, screen_name, target, limit=200, callback=None):
    for _ in range(limit):
        state = draw(overlay, scene, screen_name, target, callback=callback)
        if state is not None and state.schedule.converged:
            return state
    raise AssertionError("the viewport did not converge")


def test_callback_writes_srgb_encoded_colour(builder, overlay):
    """The viewport's overlay buffer encodes sRGB itself: the callback must
    write linear colour there, so the stored values are the sRGB encoding of
    the accumulated scene-linear colour (not encoded twice, not anything else)."""
    _ball_scene(builder)
    _, _, region, _ = _region("Scripting")
    target = Target(region.width, region.height)
    state = _until_converged(overlay, builder.scene, "Scripting", target)
    assert not state.error
    stored = target.pixels()
    w, h = state.target.size
    accum = np.array(state.target.accum.read().to_list(), dtype=np.float64).reshape(h, w, 4)[::-1]
    accum /= state.schedule.samples_done
    covered = accum[..., 3] > 0.999
    assert covered.mean() > 0.05  # the ball fills part of the view
    expected = ref.srgb_oetf(accum[..., :3] / np.maximum(accum[..., 3:], 1e-9))
    err = np.abs(stored[..., :3] - expected)[covered]
    assert err.max() <= 1.0 / 255 + 1e-3, err.max()  # 8-bit storage
    assert np.all(stored[..., 3][~(accum[..., 3] > 0)] == 0.0), "background must stay transparent"


def test_rendered_shading_with_the_sdf_engine_draws_through_the_same_renderer(builder, overlay, ext_mod):
    """A 3D view in Rendered shading with the SDF engine: the overlay stands
    aside, and the engine's view_draw runs the same progressive render into
    the viewport's display-referred buffer: the stored image is the
    overlay's (encoded once, by the shader instead of the hardware)."""
    engine = ext_mod("addon.blender.engine")
    _ball_scene(builder)
    _, area, region, _ = _region("Scripting")
    shading = area.spaces.active.shading
    builder.scene.render.engine = "SDF_RENDER"
    srgb = Target(region.width, region.height)
    _until_converged(overlay, builder.scene, "Scripting", srgb)
    overlay.reset_states()
    shading.type = "RENDERED"
    try:
        plain = Target(region.width, region.height, srgb=False)
        assert draw(overlay, builder.scene, "Scripting", plain) is None  # the overlay drew nothing
        assert np.all(plain.pixels() == 0.0)
        state = _until_converged(overlay, builder.scene, "Scripting", plain, callback=engine.draw_rendered_view)
        assert not state.error
    finally:
        shading.type = "SOLID"
    a, b = srgb.pixels(), plain.pixels()
    assert (a[..., 3] > 0.99).mean() > 0.05
    assert np.abs(a - b).max() <= 1.0 / 255 + 1e-3  # measured: 1/255 (rounding)


def test_each_region_keeps_its_own_state(builder, overlay):
    """Two regions drawn in turn: each keeps accumulating. Were the state
    shared, every redraw would see the other view's matrices and start over."""
    _ball_scene(builder)
    builder.scene.sdf.viewport_samples = 5
    targets = {name: Target(_region(name)[2].width, _region(name)[2].height) for name in SMALL_SCREENS}
    keys = {name: _region(name)[2].as_pointer() for name in SMALL_SCREENS}
    for _ in range(200):
        for name in SMALL_SCREENS:
            draw(overlay, builder.scene, name, targets[name])
        if all(overlay.states()[k].schedule.samples_done >= 3 for k in keys.values()):
            break
    assert set(overlay.states()) == set(keys.values())
    a, b = (overlay.states()[keys[n]] for n in SMALL_SCREENS)
    assert a is not b and a.target is not b.target
    assert a.schedule.resets == 1 and b.schedule.resets == 1, "one view's redraw reset the other"
    assert a.schedule.samples_done >= 3 and b.schedule.samples_done >= 3


def test_stale_regions_are_dropped_and_the_timer_stops(builder, overlay):
    _ball_scene(builder)
    builder.scene.sdf.viewport_samples = 64  # keeps work pending
    for name in SMALL_SCREENS:
        draw(overlay, builder.scene, name, Target(_region(name)[2].width, _region(name)[2].height))
    keys = [_region(n)[2].as_pointer() for n in SMALL_SCREENS]
    assert all(overlay.states()[k].work_remaining for k in keys)
    assert overlay.timer_running()
    overlay.states()[keys[0]].last_draw = time.monotonic() - 10.0  # not drawn for 10 s: closed or hidden
    assert overlay._timer() is not None, "a shown viewport still has work"
    assert keys[0] not in overlay.states() and keys[1] in overlay.states()
    overlay.states()[keys[1]].last_draw = time.monotonic() - 10.0
    assert overlay._timer() is None
    assert overlay.states() == {}


def test_shader_failure_is_compiled_and_reported_once(builder, overlay, ext_mod, monkeypatch, capfd):
    _ball_scene(builder)
    codegen = ext_mod("addon.core.codegen")
    real = codegen.generate

    def broken(tree, entry="trace", shadows=False, **kwargs):
        p = real(tree, entry, shadows, **kwargs)
        p.fragment_source = p.fragment_source.replace("float map(vec3 p)\n{", "float map(vec3 p)\n{\n  this is not glsl;")
        p.key = "broken-in-the-callback-" + p.key  # a key no other test has compiled
        return p

    monkeypatch.setattr(overlay, "generate", broken)
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    target = Target(*(_region("Scripting")[2].width, _region("Scripting")[2].height))
    capfd.readouterr()
    before = renderer.compile_count
    state = draw(overlay, builder.scene, "Scripting", target, redraws=5)
    out = capfd.readouterr()
    log = out.out + out.err
    assert "failed to compile" in state.error
    assert not state.work_remaining, "a failed viewport must not keep the timer busy"
    assert renderer.compile_count - before == 1, "a known failure was compiled again"
    assert log.count("pyGPU_Shader") == 1, log[-2000:]  # Blender's compiler log, once
    assert "Traceback" not in log
    assert np.all(target.pixels() == 0.0), "a failed shader must draw nothing"
    monkeypatch.setattr(overlay, "generate", real)
    state = _until_converged(overlay, builder.scene, "Scripting", target)
    assert state.error == "" and (target.pixels()[..., 3] > 0).any()


def test_small_budget_spreads_a_pass_over_redraws(builder, overlay, ext):
    """With the preference's smallest budget (5 ms) a full-quality pass takes
    several redraws; meanwhile the preview stays on screen."""
    _ball_scene(builder)
    builder.scene.sdf.viewport_samples = 1
    prefs = bpy.context.preferences.addons[ext.__name__].preferences
    old = prefs.redraw_budget_ms
    prefs.redraw_budget_ms = 5
    try:
        target = Target(_region("Scripting")[2].width, _region("Scripting")[2].height)
        state = draw(overlay, builder.scene, "Scripting", target)  # the preview completes at once
        assert state.schedule.preview_done and state.schedule.samples_done == 0
        redraws = 0
        while not state.schedule.converged:
            state = draw(overlay, builder.scene, "Scripting", target)
            redraws += 1
            if not state.schedule.converged:
                assert state.schedule.showing_preview and state.target._pending is not None
            assert redraws < 500
        tiles = math.ceil(state.target.size[0] / 128) * math.ceil(state.target.size[1] / 128)
        assert 1 < redraws <= tiles, (redraws, tiles)
    finally:
        prefs.redraw_budget_ms = old


def test_a_new_shader_is_announced_in_the_header_before_it_compiles(builder, overlay, ext_mod, monkeypatch):
    """The draw that needs a new shader compiles nothing: it asks for a
    header redraw, which shows "Compiling SDF shader", and the timer's
    redraw after the notice compiles and draws; a value edit compiles
    nothing and announces nothing."""
    _ball_scene(builder)
    for name in ("generate", "generate_chosen"):  # programs no other test of this worker compiled
        real = getattr(overlay, name)

        def salted(*args, _real=real, **kwargs):
            p = _real(*args, **kwargs)
            p.fragment_source += "\n// announced\n"
            p.key = "announced-" + p.key
            return p
        monkeypatch.setattr(overlay, name, salted)
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    ui = ext_mod("addon.blender.ui")
    target = Target(_region("Scripting")[2].width, _region("Scripting")[2].height)
    screen, area, region, _ = _region("Scripting")

    def header() -> list:
        stub = types.SimpleNamespace(layout=_Labels())
        with bpy.context.temp_override(screen=screen, area=area):
            ui._header_status(stub, bpy.context)
        return stub.layout.labels

    state = draw(overlay, builder.scene, "Scripting", target, wait_compiles=False)
    preview = next(p.preview for p in overlay._prepared.values() if p.preview is not None)
    assert state.compiling == preview.key and not renderer.is_compiled(preview) and state.passes_drawn == 0
    assert header() == ["Compiling SDF shader…"]
    state = draw(overlay, builder.scene, "Scripting", target, wait_compiles=False)  # within the notice: waits
    assert state.compiling and not renderer.is_compiled(preview)
    time.sleep(overlay.COMPILE_NOTICE_SECONDS)
    state = draw(overlay, builder.scene, "Scripting", target, wait_compiles=False)
    assert not state.compiling and renderer.is_compiled(preview) and state.passes_drawn == 1
    assert header() == []
    state = _until_converged(overlay, builder.scene, "Scripting", target)
    compiles = renderer.compile_count
    builder.objects[-1].sdf.radius = 1.2
    builder.update()
    state = draw(overlay, builder.scene, "Scripting", target, wait_compiles=False)
    assert not state.compiling and renderer.compile_count == compiles and state.passes_drawn > 0


class _Labels:
    def __init__(self):
        self.labels = []

    def label(self, text="", icon="NONE"):
        self.labels.append(text)
