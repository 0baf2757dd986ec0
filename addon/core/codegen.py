# SPDX-License-Identifier: GPL-3.0-or-later
"""GLSL generation: one walk of the SDF tree emits a ``map(p)`` that inlines
exactly the primitives and operations present, the list of ``glsl/`` files
they need, and the uniform values those expressions read.

Two variants of the same program, chosen by ``values=``:
- ``"uniform"``: only the tree's shape reaches the source text; every number
  (transforms, sizes, blend radii) lives in the ``SceneData`` uniform buffer,
  so the source is a structural key and a value edit never recompiles (the
  viewport while it is being edited);
- ``"constant"``: the same source with every ``scene.v[i]`` replaced by its
  float32 value as a literal, which the compiler folds (bakes, whose values
  do not change while they render);
- ``"data"``: no generated map(): a fixed interpreter (glsl/eval_data.glsl)
  reads the tree from a texture (core/tree_data.py), so neither the source
  nor the compile time grows with the scene (large scenes).

:func:`choose_variant` picks one, in one place, from measurements.
"""
from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from .alg_kernels import kernels
from .algebraic_codegen import AlgebraicCode
from .bounds import assembly_bound, bound, enclose
from .frame import FRAME_ARRAYS, FRAME_LAYOUT, PER_DRAW
from .ir import (DEFAULT_SURFACE, Algebraic, Assembly, Custom, Fractal, Instance, Node, Operation, Primitive,
                 SceneTree, _own_surface, affine_inverse_and_scale, flattened, has_modifiers, resolved_surfaces)
from .rebase import Rebasable
from . import normals, tree_data, user_glsl

GLSL_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "glsl")

# vec4 slots per primitive: three rows of the inverse world matrix, the shape
# parameters, then (sigma_min, 0, 0, 0).
PRIMITIVE_SLOTS = 5

# shape -> (file, call with {q} = local point and {v} = the parameter vec4)
_PRIMITIVE_GLSL = {
    "SPHERE": ("sd_sphere.glsl", "sdSphere({q}, {v}.x)"),
    "BOX": ("sd_box.glsl", "sdBox({q}, {v}.xyz, {v}.w)"),
    "TORUS": ("sd_torus.glsl", "sdTorus({q}, {v}.x, {v}.y)"),
    "CYLINDER": ("sd_cylinder.glsl", "sdCylinder({q}, {v}.x, {v}.y)"),
    "CAPSULE": ("sd_capsule.glsl", "sdCapsule({q}, {v}.x, {v}.y)"),
    "PLANE": ("sd_plane.glsl", "sdPlane({q})"),
}

_HARD_OPS = {"UNION": "opUnion", "INTERSECTION": "opIntersection", "DIFFERENCE": "opDifference"}
_SMOOTH_OPS = {"UNION": "opSmoothUnion", "INTERSECTION": "opSmoothIntersection", "DIFFERENCE": "opSmoothDifference",
               "META": "opMeta"}

# Files every traced image needs, in include order, around the generated map.
_TRACE_HEAD = ("trace_stats.glsl", "camera_ray.glsl", "surface.glsl")
_TRACE_TAIL = ("sphere_trace.glsl", "normal_stencil.glsl", "shading_default.glsl", "main_trace.glsl")
_SHADOW_FILES = ("shadow_ray.glsl",)
_AO_FILES = ("ambient_occlusion.glsl",)
_LIGHT_FILES = ("sampling.glsl", "bsdf_principled.glsl", "lamp_sample.glsl")
# The lamp kinds a shader can light with (core/frame.py LAMP_KINDS) and
# the spherical emitters (Soft Falloff off): each has a define, 0 where the
# scene has none, so its code is left out.
ALL_LAMPS = frozenset(("SUN", "POINT", "SPOT", "RECT", "ELLIPSE", "SPHERE"))


def _shading_files(shadows: bool, ao: bool) -> tuple[str, ...]:
    """The shading files, before the tracer's tail: shadows and ambient
    occlusion only when on."""
    return _LIGHT_FILES + (_SHADOW_FILES if shadows else ()) + (_AO_FILES if ao else ())


def _lamp_defines(lamps: frozenset) -> str:
    kinds = set(lamps)
    if "SPOT" in kinds:
        kinds.add("POINT")  # a spot is a point lamp with a cone
    return "".join(f"#define SDF_LAMP_{k} {int(k in kinds)}\n" for k in sorted(ALL_LAMPS))
_PROBE_TAIL = ("main_probe.glsl",)

# Distance returned where the scene is empty; far beyond any max distance.
EMPTY_DISTANCE = 1e10


def primitive_parameters(prim: Primitive) -> tuple[float, float, float, float]:
    """The parameter vec4 a primitive's GLSL call reads."""
    s = prim.shape
    if s == "SPHERE":
        return (prim.radius, 0.0, 0.0, 0.0)
    if s == "BOX":
        return (*prim.size, prim.rounding)
    if s == "TORUS":
        return (prim.radius, prim.minor_radius, 0.0, 0.0)
    if s in ("CYLINDER", "CAPSULE"):
        return (prim.radius, prim.height, 0.0, 0.0)
    return (0.0, 0.0, 0.0, 0.0)


@lru_cache(maxsize=None)
def read_glsl(name: str) -> str:
    """Contents of one file in glsl/ (cached: the files ship with the add-on)."""
    with open(os.path.join(GLSL_DIR, name), encoding="utf-8") as f:
        return f.read()


@dataclass
class Program:
    """A generated shader: sources, structural key and uniform values."""

    entry: str
    typedef_source: str
    fragment_source: str
    vertex_source: str
    includes: tuple[str, ...]
    values: np.ndarray  # float32, shape (slots, 4): the SceneData buffer, or the data texture's texels
    key: str
    variant: str = "uniform"  # or "constant": the values are literals in the source
    step_method: str = ""  # the method the trace entry steps with
    frame: np.ndarray | None = None  # the FrameData folded into the source (bakes), or None
    shared_start: bool = False  # SDF_SHARED_START: reads the block_start sampler (see Renderer.render)
    albedo_out: bool = False  # SDF_ALBEDO_OUT: a fourth output, the pixel centre's albedo (bakes' EXR layer)
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))  # the world point the folded values are relative to
    scene_data: Rebasable | None = None  # the SceneData slots (data programs: the texels), re-based per view
    texture: Rebasable | None = None  # generated programs' scene_data texels (instance tables), or None
    id_names: tuple[str, ...] | None = None  # SDF_ID_OUT: the albedo output's alpha is a pick id naming id_names[id - 1]
    first_apart: bool = False  # SDF_FIRST_APART: a second inlined copy of the tracer for the pixel centre

    @property
    def uniform_values(self) -> np.ndarray:
        """What the SceneData buffer holds (one unused slot when folded)."""
        return self.values if self.variant == "uniform" else np.zeros((1, 4), dtype=np.float32)

    def uniform_values_at(self, origin) -> np.ndarray:
        """The SceneData buffer for a view whose points are offsets from
        ``origin`` (core/rebase.py); folded programs hold their placements
        around their own origin, which their views use (renderer.view_for)."""
        if self.variant != "uniform":
            return self.uniform_values
        return self.scene_data.at(origin) if self.scene_data is not None else self.values

    @property
    def has_texture(self) -> bool:
        """Whether the program reads the scene_data sampler."""
        return self.variant == "data" or self.texture is not None

    def texels_at(self, origin) -> np.ndarray | None:
        """The scene_data texture's texels, (rows, DATA_WIDTH, 4), around ``origin``."""
        source = self.scene_data if self.variant == "data" else self.texture
        if source is None:
            return None
        return source.at(origin).reshape(-1, tree_data.DATA_WIDTH, 4)

    @property
    def data_texels(self) -> np.ndarray | None:
        """The scene_data texture's texels around the world origin (data programs)."""
        if self.variant != "data":
            return None
        return self.values.reshape(-1, tree_data.DATA_WIDTH, 4)


# Culling: a hard union of at least CULL_MIN_OPERANDS operands is split into
# a tree of groups, each with a bounding sphere (core/bounds.py). map() keeps
# the running minimum of the union and an upper bound of its distance (the
# far side of the nearest sphere that surely holds a surface), and skips a
# group whose sphere is no nearer than either: the group cannot lower the
# union, so the value is the unculled one (exactly, where the operands'
# fields are true distances), in about log N groups.
CULL_MIN_OPERANDS = 16
CULL_LEAF = 2


# Marks the lines of map()'s walk that only sceneSurface() keeps: the
# surface (albedo and material) of every value, combined as the operations
# combine distances. A value dN has vec4 cN (albedo, specular) and float rN
# (roughness).
_ALBEDO_MARK = "/*albedo*/"
# Marks the lines only sceneId() keeps: the pick id of every value, taken
# from the operand of the larger weight (the colours' weights, so the id is
# that of the surface whose colour dominates). A value dN has float iN, the
# 1-based index of a top-level leaf or instance in Program.id_names.
_ID_MARK = "/*id*/"


