# SPDX-License-Identifier: GPL-3.0-or-later
"""The SDF scene as plain data: the intermediate representation between
Blender objects and generated GLSL.

A tree of :class:`Primitive` leaves and :class:`Operation` nodes; the roots of a
:class:`SceneTree` are unioned. Matrices are 4x4 world matrices (row-major,
column vectors, as Blender's ``matrix_world``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Union

import numpy as np

from .polynomial import Polynomial

PRIMITIVE_SHAPES = ("SPHERE", "BOX", "TORUS", "CYLINDER", "CAPSULE", "PLANE")
# The clay albedo of objects that set no colour (nor does any SDF ancestor),
# and the material of those that set no specular or roughness: Principled's
# defaults (IOR Level 0.5, roughness 0.5).
DEFAULT_ALBEDO = (0.72, 0.70, 0.66)
DEFAULT_SPECULAR = 0.5
DEFAULT_ROUGHNESS = 0.5
DEFAULT_SURFACE = (*DEFAULT_ALBEDO, DEFAULT_SPECULAR, DEFAULT_ROUGHNESS)
Color = Optional[tuple[float, float, float]]  # linear RGB albedo; None inherits the operation's
Scalar = Optional[float]  # a material value; None inherits the operation's
OPERATIONS = ("UNION", "INTERSECTION", "DIFFERENCE", "META")


@dataclass
class Primitive:
    """A leaf: one exact distance function placed by a world matrix."""

    name: str
    shape: str
    matrix: np.ndarray
    radius: float = 1.0
    size: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rounding: float = 0.0
    minor_radius: float = 0.25
    height: float = 2.0
    color: Color = None
    specular: Scalar = None
    roughness: Scalar = None

    def __post_init__(self) -> None:
        if self.shape not in PRIMITIVE_SHAPES:
            raise ValueError(f"{self.name}: unknown primitive {self.shape!r}")
        self.matrix = np.asarray(self.matrix, dtype=np.float64).reshape(4, 4)


ESTIMATORS = ("EXACT", "LIPSCHITZ", "TAYLOR", "QUADRATIC", "LINEAR")
ALGEBRAIC_MODES = ("SURFACE", "SOLID")


@dataclass
class Algebraic:
    """A leaf: the zero set of a polynomial in object-local coordinates,
    inside the local sphere of ``bound_radius``. ``estimator`` picks how the
    tracer steps towards it (see glsl/alg_*.glsl); the Taylor parameters are
    those of the paper's Algorithm 2."""

    name: str
    matrix: np.ndarray
    polynomial: "Polynomial"
    bound_radius: float = 2.0
    mode: str = "SURFACE"
    estimator: str = "EXACT"
    taylor_lambda: float = 0.5
    taylor_r0: float = 0.0
    taylor_iterations: int = 4
    color: Color = None
    specular: Scalar = None
    roughness: Scalar = None

    def __post_init__(self) -> None:
        if self.mode not in ALGEBRAIC_MODES:
            raise ValueError(f"{self.name}: unknown mode {self.mode!r}")
        if self.estimator not in ESTIMATORS:
            raise ValueError(f"{self.name}: unknown estimator {self.estimator!r}")
        self.matrix = np.asarray(self.matrix, dtype=np.float64).reshape(4, 4)


FRACTALS = ("MANDELBULB",)


@dataclass
class Fractal:
    """A leaf: the power-``power`` Mandelbulb in object-local coordinates
    (glsl/sd_mandelbulb.glsl): ``iterations`` of z -> z^power + c from z = c,
    escaping past ``bailout``."""

    name: str
    matrix: np.ndarray
    fractal: str = "MANDELBULB"
    power: float = 8.0
    iterations: int = 12
    bailout: float = 2.0
    color: Color = None
    specular: Scalar = None
    roughness: Scalar = None

    def __post_init__(self) -> None:
        if self.fractal not in FRACTALS:
            raise ValueError(f"{self.name}: unknown fractal {self.fractal!r}")
        if not self.power >= 2.0:
            raise ValueError(f"{self.name}: the Mandelbulb's power must be at least 2 (got {self.power:g})")
        if not 1 <= self.iterations <= 256:
            raise ValueError(f"{self.name}: the Mandelbulb's iterations must be 1 to 256 (got {self.iterations})")
        if not self.bailout >= 1.0:
            raise ValueError(f"{self.name}: the Mandelbulb's bailout must be at least 1 (got {self.bailout:g})")
        self.matrix = np.asarray(self.matrix, dtype=np.float64).reshape(4, 4)

    @property
    def reach(self) -> float:
        """Local radius holding the whole solid: past min(bailout, 2) every
        orbit escapes or stays longer than 1 (see glsl/sd_mandelbulb.glsl)."""
        return min(self.bailout, 2.0)


