# SPDX-License-Identifier: GPL-3.0-or-later
"""The data-driven evaluator's input: a SceneTree encoded as a list of
instructions for the fixed interpreter in ``glsl/eval_data.glsl``.

The shader then never changes with the scene: its compile time and size are
those of one scene of every primitive kind, and only the data texture grows
(four floats a texel, ``DATA_WIDTH`` texels a row). The interpreter is a
stack machine over postfix code; operands are ordered so the stack stays
shallow (Sethi and Ullman, "The Generation of Optimal Code for Arithmetic
Expressions", 1970: the deeper operand first), and large hard unions are
culled like the generated programs' (see codegen.py), as a bounding
volume hierarchy walked nearest first.

Instruction layout (the first texel's x is the opcode):

- ``END``: the value on top of the stack is map(p);
- ``PRIM`` (shape, sigma_min, fold) + three rows of the inverse world
  matrix + the shape's parameters: push the primitive's distance bound, or
  with ``fold`` lower the top of the stack to it (a member of a culled union);
- ``OP`` (function, blend radius, swapped): pop b, pop a, push f(a, b)
  (f(b, a) when swapped: the operands were emitted in the other order);
- ``BEGIN`` (end) / ``FINISH``: open and close a culled union: push its
  running minimum (empty), its upper bound ``cut`` and ``end``, the address
  of its FINISH;
- ``BRANCH`` (second, flags, last) + the two halves' boxes (centre, half
  extents; axis-aligned boxes around the members' bounding spheres): update
  ``cut`` with the farthest points of the boxes marked as surely holding a
  surface; a half whose box is no nearer than ``cut`` or the running
  minimum is skipped; of two that remain the nearer runs first and the
  other is deferred with its distance (the first half follows the BRANCH,
  the second starts at ``second``, ``last`` is the group's final RET);
- ``RET``: a group is done: run the latest deferred group unless the
  running minimum or ``cut`` now excludes it, or go to ``end`` when none
  is left in this union.

Groups are visited nearest first, so the running minimum is soon small and
about log N boxes and a few members are read per evaluation.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .bounds import bound
from .ir import Algebraic, Custom, Fractal, Node, Operation, Primitive, SceneTree, affine_inverse_and_scale
from .rebase import Rebasable

OP_END, OP_PRIM, OP_OP, OP_BEGIN, OP_BRANCH, OP_RET, OP_FINISH = range(7)
# the interpreter's function codes: hard, then soft operations
FUNCTIONS = ("UNION", "INTERSECTION", "DIFFERENCE")  # hard; + 3: soft; 6: META (always soft)
SHAPES = ("SPHERE", "BOX", "TORUS", "CYLINDER", "CAPSULE", "PLANE")
# limits of glsl/eval_data.glsl: its value registers (the top and eight
# below), culled unions open at once, deferred groups, texels a row
DATA_STACK = 9
DATA_NESTING = 4
DATA_DEFER = 32
DATA_WIDTH = 1024
# members of a culled group evaluated without a further test
DATA_LEAF = 2
# flags of BRANCH: update cut with the first / second half's far side
CUT_FIRST, CUT_SECOND = 1, 2
BRANCH_TEXELS = 5
# a word's fields that hold addresses relative to the word (resolved by
# encode), and words that hold a row of a world placement or a world point
# (re-based with the view: core/rebase.py)
_REL_Y, _REL_W, _ROW, _POINT = 1, 2, 4, 8


class DataError(ValueError):
    """A tree the data-driven evaluator cannot hold; the message names the limit."""


@dataclass
class _Code:
    """Postfix code of a subtree and the stack slots it needs."""

    words: list
    need: int
    defer: int = 0  # deferred groups it may hold at once


def _primitive(prim: Primitive) -> Optional[_Code]:
    from .codegen import primitive_parameters  # codegen imports this module

    inv, sigma = affine_inverse_and_scale(prim.matrix)
    if sigma == 0.0:
        return None
    words = [(OP_PRIM, SHAPES.index(prim.shape), sigma, 0.0, 0, prim)]  # tagged: patch_leaf finds it
    words += [(*row, _ROW) for row in inv[:3]]
    words.append(primitive_parameters(prim))
    return _Code(words, 1)


def _has_surface(node: Node) -> bool:
    from .codegen import _has_surface as has  # one definition of "surely holds a surface"

    return has(node)


class _Encoder:
    def __init__(self, cull: bool) -> None:
        self.cull = cull
        self.nesting = 0
        self.blending = 0
        self.negated = 0
        # each primitive's culled groups: id(prim) -> [(BRANCH token, half, the group member holding it)]
        self.groups: dict[int, list] = {}

    def node(self, node: Node) -> Optional[_Code]:
        if isinstance(node, Primitive):
            return _primitive(node)
        if isinstance(node, Algebraic):
            raise DataError(f"{node.name}: the data-driven evaluator holds primitives and operations, "
                            "not algebraic surfaces")
        if isinstance(node, Fractal):
            raise DataError(f"{node.name}: the data-driven evaluator holds primitives and operations, "
                            "not fractals")
        if isinstance(node, Custom):
            raise DataError(f"{node.name}: the data-driven evaluator holds primitives and operations, "
                            "not user GLSL")
        return self.operation(node)

    def fold(self, codes: list[Optional[_Code]], op: str, blend: float) -> Optional[_Code]:
        """Left fold f(...f(f(c0, c1), c2)..., cn), each step emitting the
        operand that needs more stack first."""
        codes = [c for c in codes if c is not None]
        if not codes:
            return None
        fn = 6 if op == "META" else FUNCTIONS.index(op) + (3 if blend > 0.0 else 0)
        acc = _Code(list(codes[0].words), codes[0].need, codes[0].defer)
        for c in codes[1:]:
            swapped = c.need > acc.need
            if swapped:
                words = c.words + acc.words
            else:  # the common case extends in place: a long fold stays linear
                words = acc.words
                words.extend(c.words)
            words.append((OP_OP, fn, blend, 1.0 if swapped else 0.0))
            first, second = (c, acc) if swapped else (acc, c)
            acc = _Code(words, max(first.need, second.need + 1), max(first.defer, second.defer))
        return acc

    def operation(self, op: Operation) -> Optional[_Code]:
        if op.op in ("UNION", "META") and op.blend == 0.0:
            return self.union(op.children)
        self.blending += op.blend > 0.0
        codes = []
        for i, c in enumerate(op.children):
            negated = op.op == "DIFFERENCE" and i > 0
            self.negated += negated
            codes.append(self.node(c))
            self.negated -= negated
        self.blending -= op.blend > 0.0
        return self.fold(codes, op.op, op.blend)

    def union(self, nodes: list[Node]) -> Optional[_Code]:
        from .codegen import CULL_MIN_OPERANDS

        flat: list[Node] = []
        for n in nodes:  # hard unions of hard unions are one union (min is exact in any order)
            if isinstance(n, Operation) and n.op == "UNION" and n.blend == 0.0:
                flat += n.children
            else:
                flat.append(n)
        if len(flat) > len(nodes):
            return self.union(flat)
        if (not self.cull or self.blending or self.negated or len(nodes) < CULL_MIN_OPERANDS
                or self.nesting >= DATA_NESTING):
            return self.fold([self.node(n) for n in nodes], "UNION", 0.0)
        placed = [(n, bound(n)) for n in nodes]
        if sum(b is not None for _, b in placed) < 2:
            return self.fold([self.node(n) for n in nodes], "UNION", 0.0)
        free = [self.node(n) for n, b in placed if b is None]
        self.nesting += 1
        body = self.group([(n, b, _has_surface(n)) for n, b in placed if b is not None])
        self.nesting -= 1
        culled = _Code([(OP_BEGIN, len(body.words) + 1, 0.0, 0.0, _REL_Y)] + body.words
                       + [(OP_FINISH, 0.0, 0.0, 0.0)], body.need, body.defer)
        return self.fold(free + [culled], "UNION", 0.0)

    def group(self, items: list) -> _Code:
        """Code that lowers the running minimum (on top of the stack) to the
        union of a group of (node, bounding sphere, surely holds a surface)
        and ends with RET: at most DATA_LEAF members
        evaluated and folded in, or a BRANCH over two halves (split at the
        median of the longest axis of the members' centres)."""
        return self._group(items, [])

    def _group(self, items: list, path: list) -> _Code:
        if len(items) <= DATA_LEAF:
            words, need, defer = [], 1, 0
            for n, _, _ in items:
                c = self.node(n)
                if c is None:
                    continue
                for w in c.words:
                    if w[0] == OP_PRIM and len(w) > 5:
                        self.groups.setdefault(id(w[5]), []).extend((token, half, n) for token, half in path)
                defer = max(defer, c.defer)
                if isinstance(n, Primitive):
                    # a primitive folds itself into the minimum (its header's w)
                    words += [c.words[0][:3] + (1.0,) + c.words[0][4:]] + c.words[1:]
                else:
                    words += c.words + [(OP_OP, 0, 0.0, 0.0)]
                    need = max(need, c.need + 1)
            return _Code(words + [(OP_RET, 0.0, 0.0, 0.0)], need, defer)
        centres = np.array([b[0] for _, b, _ in items])
        axis = int(np.argmax(centres.max(axis=0) - centres.min(axis=0)))
        items = [items[i] for i in np.argsort(centres[:, axis], kind="stable")]
        half = len(items) // 2
        parts = (items[:half], items[half:])
        token = object()
        first, second = (self._group(part, path + [(token, k)]) for k, part in enumerate(parts))
        boxes = [_box([b for _, b, _ in part]) for part in parts]
        flags = sum(flag for flag, part in zip((CUT_FIRST, CUT_SECOND), parts) if any(s for _, _, s in part))
        n1, n2 = len(first.words), len(second.words)
        words = [(OP_BRANCH, BRANCH_TEXELS + n1, float(flags), BRANCH_TEXELS + n1 + n2 - 1, _REL_Y | _REL_W, token)]
        words += [(*boxes[0][0], 0.0, _POINT), (*boxes[0][1], 0.0), (*boxes[1][0], 0.0, _POINT), (*boxes[1][1], 0.0)]
        return _Code(words + first.words + second.words, max(first.need, second.need),
                     1 + max(first.defer, second.defer))


def _box(spheres: list) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half extents of the axis-aligned box around spheres: in a
    row or a grid of objects, groups are strips that a box holds far more
    tightly than a sphere."""
    lo = np.min([c - r for c, r in spheres], axis=0)
    hi = np.max([c + r for c, r in spheres], axis=0)
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def encode(tree: SceneTree, cull: bool = True) -> np.ndarray:
    """The instruction texels of a tree, float32 (rows * DATA_WIDTH, 4), in
    world coordinates. Raises DataError when the tree needs more stack than
    the interpreter has."""
    return encode_rebasable(tree, cull).at((0.0, 0.0, 0.0))


def encode_rebasable(tree: SceneTree, cull: bool = True) -> Rebasable:
    """:func:`encode`'s texels in float64, with the world rows and points
    marked, to be re-based on each view's origin."""
    encoder = _Encoder(cull)
    code = encoder.union(tree.roots)
    words = code.words if code is not None else []
    if code is not None and code.need > DATA_STACK:
        raise DataError(f"the scene's tree needs {code.need} stack slots; the data-driven evaluator holds "
                        f"{DATA_STACK} (DATA_STACK): flatten deeply nested operations")
    if code is not None and code.defer > DATA_DEFER:
        raise DataError(f"the scene's culled unions need {code.defer} deferred groups; the data-driven "
                        f"evaluator holds {DATA_DEFER} (DATA_DEFER): nest fewer large unions")
    words = list(words) + [(OP_END, 0.0, 0.0, 0.0)]
    out = np.zeros((max(1, -(-len(words) // DATA_WIDTH)) * DATA_WIDTH, 4), dtype=np.float64)
    rows, points = [], []
    headers, branches = {}, {}
    for i, w in enumerate(words):
        if len(w) > 5:
            (headers if w[0] == OP_PRIM else branches)[id(w[5])] = i
        out[i] = w[:4]
        rel = w[4] if len(w) > 4 else 0
        if rel & _REL_Y:
            out[i, 1] += i
        if rel & _REL_W:
            out[i, 3] += i
        if rel & _ROW:
            rows.append(i)
        if rel & _POINT:
            points.append(i)
    if not np.all(np.isfinite(out)):
        raise DataError("the scene holds a non-finite value (an object's transform or size)")
    data = Rebasable(out, rows, points)
    # where each primitive's words are, and the boxes of the culled groups holding it
    data.leaves = {key: (at, [(branches[id(token)], half, member) for token, half, member in encoder.groups.get(key, [])])
                   for key, at in headers.items()}
    return data


def patch_leaf(data: Rebasable, prim: Primitive) -> bool:
    """Rewrite one primitive's words in ``data`` after its values or
    placement changed (same shape, still drawn), and grow the box of every
    culled group holding it to its member's new bounding sphere: a box
    still holds every member, so the culling stays safe (looser where
    objects moved far, until the next full encoding). False where the
    encoding cannot be patched (not in it, now drawing nothing, unbounded
    or not finite): encode afresh."""
    info = getattr(data, "leaves", {}).get(id(prim))
    code = _primitive(prim) if info is not None else None
    if code is None:
        return False
    at, groups = info
    if int(data.values[at, 0]) != OP_PRIM or int(data.values[at, 1]) != SHAPES.index(prim.shape):
        return False
    rows = np.array([w[:4] for w in code.words], dtype=np.float64)
    if not np.all(np.isfinite(rows)):
        return False
    boxes = []
    for branch, half, member in groups:
        b = bound(member)
        if b is None or not np.all(np.isfinite(b[0])) or not np.isfinite(b[1]):
            return False
        boxes.append((branch + 1 + 2 * half, np.asarray(b[0], dtype=np.float64), float(b[1])))
    rows[0, 3] = data.values[at, 3]  # the fold flag of a culled group's member
    data.values[at:at + len(rows)] = rows
    for centre_at, c, r in boxes:
        box_c, box_h = data.values[centre_at, :3], data.values[centre_at + 1, :3]
        lo, hi = np.minimum(box_c - box_h, c - r), np.maximum(box_c + box_h, c + r)
        data.values[centre_at, :3], data.values[centre_at + 1, :3] = 0.5 * (lo + hi), 0.5 * (hi - lo)
    return True


_SIZES = {OP_PRIM: 5, OP_BRANCH: BRANCH_TEXELS}


def instructions(texels: np.ndarray) -> list[tuple[int, int]]:
    """(address, opcode) of every instruction in order, up to END."""
    out, pc = [], 0
    while True:
        op = int(texels[pc, 0])
        out.append((pc, op))
        if op == OP_END:
            return out
        pc += _SIZES.get(op, 1)
