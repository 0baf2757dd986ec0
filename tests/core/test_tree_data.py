# SPDX-License-Identifier: GPL-3.0-or-later
"""The data-driven evaluator (addon/core/tree_data.py, glsl/eval_data.glsl),
run as written on the CPU in float64: deep trees against the float64
reference, its limits named, its culled walk reading few leaves; and the one
place that chooses a variant. (Random trees, culled unions and the tracer run
over every variant in test_generated_code, test_culling and test_step_methods.)"""
from __future__ import annotations

import numpy as np
import pytest

import reference as ref
from addon.core import codegen, ir, tree_data
from test_generated_code import _cpu, _to_ref


def _at(x, y=0.0, z=0.0, s=1.0):
    m = np.eye(4)
    m[:3, :3] *= s
    m[:3, 3] = (x, y, z)
    return m


def _chain(depth: int, deep_first: bool) -> ir.Node:
    """Operations nested ``depth`` levels; each holds a primitive and the
    next level, the deep operand first or last."""
    node: ir.Node = ir.Primitive("core", "SPHERE", _at(0.0), radius=1.0)
    ops = ("UNION", "DIFFERENCE", "INTERSECTION")
    for i in range(depth):
        prim = ir.Primitive(f"p{i}", ("BOX", "SPHERE", "TORUS")[i % 3], _at(0.02 * i, 0.01 * i), radius=1.2,
                            size=(1.1, 1.1, 1.1), minor_radius=0.3)
        op = ops[i % 3]
        blend = 0.1 if i % 4 == 0 else 0.0
        kids = [node, prim] if deep_first else [prim, node]  # a deep subtracted operand is emitted first, swapped
        node = ir.Operation(f"o{i}", op, blend, kids)
    return node


@pytest.mark.parametrize("deep_first", [True, False])
def test_a_tree_100_levels_deep_fits_a_shallow_stack(deep_first):
    """The deeper operand is emitted first (swapped where it comes last), so
    a chain needs two stack slots at any depth, and map() is the reference."""
    tree = ir.SceneTree([_chain(100, deep_first)])
    program = codegen.generate(tree, entry="probe", values="data")
    cpu = _cpu(program)
    pts = np.random.default_rng(7).uniform(-2.0, 2.0, size=(12, 3))
    expected = ref.scene_eval(ref.Op("UNION", [_to_ref(r) for r in tree.roots]), pts)[0]
    got = np.array([cpu.call("map", p) for p in pts])
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)  # values travel as float32
    swaps = [program.values[a, 3] for a, op in tree_data.instructions(program.values) if op == tree_data.OP_OP]
    assert len(swaps) == 100 and (sum(swaps) > 0) == (not deep_first)


def _balanced(levels: int, i: int = 0) -> ir.Node:
    if levels == 0:
        return ir.Primitive(f"b{i}", "SPHERE", _at(0.01 * i), radius=1.0)
    return ir.Operation(f"i{levels}-{i}", "INTERSECTION", 0.0,
                        [_balanced(levels - 1, 2 * i), _balanced(levels - 1, 2 * i + 1)])


def test_a_tree_that_needs_more_stack_than_the_interpreter_has_is_refused_by_name():
    """A balanced binary tree of L levels needs L + 1 slots (Sethi-Ullman)."""
    assert codegen.generate(ir.SceneTree([_balanced(tree_data.DATA_STACK - 1)]), values="data")
    with pytest.raises(tree_data.DataError, match=r"needs 10 stack slots.*holds 9 \(DATA_STACK\)"):
        codegen.generate(ir.SceneTree([_balanced(tree_data.DATA_STACK)]), values="data")


def test_non_finite_values_are_refused():
    prim = ir.Primitive("huge", "SPHERE", _at(0.0), radius=float("inf"))
    with pytest.raises(tree_data.DataError, match="non-finite"):
        tree_data.encode(ir.SceneTree([prim]))