class _Emitter:
    """State of one tree walk: code lines of map() and mapRay(), values,
    files used and the algebraic nodes' functions; with ``colors`` (the
    scene's surfaces differ), the surface lines of sceneSurface() among
    map()'s (marked)."""

    def __init__(self, entry: str, cull: bool = True, spatial: bool = True, colors: bool = False,
                 ids: bool = False) -> None:
        self.entry = entry
        self.colors = colors
        self.ids = ids
        self.id_of: dict[str, str] = {}  # distance variable dN -> the N of its pick id iN
        self.id_names: list[str] = []  # the nodes the pick ids 1, 2, ... name
        self.color_of: dict[str, str] = {}  # distance variable dN -> N, its surface's cN and rN
        self.inherited = [DEFAULT_SURFACE]
        self.lines: list[str] = []
        self.ray_lines: list[str] = []
        self.values: list[tuple[float, float, float, float]] = []
        self.files: set[str] = set()
        self.counter = 0
        self.algebraic: list[AlgebraicCode] = []
        self.blending = 0  # depth of soft operations around the node being emitted
        self.negated = 0  # depth of subtracted operands (their bounds must not be raised)
        self.cull = cull
        self.spatial = spatial  # constant programs: group by position, specialise transforms; uniform ones: tree order
        self.user: dict[str, user_glsl.UserCode] = {}  # a Text's source -> its prefixed code, one per distinct Text
        self.local = 0  # depth of assembly functions being emitted (0: map() itself, in world coordinates)
        self.origin = np.zeros(3)  # what constant programs' world placements are re-based on
        self.rows: list[int] = []  # slots holding rows of world placements (re-based with the view)
        self.points: list[int] = []  # slots holding world points (bounding sphere centres)
        self.assemblies: dict[int, str | None] = {}  # id(assembly) -> its function's name (None: draws nothing)
        self.functions: list[str] = []  # the assembly functions, each after those it calls
        self.table: list[tuple[float, float, float, float]] = []  # instance tables (the scene_data texels)
        self.table_rows: list[int] = []
        self.table_points: list[int] = []
        self.asm_loads: list[str] = []  # uniform programs: lines copying the assemblies' values (see assembly_function)

    def slot(self, v: tuple[float, float, float, float]) -> int:
        self.values.append(tuple(float(x) for x in v))
        return len(self.values) - 1

    def albedo_line(self, text: str) -> None:
        self.lines.append(f"  {_ALBEDO_MARK}{text}")

    def id_line(self, text: str) -> None:
        self.lines.append(f"  {_ID_MARK}{text}")

    def tracks_ids(self) -> bool:
        """Pick ids are those of map()'s own values: an assembly's function
        is shared by its instances, which carry one id each."""
        return self.ids and not self.local

    def own_id(self, node: Node, d: str | None) -> None:
        """Give ``d`` the pick id of ``node`` (a top-level leaf or instance)."""
        if d is not None and self.tracks_ids():
            self.id_names.append(node.name)
            self.id_line(f"float i{d[1:]} = {len(self.id_names)}.0;")
            self.id_of[d] = d[1:]

    def id_var(self, d: str) -> str:
        return f"i{self.id_of[d]}" if d in self.id_of else "0.0"

    def leaf_color(self, node: Node, d: str | None) -> str | None:
        """Give the leaf's distance variable ``d`` its surface (own or
        inherited) and its pick id."""
        self.own_id(node, d)
        if self.colors and d is not None:
            r, g, b, specular, roughness = _own_surface(node, self.inherited[-1])
            k = self.slot((r, g, b, specular))
            self.slot((roughness, 0.0, 0.0, 0.0))
            self.albedo_line(f"vec4 c{d[1:]} = scene.v[{k}]; float r{d[1:]} = scene.v[{k + 1}].x;")
            self.color_of[d] = d[1:]
        return d

    def combined(self, fn: str, a: str, b: str, extra: str = "", ids: bool = True) -> str:
        """``fn(a, b extra)`` as a new variable, its surface combined alike:
        mixed by the operation's weight of ``b`` (glsl/color_blend.glsl);
        its pick id that of the operand of the larger weight (``ids``
        False: the caller makes it)."""
        d = self.var(f"{fn}({a}, {b}{extra})")
        if ids and self.tracks_ids():
            self.files.add("color_blend.glsl")
            self.id_line(f"float i{d[1:]} = {fn.replace('op', 'weight', 1)}({a}, {b}{extra}) < 0.5 ? "
                         f"{self.id_var(a)} : {self.id_var(b)};")
            self.id_of[d] = d[1:]
        if self.colors:
            self.files.add("color_blend.glsl")
            n, x, y = d[1:], self.color_of[a], self.color_of[b]
            self.albedo_line(f"float w{n} = {fn.replace('op', 'weight', 1)}({a}, {b}{extra}); "
                             f"vec4 c{n} = mix(c{x}, c{y}, w{n}); float r{n} = mix(r{x}, r{y}, w{n});")
            self.color_of[d] = n
        return d

    def surface_of(self, d: str, into: str) -> None:
        """Marked lines making ``into``'s surface and pick id those of ``d``
        where ``d`` is the nearer (a union's running minimum taking it)."""
        if self.tracks_ids():
            self.id_line(f"if ({d} < {into}) {{ i{into[1:]} = {self.id_var(d)}; }}")
        if self.colors:
            a, b = self.color_of[d], self.color_of[into]
            self.albedo_line(f"if ({d} < d{b}) {{ c{b} = c{a}; r{b} = r{a}; }}")

    def empty_id(self, acc: str) -> None:
        """A marked line declaring the pick id of a running minimum."""
        if self.tracks_ids():
            self.id_line(f"float i{acc[1:]} = 0.0;")
            self.id_of[acc] = acc[1:]

    def empty_surface(self, acc: str) -> None:
        """A marked line declaring the surface of a running minimum."""
        if self.colors:
            self.albedo_line(f"vec4 c{acc[1:]} = vec4(0.0); float r{acc[1:]} = 0.0;")
            self.color_of[acc] = acc[1:]

    def var(self, expr: str, ray_expr: str | None = None) -> str:
        """A new SSA variable in both map() and mapRay(); ``ray_expr`` is
        mapRay's expression where it differs (algebraic steps)."""
        name = f"d{self.counter}"
        self.counter += 1
        self.lines.append(f"  float {name} = {expr};")
        self.ray_lines.append(f"  float {name} = {ray_expr or expr};")
        return name

    def placement(self, matrix: np.ndarray) -> tuple[int, np.ndarray, float] | None:
        """A leaf's first slots, the rows of its inverse world matrix: (the
        first slot, the inverse, sigma_min); None for a flattened matrix,
        whose leaf draws nothing."""
        inv, sigma = affine_inverse_and_scale(matrix)
        if sigma == 0.0:
            return None
        base = len(self.values)
        for row in inv[:3]:
            self.slot(tuple(row))
        if not self.local:
            self.rows += [base, base + 1, base + 2]
        return base, inv, sigma

    def algebraic_node(self, node: Algebraic) -> str | None:
        placed = self.placement(node.matrix)
        if placed is None:
            return None
        base, inv, sigma = placed
        self.slot((node.bound_radius, sigma, 0.0, 0.0))
        self.slot((node.taylor_lambda, node.taylor_r0, float(node.taylor_iterations), 0.0))
        bases = []
        for values in (node.polynomial.coefficients, node.polynomial.constants):
            bases.append(len(self.values))
            values = list(values)
            for i in range(0, len(values), 4):
                chunk = values[i:i + 4]
                self.slot(tuple(chunk + [0.0] * (4 - len(chunk))))
        code = AlgebraicCode(len(self.algebraic), node, base, bases[0], bases[1])
        self.algebraic.append(code)
        self.files |= code.files(self.entry)
        if self.blending:
            # a soft operation blends field values: a distance along the ray
            # would move the blended surface away from the one map() describes
            return self.leaf_color(node, self.var(f"alg{code.n}Field(p)"))
        return self.leaf_color(node, self.var(f"alg{code.n}Field(p)", f"alg{code.n}Step(p, v)"))

    def primitive(self, prim: Primitive) -> str | None:
        placed = self.placement(prim.matrix)
        if placed is None:
            return None
        base, inv, sigma = placed
        self.slot(primitive_parameters(prim))
        self.slot((sigma, 0.0, 0.0, 0.0))
        fname, call = _PRIMITIVE_GLSL[prim.shape]
        self.files.add(fname)
        q = f"opTransform(p, scene.v[{base}], scene.v[{base + 1}], scene.v[{base + 2}])"
        scale = f" * scene.v[{base + 4}].x"
        if self.spatial:
            # constant programs: an unrotated, unscaled object is only moved
            # (the same float32 sums; the compiler cannot drop x * 0.0 itself)
            rows = np.asarray(inv[:3], dtype=np.float32)
            if np.array_equal(rows[:, :3], np.eye(3, dtype=np.float32)):
                moved = inv[:3, 3] + (inv[:3, :3] @ self.origin if not self.local else 0.0)
                q = "p" if not np.float32(moved).any() else \
                    f"(p + vec3(scene.v[{base}].w, scene.v[{base + 1}].w, scene.v[{base + 2}].w))"
            if np.float32(sigma) == 1.0:
                scale = ""
        if q.startswith("opTransform"):
            self.files.add("op_transform.glsl")
        expr = call.format(q=q, v=f"scene.v[{base + 3}]")
        return self.leaf_color(prim, self.var(f"{expr}{scale}"))

    def fractal(self, node: Fractal) -> str | None:
        placed = self.placement(node.matrix)
        if placed is None:
            return None
        base, inv, sigma = placed
        self.slot((node.power, float(node.iterations), node.bailout, 0.0))
        self.slot((sigma, 0.0, 0.0, 0.0))
        self.files |= {"op_transform.glsl", "sd_mandelbulb.glsl"}
        q = f"opTransform(p, scene.v[{base}], scene.v[{base + 1}], scene.v[{base + 2}])"
        v = f"scene.v[{base + 3}]"
        return self.leaf_color(node, self.var(f"sdMandelbulb({q}, {v}.x, {v}.y, {v}.z) * scene.v[{base + 4}].x"))

    def custom(self, node: Custom) -> str | None:
        placed = self.placement(node.matrix)
        if placed is None:
            return None
        base, inv, sigma = placed
        code = self.user.get(node.source)
        if code is None:
            try:
                code = self.user[node.source] = user_glsl.prepare(node.source, f"u{len(self.user)}_")
            except user_glsl.UserCodeError as exc:
                raise ValueError(f"{node.name}: Text '{node.text}' {exc}") from None
        # the local bound times sigma_min bounds the world distance (as for
        # every leaf), and 1 / lipschitz makes the user's field a bound
        k = self.slot((sigma / node.lipschitz, 0.0, 0.0, 0.0))
        self.files.add("op_transform.glsl")
        q = f"opTransform(p, scene.v[{base}], scene.v[{base + 1}], scene.v[{base + 2}])"
        return self.leaf_color(node, self.var(f"{code.entry}({q}) * scene.v[{k}].x"))

    def union(self, nodes: list[Node]) -> str | None:
        """The hard union of ``nodes``, culled by bounding spheres where that
        is safe and pays (exact float min is order-free, so regrouping
        changes no value); many placements of one assembly become a loop."""
        if not self.blending and not self.negated:
            by_assembly: dict[int, list[Instance]] = {}
            for n in nodes:
                if isinstance(n, Instance) and n.modifier is None:
                    by_assembly.setdefault(id(n.assembly), []).append(n)
            looped = [group for group in by_assembly.values() if len(group) >= INSTANCE_LOOP_MIN]
            if looped:
                taken = {id(n) for group in looped for n in group}
                rest = [n for n in nodes if id(n) not in taken]
                loops = [self.instance_loop(group) for group in looped]
                return self.fold(loops + ([self.union(rest)] if rest else []), "opUnion")
        if not self.cull or self.blending or self.negated or len(nodes) < CULL_MIN_OPERANDS:
            return self.fold([self.node(n) for n in nodes], "opUnion")
        placed = [(n, bound(n)) for n in nodes]
        free = [self.node(n) for n, b in placed if b is None]
        acc, cut = f"d{self.counter}", f"d{self.counter + 1}"
        self.counter += 2
        for out in (self.lines, self.ray_lines):
            out += [f"  float {acc} = {EMPTY_DISTANCE:.1e};", f"  float {cut} = {EMPTY_DISTANCE:.1e};"]
        self.empty_surface(acc)
        self.empty_id(acc)
        self.group([(n, b) for n, b in placed if b is not None], acc, cut)
        return self.fold(free + [acc], "opUnion")

    def fold(self, operands: list[str | None], fn: str, extra: str = "") -> str | None:
        operands = [d for d in operands if d is not None]
        if not operands:
            return None
        if len(operands) > 1:
            self.files.add("op_boolean.glsl" if not extra else "op_smooth.glsl")
        acc = operands[0]
        for d in operands[1:]:
            acc = self.combined(fn, acc, d, extra)
        return acc

    def group(self, items: list, acc: str, cut: str) -> None:
        """Lower ``acc`` to the union of a bounded group: at most CULL_LEAF
        members evaluated as they are, otherwise two halves. ``cut`` is an
        upper bound of the union's distance (a group holding a surface is
        nearer than its sphere's far side); a half whose sphere is no nearer
        than ``cut`` or ``acc`` cannot lower the union and is skipped."""
        if len(items) <= CULL_LEAF:
            for n, _ in items:
                d = self.node(n)
                if d is not None:
                    self.surface_of(d, acc)
                    for out in (self.lines, self.ray_lines):
                        out.append(f"  {acc} = min({acc}, {d});")
            return
        if self.spatial:
            centres = np.array([b[0] for _, b in items])
            axis = int(np.argmax(centres.max(axis=0) - centres.min(axis=0)))
            items = [items[i] for i in np.argsort(centres[:, axis], kind="stable")]
        half = len(items) // 2
        halves = []
        for part in (items[:half], items[half:]):
            centre, radius = enclose([b for _, b in part])
            k = self.slot((*centre, radius))
            if not self.local:
                self.points.append(k)
            near = f"d{self.counter}"
            self.counter += 1
            halves.append((part, k, near, any(_has_surface(n) for n, _ in part)))
        for out in (self.lines, self.ray_lines):
            for _, k, near, _ in halves:
                out.append(f"  float {near} = length(p - scene.v[{k}].xyz) - scene.v[{k}].w;")
            far = [f"{near} + 2.0 * scene.v[{k}].w" for _, k, near, surface in halves if surface]
            if far:
                out.append(f"  {cut} = min({cut}, {far[0] if len(far) == 1 else f'min({far[0]}, {far[1]})'});")
        for part, k, near, _ in halves:
            marks = len(self.lines), len(self.ray_lines)
            self.group(part, acc, cut)
            bodies = self.lines[marks[0]:], self.ray_lines[marks[1]:]
            del self.lines[marks[0]:], self.ray_lines[marks[1]:]
            if not bodies[0]:
                continue
            for out, body in zip((self.lines, self.ray_lines), bodies):
                out.append(f"  if ({near} <= {cut} && {near} < {acc}) {{")
                out += ["  " + line for line in body]
                out.append("  }")

    def operation(self, op: Operation) -> str | None:
        self.inherited.append(_own_surface(op, self.inherited[-1]))
        try:
            return self.operation_body(op)
        finally:
            self.inherited.pop()

    def operation_body(self, op: Operation) -> str | None:
        if op.op in ("UNION", "META") and op.blend == 0.0:
            return self.union(op.children)
        self.blending += op.blend > 0.0
        operands = []
        for i, c in enumerate(op.children):
            negated = op.op == "DIFFERENCE" and i > 0
            self.negated += negated
            operands.append(self.node(c))
            self.negated -= negated
        self.blending -= op.blend > 0.0
        operands = [d for d in operands if d is not None]
        if not operands:
            return None
        if op.blend > 0.0:
            self.files.add("op_meta.glsl" if op.op == "META" else "op_smooth.glsl")
            k = self.slot((op.blend, 0.0, 0.0, 0.0))
            fn, extra = _SMOOTH_OPS[op.op], f", scene.v[{k}].x"
        else:
            self.files.add("op_boolean.glsl")
            fn, extra = _HARD_OPS[op.op], ""
        meta = op.op == "META" and op.blend > 0.0
        acc = operands[0]
        for d in operands[1:]:
            acc = self.combined(fn, acc, d, extra, ids=not meta)
        if meta and len(operands) > 1 and self.tracks_ids():
            # the largest kernel weight exp(-d_i / r) is the nearest operand's: the pairwise
            # weights (the running sum's against the next) would not give it past two operands
            n = acc[1:]
            self.id_line(f"float m{n} = {operands[0]}; float i{n} = {self.id_var(operands[0])};")
            for d in operands[1:]:
                self.id_line(f"if ({d} < m{n}) {{ m{n} = {d}; i{n} = {self.id_var(d)}; }}")
            self.id_of[acc] = n
        return acc

    def assembly_function(self, assembly: Assembly) -> str | None:
        """The name of the function that evaluates an assembly at a point of
        its own coordinates, emitted once however often it is placed; with
        colours, also ``<name>Albedo``. Its body is emitted out of context
        (no soft operation or subtraction around it, no inherited colour),
        so every instance shares it."""
        key = id(assembly)
        if key in self.assemblies:
            return self.assemblies[key]
        saved = (self.lines, self.ray_lines, self.inherited, self.blending, self.negated)
        self.lines, self.ray_lines, self.inherited = [], [], [DEFAULT_SURFACE]
        self.blending = self.negated = 0
        self.local += 1
        try:
            ret = self.union(assembly.roots)
            body = self.lines
        finally:
            self.lines, self.ray_lines, self.inherited, self.blending, self.negated = saved
            self.local -= 1
        if ret is None:
            self.assemblies[key] = None
            return None
        name = self.assemblies[key] = f"asm{len(self.functions)}"
        lines = [line for line in body if _ALBEDO_MARK not in line and _ID_MARK not in line]
        head: list[str] = []
        if not self.spatial:
            # uniform programs: the assembly's values are copied once per map() into a private
            # array, which its function reads; read from the uniform block inside an instance
            # loop, llvmpipe took 11.7 s to compile 1,000 instances and 4.0 s a 160x120 frame
            # (2.4 s and 1.3 s this way)
            used = sorted({int(k) for line in lines for k in _SCENE_SLOT.findall(line)})
            if used:
                at = {k: i for i, k in enumerate(used)}
                lines = [_SCENE_SLOT.sub(lambda m: f"{name}_v[{at[int(m.group(1))]}]", line) for line in lines]
                head = [f"vec4 {name}_v[{len(used)}];"]
                self.asm_loads += [f"  {name}_v[{i}] = scene.v[{k}];" for i, k in enumerate(used)]
        # no name in the source: renaming a collection or a node tree recompiles nothing
        src = ["// Generated: an assembly (a collection or node tree), shared by its instances (see "
               "addon/core/codegen.py).", *head,
               f"float {name}(vec3 p)", "{", *lines, f"  return {ret};", "}"]
        if self.colors:
            k = self.color_of[ret]
            src += [f"void {name}Surface(vec3 p, out vec4 c, out float r)", "{",
                    *[line.replace(_ALBEDO_MARK, "") for line in body if _ID_MARK not in line],
                    f"  c = c{k};", f"  r = r{k};", "}"]
        self.functions.append("\n".join(src) + "\n")
        return name

    def instance(self, inst: Instance) -> str | None:
        """One placement of an assembly: its function at the point in the
        assembly's coordinates, times the placement's sigma_min (a lower
        bound of the distance, as for every leaf)."""
        fn = self.assembly_function(inst.assembly)
        if fn is None:
            return None
        placed = self.placement(inst.matrix)
        if placed is None:
            return None
        base, _, sigma = placed
        self.files.add("op_transform.glsl")
        k = self.slot((sigma, 0.0, 0.0, 0.0))
        q = f"opTransform(p, scene.v[{base}], scene.v[{base + 1}], scene.v[{base + 2}])"
        if inst.modifier is not None:
            d = self.modified(inst, fn, q, k)
            self.own_id(inst, d)
            return d
        d = self.var(f"{fn}({q}) * scene.v[{k}].x")
        self.own_id(inst, d)
        if self.colors:
            self.albedo_line(f"vec4 c{d[1:]}; float r{d[1:]}; {fn}Surface({q}, c{d[1:]}, r{d[1:]});")
            self.color_of[d] = d[1:]
        return d

    def modified(self, inst: Instance, fn: str, q: str, k: int) -> str | None:
        """A modified assembly (glsl/op_round.glsl ... op_array.glsl, each
        saying why the result stays a bound): ``fn`` at the modified local
        point ``q`` or its copies, times sigma_min (slot ``k``)."""
        mod = inst.modifier
        n = self.counter
        self.counter += 1
        d = f"d{n}"
        sigma = f"scene.v[{k}].x"
        if mod.kind in ("ROUND", "SHELL", "MIRROR", "ELONGATE", "DISPLACE"):
            if mod.kind == "DISPLACE":
                self.files.add("op_displace.glsl")
                v = self.slot((float(mod.amount), float(mod.scale), float(int(mod.count)), 0.0))
                at = q
                expr = f"opDisplace({fn}(q{n}), q{n}, scene.v[{v}].x, scene.v[{v}].y, int(scene.v[{v}].z))"
            elif mod.kind in ("ROUND", "SHELL"):
                self.files.add("op_round.glsl" if mod.kind == "ROUND" else "op_shell.glsl")
                v = self.slot((float(mod.amount), 0.0, 0.0, 0.0))
                fn_name = "opRound" if mod.kind == "ROUND" else "opShell"
                at, expr = q, f"{fn_name}({fn}(q{n}), scene.v[{v}].x)"
            else:
                fname, op = ("op_mirror.glsl", "opMirror") if mod.kind == "MIRROR" else ("op_elongate.glsl", "opElongate")
                self.files.add(fname)
                arg = tuple(float(a) for a in mod.axes) if mod.kind == "MIRROR" else tuple(float(h) for h in mod.size)
                v = self.slot((*arg, 0.0))
                at, expr = f"{op}({q}, scene.v[{v}].xyz)", f"{fn}(q{n})"
            return self.point_field([f"  vec3 q{n} = {at};", f"  float {d} = {expr} * {sigma};"], fn, f"q{n}", n)
        if mod.kind in ("TWIST", "BEND"):
            return self.warp(inst, fn, q, sigma, n)
        return self.array(inst, fn, q, sigma, n)

    def warp(self, inst: Instance, fn: str, q: str, sigma: str, n: int) -> str | None:
        """TWIST and BEND (glsl/op_warp.glsl): the warped field at the
        point's projection onto the cylinder of the shapes' extent E, over
        L(k E), and no less than the distance to that cylinder."""
        mod = inst.modifier
        inner = assembly_bound(inst.assembly)
        if inner is None:
            raise ValueError(f"{inst.name}: a twist or bend needs shapes with a bounded extent")
        centre = np.asarray(inner[0], dtype=np.float64)
        extent = float(np.hypot(*np.delete(centre, int(mod.axis)))) + float(inner[1])
        a = abs(float(mod.amount)) * extent
        lipschitz = 1.0 + a if mod.kind == "BEND" else 0.5 * (a + float(np.sqrt(a * a + 4.0)))
        self.files.add("op_warp.glsl")
        v = self.slot((float(mod.amount), extent, 1.0 / lipschitz, float(int(mod.axis))))
        d = f"d{n}"
        bend = "true" if mod.kind == "BEND" else "false"
        lines = [f"  vec3 q{n} = opWarpAxisToZ({q}, int(scene.v[{v}].w));",
                 f"  vec3 a{n} = opWarpAxisFromZ(opWarpPoint(opWarpClamp(q{n}, scene.v[{v}].y), scene.v[{v}].x, "
                 f"{bend}), int(scene.v[{v}].w));",
                 f"  float {d} = max({fn}(a{n}) * scene.v[{v}].z, length(q{n}.xy) - scene.v[{v}].y) * {sigma};"]
        return self.point_field(lines, fn, f"a{n}", n)

    def point_field(self, lines: list[str], fn: str, point: str, n: int) -> str:
        """Emit ``lines`` (ending in d{n}, the assembly ``fn`` evaluated at
        the modified ``point``) into map() and mapRay(), and with colours the
        assembly's surface at that point."""
        for out in (self.lines, self.ray_lines):
            out += lines
        d = f"d{n}"
        if self.colors:
            self.albedo_line(f"vec4 c{n}; float r{n}; {fn}Surface({point}, c{n}, r{n});")
            self.color_of[d] = str(n)
        return d

    def array(self, inst: Instance, fn: str, q: str, sigma: str, n: int) -> str | None:
        """ARRAY and RADIAL: the copies within K cells of the nearest, the
        two next ones by their bounding spheres (glsl/op_array.glsl); all
        copies where the assembly has no bound or K reaches them all."""
        mod = inst.modifier
        d = f"d{n}"
        count = int(mod.count)
        inner = assembly_bound(inst.assembly)
        self.files.add("op_array.glsl")
        lines = [f"  vec3 q{n} = {q};", f"  float {d} = {EMPTY_DISTANCE:.1e};"]
        centre = inner[0] if inner is not None else np.zeros(3)
        c = self.slot((*centre, inner[1] if inner is not None else UNBOUNDED_RADIUS))
        if mod.kind == "ARRAY":
            offset = np.asarray(mod.offset, dtype=np.float64)
            length = float(np.linalg.norm(offset))
            # the unchecked copies' spheres then never hold the point: (K + 1/2) |offset| > R
            reach = count - 1 if inner is None or length == 0.0 else \
                max(0, int(np.floor(inner[1] / length - 0.5)) + 1)
            o = self.slot((*offset, float(count)))
            every = 2 * reach + 1 >= count
            lines += [f"  int i{n} = opArrayCell(q{n}, scene.v[{c}].xyz, scene.v[{o}].xyz, {count});",
                      f"  for (int i = {0 if every else f'max(i{n} - {reach}, 0)'}; "
                      f"i <= {count - 1 if every else f'min(i{n} + {reach}, {count - 1})'}; i++) {{",
                      f"    vec3 a{n} = q{n} - float(i) * scene.v[{o}].xyz;",
                      f"    float e{n} = {fn}(a{n});"]
            sphere = [] if every else [
                f"  for (int j = -1; j <= 1; j += 2) {{",
                f"    int i = i{n} + j * {reach + 1};",
                f"    if (i >= 0 && i < {count}) {{",
                f"      {d} = min({d}, length(q{n} - scene.v[{c}].xyz - float(i) * scene.v[{o}].xyz) - scene.v[{c}].w);",
                "    }", "  }"]
        else:
            step = 2.0 * np.pi / count
            reach = (count - 1) // 2 + 1
            if inner is not None:
                rho = float(np.hypot(inner[0][0], inner[0][1]))
                for kk in range(count):
                    # a copy (K + 1/2) steps away in angle is farther than rho sin of that (rho past
                    # a quarter turn): beyond R, its sphere does not hold the point
                    if rho * np.sin(min((kk + 0.5) * step, np.pi / 2.0)) > inner[1]:
                        reach = kk
                        break
            a = self.slot((step, float(count), float(np.arctan2(centre[1], centre[0])), 0.0))
            every = inner is None or 2 * reach + 1 >= count
            lines += [f"  int i{n} = opRadialCell(q{n}, scene.v[{a}].x, scene.v[{a}].z);",
                      f"  for (int i = {f'i{n} - {count // 2}' if every else f'i{n} - {reach}'}; "
                      f"i <= {f'i{n} - {count // 2} + {count - 1}' if every else f'i{n} + {reach}'}; i++) {{",
                      f"    vec3 a{n} = opRadialPoint(q{n}, float(i) * scene.v[{a}].x);",
                      f"    float e{n} = {fn}(a{n});"]
            sphere = [] if every else [
                f"  for (int j = -1; j <= 1; j += 2) {{",
                f"    vec3 b{n} = opRadialPoint(q{n}, float(i{n} + j * {reach + 1}) * scene.v[{a}].x);",
                f"    {d} = min({d}, length(b{n} - scene.v[{c}].xyz) - scene.v[{c}].w);",
                "  }"]
        for out in (self.lines, self.ray_lines):
            out += lines
        self.empty_surface(d)
        if self.colors:
            self.albedo_line(f"  if (e{n} < {d}) {{ {fn}Surface(a{n}, c{n}, r{n}); }}")
        tail = [f"    {d} = min({d}, e{n});", "  }"] + sphere + [f"  {d} *= {sigma};"]
        for out in (self.lines, self.ray_lines):
            out += tail
        return d

    def instance_loop(self, instances: list[Instance]) -> str | None:
        """The hard union of many placements of one assembly as a loop over
        their records in the scene_data texture (data, not code: the source
        is that of one instance). Records are grouped by position
        (INSTANCE_GROUP a group), and a group or an instance whose bounding
        sphere is no nearer than the running minimum is skipped: it cannot
        lower the union (its surface is at least that far), so the value is
        a safe bound, the unculled one where the fields are distances. A
        first pass over the groups finds the nearest far side of a group
        sphere that surely holds a surface (an instance of primitives and
        unions: ``_has_surface``): the union is no larger than that, so
        whatever lies beyond it is skipped from the start, instead of the
        first groups in table order setting the running minimum."""
        fn = self.assembly_function(instances[0].assembly)
        if fn is None:
            return None
        records = []
        for inst in instances:
            inv, sigma = affine_inverse_and_scale(inst.matrix)
            if sigma == 0.0:
                continue
            b = bound(inst)
            centre, radius = (b[0], b[1]) if b is not None else (inst.matrix[:3, 3], UNBOUNDED_RADIUS)
            pick = 0.0
            if self.tracks_ids():
                self.id_names.append(inst.name)
                pick = float(len(self.id_names))
            records.append((np.asarray(centre, dtype=np.float64), float(radius), inv, sigma,
                            b is not None and radius < UNBOUNDED_RADIUS and _has_surface(inst), pick))
        if not records:
            return None
        groups = _spatial_groups(records, INSTANCE_GROUP)
        self.files |= {"op_transform.glsl", "data_fetch.glsl"}
        # a header with the group count: the loops' bounds are data, so the
        # compiler does not unroll them (constant trip counts doubled the
        # compile time of 1,000 instances over the assembly's ten primitives)
        header = len(self.table)
        self.table.append((float(len(groups)), 0.0, 0.0, 0.0))
        start = header + 1
        first_member = start + 2 * len(groups)
        at = first_member
        for g in groups:  # group records: the sphere around its members, then (first record, count)
            centre, radius = enclose([(records[i][0], records[i][1]) for i in g]) \
                if all(records[i][1] < UNBOUNDED_RADIUS for i in g) else (records[g[0]][0], UNBOUNDED_RADIUS)
            self.table_points.append(len(self.table))
            self.table.append((*centre, radius))
            self.table.append((float(at), float(len(g)), float(any(records[i][4] for i in g)), 0.0))
            at += INSTANCE_TEXELS * len(g)
        for g in groups:  # instance records: its sphere, the rows of its inverse placement, sigma_min and pick id
            for i in g:
                centre, radius, inv, sigma, _, pick = records[i]
                self.table_points.append(len(self.table))
                self.table.append((*centre, radius))
                self.table_rows += [len(self.table), len(self.table) + 1, len(self.table) + 2]
                self.table += [tuple(row) for row in inv[:3]]
                self.table.append((sigma, pick, 0.0, 0.0))
        acc = f"d{self.counter}"
        n = self.counter
        self.counter += 1
        q = "opTransform(p, dataFetch(k + 1), dataFetch(k + 2), dataFetch(k + 3))"
        head = [f"  float {acc} = {EMPTY_DISTANCE:.1e};",
                f"  float ub{n} = {EMPTY_DISTANCE:.1e};",
                f"  int gend{n} = {start} + 2 * int(dataFetch({header}).x);",
                f"  for (int g = {start}; g < gend{n}; g += 2) {{",
                f"    vec4 gs = dataFetch(g);",
                f"    if (dataFetch(g + 1).z > 0.5) {{",
                # a margin past the far side: what lies exactly there is not lost to rounding
                f"      ub{n} = min(ub{n}, length(p - gs.xyz) + gs.w * 1.0001 + 1e-6);", "    }", "  }",
                f"  for (int g = {start}; g < gend{n}; g += 2) {{",
                f"    vec4 gs = dataFetch(g);",
                f"    if (length(p - gs.xyz) - gs.w >= min({acc}, ub{n})) {{", "      continue;", "    }",
                "    vec4 gr = dataFetch(g + 1);",
                "    int last = int(gr.x) + " f"{INSTANCE_TEXELS} * int(gr.y);",
                f"    for (int k = int(gr.x); k < last; k += {INSTANCE_TEXELS}) {{",
                "      vec4 s = dataFetch(k);",
                f"      if (length(p - s.xyz) - s.w >= min({acc}, ub{n})) {{", "        continue;", "      }",
                f"      float e{n} = {fn}({q}) * dataFetch(k + 4).x;"]
        tail = [f"      {acc} = min({acc}, e{n});", "    }", "  }"]
        self.empty_surface(acc)
        self.empty_id(acc)
        for out in (self.lines, self.ray_lines):
            out += head
        if self.tracks_ids():
            self.id_line(f"  if (e{n} < {acc}) {{ i{acc[1:]} = dataFetch(k + 4).y; }}")
        if self.colors:
            self.albedo_line(f"  if (e{n} < {acc}) {{ {fn}Surface({q}, c{acc[1:]}, r{acc[1:]}); }}")
        for out in (self.lines, self.ray_lines):
            out += tail
        return acc

    def node(self, node: Node) -> str | None:
        if isinstance(node, Instance):
            return self.instance(node)
        if isinstance(node, Primitive):
            return self.primitive(node)
        if isinstance(node, Algebraic):
            return self.algebraic_node(node)
        if isinstance(node, Fractal):
            return self.fractal(node)
        if isinstance(node, Custom):
            return self.custom(node)
        return self.operation(node)


