# SPDX-License-Identifier: GPL-3.0-or-later
"""User GLSL (obj.sdf.kind = 'CUSTOM', obj.sdf.text, obj.sdf.lipschitz):
a Text's sdf() baked against the float64 oracle of the same solid, its
helpers kept apart from the add-on's own names, every broken Text reported
with its line while the rest of the scene draws, one compile per edit, and
the CLI's exit 2."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

import reference as ref
import scenes_ref
from test_accuracy import compare
from test_cli import errors, scene_file, sdf  # noqa: F401  (scene_file is a fixture)
from test_viewport import camera_matrices
from viewport_util import overlay_frame

# A rounded box less a ball, written with helpers named as the add-on's own
# GLSL (map, sdSphere, frame), at three times a distance: Lipschitz 3.
BOX_TEXT = """\
// helpers named like the add-on's own functions and buffers
const float frame = 0.08;
float sdSphere(vec3 p, float r) { return length(p) - r; }
float map(vec3 q) { return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0); }

float sdf(vec3 p)
{
    vec3 q = abs(p) - vec3(0.7, 0.5, 0.4) + frame;
    float d = max(map(q) - frame, -sdSphere(p - vec3(0.0, 0.0, 0.4), 0.45));
    return 3.0 * d;
}
"""


def _text(bpy, name: str, body: str):
    t = bpy.data.texts.new(name)
    t.from_string(body)
    return t


@pytest.fixture
def texts(builder):
    made = []

    def make(name: str, body: str):
        t = _text(builder.bpy, name, body)
        made.append(t)
        return t

    yield make
    alive = {t.as_pointer() for t in builder.bpy.data.texts}
    for t in made:
        try:
            if t.as_pointer() in alive:
                builder.bpy.data.texts.remove(t)
        except ReferenceError:  # the test removed it itself
            pass


def _box_scene(builder, texts, lipschitz=3.0):
    text = texts("box.glsl", BOX_TEXT)
    obj = builder.empty("Custom box", "CUSTOM", location=(0.3, -0.2, 0.1), rotation=(0.4, 0.2, 0.7),
                        scale=(1.3, 1.3, 1.3), text=text, lipschitz=lipschitz, color=(0.2, 0.5, 0.9))
    floor = builder.empty("Floor", "PRIMITIVE", location=(0, 0, -1.0), primitive="PLANE")
    location = (3.0, -3.4, 2.4)
    builder.camera(location, scenes_ref._look(location, (0.2, 0.0, 0.0)), lens=45, width=160, height=120)
    builder.update()
    m = scenes_ref.matrix(obj)
    shift = np.eye(4)
    shift[:3, 3] = (0.0, 0.0, 0.4)
    tree = ref.Op("UNION", [
        ref.Op("DIFFERENCE", [ref.Prim("BOX", dict(size=(0.7, 0.5, 0.4), rounding=0.08), m),
                              ref.Prim("SPHERE", dict(radius=0.45), m @ shift)]),
        scenes_ref.prim(floor),
    ])
    return obj, tree


def test_user_glsl_matches_the_oracle_of_the_same_solid(builder, ext_mod, texts):
    """The Text's solid in world space: its transform applied, its field
    divided by its Lipschitz value, its colour in the albedo layer, with the
    primitives' accuracy bars."""
    obj, tree = _box_scene(builder, texts)
    scene = builder.scene
    scene.sdf.samples, scene.sdf.shadows = 1, True
    result, problems = ext_mod("addon.blender.bake").render_scene(scene)
    assert problems == [] and result.variant == "constant"
    m = compare(scene, tree, 2.0, result)
    print({k: v for k, v in m.items() if not k.startswith("ref_")})
    # measured (llvmpipe): mismatch 0, depth p99 9.8e-5 of the scene size
    # (the floor towards the horizon), normal p99 0.074 degrees, every pixel
    # hits; no hit inside the solid (1.0e-5 px) or past the first root (3.9e-5 px)
    assert m["compared"] > 12000 and m["hit_fraction"] == 1.0
    assert m["mismatch"] <= 5e-4 and m["depth_p99"] <= 1.5e-4 and m["normal_p99"] <= 0.15
    assert m["inside_px"] <= 1e-4 and m["past_px"] <= 2e-4
    # its own colour where the oracle's first root is the box
    box_hit = m["ref_hit"] & (ref.scene_eval(tree.children[0], _points(scene, m["ref_depth"]))[0] < 1e-3)
    print("box pixels", box_hit.sum())
    assert box_hit.sum() > 2000
    np.testing.assert_allclose(result.albedo[box_hit], np.broadcast_to((0.2, 0.5, 0.9), (box_hit.sum(), 3)),
                               atol=1e-6)