def test_the_culled_walk_reads_few_leaves_nearest_first():
    """A row of 1,024 unit spheres: near any of them the walk reads the two
    leaves of its group (nearest first, the first one found prunes the
    rest) and about two boxes a level; the value is exact."""
    n = 1024
    tree = ir.SceneTree([ir.Primitive(f"s{i}", "SPHERE", _at(3.0 * i), radius=1.0) for i in range(n)])
    cpu = _cpu(codegen.generate(tree, entry="probe", values="data", cull=True))
    real, calls = cpu.call, []

    def spy(name, *args):
        calls.append(name)
        return real(name, *args)

    cpu.call = spy
    for x in (0.0, 3.0 * 517, 3.0 * (n - 1)):
        calls.clear()
        d = cpu.call("map", np.array([x, 1.5, 0.0]))
        assert abs(d - 0.5) < 1e-6
        assert calls.count("sdSphere") <= 3, calls.count("sdSphere")  # measured: 2
        assert calls.count("dataBoxNear") <= 20, calls.count("dataBoxNear")  # measured: 18, two a level


def _spheres(n: int) -> ir.SceneTree:
    return ir.SceneTree([ir.Primitive(f"s{i}", "SPHERE", _at(3.0 * i)) for i in range(n)])


def test_interactive_drawing_switches_to_the_data_evaluator_beyond_the_smallest_uniform_block():
    """Unculled, five slots a sphere: 204 spheres fit 1,024 slots (16 KiB,
    OpenGL's minimum block size) and keep the uniform buffer; 205 do not,
    and take the data-driven evaluator, which never recompiles either."""
    assert codegen.UNIFORM_SLOT_LIMIT * 16 == 16384
    # the largest scene whose generated values fit 16 KiB of vec4s, found from the programs themselves
    fits = [n for n in range(195, 215) if len(codegen.generate(_spheres(n), cull=False).values) * 16 <= 16384]
    assert fits == list(range(195, 205))  # five vec4s a sphere: 204 x 5 = 1,020 slots
    assert codegen.choose_variant(_spheres(fits[-1]), interactive=True) == "uniform"
    assert codegen.choose_variant(_spheres(fits[-1] + 1), interactive=True) == "data"
    # culling adds a sphere a group: the estimate stays above the real count
    culled = codegen.generate(_spheres(180), cull=True)
    assert codegen._leaf_counts(_spheres(180), cull=True)[1] >= len(culled.values)


def test_bakes_take_the_variant_the_cost_model_prefers():
    small, large = 320 * 240, 1920 * 1080 * 16
    assert codegen.choose_variant(_spheres(16), interactive=False, rays=large) == "constant"
    assert codegen.choose_variant(_spheres(16), interactive=False, rays=small) == "constant"
    # 256 leaves: the generated program's compile (6.8 s measured) outweighs a small frame...
    assert codegen.choose_variant(_spheres(256), interactive=False, rays=small) == "data"
    # ...but not sixteen samples at 1080p, where its cheaper rays win
    assert codegen.choose_variant(_spheres(256), interactive=False, rays=large) == "constant"
    # beyond the source size drivers compile, always data
    assert codegen.choose_variant(_spheres(1300), interactive=False, rays=large) == "data"


def test_the_bake_choice_moves_one_way_with_rays_and_with_leaves():
    """Properties of the cost model's choice, not its formula: more rays
    (the same scene) never turn a generated program into the data evaluator,
    whose rays cost more; more leaves (the same rays) never turn the data
    evaluator back into a generated program, whose compile grows with them."""
    counts = (8, 32, 96, 160, 256, 384, 640, 1024, 1400)
    rays = [320 * 240 * 4 ** k for k in range(6)]
    chosen = {(n, r): codegen.choose_variant(_spheres(n), interactive=False, rays=r) for n in counts for r in rays}
    assert set(chosen.values()) == {"constant", "data"}  # both occur on this grid
    for n in counts:
        seq = [chosen[n, r] for r in rays]
        assert seq == sorted(seq, key=lambda v: v == "constant"), (n, seq)  # data first, then constant
    for r in rays:
        seq = [chosen[n, r] for n in counts]
        assert seq == sorted(seq, key=lambda v: v == "data"), (r, seq)  # constant first, then data



