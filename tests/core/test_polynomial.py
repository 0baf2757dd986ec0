# SPDX-License-Identifier: GPL-3.0-or-later
"""The polynomial parser (pure Python) and the algebraic shader structure."""
from __future__ import annotations

import math

import numpy as np
import pytest

from addon.core import codegen, ir
from addon.core.polynomial import MAX_DEGREE, PolynomialError, parse

FIG4 = "(x^2+y^2+z^2)(K1 x^2 + K2 y^2) - 2z(x^2+y^2)"


def _eval(poly, p):
    return sum(c * p[0] ** e[0] * p[1] ** e[1] * p[2] ** e[2] for e, c in zip(poly.exponents, poly.coefficients))


def test_figure4_expands_exactly():
    k1, k2 = 0.5, 1.25
    poly = parse(FIG4, {"K1": k1, "K2": k2})
    rng = np.random.default_rng(1)
    for p in rng.normal(size=(20, 3)):
        x, y, z = p
        expected = (x * x + y * y + z * z) * (k1 * x * x + k2 * y * y) - 2 * z * (x * x + y * y)
        assert math.isclose(_eval(poly, p), expected, rel_tol=1e-12, abs_tol=1e-12)
    assert poly.degree == 4


@pytest.mark.parametrize("text", ["x**2 - 2*x*y + y^2", "(x-y)^2", "x^2 -2x y + y^2", "x x - 2 x y + y y"])
def test_equivalent_spellings(text):
    assert parse(text).as_dict() == {(2, 0, 0): 1.0, (1, 1, 0): -2.0, (0, 2, 0): 1.0}


def test_constants_divide_and_scientific_numbers():
    assert parse("x/4 + 1.5e-1 y - .5z + 2^3").as_dict() == {(1, 0, 0): 0.25, (0, 1, 0): 0.15, (0, 0, 1): -0.5, (0, 0, 0): 8.0}


def test_names_keep_the_shape_when_a_coefficient_is_zero():
    a, b = parse("K1 x^2 + y", {"K1": 0.0}), parse("K1 x^2 + y", {"K1": 3.0})
    assert a.exponents == b.exponents and a.coefficients != b.coefficients


def test_degree_limit():
    assert parse(f"x^{MAX_DEGREE} + y - 1").degree == MAX_DEGREE
    assert parse("(x^2+y^2+z^2-1)^6 - 0.001").degree == 12


@pytest.mark.parametrize("text,names,message", [
    ("", {}, "the polynomial is empty: type an expression in x, y and z"),
    ("   ", {}, "the polynomial is empty: type an expression in x, y and z"),
    ("sin(x) + y", {}, "function 'sin' at position 1: only polynomials in x, y, z can be rendered (no sin, sqrt, exp...)"),
    ("sqrt(x)", {}, "function 'sqrt' at position 1: only polynomials in x, y, z can be rendered (no sin, sqrt, exp...)"),
    ("1/x", {}, "division by an expression with x, y or z at position 2: only polynomials can be rendered"),
    ("x^0.5", {}, "fractional power 0.5 at position 2: only whole powers >= 0 give a polynomial"),
    ("x^(1/2)", {}, "fractional power 0.5 at position 2: only whole powers >= 0 give a polynomial"),
    ("x^-2", {}, "negative power -2 at position 2: only whole powers >= 0 give a polynomial"),
    ("x^y", {}, "exponent with x, y or z at position 2: powers must be whole numbers"),
    ("K3 x^2 - 1", {}, "unknown name 'K3' at position 1: use x, y, z or add 'K3' as a custom property of the object"),
    ("x^2 + ", {}, "the expression ends too early"),
    ("(x + 1", {}, "missing ')' at the end"),
    ("x + 1)", {}, "unexpected ')' at position 6"),
    (")", {}, "unexpected ')' at position 1"),
    ("x # y", {}, "unexpected character '#' at position 3"),
    (f"x^{MAX_DEGREE + 1}", {}, "degree 17 at position 2 is above the limit of 16"),
    ("(x^2+y^2)^9", {}, "degree 18 at position 10 is above the limit of 16"),
    ("(x^9)(y^9)", {}, "degree 18 is above the limit of 16"),
    ("(x^9)(x^9) - (x^9)(x^9) + x", {},
     "a part of the expression has degree 18, above the limit of 16 (expand or simplify it)"),
    ("K x - 1", {"K": float("nan")}, "custom property 'K' is nan (not a finite number)"),
    ("K x - 1", {"K": float("inf")}, "custom property 'K' is inf (not a finite number)"),
    ("K x", {"K": True}, "custom property 'K' is not a number"),
    ("K x", {"K": "abc"}, "custom property 'K' is not a number"),
    ("1e999 x", {}, "number 1e999 at position 1 is too large"),
    ("1e300 * 1e300 * x", {}, "coefficient of x^1 y^0 z^0 is inf (overflow)"),
    ("x - x", {}, "the polynomial is zero everywhere: nothing to render"),
    ("42", {}, "the polynomial has no x, y or z: nothing to render"),
    ("1/0 x", {}, "division by zero at position 2"),
])
def test_bad_input_is_explained(text, names, message):
    """The whole message: it is what the artist reads in the N-panel and the CLI."""
    with pytest.raises(PolynomialError) as err:
        parse(text, names)
    assert str(err.value) == message