_ALGEBRAIC_FILES = ("alg_poly.glsl", "alg_local.glsl", "alg_exact.glsl", "alg_lipschitz.glsl", "alg_taylor.glsl")


# Placements of one assembly in one hard union from which they are drawn by
# a loop over a table (fewer are inlined as calls), the members of a group
# of that table, and the texels of one instance record.
INSTANCE_LOOP_MIN = 4
INSTANCE_GROUP = 16
INSTANCE_TEXELS = 5
# The bounding radius of what has no bound (a plane): never culled.
UNBOUNDED_RADIUS = 1e30


def _spatial_groups(records: list, size: int) -> list[list[int]]:
    """Indices of ``records`` (centre first) split at the median of the
    longest axis of their centres until each group holds at most ``size``."""
    todo, out = [list(range(len(records)))], []
    while todo:
        idx = todo.pop()
        if len(idx) <= size:
            out.append(idx)
            continue
        centres = np.array([records[i][0] for i in idx])
        axis = int(np.argmax(np.ptp(centres, axis=0)))
        order = [idx[i] for i in np.argsort(centres[:, axis], kind="stable")]
        half = len(order) // 2
        todo += [order[half:], order[:half]]
    return out


def _has_surface(node: Node) -> bool:
    """Whether a subtree surely has a surface inside its bound: primitives
    that are drawn, and unions of them (hard or soft). Intersections,
    differences and algebraic zero sets may be empty."""
    if isinstance(node, Instance):
        return affine_inverse_and_scale(node.matrix)[1] > 0.0 and any(_has_surface(c) for c in node.assembly.roots)
    if isinstance(node, Primitive):
        return affine_inverse_and_scale(node.matrix)[1] > 0.0
    if isinstance(node, (Algebraic, Fractal, Custom)):
        return False
    return node.op in ("UNION", "META") and any(_has_surface(c) for c in node.children)