def test_a_second_copy_of_the_tracer_only_where_a_bake_repays_its_compile():
    """SDF_FIRST_APART (two inlined tracers, frames up to 12 % faster, twice
    the field to compile): never in the viewport nor with algebraic
    surfaces; in a bake only where the cost model's frame saving exceeds
    the second copy's compile, and the chosen program says so."""
    from addon.core.polynomial import parse
    small, large = 320 * 240, 1920 * 1080 * 16
    assert not codegen.first_apart(_spheres(16), interactive=True, rays=large, variant="uniform")
    # 16 spheres: 0.06 s of trace at 320x240 repays nothing, 11 s at 1080p x 16 does
    assert not codegen.first_apart(_spheres(16), interactive=False, rays=small, variant="constant")
    assert codegen.first_apart(_spheres(16), interactive=False, rays=large, variant="constant")
    alg = ir.SceneTree([ir.Algebraic("a", np.eye(4), parse("x^2 + y^2 + z^2 - 1"))])
    assert not codegen.first_apart(alg, interactive=False, rays=large, variant="constant")
    for n, rays in ((16, small), (16, large), (256, large), (4096, large)):
        tree = _spheres(n)
        program = codegen.generate_chosen(tree, interactive=False, rays=rays)
        compile_s, trace_s = codegen.estimated_parts(program.variant, n, rays)
        assert program.first_apart == (0.08 * trace_s > 0.4 * compile_s)
        assert f"#define SDF_FIRST_APART {int(program.first_apart)}" in program.fragment_source
    viewport = codegen.generate_chosen(_spheres(16), interactive=True)
    assert not viewport.first_apart and "#define SDF_FIRST_APART 0" in viewport.fragment_source
    assert "#define SDF_FIRST_APART 1" in codegen.generate(_spheres(16), first_apart=True).fragment_source

def test_algebraic_surfaces_keep_generated_programs():
    from addon.core.polynomial import parse
    alg = ir.Algebraic("a", np.eye(4), parse("x^2 + y^2 + z^2 - 1"))
    tree = ir.SceneTree([alg] + _spheres(300).roots)
    assert codegen.choose_variant(tree, interactive=False) == "constant"
    assert codegen.choose_variant(tree, interactive=True) == "constant"  # too many values for the buffer
    assert codegen.choose_variant(ir.SceneTree([alg]), interactive=True) == "uniform"
    with pytest.raises(tree_data.DataError, match="a: the data-driven evaluator holds primitives"):
        codegen.generate(tree, values="data")


def test_the_data_program_does_not_change_with_the_scene():
    """One source and key for every scene (with the same structural
    settings): a new scene or an edit uploads texels and never recompiles."""
    a = codegen.generate(_spheres(3), values="data")
    b = codegen.generate(ir.SceneTree([_chain(20, True)]), values="data")
    assert a.key == b.key and a.fragment_source == b.fragment_source
    assert not np.array_equal(a.values, b.values)
    assert a.uniform_values.shape == (1, 4)
    assert a.data_texels.shape[1:] == (tree_data.DATA_WIDTH, 4)
    assert codegen.generate(_spheres(3), values="data", shadows=True).key != a.key


def test_a_tree_too_deep_for_the_interpreter_falls_back_to_a_generated_program():
    """1,024 leaves in a balanced tree of intersections need 11 stack slots:
    the data evaluator the size would pick refuses it, and the chosen
    program is a generated one instead, for bakes and the viewport alike."""
    tree = ir.SceneTree([_balanced(10)])
    assert codegen.choose_variant(tree, interactive=False) == "data"
    assert codegen.generate_chosen(tree, interactive=False).variant == "constant"
    assert codegen.generate_chosen(tree, interactive=True).variant == "constant"  # 6,000 slots: no uniform
    assert codegen.generate_chosen(_spheres(300), interactive=False).variant == "data"


def test_the_chosen_data_program_always_culls():
    """scene.sdf.culling is for generated programs; the data evaluator
    unculled would read every leaf per evaluation."""
    p = codegen.generate_chosen(_spheres(300), interactive=False, cull=False)
    assert p.variant == "data" and tree_data.OP_BRANCH in {op for _, op in tree_data.instructions(p.values)}


def _branches(node: ir.Node) -> int:
    """Culled groups (BRANCH instructions) in the data evaluator's code."""
    return sum(op == tree_data.OP_BRANCH for _, op in tree_data.instructions(tree_data.encode(ir.SceneTree([node]))))