def _points(scene, depth):
    h, w = depth.shape
    origins, dirs = scenes_ref.camera_rays(scene, w, h)
    cam = scenes_ref.matrix(scene.camera)
    forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    return origins + dirs * (np.minimum(depth, 1e3) / (dirs @ forward))[..., None]


BROKEN = {
    "empty": ("", "Text 'bad.glsl': the Text is empty"),
    "comments only": ("// nothing yet\n/* still nothing */\n", "Text 'bad.glsl': the Text is empty"),
    "no sdf": ("float f(vec3 p) { return length(p) - 1.0; }\n", "Text 'bad.glsl': it defines no float sdf(vec3 p)"),
    "wrong signature": ("\nfloat sdf(vec2 p) { return length(p) - 1.0; }\n",
                        "Text 'bad.glsl' line 2: sdf() must be declared as float sdf(vec3 p)"),
    "preprocessor": ("float sdf(vec3 p)\n{\n#define R 1.0\n  return length(p) - R;\n}\n",
                     "Text 'bad.glsl' line 3: preprocessor directives"),
    "typo": ("// a sphere\nfloat sdf(vec3 p)\n{\n  return lenght(p) - 1.0;\n}\n",
             "Text 'bad.glsl' line 4: no function with name 'lenght'"),
    "type error": ("float sdf(vec3 p)\n{\n  vec2 q = p;\n  return length(q) - 1.0;\n}\n",
                   "Text 'bad.glsl' line 3: initializer of type vec3 cannot be assigned to variable of type vec2"),
}


# Blender 4.5's log gives this error neither a line number nor a source
# line (it echoes one only for some errors): the message names the Text
# alone. (4.2's and 5.0's logs number every error.)
LINELESS_IN_4_5 = {"type error": "Text 'bad.glsl': initializer of type vec3 cannot be assigned"}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_a_broken_text_is_reported_with_its_line_and_stops_a_bake(builder, ext_mod, texts, case):
    import bpy

    body, expected = BROKEN[case]
    if (4, 5) <= bpy.app.version[:2] < (5, 0):
        expected = LINELESS_IN_4_5.get(case, expected)
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE", radius=0.5)
    obj = builder.empty("Mine", "CUSTOM", location=(2, 0, 0), text=texts("bad.glsl", body))
    builder.camera((0, -6, 0), (math.radians(90), 0, 0), width=32, height=24)
    read_scene, bake = ext_mod("addon.blender.read_scene"), ext_mod("addon.blender.bake")
    tree = read_scene.read_tree(builder.scene, read_scene.depsgraph_for(builder.scene))
    assert [p.name for p in tree.primitives()] == ["Ball"], "the rest of the scene still draws"
    (problem,) = tree.problems
    assert problem.name == obj.name and problem.fatal and problem.message.startswith(expected), problem.message
    assert "u0_" not in problem.message  # the add-on's prefix never shows
    with pytest.raises(bake.BakeError, match=f"object 'Mine': {expected[:20]}"):
        bake.render_scene(builder.scene)


def test_texts_deleted_renamed_or_unset_never_crash(builder, ext_mod, texts):
    read_scene = ext_mod("addon.blender.read_scene")
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE", radius=0.5)
    obj = builder.empty("Mine", "CUSTOM", location=(2, 0, 0))

    def read():
        return read_scene.read_tree(builder.scene, read_scene.depsgraph_for(builder.scene))

    (problem,) = read().problems
    assert problem.name == "Mine" and problem.message.startswith("no Text")
    obj.sdf.text = texts("mine.glsl", "float sdf(vec3 p) { return length(p) - 0.5; }\n")
    tree = read()
    assert tree.problems == [] and [n.name for n in tree.primitives()] == ["Ball", "Mine"]
    obj.sdf.text.name = "renamed.glsl"  # the object follows its Text
    tree = read()
    assert tree.problems == [] and tree.primitives()[1].text == "renamed.glsl"
    obj.sdf.text.from_string("float sdf(vec3 p) { return length(p) - 0.5 }\n")
    (problem,) = read().problems
    assert problem.message.startswith("Text 'renamed.glsl' line 1: syntax error"), problem.message
    builder.bpy.data.texts.remove(obj.sdf.text)
    (problem,) = read().problems
    assert problem.message.startswith("no Text") and [n.name for n in read().primitives()] == ["Ball"]