def _file_order(used: set[str]) -> list[str]:
    """Deterministic include order: transforms, primitives, operations, then
    the algebraic estimators."""
    order = (["op_transform.glsl"] + [f for f, _ in _PRIMITIVE_GLSL.values()] + ["sd_mandelbulb.glsl"]
             + ["op_boolean.glsl", "op_smooth.glsl", "op_meta.glsl", "op_round.glsl", "op_shell.glsl",
                "op_mirror.glsl", "op_elongate.glsl", "op_array.glsl", "op_displace.glsl", "op_warp.glsl",
                "color_blend.glsl",
                "data_fetch.glsl"]
             + list(_ALGEBRAIC_FILES))
    return [f for f in order if f in used]


VALUE_VARIANTS = ("uniform", "constant", "data")
GENERATED_VARIANTS = VALUE_VARIANTS[:2]  # with a generated map(): the ones algebraic surfaces can use
# vec4 slots the SceneData uniform block may hold: 16 KiB, the smallest
# GL_MAX_UNIFORM_BLOCK_SIZE OpenGL allows (Metal and Vulkan allow more).
UNIFORM_SLOT_LIMIT = 1024
# Cost model of a bake, fitted to ./sdf bench perf "Scale" on llvmpipe (N
# spread-out spheres; README "Speed"): the generated constant program's
# compile time grows as N^1.77 (0.45 s at 16 leaves, 6.8 s at 256, 40 to 80 s
# at 1,024) and its cost per ray as N^0.83; the data-driven evaluator
# compiles once in about 2 s and its cost per ray grows with log N (a walk of
# the bounding volume hierarchy), from about 18x the generated program's at
# 16 leaves to 3x at 1,024.
_COMPILE_S = (0.3, 3.7e-4, 1.77)  # constant: a + b N^c seconds
_RAY_US = (0.22, 0.83)  # constant: a (N / 16)^b microseconds a ray
_DATA_COMPILE_S = 2.0
_DATA_RAY_US = (4.0, 2.6)  # data: a + b log2(N / 16) microseconds a ray
# Generated source a leaf adds (unculled constant program), and the size
# from which drivers' compilers give up (renderer.LARGE_SOURCE_BYTES).
_SOURCE_BYTES_PER_LEAF = 215
_LARGE_SOURCE_BYTES = 256 * 1024


