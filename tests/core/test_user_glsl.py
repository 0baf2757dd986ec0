# SPDX-License-Identifier: GPL-3.0-or-later
"""User GLSL in the core (core/user_glsl.py, the CUSTOM leaf of codegen):
every global a Text declares is prefixed and nothing else changes, so the
generated map() evaluates the user's own function, placed and divided by
its Lipschitz value (checked in the CPU interpreter against float64 numpy);
bad Texts are refused with their line; compiler logs map back to the Text."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from addon.core import codegen, frame, ir, user_glsl
from test_culling import _rigid
from test_generated_code import QUICK, _cpu_own

_settings = settings(max_examples=8 if QUICK else 25, deadline=None, derandomize=True)

# Names the add-on's own GLSL uses, and GLSL-looking ones a user might pick.
_CLASHING = ("map", "mapRay", "sdSphere", "sdBox", "opUnion", "opTransform", "frame", "scene", "sceneAlbedo",
             "trace", "d0", "c0", "main", "out_color", "SceneData", "FrameData", "calcNormal", "helper", "k")


def _world_points(rng, n=10, spread=3.0):
    return rng.uniform(-spread, spread, size=(n, 3))


@_settings
@given(names=st.lists(st.sampled_from(_CLASHING), min_size=3, max_size=3, unique=True),
       matrix=_rigid(spread=2.0), k=st.floats(1.0, 4.0), extra=st.floats(1.0, 2.0), seed=st.integers(0, 2**31))
def test_map_is_the_users_function_placed_and_divided_by_its_lipschitz_value(names, matrix, k, extra, seed):
    """A Text whose helpers, constant and struct carry the add-on's names.
    It describes a ball of radius 0.7 around local (0, 0, 0.2) with a field
    k times a distance; asserting Lipschitz k * extra gives map() = the
    world distance to that ball (a rigid placement keeps distances) divided
    by extra: never more than the distance, and exactly it at extra = 1.
    (A uniform scale s makes the ball's world radius 0.7 s.)"""
    helper, const, kind = names
    text = (f"// helpers\nstruct {kind} {{ vec3 c; float r; }};\nconst float {const} = {k!r};\n"
            f"float {helper}({kind} b, vec3 q)\n{{\n  return length(q - b.c) - b.r;\n}}\n"
            f"float sdf(vec3 p)\n{{\n  {kind} b = {kind}(vec3(0.0, 0.0, 0.2), 0.7);\n"
            f"  return {const} * {helper}(b, p);\n}}\n")
    node = ir.Custom("mine", matrix, text, "mine.glsl", lipschitz=k * extra)
    centre = matrix[:3, :3] @ np.array([0.0, 0.0, 0.2]) + matrix[:3, 3]
    pts = _world_points(np.random.default_rng(seed)) + centre
    scale = np.linalg.norm(matrix[:3, 0])
    truth = np.linalg.norm(pts - centre, axis=1) - 0.7 * scale
    for variant in ("uniform", "constant"):
        cpu = _cpu_own(codegen.generate(ir.SceneTree([node]), entry="probe", values=variant))
        got = np.array([cpu.call("map", p) for p in pts])
        np.testing.assert_allclose(got, truth / extra, rtol=2e-5, atol=2e-5)  # values travel as float32
        assert np.all(got <= np.maximum(truth, truth / extra) + 2e-5)


def test_prefixing_changes_only_the_declared_globals_and_keeps_every_line():
    text = """\
struct Ball { vec3 c; float r; };   // a struct, its members stay
const float frame = 0.5, scene = 2.0, r = 1.0, xy = 3.0;
Ball map;
float sdSphere(vec3 p, float s);
float sdSphere(vec3 p, float s) { float map = s; return length(p) - map; }
float sdf(vec3 p)
{
  vec3 q = p.xyz;   /* frame in a comment */
  Ball b = Ball(q, frame);
  return sdSphere(p - b.c, b.r * scene) + length(q.xy) * r * xy;
}
"""
    code = user_glsl.prepare(text, "u3_")
    assert code.names == ("Ball", "frame", "map", "r", "scene", "sdSphere", "sdf", "xy") and code.entry == "u3_sdf"
    assert len(code.source.splitlines()) == len(text.splitlines())
    assert code.source.splitlines()[0] == "struct u3_Ball { vec3 c; float r; };   // a struct, its members stay"
    assert "const float u3_frame = 0.5, u3_scene = 2.0, u3_r = 1.0, u3_xy = 3.0;" in code.source
    assert "u3_Ball u3_map;" in code.source and "float u3_sdSphere(vec3 p, float s);" in code.source
    # a local of a global's name is renamed with it: the same meaning
    assert "{ float u3_map = s; return length(p) - u3_map; }" in code.source
    assert "vec3 q = p.xyz;   /* frame in a comment */" in code.source  # comments and swizzles untouched
    # members and swizzles named like globals (b.r, q.xy) are not the globals
    assert "return u3_sdSphere(p - b.c, b.r * u3_scene) + length(q.xy) * u3_r * u3_xy;" in code.source
    # GLSL's own words are never taken for the user's globals
    assert "precision" not in user_glsl.prepare("precision highp float;\nfloat sdf(vec3 p) { return 1.0; }\n",
                                                "u0_").names


@pytest.mark.parametrize("text, line, message", [
    ("", None, "the Text is empty"),
    ("  \n// only a comment\n/* and\n another */\n", None, "the Text is empty"),
    ("float f(vec3 p) { return 1.0; }", None, "it defines no float sdf(vec3 p)"),
    ("\n\nvec3 sdf(vec3 p) { return p; }", 3, "sdf() must be declared as float sdf(vec3 p)"),
    ("float sdf(vec3 p, float r) { return 1.0; }", 1, "sdf() must be declared as float sdf(vec3 p)"),
    ("float sdf(vec3 p)\n{\n  return 1.0;\n}\n  #define X 2\n", 5, "preprocessor directives"),
    ("/* #define X in a comment is fine */\nfloat sdf(vec3 p)\n{\n#if 1\n return 1.0;\n#endif\n}\n", 4,
     "preprocessor directives"),
    ("float sdf(vec3 p) { return 1.0; }\n// " + "x" * user_glsl.MAX_SOURCE_CHARS, None, "characters"),
])
def test_texts_that_are_no_sdf_are_refused_with_their_line(text, line, message):
    with pytest.raises(user_glsl.UserCodeError) as err:
        user_glsl.prepare(text, "u0_")
    assert err.value.line == line and message in err.value.message


def test_accepted_entry_points():
    for text in ("float sdf(vec3 p) { return 1.0; }", "float sdf(in vec3 p) { return 1.0; }",
                 "highp float sdf(const in highp vec3 p) { return 1.0; }",
                 "// /* a comment that opens\nfloat sdf(vec3 p) { return 1.0; }"):
        assert user_glsl.prepare(text, "u0_").entry == "u0_sdf"


def test_compile_logs_map_back_to_the_text():
    """Blender's normalised log (as printed for llvmpipe), and drivers' own
    forms; the wrapper's call (line 1,000,000 on) is line 0."""
    blender = """00:00.477  gpu.shader       | ERROR pyGPU_Shader FragShader:
                            |   276 |   return lenght(p) - u0_helper(1.0);
                            |       | :3:10: Error: no function with name 'lenght'
                            |       | :3:10: Error: operands to arithmetic operators must be numeric
                            |       | :7:3: Error: `u0_frame' undeclared\x00
                            |       | :1000002:28: Error: no matching function for call to `u0_sdf(vec3)'
"""
    errs = user_glsl.compile_errors(blender, "u0_")
    assert errs == [(3, "no function with name 'lenght'"), (3, "operands to arithmetic operators must be numeric"),
                    (7, "`frame' undeclared"), (0, "no matching function for call to `sdf(vec3)'")]
    assert user_glsl.error_text("a.glsl", errs) == \
        "Text 'a.glsl' line 3: no function with name 'lenght' (more errors on line 7)"
    assert user_glsl.compile_errors("0:12(5): error: syntax error, unexpected '}'", "u0_") == \
        [(12, "syntax error, unexpected '}'")]
    assert user_glsl.compile_errors("ERROR: 0:4: 'u0_x' : undeclared identifier", "u0_") == \
        [(4, "'x' : undeclared identifier")]
    assert user_glsl.compile_errors("warning only: nothing here", "u0_") == []
    # Blender 4.5: errors without numbers, placed by the source line echoed
    # after them (matched in the Text), or left without a line
    source = "// a sphere\nfloat u0_sdf(vec3 p)\n{\n  return lenght(p) - 1.0;\n}\n"
    blender45 = """ERROR (gpu.shader): pyGPU_Shader FragShader:
      |
      | Error: no function with name 'lenght'
      | Error: operands to arithmetic operators must be numeric
      |
  258 |   return lenght(p) - 1.0;
      |   ^
      | Error: could not implicitly convert return value to float, in function `u0_sdf'
"""
    assert user_glsl.compile_errors(blender45, "u0_", source) == [
        (4, "no function with name 'lenght'"), (4, "operands to arithmetic operators must be numeric"),
        (4, "could not implicitly convert return value to float, in function `sdf'")]
    lone = "ERROR (gpu.shader): pyGPU_Shader FragShader:\n      |\n      | Error: initializer of type vec3\n"
    assert user_glsl.compile_errors(lone, "u0_", source) == [(None, "initializer of type vec3")]
    assert user_glsl.error_text("a.glsl", [(None, "initializer of type vec3")]) == \
        "Text 'a.glsl': initializer of type vec3"
    assert user_glsl.error_text("a.glsl", [(0, "no matching function")]).startswith(
        "Text 'a.glsl': sdf() cannot be called as float sdf(vec3 p)")
    assert "gave no message" in user_glsl.error_text("a.glsl", [])


def test_the_check_shader_holds_only_the_text_numbered_as_written():
    code = user_glsl.prepare("float sdf(vec3 p)\n{\n  return 1.0;\n}\n", "u0_")
    src = user_glsl.check_source(code)
    assert src.startswith("float u0_sdf(vec3 p)\n")  # the Text's line 1 is the source's
    assert f"#line {user_glsl.WRAPPER_LINE}\n" in src and "u0_sdf(vec3(0.0))" in src
    assert "map" not in src and "scene" not in src


def _ball(name, text, x):
    m = np.eye(4)
    m[0, 3] = x
    return ir.Custom(name, m, text, f"{name}.glsl")


def test_each_distinct_text_is_emitted_once_with_its_own_prefix():
    a = "float helper(vec3 p) { return length(p) - 0.5; }\nfloat sdf(vec3 p) { return helper(p); }\n"
    b = "float helper(vec3 p) { return length(p) - 0.25; }\nfloat sdf(vec3 p) { return helper(p); }\n"
    tree = ir.SceneTree([_ball("A", a, -2.0), _ball("A2", a, 0.0), _ball("B", b, 2.0)])
    prog = codegen.generate(tree, entry="probe", values="constant")
    src = prog.fragment_source
    assert src.count("float u0_helper(") == 1 and src.count("float u1_helper(") == 1
    assert src.count("u0_sdf(") == 3 and src.count("u1_sdf(") == 2  # the definition and the calls
    cpu = _cpu_own(prog)
    for x, r in ((-2.0, 0.5), (0.0, 0.5), (2.0, 0.25)):
        # beside each ball, nearer to it than to the others
        assert cpu.call("map", np.array([x, 0.0, 0.4])) == pytest.approx(0.4 - r, abs=1e-6)
    assert codegen.generate(tree, entry="probe", values="constant").key == prog.key  # deterministic


def test_folding_values_never_touches_user_code():
    """A bake folds the scene's and camera's values into the source: user
    locals called frame or scene, with members, come through unchanged."""
    text = ("struct S { vec3 v[2]; };\nfloat sdf(vec3 p)\n{\n  vec3 frame = p;\n  S scene = S(vec3[2](p, p));\n"
            "  return length(frame.xy) + scene.v[1].z * 0.0 - 1.0;\n}\n")
    node = _ball("C", text, 0.0)
    view = frame.View(np.eye(4), _projection(), 32, 24)
    data = frame.pack_frame(view, frame.TraceSettings(), frame.Lighting())
    prog = codegen.generate(ir.SceneTree([node]), values="constant", frame=data)
    assert "  return length(frame.xy) + scene.v[1].z * 0.0 - 1.0;" in prog.fragment_source
    assert prog.frame is not None  # the camera was folded elsewhere


def _projection():
    n, f, t = 0.1, 100.0, np.tan(0.4)
    return np.array([[1 / (t * 4 / 3), 0, 0, 0], [0, 1 / t, 0, 0], [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                     [0, 0, -1, 0]])


def test_user_glsl_takes_a_generated_program_and_refuses_bad_text_in_the_generator():
    node = _ball("C", "float sdf(vec3 p) { return length(p) - 1.0; }", 0.0)
    tree = ir.SceneTree([node] + [ir.Primitive(f"s{i}", "SPHERE", np.eye(4)) for i in range(3)])
    # the data-driven evaluator holds no user code: a bake falls back to a generated program
    prog = codegen.generate_chosen(tree, interactive=False, rays=1e12)
    assert prog.variant == "constant" and "u0_sdf" in prog.fragment_source
    with pytest.raises(ValueError, match="C: Text 'C.glsl' it defines no float sdf"):
        codegen.generate(ir.SceneTree([_ball("C", "float f(vec3 p) { return 1.0; }", 0.0)]))
    with pytest.raises(ValueError, match="Lipschitz constant must be a positive number"):
        ir.Custom("C", np.eye(4), "float sdf(vec3 p) { return 1.0; }", lipschitz=0.0)


def test_what_is_and_is_not_a_global_declaration():
    """Cases mutation testing found unexercised: a global after a struct's
    body, arrays (a size before the name), names only called or read at
    global scope, locals and parameters inside nested braces and
    parentheses, and GLSL's own type words."""
    text = """\
struct Pair { float a; float b; } pair;
float[2] weights = float[2](0.25, 0.75);
const float k = max(abs(-1.0), 0.5), j = min(k, 2.0);
float helper(vec3 p, float r)
{
  float inner = r;
  if ((p.x > 0.0) && (p.y > 0.0)) { float deep = inner; return deep; }
  return (length(p) - inner) * weights[1] + pair.a * j;
}
float sdf(vec3 p) { return helper(p, k); }
"""
    code = user_glsl.prepare(text, "u0_")
    assert code.names == ("Pair", "helper", "j", "k", "pair", "sdf", "weights")
    src = code.source.splitlines()
    assert src[0] == "struct u0_Pair { float a; float b; } u0_pair;"
    assert src[1] == "float[2] u0_weights = float[2](0.25, 0.75);"
    assert src[2] == "const float u0_k = max(abs(-1.0), 0.5), u0_j = min(u0_k, 2.0);"
    assert src[6] == "  if ((p.x > 0.0) && (p.y > 0.0)) { float deep = inner; return deep; }"
    assert src[7] == "  return (length(p) - inner) * u0_weights[1] + u0_pair.a * u0_j;"
    assert src[9] == "float u0_sdf(vec3 p) { return u0_helper(p, u0_k); }"
    # a precision statement names a type, no global (sampler types are GLSL's words too)
    assert user_glsl.prepare("precision highp sampler2D;\nfloat sdf(vec3 p) { return 1.0; }\n", "u0_").names == ("sdf",)