def test_zeroth_powers_are_one():
    assert parse("x^0 + y").as_dict() == {(0, 0, 0): 1.0, (0, 1, 0): 1.0}
    assert parse("(x + y)^0 z").as_dict() == {(0, 0, 1): 1.0}


def _alg(text, names=None, estimator="EXACT", mode="SURFACE", matrix=None):
    return ir.Algebraic("A", np.eye(4) if matrix is None else matrix, parse(text, names or {}), estimator=estimator,
                        mode=mode)


def test_coefficient_change_is_uniform_only():
    a = codegen.generate(ir.SceneTree([_alg(FIG4, {"K1": 0.5, "K2": 1.0})]))
    b = codegen.generate(ir.SceneTree([_alg(FIG4, {"K1": 0.9, "K2": 0.2})]))
    assert a.key == b.key and not np.array_equal(a.values, b.values)
    c = codegen.generate(ir.SceneTree([_alg("x^2 + y^2 + z^2 - 1")]))
    assert c.key != a.key


def test_estimators_include_only_their_code():
    own = {"EXACT": {"alg_exact.glsl"}, "LIPSCHITZ": {"alg_lipschitz.glsl"},
           "TAYLOR": {"alg_taylor.glsl", "alg_local.glsl"},  # Taylor starts from the linear estimate
           "QUADRATIC": {"alg_local.glsl"}, "LINEAR": {"alg_local.glsl"}}
    for est, files in own.items():
        p = codegen.generate(ir.SceneTree([_alg("x^2 + y^2 - z", estimator=est)]))
        assert {f for f in p.includes if f.startswith("alg_")} == files | {"alg_poly.glsl"}, est
    plain = codegen.generate(ir.SceneTree([ir.Primitive("s", "SPHERE", np.eye(4))]))
    assert not any(f.startswith("alg_") for f in plain.includes)
    assert "return map(p);" in plain.fragment_source


def test_names_are_not_in_the_source():
    p = codegen.generate(ir.SceneTree([ir.Algebraic("My Secret Name", np.eye(4), parse("x^2 + y - 1"))]))
    assert "Secret" not in p.fragment_source


# ------------------------------------------------- random formulas, as typed
from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_NAMES = {"K1": 0.75, "Kb": -1.25}


