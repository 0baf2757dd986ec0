# SPDX-License-Identifier: GPL-3.0-or-later
"""GLSL for one algebraic surface: f, its gradient (and Hessian norm), the
exact coefficients of f along a ray, and the step and field functions the
generated map()/mapRay() call. Only the polynomial's exponents reach the
source; its coefficients are read from the SceneData uniform buffer.

Symbolic work happens here, at generation time (Balint & Valasek 2018 note
that it is what their Taylor method avoids): the ray coefficients are a
univariate polynomial arithmetic on the formula as typed (each x, y, z is the
linear polynomial q + s v), which keeps its conditioning: the expanded
monomials of (x^2+y^2+z^2-1)^6 - 0.001 cancel catastrophically in float32,
the formula does not. The sparse form is still used where the paper's
algorithm is defined on it (Algorithm 1) and for the Hessian.
"""
from __future__ import annotations

from .ir import Algebraic
from .polynomial import Polynomial

_COMP = "xyzw"


def _monomial(e: tuple[int, int, int]) -> str:
    parts = [f"{v}{n}" for v, n in zip("xyz", e) if n > 0]
    return " * ".join(parts) if parts else "1.0"


def _powers(poly: Polynomial, q: str) -> list[str]:
    """Declarations of the powers x1.. y1.. z1.. a body needs."""
    lines = []
    for axis, var in enumerate("xyz"):
        top = max((e[axis] for e in poly.exponents), default=0)
        for n in range(1, top + 1):
            value = f"{q}.{var}" if n == 1 else f"{var}{n - 1} * {q}.{var}"
            lines.append(f"  float {var}{n} = {value};")
    return lines


def _power(base: str, n: int, mul, release=None) -> str:
    """base^n by repeated squaring with the emitter's multiply; n >= 1.
    ``release`` (optional) is told when an intermediate is no longer needed."""
    if n == 0:
        raise ValueError("zero powers are folded into constants")
    result = None
    square = base
    while n:
        if n & 1:
            if result is None:
                result = square
            else:
                product = mul(result, square)
                if release is not None and result != square:
                    release(result)
                result = product
        n >>= 1
        if n:
            nxt = mul(square, square)
            if release is not None and square != result:
                release(square)
            square = nxt
    if release is not None and square != result:
        release(square)
    return result


def _sum(terms: list[str]) -> str:
    return " + ".join(terms) if terms else "0.0"


def _scaled(coef: str, factor: int, mono: str) -> str:
    k = f"{float(factor):.1f} * " if factor != 1 else ""
    return f"{k}{coef}" if mono == "1.0" else f"{k}{coef} * {mono}"


