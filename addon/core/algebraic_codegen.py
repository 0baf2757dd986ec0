# SPDX-License-Identifier: GPL-3.0-or-later
"""GLSL for one algebraic surface: f, its gradient (and Hessian norm), the
exact coefficients of f along a ray, and the step and field functions the
generated map()/mapRay() call. Only the polynomial's exponents reach the
source; its coefficients are read from the SceneData uniform buffer.

Symbolic work happens here, at generation time (Balint & Valasek 2018 note
that it is what their Taylor method avoids): the ray coefficients are a
straight-line expansion of each monomial through products of linear factors
(q + s v), grouped by x and y exponents like a Horner scheme.
"""
from __future__ import annotations

from collections import defaultdict

from .ir import Algebraic
from .polynomial import Polynomial

_COMP = "xyzw"


def _monomial(e: tuple[int, int, int]) -> str:
    parts = [f"{v}{n}" for v, n in zip("xyz", e) if n > 0]
    return " * ".join(parts) if parts else "1.0"


def _powers(poly: Polynomial, q: str, lowered: int = 0) -> list[str]:
    """Declarations of the powers x1.. y1.. z1.. a body needs."""
    lines = []
    for axis, var in enumerate("xyz"):
        top = max((e[axis] for e in poly.exponents), default=0)
        for n in range(1, top + 1):
            value = f"{q}.{var}" if n == 1 else f"{var}{n - 1} * {q}.{var}"
            lines.append(f"  float {var}{n} = {value};")
    return lines


def _sum(terms: list[str]) -> str:
    return " + ".join(terms) if terms else "0.0"


def _scaled(coef: str, factor: int, mono: str) -> str:
    k = f"{float(factor):.1f} * " if factor != 1 else ""
    return f"{k}{coef}" if mono == "1.0" else f"{k}{coef} * {mono}"


class AlgebraicCode:
    """The GLSL of one algebraic node; ``base`` is its first SceneData slot."""

    def __init__(self, index: int, node: Algebraic, base: int, coefficient_base: int) -> None:
        self.n = index
        self.node = node
        self.base = base
        self.cbase = coefficient_base
        self.poly = node.polynomial

    def coef(self, t: int) -> str:
        return f"scene.v[{self.cbase + t // 4}].{_COMP[t % 4]}"

    def _derivative_terms(self, d: tuple[int, int, int]) -> list[str]:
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

    def value_functions(self) -> str:
        """f, grad f (and |Hessian| for the quadratic estimator) in local coordinates."""
        n = self.n
        pw = _powers(self.poly, "q")
        f = _sum(self._derivative_terms((0, 0, 0)))
        gx, gy, gz = (_sum(self._derivative_terms(d)) for d in ((1, 0, 0), (0, 1, 0), (0, 0, 1)))
        src = [f"float alg{n}F(vec3 q)", "{", *pw, f"  return {f};", "}", "",
               f"vec3 alg{n}Grad(vec3 q)", "{", *pw, f"  return vec3({gx},", f"              {gy},", f"              {gz});", "}", ""]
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
        n = self.n
        lines = [f"void alg{n}Ray(vec3 q, vec3 v, out float c[ALG_N])", "{",
                 "  float unit[ALG_N];", "  for (int i = 0; i < ALG_N; i++) { unit[i] = 0.0; c[i] = 0.0; }",
                 "  unit[0] = 1.0;"]
        for axis, var in enumerate("XYZ"):
            top = max((e[axis] for e in self.poly.exponents), default=0)
            comp = "xyz"[axis]
            prev = "unit"
            for k in range(1, top + 1):
                lines.append(f"  float {var}{k}[ALG_N] = {prev};")
                lines.append(f"  polyMulLinear({var}{k}, q.{comp}, v.{comp});")
                prev = f"{var}{k}"
        groups: dict[int, dict[int, list[tuple[int, int]]]] = defaultdict(lambda: defaultdict(list))
        for t, (i, j, k) in enumerate(self.poly.exponents):
            groups[i][j].append((t, k))
        lines += ["  float inner[ALG_N];", "  float acc[ALG_N];", "  float prod[ALG_N];"]
        for i in sorted(groups):
            lines.append("  for (int m = 0; m < ALG_N; m++) { acc[m] = 0.0; }")
            for j in sorted(groups[i]):
                lines.append("  for (int m = 0; m < ALG_N; m++) { inner[m] = 0.0; }")
                for t, k in groups[i][j]:
                    lines.append(f"  polyAxpy(inner, {self.coef(t)}, {'Z' + str(k) if k else 'unit'});")
                if j:
                    lines += [f"  polyMul(Y{j}, inner, prod);", "  polyAxpy(acc, 1.0, prod);"]
                else:
                    lines.append("  polyAxpy(acc, 1.0, inner);")
            if i:
                lines += [f"  polyMul(X{i}, acc, prod);", "  polyAxpy(c, 1.0, prod);"]
            else:
                lines.append("  polyAxpy(c, 1.0, acc);")
        lines += ["}", ""]
        return "\n".join(lines)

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
                 "  if (!ballInside(q, R)) {", "    return ballApproach(q, v, R);", "  }",
                 "  float S = max(ballExit(q, v, R), 0.0);",
                 "  // past the exit, clear of the inside margin: nothing of this surface further along",
                 "  float beyond = S + 2e-3 * R / length(v);"]
        est = node.estimator
        if est in ("EXACT", "LIPSCHITZ"):
            lines += ["  float c[ALG_N];", f"  alg{n}Ray(q, v, c);"]
            sign = "(c[0] < 0.0 ? -1.0 : 1.0)" if solid else "1.0"
            if est == "EXACT":
                lines += ["  float eps = frame.trace.y * pixelFootprint(cameraDepth(p));",
                          "  float root = algFirstRoot(c, S, eps);",
                          "  // far away, stop a few float32 ulps short so that p + s rd cannot round",
                          "  // past the root; within the hit tolerance, the exact distance",
                          "  float margin = 4e-6 * (length(p) + abs(cameraDepth(p))) + 2e-5 * root;",
                          "  if (root < 0.0) {",
                          f"    return {sign} * beyond;",
                          "  }",
                          "  if (root <= eps) {",
                          "    return root;  // at the surface: exact, whatever the (noisy) sign of f here",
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
        out = {"op_transform.glsl"}
        if entry != "trace":
            return out
        out |= {"alg_poly.glsl"}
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
