# SPDX-License-Identifier: GPL-3.0-or-later
"""Fixed-size polynomial kernels for the algebraic estimators, unrolled at
generation time for the scene's ALG_N.

Every array index in them is a constant. Loops over the coefficient arrays
that a GLSL compiler leaves rolled index private arrays dynamically, and Mesa
22.3's llvmpipe computes wrong results for those once ALG_N reaches 12
(degree-11 and higher formulas); straight-line code avoids that path on
every driver and costs nothing on GPUs.
"""
from __future__ import annotations

from math import comb, factorial


def _f(x: float) -> str:
    return f"{float(x):.9g}" if "e" in f"{float(x):.9g}" or "." in f"{float(x):.9g}" else f"{float(x):.1f}"


def kernels(n: int) -> str:
    """GLSL for ALG_N = n: the array helpers of alg_poly.glsl, plus the
    derivative evaluation and the Bernstein exclusion test of alg_exact.glsl."""
    N = n - 1
    out: list[str] = []
    emit = out.append

    emit("void polyConstant(out float a[ALG_N], float k)\n{")
    emit("  a[0] = k;")
    for i in range(1, n):
        emit(f"  a[{i}] = 0.0;")
    emit("}\n")

    emit("// One coordinate along the ray: p + s v.")
    emit("void polyLinear(out float a[ALG_N], float p, float v)\n{")
    emit("  a[0] = p;\n  a[1] = v;")
    for i in range(2, n):
        emit(f"  a[{i}] = 0.0;")
    emit("}\n")

    emit("void polyScale(in float a[ALG_N], float k, out float r[ALG_N])\n{")
    for i in range(n):
        emit(f"  r[{i}] = k * a[{i}];")
    emit("}\n")

    emit("// r = a + k b")
    emit("void polyCombine(in float a[ALG_N], in float b[ALG_N], float k, out float r[ALG_N])\n{")
    for i in range(n):
        emit(f"  r[{i}] = a[{i}] + k * b[{i}];")
    emit("}\n")

    emit("void polyMul(in float a[ALG_N], in float b[ALG_N], out float r[ALG_N])\n{")
    for i in range(n):
        emit(f"  r[{i}] = " + " + ".join(f"a[{m}] * b[{i - m}]" for m in range(i + 1)) + ";")
    emit("}\n")

    emit("float polyEval(in float c[ALG_N], float s)\n{")
    emit(f"  float r = c[{N}];")
    for i in range(N - 1, -1, -1):
        emit(f"  r = r * s + c[{i}];")
    emit("  return r;\n}\n")

    # derivatives k = 0..3 of g at s, with the size of their terms
    emit("// k-th derivative of g at s (k <= 3), and the size of its terms (the float32 noise scale).")
    emit("vec2 algDerivative(in float c[ALG_N], int k, float s)\n{")
    emit("  float v = 0.0;\n  float mag = 0.0;\n  float as = abs(s);")
    for k in range(4):
        emit(f"  {'if' if k == 0 else 'else if'} (k == {k}) {{")
        for i in range(N, k - 1, -1):
            fac = factorial(i) // factorial(i - k)
            emit(f"    v = v * s + {_f(fac)} * c[{i}];")
            emit(f"    mag = mag * as + abs({_f(fac)} * c[{i}]);")
        emit("  }")
    emit("  return vec2(v, mag);\n}\n")

    # Bernstein exclusion test
    emit("// Bernstein exclusion test of g on [a, a + w]: +1 or -1 when g has that")
    emit("// strict sign throughout, 0 when a root cannot be ruled out.")
    emit("int algIntervalSign(in float c[ALG_N], float a, float w)\n{")
    emit(f"  float ap[{n}];\n  ap[0] = 1.0;")
    for i in range(1, n):
        emit(f"  ap[{i}] = ap[{i - 1}] * a;")
    emit("  float scale = 0.0;\n  float wn = 1.0;")
    for i in range(n):
        terms = [f"{_f(comb(m, i))} * c[{m}] * ap[{m - i}]" for m in range(i, n)]
        emit(f"  float d{i} = (" + " + ".join(terms) + ") * wn;")
        emit(f"  scale += (" + " + ".join(f"abs({t})" for t in terms) + ") * wn;")
        if i < N:
            emit("  wn *= w;")
    emit(f"  float tol = {_f(32 * n * 1.2e-7)} * scale;")
    emit("  bool pos = true;\n  bool neg = true;\n  float b;")
    for k in range(n):
        emit("  b = " + " + ".join(f"{_f(comb(k, i) / comb(N, i))} * d{i}" for i in range(k + 1)) + ";")
        emit("  pos = pos && b > tol;\n  neg = neg && b < -tol;")
    emit("  return pos ? 1 : (neg ? -1 : 0);\n}\n")
    return "\n".join(out)