class AlgebraicCode:
    """The GLSL of one algebraic node; ``base`` is its first SceneData slot."""

    def __init__(self, index: int, node: Algebraic, base: int, coefficient_base: int, constant_base: int) -> None:
        self.n = index
        self.node = node
        self.base = base
        self.cbase = coefficient_base
        self.kbase = constant_base
        self.poly = node.polynomial

    def coef(self, t: int) -> str:
        return f"scene.v[{self.cbase + t // 4}].{_COMP[t % 4]}"

    def const(self, k: int) -> str:
        return f"scene.v[{self.kbase + k // 4}].{_COMP[k % 4]}"

    def _derivative_terms(self, d: tuple[int, int, int]) -> list[str]:
        """Terms of a partial derivative of the sparse form (for the Hessian)."""
        out = []
        for t, e in enumerate(self.poly.exponents):
            if any(e[a] < d[a] for a in range(3)):
                continue
            factor = 1
            for a in range(3):
                for k in range(d[a]):
                    factor *= e[a] - k
            if factor == 0:
                continue
            low = tuple(e[a] - d[a] for a in range(3))
            out.append(_scaled(self.coef(t), factor, _monomial(low)))
        return out

    def _walk(self, ast, emit_leaf, emit_op) -> str:
        """Post-order SSA emission of the expression tree; returns the name
        holding the root. ``emit_leaf(ast) -> name``, ``emit_op(kind, args, n) -> name``."""
        kind = ast[0]
        if kind in ("c", "var"):
            return emit_leaf(ast)
        if kind in ("neg", "pow"):
            return emit_op(kind, [self._walk(ast[1], emit_leaf, emit_op)], ast[2] if kind == "pow" else 0)
        return emit_op(kind, [self._walk(ast[1], emit_leaf, emit_op), self._walk(ast[2], emit_leaf, emit_op)], 0)

    def _dual_body(self) -> list[str]:
        """f and grad f together (forward-mode differentiation) from the formula as typed."""
        lines: list[str] = []
        count = [0]

        def new(expr: str) -> str:
            name = f"e{count[0]}"
            count[0] += 1
            lines.append(f"  vec4 {name} = {expr};")
            return name

        def leaf(ast) -> str:
            if ast[0] == "c":
                return new(f"vec4({self.const(ast[1])}, 0.0, 0.0, 0.0)")
            return new(f"vec4(q.{'xyz'[ast[1]]}, {', '.join('1.0' if i == ast[1] else '0.0' for i in range(3))})")

        def op(kind: str, args: list[str], n: int) -> str:
            if kind == "add":
                return new(f"{args[0]} + {args[1]}")
            if kind == "sub":
                return new(f"{args[0]} - {args[1]}")
            if kind == "neg":
                return new(f"-{args[0]}")
            if kind == "mul":
                return new(f"dualMul({args[0]}, {args[1]})")
            return _power(args[0], n, lambda a, b: new(f"dualMul({a}, {b})"))

        root = self._walk(self.poly.expression, leaf, op)
        return lines + [f"  return {root};"]

    def _ray_body(self) -> list[str]:
        """Coefficients of f(q + s v) in s, by univariate polynomial arithmetic
        on the formula as typed (exact, and as well conditioned as the formula).
        Temporaries are recycled as soon as they are consumed, so the number of
        live arrays follows the depth of the formula, not its size (large
        private arrays are slow on GPUs and have broken software rasterisers)."""
        lines: list[str] = []
        free: list[str] = []
        count = [0]

        def alloc() -> str:
            if free:
                return free.pop()
            name = f"r{count[0]}"
            count[0] += 1
            lines.append(f"  float {name}[ALG_N];")
            return name

        def release(*names: str) -> None:
            for n in names:
                if n not in free:
                    free.append(n)

        def leaf(ast) -> str:
            name = alloc()
            if ast[0] == "c":
                lines.append(f"  polyConstant({name}, {self.const(ast[1])});")
            else:
                comp = "xyz"[ast[1]]
                lines.append(f"  polyLinear({name}, q.{comp}, v.{comp});")
            return name

        def mul(a: str, b: str) -> str:
            name = alloc()
            lines.append(f"  polyMul({a}, {b}, {name});")
            return name

        def op(kind: str, args: list[str], n: int) -> str:
            if kind == "pow":
                return _power(args[0], n, mul, release)
            if kind == "mul":
                name = mul(args[0], args[1])
            else:
                name = alloc()
                if kind == "neg":
                    lines.append(f"  polyScale({args[0]}, -1.0, {name});")
                else:
                    lines.append(f"  polyCombine({args[0]}, {args[1]}, {'1.0' if kind == 'add' else '-1.0'}, {name});")
            release(*args)
            return name

        root = self._walk(self.poly.expression, leaf, op)
        return lines + [f"  c = {root};"]

    def value_functions(self) -> str:
        """f, grad f (and |Hessian| for the quadratic estimator) in local coordinates."""
        n = self.n
        pw = _powers(self.poly, "q")
        src = [f"vec4 alg{n}FG(vec3 q)", "{", *self._dual_body(), "}", "",
               f"float alg{n}F(vec3 q)", "{", f"  return alg{n}FG(q).x;", "}", "",
               f"vec3 alg{n}Grad(vec3 q)", "{", f"  return alg{n}FG(q).yzw;", "}", ""]
        if self.node.estimator == "QUADRATIC":
            second = {k: _sum(self._derivative_terms(d)) for k, d in
                      (("xx", (2, 0, 0)), ("yy", (0, 2, 0)), ("zz", (0, 0, 2)),
                       ("xy", (1, 1, 0)), ("xz", (1, 0, 1)), ("yz", (0, 1, 1)))}
            src += [f"float alg{n}Hessian(vec3 q)", "{", *pw,
                    *[f"  float h{k} = {v};" for k, v in second.items()],
                    "  return sqrt(hxx * hxx + hyy * hyy + hzz * hzz + 2.0 * (hxy * hxy + hxz * hxz + hyz * hyz));",
                    "}", ""]
        return "\n".join(src)

    def ray_function(self) -> str:
        """c[n]: the coefficients of f(q + s v) in powers of s, expanded exactly."""
        return "\n".join([f"void alg{self.n}Ray(vec3 q, vec3 v, out float c[ALG_N])", "{",
                          *self._ray_body(), "}", ""])

    def taylor_function(self) -> str:
        """P[n] by the paper's Algorithm 1 (term by term, with its divisions)."""
        n = self.n
        lines = [f"void alg{n}Taylor(vec3 q, vec3 v, out float P[ALG_N])", "{",
                 "  for (int i = 0; i < ALG_N; i++) { P[i] = 0.0; }"]
        for t, e in enumerate(self.poly.exponents):
            lines.append(f"  taylorTerm({self.coef(t)}, vec3({e[0]:.1f}, {e[1]:.1f}, {e[2]:.1f}), q, v, P);")
        lines += ["}", ""]
        return "\n".join(lines)

    def _rows(self) -> str:
        b = self.base
        return f"scene.v[{b}], scene.v[{b + 1}], scene.v[{b + 2}]"

    def field_function(self) -> str:
        """An isotropic field for map(): normals (stencil), probes, CSG of
        fields. Outside the bound sphere the distance to it (safe); inside
        f / |grad f|, whose gradient at the surface is the unit normal."""
        n, b = self.n, self.base
        solid = self.node.mode == "SOLID"
        body = [f"float alg{n}Field(vec3 p)", "{",
                f"  vec3 q = opTransform(p, {self._rows()});",
                f"  float R = scene.v[{b + 3}].x;", f"  float sigma = scene.v[{b + 3}].y;",
                "  float ball = (length(q) - R) * sigma;",
                f"  float est = alg{n}F(q) / max(length(alg{n}Grad(q)), 1e-20) * sigma;"]
        if solid:
            body.append("  return max(est, ball);")
        else:
            body.append("  return ball > 0.0 ? ball : est;")
        body += ["}", ""]
        return "\n".join(body)

    def step_function(self) -> str:
        """Along-ray step towards the surface from world point p in world
        direction rd (unit): the estimator's distance, signed negative inside
        a SOLID, in world units along the ray."""
        n, b = self.n, self.base
        node = self.node
        solid = node.mode == "SOLID"
        lines = [f"float alg{n}Step(vec3 p, vec3 rd)", "{",
                 f"  vec3 q = opTransform(p, {self._rows()});",
                 f"  vec3 v = vec3(dot(scene.v[{b}].xyz, rd), dot(scene.v[{b + 1}].xyz, rd), dot(scene.v[{b + 2}].xyz, rd));",
                 f"  float R = scene.v[{b + 3}].x;", f"  float sigma = scene.v[{b + 3}].y;",
                 "  // how far float32 can misplace p: a root that close behind p (g falls",
                 "  // away from it: rounding carried p past it) is where p is, and a bound",
                 "  // sphere that close ahead is where p is (its distance is no surface's)",
                 "  float ulps = 4e-6 * (length(p) + abs(cameraDepth(p)));",
                 "  if (!ballInside(q, R)) {", "    float approach = ballApproach(q, v, R);",
                 "    if (approach > ulps) {", "      return approach;", "    }", "  }",
                 "  float S = max(ballExit(q, v, R), 0.0);",
                 "  // past the exit, clear of the inside margin: nothing of this surface further along",
                 "  float beyond = S + 2e-3 * R / length(v);"]
        est = node.estimator
        if est in ("EXACT", "LIPSCHITZ"):
            lines += ["  float c[ALG_N];", f"  alg{n}Ray(q, v, c);"]
            sign = "(c[0] < 0.0 ? -1.0 : 1.0)" if solid else "1.0"
            if est == "EXACT":
                lines += ["  float eps = frame.trace.y * pixelFootprint(cameraDepth(p));",
                          "  if (c[0] * c[1] >= 0.0 && abs(c[0]) <= ulps * abs(c[1])) {",
                          "    return 0.0;",
                          "  }",
                          "  float root = algFirstRoot(c, S, eps);",
                          "  // far away, stop a few float32 ulps short so that p + s rd cannot round",
                          "  // past the root; within the hit tolerance, the exact distance",
                          "  float margin = ulps + 2e-5 * root;",
                          "  if (root < 0.0) {",
                          "    // no root before the exit: outside, the ray never meets this surface",
                          "    // again (it lies in the ball); a short step here would read as a hit",
                          f"    return {'c[0] < 0.0 ? -beyond : 1e10' if solid else '1e10'};",
                          "  }",
                          "  if (root <= eps) {",
                          "    // at the surface: the exact distance; inside a SOLID it is the way out",
                          f"    return {sign} * root;",
                          "  }",
                          f"  return {sign} * max(root - margin, 0.0);"]
            else:
                lines += [f"  float r0 = min(abs(c[0]) / max(abs(c[1]), 1e-20), S);",
                          f"  float r = algLipschitzStep(c, max(r0, 1e-6), int(scene.v[{b + 4}].z));",
                          f"  return {sign} * min(r, beyond);"]
        elif est == "TAYLOR":
            sign = f"(alg{n}F(q) < 0.0 ? -1.0 : 1.0)" if solid else "1.0"
            lines += ["  float P[ALG_N];", f"  alg{n}Taylor(q, v, P);",
                      f"  float r0 = scene.v[{b + 4}].y > 0.0 ? scene.v[{b + 4}].y"
                      f" : algLinear(P[0], alg{n}Grad(q)) * sigma;",
                      f"  float r = taylorFixedPoint(P, scene.v[{b + 4}].x, r0, int(scene.v[{b + 4}].z));",
                      f"  return {sign} * min(r, beyond);"]
        else:
            f = f"alg{n}F(q)"
            sign = f"({f} < 0.0 ? -1.0 : 1.0)" if solid else "1.0"
            call = (f"algLinear({f}, alg{n}Grad(q))" if est == "LINEAR"
                    else f"algQuadratic({f}, alg{n}Grad(q), alg{n}Hessian(q))")
            lines += [f"  return {sign} * min({call} * sigma, beyond);"]
        lines += ["}", ""]
        return "\n".join(lines)

    def files(self, entry: str) -> set[str]:
        """glsl/ files this node needs for an entry point."""
        out = {"op_transform.glsl", "alg_poly.glsl"}  # dualMul and the bound sphere
        if entry != "trace":
            return out
        est = self.node.estimator
        out.add({"EXACT": "alg_exact.glsl", "LIPSCHITZ": "alg_lipschitz.glsl", "TAYLOR": "alg_taylor.glsl",
                 "QUADRATIC": "alg_local.glsl", "LINEAR": "alg_local.glsl"}[est])
        if est == "TAYLOR":
            out.add("alg_local.glsl")
        return out

    def source(self, entry: str) -> str:
        parts = [self.value_functions(), self.field_function()]
        if entry == "trace":
            est = self.node.estimator
            if est in ("EXACT", "LIPSCHITZ"):
                parts.append(self.ray_function())
            if est == "TAYLOR":
                parts.append(self.taylor_function())
            parts.append(self.step_function())
        return "\n".join(parts)