@dataclass
class Custom:
    """A leaf: user GLSL (core/user_glsl.py), the ``float sdf(vec3 p)`` a
    Text defines, evaluated in object-local coordinates and divided by
    ``lipschitz``, the bound the user asserts on its gradient, so that a
    function steeper than a distance still traces safely."""

    name: str
    matrix: np.ndarray
    source: str
    text: str = ""  # the Text's name, for messages
    lipschitz: float = 1.0
    color: Color = None
    specular: Scalar = None
    roughness: Scalar = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lipschitz) and self.lipschitz > 0.0):
            raise ValueError(f"{self.name}: the Lipschitz constant must be a positive number (got {self.lipschitz:g})")
        self.matrix = np.asarray(self.matrix, dtype=np.float64).reshape(4, 4)


@dataclass
class Operation:
    """An inner node: a set operation over its ordered operands. ``blend``
    is the soft operations' blend radius, and META's field radius (META at 0
    is the hard union)."""

    name: str
    op: str
    blend: float = 0.0
    children: list["Node"] = field(default_factory=list)
    color: Color = None
    specular: Scalar = None
    roughness: Scalar = None

    def __post_init__(self) -> None:
        if self.op not in OPERATIONS:
            raise ValueError(f"{self.name}: unknown operation {self.op!r}")


@dataclass(eq=False)
class Assembly:
    """A subtree shared by every instance of one Blender collection: its
    roots (unioned) in the collection's own coordinates. Instances of one
    assembly share its generated code and values; only their placements
    differ (codegen emits it once, as a function)."""

    name: str
    roots: list["Node"] = field(default_factory=list)


MODIFIERS = ("ROUND", "SHELL", "MIRROR", "ELONGATE", "ARRAY", "RADIAL", "DISPLACE", "TWIST", "BEND")


@dataclass(frozen=True)
class Modifier:
    """A domain or distance operation applied to an assembly in its own
    coordinates (glsl/op_modifiers.glsl says why each stays a bound):
    ROUND subtracts ``amount``; SHELL keeps a wall ``amount`` thick around
    the surface; MIRROR reflects the positive side of the ``axes`` set
    onto the negative; ELONGATE stretches by ``size`` (half lengths);
    ARRAY places ``count`` copies ``offset`` apart; RADIAL ``count``
    copies around the local Z axis; DISPLACE adds noise of amplitude
    ``amount``, frequency ``scale`` and ``count`` octaves; TWIST and BEND
    turn space about local ``axis`` (0 X, 1 Y, 2 Z) at ``amount`` radians
    a unit."""

    kind: str
    amount: float = 0.0
    axes: tuple[bool, bool, bool] = (True, False, False)
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    count: int = 2
    offset: tuple[float, float, float] = (1.0, 0.0, 0.0)
    scale: float = 1.0
    axis: int = 2

    def __post_init__(self) -> None:
        if self.kind == "DISPLACE" and not 1 <= int(self.count) <= 16:
            raise ValueError(f"the octaves must be 1 to 16 (got {self.count})")
        if self.kind not in MODIFIERS:
            raise ValueError(f"unknown modifier {self.kind!r}")
        if self.kind in ("ARRAY", "RADIAL") and not 1 <= int(self.count) <= MAX_COPIES:
            raise ValueError(f"the count must be 1 to {MAX_COPIES} (got {self.count})")


MAX_COPIES = 10000


@dataclass
class Instance:
    """A placement of an assembly: ``matrix`` maps the assembly's
    coordinates to its parent's (the world, or the enclosing assembly's).
    Its colours are the assembly's own, wherever it is placed. With a
    ``modifier``, what it places is the assembly so modified."""

    name: str
    matrix: np.ndarray
    assembly: Assembly
    modifier: Optional[Modifier] = None

    def __post_init__(self) -> None:
        self.matrix = np.asarray(self.matrix, dtype=np.float64).reshape(4, 4)

    @property
    def color(self) -> Color:
        return None

    specular = roughness = color


Node = Union[Primitive, Algebraic, Fractal, Custom, Operation, Instance]


@dataclass(frozen=True)
class Problem:
    """Something wrong with one object, reported next to it in the UI and CLI."""

    name: str
    message: str
    fatal: bool = False  # bad input that stops a bake (exit 2); the viewport drops the object

    def __str__(self) -> str:
        return f"{self.name}: {self.message}"


@dataclass
class SceneTree:
    """The roots (unioned) and the problems found while reading the scene."""

    roots: list[Node] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)

    def primitives(self) -> list[Node]:
        """All leaves (primitives, algebraic surfaces, fractals, user GLSL) in
        depth-first order; an assembly's once, however often it is placed."""
        out: list[Node] = []
        seen: set[int] = set()

        def walk(node: Node) -> None:
            if isinstance(node, Instance):
                if id(node.assembly) not in seen:
                    seen.add(id(node.assembly))
                    for c in node.assembly.roots:
                        walk(c)
            elif not isinstance(node, Operation):
                out.append(node)
            else:
                for c in node.children:
                    walk(c)

        for r in self.roots:
            walk(r)
        return out


def _own_surface(node: "Node", inherited: tuple) -> tuple:
    """A node's (r, g, b, specular, roughness): each value its own where set,
    else the inherited one."""
    albedo = tuple(float(c) for c in node.color) if node.color is not None else inherited[:3]
    specular = float(node.specular) if node.specular is not None else inherited[3]
    roughness = float(node.roughness) if node.roughness is not None else inherited[4]
    return (*albedo, specular, roughness)