@st.composite
def _formula(draw, depth=0):
    """(text, f(x, y, z), degree, highest degree of any part) of a random
    formula, written the ways a user may: juxtaposition, ^ and **, names,
    division by constants, unary minus. Every operation is parenthesised, so
    the parts are the parser's parts."""
    if depth >= 3 or draw(st.integers(0, 2)) == 0:
        kind = draw(st.sampled_from(["x", "y", "z", "num", "name"]))
        if kind in "xyz":
            i = "xyz".index(kind)
            return kind, (lambda p, i=i: p[i]), 1, 1
        if kind == "num":
            text, v = draw(st.sampled_from([("2", 2.0), ("0.5", 0.5), ("1.5e-1", 0.15), (".25", 0.25), ("3", 3.0)]))
            return text, (lambda p, v=v: v), 0, 0
        name = draw(st.sampled_from(sorted(_NAMES)))
        return name, (lambda p, v=_NAMES[name]: v), 0, 0
    op = draw(st.sampled_from(["+", "-", "*", "juxt", "^", "**", "neg", "/"]))
    a, fa, da, ta = draw(_formula(depth + 1))
    if op == "neg":
        return f"(-{a})", (lambda p: -fa(p)), da, ta
    if op in ("^", "**"):
        n = draw(st.integers(0, 3))
        return f"({a}){op}{n}", (lambda p: fa(p) ** n), da * n, max(ta, da * n)
    if op == "/":
        return f"({a})/4", (lambda p: fa(p) / 4.0), da, ta
    b, fb, db, tb = draw(_formula(depth + 1))
    if op in ("*", "juxt"):
        text = f"({a}) ({b})" if op == "juxt" else f"({a})*({b})"
        return text, (lambda p: fa(p) * fb(p)), da + db, max(ta, tb, da + db)
    sign = 1.0 if op == "+" else -1.0
    return f"({a}) {op} ({b})", (lambda p: fa(p) + sign * fb(p)), max(da, db), max(ta, tb, da, db)


def _eval_expression(poly, p):
    """The folded formula, evaluated with its constant slots."""
    def walk(n):
        k = n[0]
        if k == "c":
            return poly.constants[n[1]]
        if k == "var":
            return p[n[1]]
        if k == "neg":
            return -walk(n[1])
        if k == "pow":
            return walk(n[1]) ** n[2]
        a, b = walk(n[1]), walk(n[2])
        return a + b if k == "add" else a - b if k == "sub" else a * b
    return walk(poly.expression)


def _folded(n) -> bool:
    """No part without x, y or z is left unfolded."""
    if n[0] in ("c", "var"):
        return True
    kids = [c for c in n[1:] if isinstance(c, tuple)]
    return not all(c[0] == "c" for c in kids) and all(_folded(c) for c in kids)


@settings(max_examples=120, deadline=None, derandomize=True)
@given(formula=_formula(), seed=st.integers(0, 2**31))
def test_random_formulas_expand_and_fold_exactly(formula, seed):
    text, f, degree, top = formula
    assume(top <= MAX_DEGREE)
    pts = np.random.default_rng(seed).uniform(-1.5, 1.5, size=(6, 3))
    expected = np.array([f(p) for p in pts])
    try:
        poly = parse(text, _NAMES)
    except PolynomialError as exc:  # only for a formula that is constant or zero
        assert "nothing to render" in str(exc), (text, exc)
        assert np.allclose(expected, expected[0], atol=1e-9)
        return
    expanded = np.array([_eval(poly, p) for p in pts])
    scale = 1.0 + np.abs(expected).max()
    np.testing.assert_allclose(expanded, expected, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose([_eval_expression(poly, p) for p in pts], expected, rtol=0, atol=1e-9 * scale)
    assert _folded(poly.expression), poly.expression
    assert poly.degree <= degree and poly.working_degree == max(top, poly.degree)


@pytest.mark.parametrize("text,where", [
    ("x + * y", "at position 5"), ("x^2 + sin(y)", "at position 7"), ("(x + 1", "at the end"),
    ("x + 1)", "at position 6"), ("  x #", "at position 5"), ("x^y", "at position 2"), ("1/x", "at position 2"),
])
def test_errors_name_the_place(text, where):
    with pytest.raises(PolynomialError) as err:
        parse(text)
    assert where in str(err.value), str(err.value)