def test_the_data_evaluator_culls_only_where_culling_is_exact():
    """Hard unions of many operands are culled wherever their value is used
    as it is (at the top, inside hard unions and intersections, as an
    intersection's later operand); never inside a soft operation, even one
    level further down, or as a subtracted operand, where skipping a far
    group could raise the blended or negated value."""
    def many(tag):
        return ir.Operation(f"many {tag}", "UNION", 0.0,
                            [ir.Primitive(f"b{tag}{i}", "SPHERE", _at(2.0 * i), radius=0.5) for i in range(20)])

    box = ir.Primitive("box", "BOX", _at(20.0), size=(30.0, 2.0, 2.0))
    exact = [many("top"), ir.Operation("u", "UNION", 0.0, [box, many("u")]),
             ir.Operation("i", "INTERSECTION", 0.0, [box, many("i")]),
             ir.Operation("d", "DIFFERENCE", 0.0, [many("d"), box])]
    for node in exact:
        assert _branches(node) > 0, node.name
    blended = [ir.Operation("soft", "UNION", 0.3, [many("s"), box]),
               ir.Operation("soft", "INTERSECTION", 0.3, [ir.Operation("hard", "INTERSECTION", 0.0, [box, many("h")]),
                                                          box]),
               ir.Operation("cut", "DIFFERENCE", 0.0, [box, many("c")]),
               ir.Operation("cut", "DIFFERENCE", 0.0, [box, ir.Operation("hard", "UNION", 0.0, [box, many("n")])])]
    for node in blended:
        assert _branches(node) == 0, node.name


def test_a_patched_leaf_gives_the_freshly_encoded_field():
    """Moving and resizing primitives of a culled scene (40 balls and boxes,
    a soft pair among them, one leaf inside an operation) by patching their
    words and growing the boxes of the groups holding them gives map() of
    the tree encoded afresh: the culling stays exact with the old grouping
    (evaluated at points near every leaf, old place and new)."""
    rng = np.random.default_rng(11)
    leaves = []
    for i in range(40):
        shape = ("SPHERE", "BOX")[i % 2]
        leaves.append(ir.Primitive(f"l{i}", shape, _at(*rng.uniform(-8.0, 8.0, 3)), radius=float(rng.uniform(0.3, 0.8)),
                                   size=tuple(rng.uniform(0.2, 0.6, 3))))
    pair = ir.Operation("pair", "UNION", 0.3, [leaves[0], leaves[1]])
    tree = ir.SceneTree([pair] + leaves[2:])
    program = codegen.generate(tree, entry="probe", values="data", cull=True)
    data = program.scene_data
    before = [leaf.matrix[:3, 3].copy() for leaf in leaves]
    moved = [0, 5, 17, 33]
    for k in moved:
        leaf = leaves[k]
        leaf.matrix = _at(*(leaf.matrix[:3, 3] + rng.uniform(-6.0, 6.0, 3)))
        leaf.radius *= 1.5
        leaf.size = tuple(1.3 * v for v in leaf.size)
        assert tree_data.patch_leaf(data, leaf)
    fresh = codegen.generate(ir.SceneTree(list(tree.roots)), entry="probe", values="data", cull=True)
    fresh_data = tree_data.encode_rebasable(ir.SceneTree([ir.flattened(r) for r in tree.roots]), cull=True)
    assert not np.array_equal(fresh_data.values, data.values)  # the grouping differs: a real patch, not a rebuild
    patched_cpu, fresh_cpu = _cpu(program), _cpu(fresh, scene_data=fresh_data.at((0, 0, 0)).astype(np.float64)
                                                  .reshape(-1, tree_data.DATA_WIDTH, 4))
    pts = [p + rng.uniform(-1.5, 1.5, 3) for k in moved for p in (before[k], leaves[k].matrix[:3, 3])]
    pts += [leaf.matrix[:3, 3] + rng.uniform(-1.0, 1.0, 3) for leaf in leaves[::5]]
    expected = ref.scene_eval(ref.Op("UNION", [_to_ref(r) for r in tree.roots]), np.array(pts))[0]
    got = np.array([patched_cpu.call("map", p) for p in pts])
    np.testing.assert_allclose(got, [fresh_cpu.call("map", p) for p in pts], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)
    # a leaf not in the encoding, or one now drawing nothing, is refused: encode afresh
    assert not tree_data.patch_leaf(data, ir.Primitive("stranger", "SPHERE", _at(0.0)))
    leaves[9].matrix = np.diag([0.0, 1.0, 1.0, 1.0])
    assert not tree_data.patch_leaf(data, leaves[9])