def test_text_is_only_ever_compiled_as_glsl(builder, ext_mod, texts, tmp_path):
    """Python or shell in a Text is a GLSL error, and nothing of it runs."""
    marker = tmp_path / "ran"
    body = f"import os\nos.system('touch {marker}')\n__import__('os').system('touch {marker}')\n"
    read_scene = ext_mod("addon.blender.read_scene")
    builder.empty("Mine", "CUSTOM", text=texts("evil.glsl", body))
    (problem,) = read_scene.read_tree(builder.scene, read_scene.depsgraph_for(builder.scene)).problems
    assert problem.message.startswith("Text 'evil.glsl'") and not marker.exists()


def test_the_viewport_draws_the_rest_and_recompiles_once_per_edit(builder, ext_mod, texts, capfd):
    overlay = ext_mod("addon.blender.overlay")
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    scene = builder.scene
    builder.empty("Ball", "PRIMITIVE", location=(-1.2, 0, 0), primitive="SPHERE", radius=0.6)
    text = texts("mine.glsl", "float sdf(vec3 p)\n{\n  return lenght(p) - 0.6;\n}\n")
    builder.empty("Mine", "CUSTOM", location=(1.2, 0, 0), text=text)
    builder.camera((0, -6, 0), (math.radians(90), 0, 0), width=64, height=48)
    scene.sdf.viewport_samples = 2
    vm, pm = camera_matrices(scene, 64, 48)
    state = overlay.ViewState()
    capfd.readouterr()
    compiles = renderer.compile_count
    _, depth = overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=4)
    assert state.error == "" and state.schedule.converged
    assert [p.message for p in state.problems] == ["Text 'mine.glsl' line 3: no function with name 'lenght'"]
    drawn = depth < 1.0
    assert drawn[:, :32].mean() > 0.1 and not drawn[:, 32:].any(), "the ball draws, the broken Text nothing"
    assert overlay.problems_of("Mine") == [state.problems[0].message]
    # a still viewport keeps watching the Text; an edit is seen without any depsgraph update
    assert overlay._timer() == overlay.TEXT_POLL_INTERVAL and not overlay.texts_edited()
    once = renderer.compile_count
    overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=3)
    reads = overlay.reads
    scene.objects["Ball"].location.z += 0.1  # a change elsewhere: the scene is read again, the Text is not
    overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=3)
    assert overlay.reads == reads + 1
    scene.objects["Ball"].location.z -= 0.1
    overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=3)
    assert renderer.compile_count == once, "a known broken Text was compiled again"
    reads = overlay.reads
    text.from_string("float sdf(vec3 p)\n{\n  return length(p) - 0.6;\n}\n")
    assert overlay.texts_edited()
    _, depth = overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=4)
    assert overlay.reads == reads + 1 and state.problems == []
    # the Text alone, then the scene's two programs (full and preview)
    assert renderer.compile_count == once + 3
    drawn = depth < 1.0
    assert drawn[:, 32:].mean() > 0.1 and drawn[:, :32].mean() > 0.1
    np.testing.assert_array_equal(drawn[:, 32:], drawn[:, :32][:, ::-1])  # the same ball, mirrored
    overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=3)
    assert renderer.compile_count == once + 3 and overlay.reads == reads + 1
    log = "".join(capfd.readouterr())
    assert "Traceback" not in log and "pyGPU_Shader" not in log  # the Text's log is read, not printed
    overlay.reset_states()


def test_cli_exits_2_naming_the_object_the_text_and_the_line(scene_file, tmp_path):
    body = "float sdf(vec3 p)\\n{\\n  return lenght(p) - 1.0;\\n}\\n"
    text = (
        "import bpy\n"
        "scene = bpy.context.scene\n"
        f"t = bpy.data.texts.new('blob.glsl'); t.from_string('{body}')\n"
        "o = bpy.data.objects.new('Blob', None); scene.collection.objects.link(o)\n"
        "o.sdf.kind = 'CUSTOM'; o.sdf.text = t\n"
        "cam = bpy.data.objects.new('Cam', bpy.data.cameras.new('Cam')); scene.collection.objects.link(cam)\n"
        "cam.location = (0, -6, 0); cam.rotation_euler = (1.5707963, 0, 0); scene.camera = cam\n"
    )
    out = tmp_path / "blob.exr"
    res = sdf("bake", scene_file(text), "--out", str(out), "--width", "32", "--height", "24")
    assert res.returncode == 2, res.stderr
    assert errors(res) == ["sdf bake: object 'Blob': Text 'blob.glsl' line 3: no function with name 'lenght'"]
    assert not out.exists() and sorted(os.listdir(tmp_path)) == ["scene.py"]