def _leaf_counts(tree: SceneTree, cull: bool = False) -> tuple[int, int, bool]:
    """(leaves, an upper bound of the uniform program's value slots, any
    algebraic leaf), without generating it."""
    leaves, operations, seen = [], 0, set()
    todo = list(tree.roots)
    while todo:
        n = todo.pop()
        if isinstance(n, Instance):  # its placement's slots; the assembly's code once
            operations += PRIMITIVE_SLOTS
            if id(n.assembly) not in seen:
                seen.add(id(n.assembly))
                todo += n.assembly.roots
        elif isinstance(n, Operation):
            operations += 1
            todo += n.children
        else:
            leaves.append(n)
    algebraic = any(isinstance(n, Algebraic) for n in leaves)
    slots = operations + 2 * len(leaves) * cull  # soft operations' radii, culling groups' spheres
    for n in leaves:
        slots += PRIMITIVE_SLOTS
        if isinstance(n, Algebraic):
            slots += sum(-(-len(v) // 4) for v in (n.polynomial.coefficients, n.polynomial.constants))
    return len(leaves), slots, algebraic


def estimated_parts(variant: str, leaves: int, rays: float) -> tuple[float, float]:
    """The cost model's (compile, trace) seconds of a bake of ``rays`` camera rays."""
    n = max(leaves, 1)
    if variant == "data":
        return _DATA_COMPILE_S, rays * 1e-6 * (_DATA_RAY_US[0] + _DATA_RAY_US[1] * max(np.log2(n / 16.0), 0.0))
    a, b, c = _COMPILE_S
    return a + b * n ** c, rays * 1e-6 * _RAY_US[0] * max(n / 16.0, 1.0) ** _RAY_US[1]


def estimated_seconds(variant: str, leaves: int, rays: float) -> float:
    """The cost model's bake time (compile and trace) of ``rays`` camera rays."""
    return sum(estimated_parts(variant, leaves, rays))


# A second inlined copy of the tracer (SDF_FIRST_APART) keeps the pixel
# centre's refinement and long steps out of the loop over the other samples,
# and doubles every call of the field the compiler sees. Measured on
# llvmpipe (A/B in one process, 4 samples): two copies draw frames 5-12 %
# faster (tools/bench_scenes/csg5.py at 480x270, 63 against 72 ms); one copy
# compiles in 0.6x the time (the ten primitives of bench_scenes/instances.py
# 0.71 against 1.21 s, their 1,000 instances 0.93 against 1.47 s).
_APART_FRAME_SAVING = 0.08
_APART_COMPILE_SHARE = 0.4


def first_apart(tree: SceneTree, interactive: bool, rays: float, variant: str, cull: bool = False) -> bool:
    """Whether a program keeps the tracer's second copy: only in a bake
    whose trace time it shortens by more than its compile costs. The
    viewport never does (a structural edit waits for the compile; its
    frames are progressive), nor do algebraic programs (their steps are
    large to compile twice)."""
    leaves, _, algebraic = _leaf_counts(tree, cull)
    if interactive or algebraic:
        return False
    compile_s, trace_s = estimated_parts(variant, leaves, rays)
    return _APART_FRAME_SAVING * trace_s > _APART_COMPILE_SHARE * compile_s


def choose_variant(tree: SceneTree, interactive: bool, rays: float = 320 * 240, cull: bool = False) -> str:
    """The value variant a tree is drawn with: the one place that decides.

    - Algebraic surfaces have generated estimator code: the uniform program
      while it fits the uniform block and values may change (interactive),
      the constant-folded one otherwise.
    - Interactive drawing keeps the uniform buffer so a drag never waits for
      a compile; when the values outgrow the smallest uniform block it uses
      the data-driven evaluator, which never recompiles either.
    - A bake of ``rays`` camera rays (pixels times samples) takes the variant
      the cost model says is faster, and the data-driven evaluator wherever
      the generated source would pass the size drivers accept.
    """
    leaves, slots, algebraic = _leaf_counts(tree, cull)
    if algebraic:
        return interactive_variant(slots) if interactive else "constant"
    if interactive:
        return "uniform" if slots <= UNIFORM_SLOT_LIMIT else "data"
    if leaves * _SOURCE_BYTES_PER_LEAF > _LARGE_SOURCE_BYTES:
        return "data"
    return min(("constant", "data"), key=lambda v: estimated_seconds(v, leaves, rays))


def generate_chosen(tree: SceneTree, interactive: bool, rays: float = 320 * 240, **options) -> Program:
    """``generate`` with the variant choose_variant picks; the data
    evaluator culls whatever ``cull`` says (scene.sdf.culling is for the
    generated programs). A tree the data evaluator cannot hold (its stack or
    deferral limits) falls back to a generated program: slower to compile,
    never refused."""
    variant = choose_variant(tree, interactive, rays, cull=options.get("cull", False))
    # samples start where the pixel centre proved them clear: in bakes within
    # a draw, in the viewport from the first full pass's kept starts
    options.setdefault("shared_start", True)
    options.setdefault("first_apart", first_apart(tree, interactive, rays, variant, options.get("cull", False)))
    try:
        # the data evaluator always culls: unculled it reads every leaf per evaluation
        return generate(tree, values=variant, **{**options, "cull": options.get("cull", False) or variant == "data"})
    except tree_data.DataError:
        if variant != "data":
            raise
        _, slots, _ = _leaf_counts(tree, options.get("cull", False))
        return generate(tree, values=interactive_variant(slots) if interactive else "constant", **options)


def interactive_variant(slots: int) -> str:
    """The value variant for interactive drawing of generated programs: the
    uniform buffer (a value edit never recompiles) while the scene's values
    fit the smallest uniform block; beyond, the constant-folded program."""
    return "uniform" if slots <= UNIFORM_SLOT_LIMIT else "constant"
# Step methods of glsl/sphere_trace.glsl, by their SDF_STEP_METHOD value.
STEP_METHODS = ("SPHERE", "RELAXED", "ACCELERATED")
DEFAULT_STEP_METHOD = "ACCELERATED"


def effective_step_method(tree_has_algebraic: bool, step_method: str) -> str:
    """The method a program really uses. Longer steps are accepted where two
    unbounding spheres overlap, which needs an isotropic bound around each
    sample; an algebraic node's along-ray step bounds only forwards (and its
    blended field is no bound at all), so scenes with one trace with SPHERE."""
    if step_method not in STEP_METHODS:
        raise ValueError(f"unknown step method {step_method!r}")
    return "SPHERE" if tree_has_algebraic else step_method
_SCENE_REF = re.compile(r"scene\.v\[(\d+)\](?:\.([xyzw]{1,4})\b)?")
_SCENE_SLOT = re.compile(r"scene\.v\[(\d+)\]")


def float_literal(x: float) -> str:
    """A GLSL literal that parses to exactly the float32 value ``x``."""
    with np.errstate(over="ignore"):
        v = float(np.float32(x))
    if not np.isfinite(v):
        raise ValueError(f"non-finite scene value {v!r}")
    text = repr(v)  # shortest round trip of the float64, itself a float32 value
    return f"({text})" if v < 0.0 or text.startswith("-") else text


def fold_constants(source: str, values: np.ndarray) -> str:
    """``source`` with every read of the SceneData buffer replaced by its value."""

    def literal(m: re.Match) -> str:
        row = values[int(m.group(1))]
        swz = m.group(2) or "xyzw"
        parts = [float_literal(row["xyzw".index(c)]) for c in swz]
        return parts[0] if len(parts) == 1 else f"vec{len(parts)}({', '.join(parts)})"

    return _SCENE_REF.sub(literal, source)


def with_private_values(program: Program) -> Program:
    """The uniform program reading its values from a private copy of the
    SceneData block, made once at the start of main(), instead of from the
    block at every use. For software renderers (the renderer chooses): a
    map() inlined at a dozen calls read the block some 1,800 times, and on
    llvmpipe the copy compiled in about half the time and drew frames 4-5x
    faster (bench/uniform.md, ``./sdf bench uniform``). GPU drivers, whose
    uniform loads are cheap and whose registers a copy of many slots would
    crowd, keep the block. Other programs, and sources without the one
    main() they expect, are returned as they are."""
    if program.variant != "uniform" or "sv[" in program.fragment_source:
        return program
    head = "void main()\n{\n"
    if program.fragment_source.count(head) != 1:
        return program
    slots = re.search(r"vec4 v\[(\d+)\];", program.typedef_source)
    if slots is None:
        return program
    n = int(slots.group(1))
    source = program.fragment_source.replace("scene.v[", "sv[")
    source = source.replace(head, head + "  loadSceneValues();\n")
    copy = (f"// the SceneData block, copied once (core/codegen.py with_private_values)\nvec4 sv[{n}];\n"
            f"void loadSceneValues()\n{{\n  for (int i = 0; i < {n}; i++) {{\n    sv[i] = scene.v[i];\n  }}\n}}\n")
    source = copy + source
    key = hashlib.sha1("\0".join((program.entry, program.typedef_source, program.vertex_source,
                                   source)).encode()).hexdigest()
    return replace(program, fragment_source=source, key=key)


_FRAME_REF = re.compile(r"\bframe\.(\w+)(?:\[(\d+)\])?(?:\.([xyzwrgba]{1,4})\b)?")


def fold_frame(source: str, frame_values: np.ndarray) -> str:
    """``source`` with every read of a FrameData member that no draw of a
    bake changes (frame.FRAME_LAYOUT, PER_DRAW) replaced by its value; the
    per-draw components stay buffer reads, and so do array members indexed
    by anything but a literal."""
    offsets, at = {}, 0
    for name, size in FRAME_LAYOUT:
        offsets[name] = (at, size)
        at += size
    values = np.asarray(frame_values, dtype=np.float32).reshape(-1)
    if len(values) != at:
        raise ValueError(f"FrameData has {at} floats, got {len(values)}")

    def literal(m: re.Match) -> str:
        name, index, swz = m.group(1), m.group(2), m.group(3)
        if name not in offsets:
            raise ValueError(f"unknown FrameData member {name!r}")
        start, size = offsets[name]
        if name in FRAME_ARRAYS:
            if index is None:
                return m.group(0)
            start, size = start + 4 * int(index), 4
        if size == 16:  # a matrix: column-major, as packed
            text = f"mat4({', '.join(float_literal(x) for x in values[start:start + 16])})"
            return text if swz is None else f"{text}.{swz}"  # (a matrix is never swizzled)
        swz_or_all = (swz or "xyzw").translate(str.maketrans("rgba", "xyzw"))
        if any(c in PER_DRAW.get(name, "") for c in swz_or_all):
            return m.group(0)
        parts = [float_literal(values[start + "xyzw".index(c)]) for c in swz_or_all]
        return parts[0] if len(parts) == 1 else f"vec{len(parts)}({', '.join(parts)})"

    return _FRAME_REF.sub(literal, source)


# Files of the data-driven evaluator: every kind of primitive and operation.
_DATA_FILES = (["op_transform.glsl"] + [f for f, _ in _PRIMITIVE_GLSL.values()]
               + ["op_boolean.glsl", "op_smooth.glsl", "op_meta.glsl", "data_fetch.glsl", "eval_data.glsl"])


def _header(shadows: bool, entry: str, alg_n: int, method: str, algebraic: bool = False,
            shared_start: bool = False, normal_method: str = normals.DEFAULT_NORMAL_METHOD,
            albedo_out: bool = False, ao: bool = False, lamps: frozenset = ALL_LAMPS, ids: bool = False,
            first_apart: bool = True) -> str:
    stencil = normals.glsl_define(normal_method, float_literal) if entry == "trace" else ""
    stencil += _lamp_defines(lamps) if entry == "trace" else ""
    return ("// Generated constants.\n"
            f"#define SDF_SHADOWS {int(shadows and entry == 'trace')}\n#define ALG_N {alg_n}\n"
            f"#define SDF_AO {int(ao and entry == 'trace')}\n"
            f"#define SDF_STEP_METHOD {STEP_METHODS.index(method)}  // {method}\n"
            f"#define SDF_LONG_STEPS {int(method != 'SPHERE')}\n"
            f"#define SDF_FIRST_APART {int(first_apart and not algebraic)}\n"
            f"#define SDF_ISOTROPIC {int(not algebraic)}  // map() bounds the distance to the nearest surface\n"
            f"#define SDF_SHARED_START {int(shared_start and not algebraic and entry == 'trace')}\n"
            f"#define SDF_ALBEDO_OUT {int(albedo_out and entry == 'trace')}\n"
            f"#define SDF_ID_OUT {int(ids and albedo_out and entry == 'trace')}\n" + stencil)


def default_surface() -> str:
    """The GLSL of the default surface: the clay albedo, Principled's
    default specular and roughness (core/ir.py DEFAULT_SURFACE)."""
    r, g, b, specular, roughness = DEFAULT_SURFACE
    return (f"Surface(vec3({float_literal(r)}, {float_literal(g)}, {float_literal(b)}), {float_literal(specular)}, "
            f"{float_literal(roughness)})")


def _typedef(slots: int) -> str:
    return read_glsl("frame_data.glsl") + (
        "\n// Generated: the scene's uniform values (see addon/core/codegen.py).\n"
        f"struct SceneData {{\n  vec4 v[{slots}];\n}};\n")


def _generate_data(tree: SceneTree, entry: str, shadows: bool, step_method: str, cull: bool,
                   shared_start: bool, normal_method: str, albedo_out: bool, ao: bool = False,
                   lamps: frozenset = ALL_LAMPS, ids: bool = False, first_apart: bool = True) -> Program:
    """The data-driven program: a fixed source, the tree in its texels
    (instances placed copy by copy: the interpreter's code is data anyway)."""
    if has_modifiers(tree):
        raise tree_data.DataError("the data-driven evaluator holds no modifiers (mirror, array, round ...)")
    if ids:
        raise tree_data.DataError("the data-driven evaluator gives no object ids (picking, the Object Index pass)")
    # a read's tree is encoded once however many programs draw it (the viewport's preview and
    # full passes: at 10,000 objects each encoding took over a second)
    encoded = tree.__dict__.setdefault("_encoded", {})
    if cull not in encoded:
        flat = SceneTree([flattened(r) for r in tree.roots], tree.problems)
        encoded[cull] = (flat, tree_data.encode_rebasable(flat, cull=cull))
    tree, data = encoded[cull]
    texels = data.at((0.0, 0.0, 0.0))
    if set(resolved_surfaces(tree)) - {DEFAULT_SURFACE}:
        raise tree_data.DataError("the data-driven evaluator draws every surface in the default clay and "
                                  "material; the scene sets colours or materials")
    method = effective_step_method(False, step_method)
    head, tail = (_TRACE_HEAD, _shading_files(shadows, ao) + _TRACE_TAIL) if entry == "trace" else ((), _PROBE_TAIL)
    includes = tuple(head) + tuple(_DATA_FILES)
    parts = [_header(shadows, entry, 2, method, shared_start=shared_start, normal_method=normal_method,
                     albedo_out=albedo_out, ao=ao, lamps=lamps, first_apart=first_apart)]
    parts += [f"// ---- {name}\n{read_glsl(name)}" for name in includes]
    if entry == "trace":
        parts.append("// Generated surface (see addon/core/codegen.py).\nSurface sceneSurface(vec3 p)\n{\n"
                     f"  return {default_surface()};\n}}\n")
    parts += [f"// ---- {name}\n{read_glsl(name)}" for name in tail]
    fragment = "\n".join(parts)
    typedef, vertex = _typedef(1), read_glsl("fullscreen_vert.glsl")
    key = hashlib.sha1("\0".join(("data", entry, typedef, vertex, fragment)).encode()).hexdigest()
    return Program(entry, typedef, fragment, vertex, includes + tuple(tail), texels, key, "data",
                   method if entry == "trace" else "", None, shared_start and entry == "trace",
                   albedo_out and entry == "trace", np.zeros(3), data, first_apart=first_apart and entry == "trace")


def generate(tree: SceneTree, entry: str = "trace", shadows: bool = False, values: str = "uniform",
             step_method: str = DEFAULT_STEP_METHOD, cull: bool = False, frame: np.ndarray | None = None,
             shared_start: bool = False, normal_method: str = normals.DEFAULT_NORMAL_METHOD,
             albedo_out: bool = False, ao: bool = False, origin=(0.0, 0.0, 0.0),
             lamps: frozenset = ALL_LAMPS, ids: bool = False, first_apart: bool = True,
             probe_surface: bool = False) -> Program:
    """Generate the shader for a tree. ``entry`` is ``'trace'`` (the renderer)
    or ``'probe'`` (evaluates map at points, for tests and diagnostics);
    ``shadows`` adds the Sun lamps' shadows (a structural choice);
    ``values`` picks the uniform-buffer or constant-folded variant;
    ``step_method`` one of STEP_METHODS (see effective_step_method);
    ``cull`` skips far groups of a large union (bounding spheres; off by
    default: on llvmpipe, which predicates branches, it measured slower);
    ``frame`` (a packed FrameData, core.frame.pack_frame) folds the camera,
    budget and lighting of a bake into a constant program too (the program
    then draws only that view: Renderer checks); ``shared_start`` makes
    every draw trace the pixel centre first and start the other samples of
    the draw where its spheres prove them clear (bakes, several samples a
    draw; not with algebraic surfaces, whose steps are directional);
    ``normal_method`` the normal stencil (core/normals.py NORMAL_METHODS);
    ``albedo_out`` adds the albedo output (bakes, for the EXR's albedo layer);
    ``ao`` adds ambient occlusion (scene.sdf.ambient_occlusion; structural
    like ``shadows``, its distance and rays are FrameData values);
    ``origin`` the world point the views' coordinates are offsets from
    (core/rebase.py: the camera's position), which only constant programs
    fold: the others re-base their values per view; ``lamps`` the lamp
    kinds the shader lights with (ALL_LAMPS; core/frame.py Lighting.kinds):
    the others' code is left out; ``ids`` (with ``albedo_out``) makes the
    albedo output's alpha the pick id of the pixel centre's surface: the
    top-level leaf or instance whose weight dominates there, 1-based in
    Program.id_names, 0 on a miss (click-to-select, the Object Index pass);
    ``first_apart`` keeps a second inlined copy of the tracer for the pixel
    centre (faster frames, twice the field to compile: see first_apart);
    ``probe_surface`` (probe entry) writes the surface at each point instead
    of the field (Renderer.probe_surface: mesh colours and materials)."""
    if entry not in ("trace", "probe"):
        raise ValueError(f"unknown shader entry {entry!r}")
    if values not in VALUE_VARIANTS:
        raise ValueError(f"unknown value variant {values!r}")
    if normal_method not in normals.NORMAL_METHODS:
        raise ValueError(f"unknown normal method {normal_method!r}")
    probe_surface = probe_surface and entry == "probe"
    if values == "data":  # one fixed source for every view: nothing folded
        if probe_surface:
            raise tree_data.DataError("the data-driven evaluator probes no surface colours")
        return _generate_data(tree, entry, shadows, step_method, cull, shared_start, normal_method, albedo_out, ao,
                              lamps, ids, first_apart)
    tree = shareable(tree)
    origin = np.asarray(origin, dtype=np.float64).reshape(3) if values == "constant" else np.zeros(3)
    # grouping by position would make moving an object a structural change:
    # uniform programs group in tree order, so a drag never recompiles
    surfaces = sorted(set(resolved_surfaces(tree)))
    ids = ids and albedo_out and entry == "trace"
    em = _Emitter(entry, cull=cull, spatial=values == "constant",
                  colors=(entry == "trace" or probe_surface) and len(surfaces) > 1,
                  ids=ids)
    em.origin = origin
    effective_step_method(False, step_method)  # refuses an unknown method before any work
    ret = em.union(tree.roots) or f"{EMPTY_DISTANCE:.1e}"
    single = None  # one surface for the whole scene: no surface code at all, and the default is a literal
    if not em.colors and surfaces and surfaces[0] != DEFAULT_SURFACE:
        single = em.slot(surfaces[0][:4])
        em.slot((surfaces[0][4], 0.0, 0.0, 0.0))
    slots = max(len(em.values), 1)
    scene_data = Rebasable(np.asarray(em.values, dtype=np.float64) if em.values else np.zeros((1, 4)),
                           em.rows, em.points)
    values_array = scene_data.at(origin)
    texture = None
    if em.table:
        texels = np.zeros((-(-len(em.table) // tree_data.DATA_WIDTH) * tree_data.DATA_WIDTH, 4))
        texels[: len(em.table)] = em.table
        texture = Rebasable(texels, em.table_rows, em.table_points)

    typedef = _typedef(slots if values == "uniform" else 1)
    map_src = "\n".join(
        ["// Generated scene distance bound (see addon/core/codegen.py).",
         "float map(vec3 p)", "{"]
        + em.asm_loads + [line for line in em.lines if _ALBEDO_MARK not in line and _ID_MARK not in line]
        + [f"  return {ret};", "}", ""]
    )
    if entry == "trace" or probe_surface:
        if em.colors and ret in em.color_of:
            k = em.color_of[ret]
            surface_body = ([line.replace(_ALBEDO_MARK, "") for line in em.lines if _ID_MARK not in line]
                            + [f"  return Surface(c{k}.rgb, c{k}.a, r{k});"])
        elif single is not None:
            surface_body = [f"  return Surface(scene.v[{single}].rgb, scene.v[{single}].a, scene.v[{single + 1}].x);"]
        else:
            surface_body = [f"  return {default_surface()};"]
        map_src += "\n".join([
            "// Generated surface at a point: albedo and material, blended as the distances are (see",
            "// addon/core/codegen.py).", "Surface sceneSurface(vec3 p)", "{", *surface_body, "}", ""])
    if entry == "trace":
        if ids:
            id_body = em.asm_loads + [line.replace(_ID_MARK, "") for line in em.lines if _ALBEDO_MARK not in line]
            map_src += "\n".join([
                "// Generated pick id at a point: the top-level part whose weight dominates (see",
                "// addon/core/codegen.py).", "float sceneId(vec3 p)", "{", *id_body,
                f"  return {em.id_var(ret)};", "}", ""])
        # mapRay(p, v): the step along direction v; equal to map(p) unless
        # algebraic surfaces step with their directional estimators
        if em.algebraic:
            ray_body = em.asm_loads + em.ray_lines + [f"  return {ret};"]
        else:
            ray_body = ["  return map(p);"]
        map_src += "\n".join([
            "// Generated step along a ray (see addon/core/codegen.py).",
            "float mapRay(vec3 p, vec3 v)", "{", *ray_body, "}", ""])
        head, tail = _TRACE_HEAD, _shading_files(shadows, ao) + _TRACE_TAIL
    else:
        head, tail = (("surface.glsl",), ("main_probe_surface.glsl",)) if probe_surface else ((), _PROBE_TAIL)
    includes = tuple(head) + tuple(_file_order(em.files))
    alg_n_used = max(max((a.poly.working_degree for a in em.algebraic), default=0) + 1, 2)
    parts = [f"// ---- {name}\n{read_glsl(name)}" for name in includes]
    parts += [f"// ---- generated: algebraic surface {a.n}\n{a.source(entry)}" for a in em.algebraic]
    # each user Text once, its global names prefixed (core/user_glsl.py);
    # placeholders while values are folded, which must not touch user code
    user_blocks = {f"\0user{i}\0": f"// ---- user GLSL {code.prefix[:-1]} (a Text's float sdf(vec3 p))\n{code.source}\n"
                   for i, code in enumerate(em.user.values())}
    parts += list(user_blocks)
    parts += em.functions
    if em.algebraic and entry == "trace":
        # the unrolled array kernels go first: the estimator files call them
        parts.insert(0, "// ---- generated: polynomial kernels for ALG_N (see addon/core/alg_kernels.py)\n"
                        + kernels(alg_n_used))
    parts.append(map_src)
    parts += [f"// ---- {name}\n{read_glsl(name)}" for name in tail]
    method = effective_step_method(bool(em.algebraic), step_method)
    parts.insert(0, _header(shadows, entry, alg_n_used, method, bool(em.algebraic), shared_start, normal_method,
                            albedo_out, ao, lamps, ids, first_apart))
    fragment = "\n".join(parts)
    if values == "constant":
        fragment = fold_constants(fragment, values_array)
    folded = None
    # algebraic programs keep the frame in the buffer: folded, the compiler
    # rounds the camera's arithmetic differently, and the hard-case suite's
    # far views gained a false hit at a silhouette
    if frame is not None and values == "constant" and entry == "trace" and not em.algebraic:
        folded = np.asarray(frame, dtype=np.float32).reshape(-1).copy()
        fragment = fold_frame(fragment, folded)
    for mark, block in user_blocks.items():
        fragment = fragment.replace(mark, block)
    vertex = read_glsl("fullscreen_vert.glsl")
    key = hashlib.sha1("\0".join((entry, typedef, vertex, fragment)).encode()).hexdigest()
    return Program(entry, typedef, fragment, vertex, includes + tuple(tail), values_array, key, values,
                   method if entry == "trace" else "", folded,
                   shared_start and entry == "trace" and not em.algebraic, albedo_out and entry == "trace",
                   origin.copy(), scene_data, texture, tuple(em.id_names) if ids else None,
                   first_apart and entry == "trace" and not em.algebraic)


def shareable(tree: SceneTree) -> SceneTree:
    """The tree with the instances generated code cannot share flattened
    into copies: an assembly holding an algebraic surface (whose estimators
    take world points and directions) is placed copy by copy."""
    def algebraic(node: Node) -> bool:
        if isinstance(node, Algebraic):
            return True
        if isinstance(node, Instance):
            return any(algebraic(c) for c in node.assembly.roots)
        return isinstance(node, Operation) and any(algebraic(c) for c in node.children)

    def walk(node: Node) -> Node:
        if isinstance(node, Instance):
            return flattened(node) if algebraic(node) else node
        if isinstance(node, Operation) and any(algebraic(c) for c in node.children):
            import dataclasses

            return dataclasses.replace(node, children=[walk(c) for c in node.children])
        return node

    if not any(algebraic(r) and not isinstance(r, Algebraic) for r in tree.roots):
        return tree
    return SceneTree([walk(r) for r in tree.roots], tree.problems)