def _glsl(name: str) -> str:
    import os
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with open(os.path.join(root, "glsl", name), encoding="utf-8") as f:
        return f.read()


def test_the_interpreters_limits_are_the_encoders():
    """The GLSL interpreter and the encoder agree on every limit they share:
    the stack (the top and its registers s0..), open culled unions, deferred
    groups and the texture's row width; a mismatch would read past an array
    or refuse a tree the shader could draw."""
    import re
    src = _glsl("eval_data.glsl")
    registers = re.search(r"float (s0 = 0\.0(?:, s\d+ = 0\.0)*);", src).group(1).count("=")
    assert registers + 1 == tree_data.DATA_STACK  # and `top`
    for name in ("DATA_NESTING", "DATA_DEFER"):
        assert int(re.search(rf"const int {name} = (\d+);", src).group(1)) == getattr(tree_data, name), name
    assert int(re.search(r"const int DATA_WIDTH = (\d+);", _glsl("data_fetch.glsl")).group(1)) == tree_data.DATA_WIDTH


def test_a_tree_that_fills_the_stack_exactly_draws_its_reference():
    """A balanced tree of DATA_STACK - 1 levels needs every stack slot: the
    interpreter's map() equals the float64 reference (the intersection of
    256 offset balls, empty here, so the values are its max), as with room
    to spare."""
    tree = ir.SceneTree([_balanced(tree_data.DATA_STACK - 1)])
    program = codegen.generate(tree, entry="probe", values="data")
    cpu = _cpu(program)
    pts = np.random.default_rng(3).uniform(-1.2, 1.5, size=(8, 3))
    expected = ref.scene_eval(ref.Op("UNION", [_to_ref(r) for r in tree.roots]), pts)[0]
    got = np.array([cpu.call("map", p) for p in pts])
    assert np.ptp(expected) > 0.5  # points that tell the balls apart
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)


def _nested_rows(levels: int, n: int = 16, spacing: float = 3.0, offset=(0.0, 0.0, 0.0), name="r") -> ir.Node:
    """``n`` spheres in a row, every other one replaced by a nested row of
    the next level (a culled union inside a culled union), ``levels`` deep."""
    kids = []
    for i in range(n):
        at = np.array(offset) + np.array([spacing * i, 0.0, 0.0])
        if levels > 1 and i % 4 == 1:  # inside an intersection, so the unions are not flattened into one
            inner = _nested_rows(levels - 1, n, spacing / n, tuple(at + [0.0, 2.0, 0.0]), f"{name}{i}.")
            kids.append(ir.Operation(f"{name}{i}x", "INTERSECTION", 0.0,
                                     [ir.Primitive(f"{name}{i}big", "SPHERE", _at(*at), radius=50.0), inner]))
        else:
            kids.append(ir.Primitive(f"{name}{i}", "SPHERE", _at(*at), radius=0.9 * min(spacing, 1.0) / 2))
    return ir.Operation(f"{name}u", "UNION", 0.0, [ir.Primitive(f"{name}w", "SPHERE", _at(*offset), radius=0.1),
                                                     *kids])


@pytest.mark.parametrize("levels", [tree_data.DATA_NESTING, tree_data.DATA_NESTING + 1])
def test_culled_unions_nested_to_the_limit_and_past_it_draw_their_reference(levels):
    """Culled unions inside culled unions, to DATA_NESTING levels and one
    more (the one past the limit is folded unculled): the walk defers and
    resumes groups across the levels and map() is the unculled value."""
    tree = ir.SceneTree([_nested_rows(levels)])
    program = codegen.generate(tree, entry="probe", values="data", cull=True)
    begins = sum(1 for _, op in tree_data.instructions(program.values) if op == tree_data.OP_BEGIN)
    assert begins >= tree_data.DATA_NESTING  # every level up to the limit is culled
    cpu = _cpu(program)
    rng = np.random.default_rng(levels)
    pts = np.concatenate([rng.uniform([-1, -1, -1], [48, 3, 1], size=(5, 3)),
                          rng.uniform([3, 1.5, -0.2], [6.5, 2.5, 0.2], size=(3, 3))])  # near the nested rows
    expected = ref.scene_eval(ref.Op("UNION", [_to_ref(r) for r in tree.roots]), pts)[0]
    got = np.array([cpu.call("map", p) for p in pts])
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)
