# SPDX-License-Identifier: GPL-3.0-or-later
"""Polynomials typed by users: a safe parser into the sparse form of
Balint & Valasek 2018, Algorithm 1 (f = sum A_l x^I_l y^J_l z^K_l).

The text is tokenised and parsed by recursive descent into exact polynomial
arithmetic on dicts {(i, j, k): coefficient}; nothing is ever evaluated as
Python. Names are the object's custom properties, substituted as numbers.
Juxtaposition multiplies ("2z(x^2+y^2)", "K1 x^2"), ``^`` and ``**`` raise
to non-negative integer powers, ``/`` divides by constants only.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Mapping

MAX_DEGREE = 16
_VARS = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}
_TOKEN = re.compile(r"\s*(?:(\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)|([A-Za-z_][A-Za-z_0-9]*)|(\*\*|[-+*/^()])|(\S))")

Poly = dict  # {(i, j, k): float}


class PolynomialError(ValueError):
    """The text is not a polynomial we can render; the message says why and where."""


@dataclass(frozen=True)
class Polynomial:
    """Sparse polynomial: exponent triples (the shape, which decides the
    generated code) and their coefficients (which travel as uniforms).

    ``expression`` keeps the formula as typed, with constants folded into
    the slots of ``constants``: evaluating (x^2+y^2+z^2-1)^6 - 0.001 as
    written is far better conditioned in float32 than its 84 expanded terms.
    """

    exponents: tuple[tuple[int, int, int], ...]
    coefficients: tuple[float, ...]
    expression: tuple = ()
    constants: tuple[float, ...] = ()

    @property
    def degree(self) -> int:
        return max((sum(e) for e in self.exponents), default=0)

    @property
    def working_degree(self) -> int:
        """The highest degree of any subexpression: what evaluating the
        formula as written along a ray needs room for."""
        return max(self.degree, expression_degree(self.expression)[1]) if self.expression else self.degree

    def as_dict(self) -> dict[tuple[int, int, int], float]:
        return dict(zip(self.exponents, self.coefficients))


def _add(a: Poly, b: Poly, sign: float = 1.0) -> Poly:
    out = dict(a)
    for e, c in b.items():
        out[e] = out.get(e, 0.0) + sign * c
    return out


def _mul(a: Poly, b: Poly) -> Poly:
    out: Poly = {}
    for ea, ca in a.items():
        for eb, cb in b.items():
            e = (ea[0] + eb[0], ea[1] + eb[1], ea[2] + eb[2])
            out[e] = out.get(e, 0.0) + ca * cb
    return out


def _degree(p: Poly) -> int:
    return max((sum(e) for e, c in p.items() if c != 0.0), default=0)


def _constant(p: Poly):
    """The value of a polynomial with no variables, else None."""
    if all(e == (0, 0, 0) for e, c in p.items() if c != 0.0):
        return p.get((0, 0, 0), 0.0)
    return None


class _Parser:
    def __init__(self, text: str, names: Mapping[str, float]) -> None:
        self.text = text
        self.names = names
        self.tokens: list[tuple[str, str, int]] = []
        pos = 0
        for m in _TOKEN.finditer(text):
            if m.group(0).strip() == "":
                continue
            num, ident, op, bad = m.groups()
            at = m.start() + len(m.group(0)) - len(m.group(0).lstrip())
            if bad is not None:
                raise PolynomialError(f"unexpected character '{bad}' at position {at + 1}")
            kind = "num" if num else "name" if ident else "op"
            self.tokens.append((kind, num or ident or op, at))
            pos = m.end()
        if text[pos:].strip():
            raise PolynomialError(f"cannot read '{text[pos:].strip()}'")
        self.i = 0

    def peek(self):
        return self.tokens[self.i] if self.i < len(self.tokens) else ("end", "", len(self.text))

    def take(self):
        t = self.peek()
        self.i += 1
        return t

    def where(self, tok) -> str:
        return "at the end" if tok[0] == "end" else f"at position {tok[2] + 1}"

    # expr := term (('+'|'-') term)*
    def expr(self):
        p, a = self.term()
        while self.peek()[1] in ("+", "-") and self.peek()[0] == "op":
            op = self.take()[1]
            q, b = self.term()
            p = _add(p, q, 1.0 if op == "+" else -1.0)
            a = ("add" if op == "+" else "sub", a, b)
        return p, a

    # term := unary (('*'|'/'|juxtaposition) unary)*
    def term(self):
        p, a = self.unary()
        while True:
            kind, val, _ = self.peek()
            if kind == "op" and val == "*":
                self.take()
                q, b = self.unary()
                p, a = _mul(p, q), ("mul", a, b)
            elif kind == "op" and val == "/":
                tok = self.take()
                q, b = self.unary()
                c = _constant(q)
                if c is None:
                    raise PolynomialError(f"division by an expression with x, y or z {self.where(tok)}: "
                                          "only polynomials can be rendered")
                if c == 0.0:
                    raise PolynomialError(f"division by zero {self.where(tok)}")
                p, a = {e: v / c for e, v in p.items()}, ("mul", a, ("const", 1.0 / c))
            elif kind in ("num", "name") or (kind == "op" and val == "("):
                q, b = self.power()  # juxtaposition: 2x, K1 x^2, (x+1)(x-1)
                p, a = _mul(p, q), ("mul", a, b)
            else:
                return p, a

    # unary := ('-'|'+') unary | power
    def unary(self):
        kind, val, _ = self.peek()
        if kind == "op" and val in ("-", "+"):
            self.take()
            p, a = self.unary()
            return ({e: -c for e, c in p.items()}, ("neg", a)) if val == "-" else (p, a)
        return self.power()

    # power := atom (('^'|'**') exponent)?   (right associative)
    def power(self):
        base, ast = self.atom()
        kind, val, _ = self.peek()
        if kind == "op" and val in ("^", "**"):
            tok = self.take()
            e, _ = self.unary() if self.peek()[1] in ("-", "+") else self.power()
            n = _constant(e)
            if n is None:
                raise PolynomialError(f"exponent with x, y or z {self.where(tok)}: powers must be whole numbers")
            if n < 0 or n != math.floor(n):
                kind_word = "negative" if n < 0 else "fractional"
                raise PolynomialError(f"{kind_word} power {n:g} {self.where(tok)}: only whole powers >= 0 "
                                      "give a polynomial")
            n = int(n)
            if n * _degree(base) > MAX_DEGREE:
                raise PolynomialError(f"degree {n * _degree(base)} {self.where(tok)} is above the limit of {MAX_DEGREE}")
            out: Poly = {(0, 0, 0): 1.0}
            for _ in range(n):
                out = _mul(out, base)
            return out, ("pow", ast, n)
        return base, ast

    def atom(self) -> Poly:
        tok = self.take()
        kind, val, _ = tok
        if kind == "num":
            v = float(val)
            if not math.isfinite(v):
                raise PolynomialError(f"number {val} {self.where(tok)} is too large")
            return {(0, 0, 0): v}, ("const", v)
        if kind == "name":
            if val in _VARS:
                return {_VARS[val]: 1.0}, ("var", "xyz".index(val))
            if self.peek()[1] == "(" and val not in self.names:
                raise PolynomialError(f"function '{val}' {self.where(tok)}: only polynomials in x, y, z can "
                                      "be rendered (no sin, sqrt, exp...)")
            if val not in self.names:
                raise PolynomialError(f"unknown name '{val}' {self.where(tok)}: use x, y, z or add '{val}' "
                                      "as a custom property of the object")
            v = self.names[val]
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise PolynomialError(f"custom property '{val}' is not a number")
            v = float(v)
            if not math.isfinite(v):
                raise PolynomialError(f"custom property '{val}' is {v} (not a finite number)")
            return {(0, 0, 0): v}, ("const", v)
        if kind == "op" and val == "(":
            p = self.expr()
            close = self.take()
            if close[1] != ")":
                raise PolynomialError(f"missing ')' {self.where(close)}")
            return p
        if kind == "end":
            raise PolynomialError("the expression ends too early")
        raise PolynomialError(f"unexpected '{val}' {self.where(tok)}")


def _expand(text: str, names: Mapping[str, float]):
    """(expanded polynomial, expression tree) of the text."""
    if not text.strip():
        raise PolynomialError("the polynomial is empty: type an expression in x, y and z")
    parser = _Parser(text, names)
    poly, ast = parser.expr()
    if parser.peek()[0] != "end":
        raise PolynomialError(f"unexpected '{parser.peek()[1]}' {parser.where(parser.peek())}")
    return poly, ast


def expression_degree(ast) -> tuple[int, int]:
    """(degree of the node, highest degree of any node below and at it)."""
    kind = ast[0]
    if kind == "c":
        return 0, 0
    if kind == "var":
        return 1, 1
    if kind in ("neg", "pow"):
        d, top = expression_degree(ast[1])
        d = d * ast[2] if kind == "pow" else d
        return d, max(top, d)
    (da, ta), (db, tb) = expression_degree(ast[1]), expression_degree(ast[2])
    d = da + db if kind == "mul" else max(da, db)
    return d, max(ta, tb, d)


def _fold(ast, constants: list[float]):
    """The expression tree with every variable-free subtree folded into one
    constant slot: ('c', index). Its shape is independent of the names'
    values, so it can be part of the structural key."""
    kind = ast[0]
    if kind == "const":
        constants.append(float(ast[1]))
        return ("c", len(constants) - 1)
    if kind == "var":
        return ast
    if kind == "pow":
        inner = _fold(ast[1], constants)
        if inner[0] == "c":
            constants[inner[1]] = constants[inner[1]] ** ast[2]
            return inner
        return ("pow", inner, ast[2])
    if kind == "neg":
        inner = _fold(ast[1], constants)
        if inner[0] == "c":
            constants[inner[1]] = -constants[inner[1]]
            return inner
        return ("neg", inner)
    a = _fold(ast[1], constants)
    b = _fold(ast[2], constants)
    if a[0] == "c" and b[0] == "c":
        x, y = constants[a[1]], constants[b[1]]
        constants[a[1]] = x + y if kind == "add" else x - y if kind == "sub" else x * y
        constants.pop()  # b was the last slot allocated
        return a
    return (kind, a, b)


def parse(text: str, names: Mapping[str, float] | None = None) -> Polynomial:
    """Parse ``text`` into a sparse polynomial, substituting ``names``.

    The exponent set is taken from a generic substitution of the names, so
    a custom property that happens to zero a term (K1 = 0) keeps the shape
    and changes uniforms only.
    """
    names = dict(names or {})
    poly, ast = _expand(text, names)
    generic = {k: (math.pi + i) / 7.0 for i, k in enumerate(sorted(names))}
    try:
        shape = _expand(text, generic)[0] if names else poly
    except PolynomialError:
        shape = poly  # e.g. a division by a name that is generic-nonzero only by value
    exponents = tuple(sorted(e for e, c in shape.items() if c != 0.0 or poly.get(e, 0.0) != 0.0))
    coefficients = tuple(float(poly.get(e, 0.0)) for e in exponents)
    for e, c in zip(exponents, coefficients):
        if not math.isfinite(c):
            raise PolynomialError(f"coefficient of x^{e[0]} y^{e[1]} z^{e[2]} is {c} (overflow)")
    if not exponents or all(c == 0.0 for c in coefficients):
        raise PolynomialError("the polynomial is zero everywhere: nothing to render")
    if all(e == (0, 0, 0) for e in exponents):
        raise PolynomialError("the polynomial has no x, y or z: nothing to render")
    deg = max(sum(e) for e in exponents)
    if deg > MAX_DEGREE:
        raise PolynomialError(f"degree {deg} is above the limit of {MAX_DEGREE}")
    constants: list[float] = []
    expression = _fold(ast, constants)
    if not all(math.isfinite(c) for c in constants):
        raise PolynomialError("a constant in the expression overflows")
    top = expression_degree(expression)[1]
    if top > MAX_DEGREE:
        raise PolynomialError(f"a part of the expression has degree {top}, above the limit of {MAX_DEGREE} "
                              "(expand or simplify it)")
    return Polynomial(exponents, coefficients, expression, tuple(constants))