def resolved_surfaces(tree: "SceneTree") -> list[tuple[float, float, float, float, float]]:
    """Each leaf's (r, g, b, specular, roughness) in depth-first order: its
    own values, else its nearest ancestor's that set them, else the
    defaults (DEFAULT_SURFACE). An assembly's leaves inherit within the
    assembly only (an instance looks the same wherever it is placed), and
    count once."""
    out: list[tuple] = []
    seen: set[int] = set()

    def walk(node: Node, inherited: tuple) -> None:
        if isinstance(node, Instance):
            if id(node.assembly) not in seen:
                seen.add(id(node.assembly))
                for c in node.assembly.roots:
                    walk(c, DEFAULT_SURFACE)
            return
        own = _own_surface(node, inherited)
        if isinstance(node, Operation):
            for c in node.children:
                walk(c, own)
        else:
            out.append(own)

    for r in tree.roots:
        walk(r, DEFAULT_SURFACE)
    return out


def resolved_colors(tree: "SceneTree") -> list[tuple[float, float, float]]:
    """Each leaf's albedo in depth-first order (resolved_surfaces)."""
    return [s[:3] for s in resolved_surfaces(tree)]


def affine_inverse_and_scale(matrix: np.ndarray) -> tuple[np.ndarray, float]:
    """Inverse of a world matrix and its smallest singular value.

    The local distance times sigma_min is a lower bound of the world distance
    for any affine map (non-uniform scale, shear): |M^-1 v| <= |v| / sigma_min.
    Returns sigma_min = 0 for a degenerate (flattened) matrix.
    """
    m = np.asarray(matrix, dtype=np.float64)
    if not np.all(np.isfinite(m[:3, :3])):
        return np.eye(4), 0.0
    u, sigma, vt = np.linalg.svd(m[:3, :3])
    smin = float(sigma[-1])
    if not np.isfinite(smin) or smin <= 1e-12 * max(float(sigma[0]), 1e-300):
        return np.eye(4), 0.0
    # the inverse from the decomposition already made (L^-1 = V S^-1 U^T): a separate
    # np.linalg.inv per leaf took most of a 10,000-object read
    inv = np.eye(4)
    inv[:3, :3] = (vt.T / sigma) @ u.T
    inv[:3, 3] = -inv[:3, :3] @ m[:3, 3]
    return inv, smin


def flattened(node: Node) -> Node:
    """The subtree with every instance replaced by a copy of its assembly
    placed by the instance's matrix (for evaluators that hold no shared
    code: the data-driven one, algebraic surfaces). Surfaces stay each
    assembly's own: its roots are wrapped in an operation of the default
    albedo and material, so nothing is inherited from around the instance."""
    import dataclasses

    def place(n: Node, m: np.ndarray) -> Node:
        if isinstance(n, Operation):
            return dataclasses.replace(n, children=[place(c, m) for c in n.children])
        if isinstance(n, Instance) and n.modifier is not None:
            return dataclasses.replace(n, matrix=m @ n.matrix)  # a modified assembly is code, never copies
        if isinstance(n, Instance):
            return place_assembly(n.assembly, m @ n.matrix, n.name)
        return dataclasses.replace(n, matrix=m @ n.matrix)

    def place_assembly(a: Assembly, m: np.ndarray, name: str) -> Node:
        return Operation(name, "UNION", 0.0, [place(c, m) for c in a.roots], color=DEFAULT_ALBEDO,
                         specular=DEFAULT_SPECULAR, roughness=DEFAULT_ROUGHNESS)

    if isinstance(node, Instance) and node.modifier is None:
        return place_assembly(node.assembly, node.matrix, node.name)
    if isinstance(node, Operation):
        return dataclasses.replace(node, children=[flattened(c) for c in node.children])
    return node


def transformed(node: Node, m: np.ndarray) -> Node:
    """The subtree placed by ``m`` (applied after each node's own matrix):
    leaves and instances get m @ matrix, operations keep their values."""
    import dataclasses

    if isinstance(node, Operation):
        return dataclasses.replace(node, children=[transformed(c, m) for c in node.children])
    return dataclasses.replace(node, matrix=np.asarray(m, dtype=np.float64) @ node.matrix)


def has_modifiers(tree: "SceneTree") -> bool:
    """Whether any node of the tree is a modified assembly (which only
    generated code evaluates: the data-driven evaluator holds none)."""
    todo, seen = list(tree.roots), set()
    while todo:
        n = todo.pop()
        if isinstance(n, Instance):
            if n.modifier is not None:
                return True
            if id(n.assembly) not in seen:
                seen.add(id(n.assembly))
                todo += n.assembly.roots
        elif isinstance(n, Operation):
            todo += n.children
    return False


def has_instances(tree: "SceneTree") -> bool:
    """Whether any node of the tree is an instance."""
    todo = list(tree.roots)
    while todo:
        n = todo.pop()
        if isinstance(n, Instance):
            return True
        if isinstance(n, Operation):
            todo += n.children
    return False
