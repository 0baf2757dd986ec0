# SPDX-License-Identifier: GPL-3.0-or-later
"""Independent float64 numpy reference ("oracle") for algebraic-surface tests.

A polynomial is kept in *sparse form*: a list of terms ``(coef, i, j, k)``
meaning ``sum coef * x^i * y^j * z^k`` in object-local coordinates.  Parser,
ray expansion and root finder are written from scratch (numpy only).

* :func:`parse_poly` - recursive-descent expander (never ``eval``).
* :func:`poly_eval`, :func:`poly_grad`, :func:`normal`, :func:`singular_mask`,
  :func:`near_singular`.
* :func:`ray_coefficients` - binomial expansion of ``f(o + t d)`` in t.
* :func:`first_root` - first zero along rays inside the bound ball |p| <= R:
  'SURFACE' = two-sided zero set (touching zeros included), 'SOLID' =
  boundary of ``{f < 0}`` (sign changes only).
* :data:`HARD_SURFACES` - catalogue of dicts {name, text, names (custom
  property values), R (bound radius), mode, notes, singular (points (x, y, z),
  lines (point, direction), {'ellipse': (centre, u, v)})}; :func:`entry_terms`.
* :func:`views`, :func:`pixel_rays`, :func:`camera_matrix` - test cameras
  (row 0 top, column 0 left, right = forward x up).

Root finding: the ray's part inside the ball is cut into a few sub-segments,
each re-centred exactly at its start, ``g(s) = f(o + (t_k + s) d)``, s in
[0, h].  Derivative cascade: the highest non-trivial derivative is linear;
working down, the sign-change roots of g^(k+1) split [0, h] into pieces on
which g^(k) is monotone, so every sign change of g^(k) is bracketed and
bisected.  No odd-multiplicity root is missed (up to coefficient rounding).
At the end points and critical points of g, f and grad f are evaluated
directly at p; a point is a (touching) zero when
``|f| <= touch_tol * R * |grad f| + 1e-13 * f_abs`` (``f_abs`` = f with all
terms and coordinates made positive): the first-order distance |f|/|grad f|
to the zero set is <= touch_tol * R (this also holds near singular lines,
where f ~ dist^2, |grad f| ~ dist), or f is at rounding level.  Crossings are
bisected on f itself.
"""
from __future__ import annotations

import math
import re
from typing import NamedTuple

import numpy as np

Terms = list  # list[tuple[float, int, int, int]]

# ------------------------------------------------------------------ parser
_TOKEN = re.compile(r"\s*(?:(\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)"
                    r"|([A-Za-z_][A-Za-z_0-9]*)|(\*\*|[-+*/^()]))")
_VARS = {'x': (1, 0, 0), 'y': (0, 1, 0), 'z': (0, 0, 1)}


def _clean(p):
    return {k: c for k, c in p.items() if c != 0.0}


def _padd(a, b, sign=1.0):
    out = dict(a)
    for key, c in b.items():
        out[key] = out.get(key, 0.0) + sign * c
    return _clean(out)


def _pmul(a, b):
    out = {}
    for (i1, j1, k1), c1 in a.items():
        for (i2, j2, k2), c2 in b.items():
            key = (i1 + i2, j1 + j2, k1 + k2)
            out[key] = out.get(key, 0.0) + c1 * c2
    return _clean(out)


def _ppow(a, n):
    result = {(0, 0, 0): 1.0}
    for _ in range(n):
        result = _pmul(result, a)
    return result


class _Parser:
    """expr := term (('+'|'-') term)*;  term := factor (('*'|'/') factor)*;
    factor := ('-'|'+') factor | atom ['^' INT];  atom := NUM | NAME | (expr).
    Division only by a non-zero constant; '**' is accepted for '^'."""

    def __init__(self, text, names):
        self.names, self.toks, self.i, pos, text = names, [], 0, 0, text.rstrip()
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if not m:
                raise ValueError(f"bad character at {pos}: {text[pos:pos + 10]!r}")
            num, name, op = m.groups()
            self.toks.append(num or name or ('^' if op == '**' else op))
            pos = m.end()

    def peek(self):
        return self.toks[self.i] if self.i < len(self.toks) else None

    def take(self):
        self.i += 1
        return self.toks[self.i - 1] if self.i <= len(self.toks) else None

    def expr(self):
        out = self.term()
        while self.peek() in ('+', '-'):
            sign = -1.0 if self.take() == '-' else 1.0
            out = _padd(out, self.term(), sign)
        return out

    def term(self):
        out = self.factor()
        while self.peek() in ('*', '/'):
            if self.take() == '*':
                out = _pmul(out, self.factor())
                continue
            div = self.factor()
            if set(div) != {(0, 0, 0)}:
                raise ValueError("division only by a non-zero constant")
            out = {k: c / div[(0, 0, 0)] for k, c in out.items()}
        return out

    def factor(self):
        if self.peek() in ('-', '+'):
            sign = -1.0 if self.take() == '-' else 1.0
            return {k: sign * c for k, c in self.factor().items()}
        base = self.atom()
        if self.peek() == '^':
            self.take()
            e = self.take()
            if e is None or not e.isdigit() or int(e) > 64:
                raise ValueError(f"exponent must be an integer 0..64, got {e!r}")
            base = _ppow(base, int(e))
        return base

    def atom(self):
        tok = self.take()
        if tok == '(':
            out = self.expr()
            if self.take() != ')':
                raise ValueError("missing ')'")
            return out
        if tok is None or not (tok[0].isalnum() or tok[0] in '._'):
            raise ValueError(f"unexpected {tok or 'end of input'!r}")
        if tok[0].isdigit() or tok[0] == '.':
            return _clean({(0, 0, 0): float(tok)})
        if tok in _VARS:
            return {_VARS[tok]: 1.0}
        if tok not in self.names:
            raise ValueError(f"unknown name {tok!r}")
        return _clean({(0, 0, 0): float(self.names[tok])})


def parse_poly(text: str, names: dict | None = None) -> Terms:
    """Expand ``text`` into sparse terms ``[(coef, i, j, k), ...]`` sorted by
    exponents (exact zeros dropped)."""
    parser = _Parser(text, names or {})
    poly = parser.expr()
    if parser.peek() is not None:
        raise ValueError(f"unexpected {parser.peek()!r}")
    return [(c, i, j, k) for (i, j, k), c in sorted(poly.items())]


def degree(terms: Terms) -> int:
    """Total degree (0 for an empty/zero polynomial)."""
    return max((i + j + k for _, i, j, k in terms), default=0)


# ------------------------------------------------------------------ fields
def _powers(p, terms):
    """Per axis, list of p[..., axis] ** e for e up to the highest exponent."""
    out = []
    for axis in range(3):
        top = max((t[1 + axis] for t in terms), default=0)
        pw = [np.ones(p.shape[:-1]), p[..., axis]]
        while len(pw) <= top:
            pw.append(pw[-1] * p[..., axis])
        out.append(pw)
    return out


def poly_eval(terms: Terms, p) -> np.ndarray:
    """f at points ``p`` shaped (..., 3)."""
    p = np.asarray(p, dtype=np.float64)
    X, Y, Z = _powers(p, terms)
    out = np.zeros(p.shape[:-1])
    for c, i, j, k in terms:
        out += c * (X[i] * Y[j] * Z[k])
    return out


def poly_grad(terms: Terms, p) -> np.ndarray:
    """Analytic gradient of f at ``p`` (..., 3) -> (..., 3)."""
    p = np.asarray(p, dtype=np.float64)
    X, Y, Z = _powers(p, terms)
    g = np.zeros(p.shape)
    for c, i, j, k in terms:
        if i:
            g[..., 0] += c * i * (X[i - 1] * Y[j] * Z[k])
        if j:
            g[..., 1] += c * j * (X[i] * Y[j - 1] * Z[k])
        if k:
            g[..., 2] += c * k * (X[i] * Y[j] * Z[k - 1])
    return g


def poly_hessian(terms: Terms, p) -> np.ndarray:
    """Analytic Hessian of f at ``p`` (..., 3) -> (..., 3, 3)."""
    p = np.asarray(p, dtype=np.float64)
    pw = _powers(p, terms)
    H = np.zeros(p.shape[:-1] + (3, 3))
    for c, *e in terms:
        for a in range(3):
            for b in range(3):
                d = list(e)
                f = c * d[a]
                d[a] -= 1
                f *= d[b] if d[a] >= 0 else 0
                d[b] -= 1
                if f == 0 or min(d) < 0:
                    continue
                H[..., a, b] += f * (pw[0][d[0]] * pw[1][d[1]] * pw[2][d[2]])
    return H


def normal(terms: Terms, p) -> np.ndarray:
    """Unit gradient (outward from ``{f < 0}``); the zero vector where the
    gradient is exactly zero."""
    g = poly_grad(terms, p)
    n = np.linalg.norm(g, axis=-1, keepdims=True)
    return np.divide(g, n, out=np.zeros_like(g), where=n > 0)


def singular_mask(terms: Terms, p, tol: float = 1e-2, scale=None) -> np.ndarray:
    """True where ``|grad f(p)| <= tol * scale``.  ``scale`` defaults to the
    median ``|grad f|`` over the finite points in ``p`` (the typical gradient on
    the tested hits), so the mask is invariant to rescaling f.  Near a node or
    singular line |grad f| falls linearly with distance, so this excludes a
    neighbourhood of relative size ~tol around the singular set."""
    gn = np.linalg.norm(poly_grad(terms, p), axis=-1)
    if scale is None:
        finite = gn[np.isfinite(gn)]
        scale = float(np.median(finite)) if finite.size else 0.0
    return ~(gn > tol * scale)


def near_singular(entry: dict, p, dist: float, point_dist=None) -> np.ndarray:
    """True where ``p`` lies within ``dist`` (scalar or per point) of a
    catalogue entry's listed singular set (geometric alternative to
    :func:`singular_mask`): points (x, y, z), lines (point, direction) and
    ellipses {'ellipse': (centre, u, v)} (distance to 4096 samples);
    ``point_dist`` (default ``dist``) applies to points."""
    p = np.asarray(p, dtype=np.float64)
    out = np.zeros(p.shape[:-1], bool)
    for s in entry.get('singular', ()):
        if isinstance(s, dict):  # ellipse (centre, u, v): c + u cos a + v sin a
            c, u, v = (np.asarray(w, float) for w in s['ellipse'])
            ang = np.linspace(0.0, 2.0 * np.pi, 4096, endpoint=False)[:, None]
            q, flat = c + u * np.cos(ang) + v * np.sin(ang), p.reshape(-1, 3)
            dd = [np.linalg.norm(flat[i:i + 1024, None] - q[None], axis=-1).min(1)
                  for i in range(0, flat.shape[0], 1024)]
            out |= np.concatenate(dd + [np.zeros(0)]).reshape(out.shape) <= dist
        elif np.ndim(s[0]) == 0:  # a point
            out |= np.linalg.norm(p - np.asarray(s, float), axis=-1) <= (dist if point_dist is None else point_dist)
        else:  # a line (point, direction)
            q, u = np.asarray(s[0], float), np.asarray(s[1], float)
            u = u / np.linalg.norm(u)
            r = p - q
            r = r - (r @ u)[..., None] * u
            out |= np.linalg.norm(r, axis=-1) <= dist
    return out


# ------------------------------------------------------------------ rays
def _binom_rows(o, d, e):
    """(N, e+1) coefficients of (o + t d)^e in powers of t."""
    n = np.arange(e + 1)
    binom = np.array([math.comb(e, a) for a in n], dtype=np.float64)
    return binom * o[:, None] ** (e - n) * d[:, None] ** n


def _conv(a, b):
    out = np.zeros((a.shape[0], a.shape[1] + b.shape[1] - 1))
    for n in range(a.shape[1]):
        out[:, n:n + b.shape[1]] += a[:, n:n + 1] * b
    return out


def ray_coefficients(terms: Terms, o, d) -> np.ndarray:
    """c (N, deg+1) with ``f(o + t d) = sum_n c[:, n] t^n`` (o, d (N, 3)),
    by binomial expansion of every monomial, nested as
    sum_i X^i (sum_j Y^j (sum_k c_ijk Z^k)): one product of polynomials in t
    per distinct (i, j) and per distinct i, not two per monomial."""
    o = np.asarray(o, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(d, dtype=np.float64).reshape(-1, 3)
    out = np.zeros((o.shape[0], degree(terms) + 1))
    cache = {}

    def rows(axis, e):
        if (axis, e) not in cache:
            cache[axis, e] = _binom_rows(o[:, axis], d[:, axis], e)
        return cache[axis, e]

    nested: dict = {}
    for c, i, j, k in terms:
        nested.setdefault(i, {}).setdefault(j, []).append((c, k))
    for i, by_j in nested.items():
        yz_parts = []
        for j, ks in by_j.items():
            z = np.zeros((o.shape[0], max(k for _, k in ks) + 1))
            for c, k in ks:
                z[:, :k + 1] += c * rows(2, k)
            yz_parts.append(_conv(rows(1, j), z))
        yz = np.zeros((o.shape[0], max(p.shape[1] for p in yz_parts)))
        for p in yz_parts:
            yz[:, :p.shape[1]] += p
        xyz = _conv(rows(0, i), yz)
        out[:, :xyz.shape[1]] += xyz
    return out


def _horner(c, s):
    """Evaluate per-ray polynomials c (N, q) at s (N, P)."""
    r = np.repeat(c[:, -1:], s.shape[1], axis=1)
    for n in range(c.shape[1] - 2, -1, -1):
        r = r * s + c[:, n:n + 1]
    return r


def _bisect(fun, lo, hi, vlo, iters=64):
    """Sign-change root of ``fun`` on [lo, hi] (arrays); vlo = fun(lo)."""
    pos = vlo > 0
    for it in range(iters):
        mid = 0.5 * (lo + hi)
        right = (fun(mid) > 0) == pos
        lo, hi = np.where(right, mid, lo), np.where(right, hi, mid)
        if it % 8 == 7 and np.all(hi - lo <= 4.5e-16 * np.maximum(np.abs(lo), np.abs(hi))):
            break
    return 0.5 * (lo + hi)


def _strip(c, cabs, L, rel=1e-13):
    """Zero negligible leading coefficients (degree drop along the ray)."""
    c = c.copy()
    Lp = L[:, None] ** np.arange(c.shape[1])
    size = (cabs * Lp).sum(1)
    for n in range(c.shape[1] - 1, 0, -1):
        small = (np.abs(c[:, n]) * Lp[:, n] <= rel * size) & np.all(c[:, n + 1:] == 0, 1)
        c[small, n] = 0.0
    return c


def _critical_points(c, L):
    """Sign-change roots of g' on [0, L] per row (nan-free, padded with L),
    by the derivative cascade on the re-centred coefficients c (N, m+1)."""
    N, m1 = c.shape
    fact = [math.factorial(n) for n in range(m1)]
    breaks = np.zeros((N, 0))
    for k in range(m1 - 1, 0, -1):
        dk = c[:, k:] * np.array([fact[n + k] / fact[n] for n in range(m1 - k)])
        pts = np.concatenate([np.zeros((N, 1)), np.sort(breaks, 1), L[:, None]], 1)
        vals = _horner(dk, pts)
        va, vb, a, b = vals[:, :-1], vals[:, 1:], pts[:, :-1], pts[:, 1:]
        breaks = np.where(va == 0, a, np.where(vb == 0, b, L[:, None]))
        r, q = np.nonzero(va * vb < 0)
        if r.size:
            dr = dk[r]
            breaks[r, q] = _bisect(lambda u: _horner(dr, u[:, None])[:, 0],
                                   a[r, q], b[r, q], va[r, q])
    return np.sort(breaks, 1)


def _segment_roots(terms, abs_terms, oc, d, L, R, mode, touch_tol, zero_tol):
    """First root s in [0, L] of g(s) = f(oc + s d) per row; returns
    (s, touch, degenerate)."""
    N = oc.shape[0]
    c, cabs = ray_coefficients(terms, oc, d), ray_coefficients(abs_terms, np.abs(oc), np.abs(d))
    Lp = L[:, None] ** np.arange(c.shape[1])
    degenerate = (np.abs(c) * Lp).sum(1) <= zero_tol * (cabs * Lp).sum(1)
    c = _strip(c, cabs, L)
    pts = np.concatenate([np.zeros((N, 1)), _critical_points(c, L), L[:, None]], 1)
    P = oc[:, None] + pts[..., None] * d[:, None]
    vals = poly_eval(terms, P)
    band = (touch_tol * R * np.linalg.norm(poly_grad(terms, P), axis=-1)
            + 1e-13 * poly_eval(abs_terms, np.abs(P)))
    va, vb, rows = vals[:, :-1], vals[:, 1:], np.arange(N)
    s_touch = np.where(np.abs(vals) <= band, pts, np.inf).min(1)
    if mode == 'SOLID':  # enter where f drops below the band
        pick = vb < -band[:, 1:]
    else:
        pick = (va * vb < 0) | (va == 0) | (vb == 0)
    found, j = pick.any(1), np.argmax(pick, 1)
    lo, hi, flo, fhi = pts[rows, j], pts[rows, j + 1], va[rows, j], vb[rows, j]
    s = np.where((flo == 0) | (mode == 'SOLID'), lo, hi)
    if mode == 'SOLID':
        inside = vals[:, 0] < -band[:, 0]
        s, found = np.where(inside, 0.0, s), found | inside
    else:
        inside = np.zeros(N, bool)
    sub = np.nonzero(found & ~inside & (flo * fhi < 0))[0]
    if sub.size:  # bisection on f itself, only where needed
        o2, d2 = oc[sub], d[sub]
        s[sub] = _bisect(lambda u: poly_eval(terms, o2 + u[:, None] * d2),
                         lo[sub], hi[sub], flo[sub])
    s = np.where(found, s, np.inf)
    touch = np.isfinite(s_touch) & (s_touch <= s + math.sqrt(touch_tol) * L)
    if mode != 'SOLID':  # report the critical point, not rounding crossings
        s = np.where(touch, s_touch, s)
    return np.where(degenerate, 0.0, s), touch & ~degenerate, degenerate


def first_root(terms: Terms, origins, dirs, R: float, mode: str = 'SURFACE',
               t_max=np.inf, *, touch_tol: float = 1e-9, zero_tol: float = 1e-12,
               pieces: int = 4, info: bool = False, chunk: int = 2048):
    """First zero of f on rays ``o + t d`` (t >= 0) inside the ball |p| <= R.

    origins, dirs (..., 3) (dirs need not be unit; t is in units of d) ->
    ``(hit, t)`` shaped (...), t = inf on a miss.  [t0, t1] = the ray inside
    the ball (t0 >= 0, t1 <= t_max), cut into ``pieces`` re-centred parts.
    SURFACE: first sign change, exact zero or band point (module docstring);
    SOLID: t0 if f(o + t0 d) < -band, else the first crossing into f < -band.
    A ray along which g is identically ~0 (sum|c_n| L^n <= zero_tol *
    sum|cabs_n| L^n) hits at t0 in both modes.  ``info=True`` adds a dict:
    'touch' (a band point lies at or before the hit, up to sqrt(touch_tol) L,
    or anywhere on a SOLID miss: a fragile answer, e.g. tangent rays and rays
    through or within ~touch_tol R of a singular line; SURFACE then returns
    the critical point itself), 'degenerate', 't0', 't1' (nan: ball missed).
    """
    o = np.asarray(origins, dtype=np.float64)
    d = np.broadcast_to(np.asarray(dirs, dtype=np.float64), o.shape)
    shape = o.shape[:-1]
    o, d = o.reshape(-1, 3), d.reshape(-1, 3)
    tmax = np.broadcast_to(np.asarray(t_max, dtype=np.float64), shape).reshape(-1)
    a, b, cc = (d * d).sum(1), (o * d).sum(1), (o * o).sum(1) - R * R
    disc = b * b - a * cc
    root = np.sqrt(np.maximum(disc, 0.0))
    t0 = np.maximum((-b - root) / a, 0.0)
    t1 = np.minimum((-b + root) / a, tmax)
    live = (disc >= 0) & (t1 >= t0)
    abs_terms = [(abs(c), i, j, k) for c, i, j, k in terms]
    t = np.full(o.shape[0], np.inf)
    touch, degen = np.zeros(o.shape[0], bool), np.zeros(o.shape[0], bool)
    idx = np.nonzero(live)[0]
    K = max(int(pieces), 1)
    for start in range(0, idx.size, chunk):
        sel = idx[start:start + chunk]
        n, ds, L = sel.size, d[sel], t1[sel] - t0[sel]
        tk = t0[sel, None] + L[:, None] * (np.arange(K + 1) / K)  # (n, K+1)
        tt, tch, dg = np.full(n, np.inf), np.zeros(n, bool), np.zeros(n, bool)
        todo = np.arange(n)
        for piece in range(K):  # pieces in order, only rays still unresolved
            if not todo.size:
                break
            lo, hi = tk[todo, piece], tk[todo, piece + 1]
            s, tc, dgp = _segment_roots(terms, abs_terms, o[sel][todo] + lo[:, None] * ds[todo],
                                        ds[todo], hi - lo, R, mode.upper(), touch_tol, zero_tol)
            if piece == 0:  # identically ~0 along the ray: hit at t0
                dg = dgp
            tch[todo] |= tc
            done = np.isfinite(s)
            tt[todo[done]] = lo[done] + s[done]
            todo = todo[~done]
        t[sel], touch[sel], degen[sel] = tt, tch, dg
    hit = np.isfinite(t)
    out = (hit.reshape(shape), t.reshape(shape))
    if info:
        extra = {'touch': touch.reshape(shape), 'degenerate': degen.reshape(shape),
                 't0': np.where(live, t0, np.nan).reshape(shape),
                 't1': np.where(live, t1, np.nan).reshape(shape)}
        return out + (extra,)
    return out


# ------------------------------------------------------------------ catalogue
_PHI = (1.0 + math.sqrt(5.0)) / 2.0
_TORUS = "((X)^2+(Y)^2+(Z)^2+A^2-B^2)^2 - 4*A^2*((X)^2+(Y)^2)"


def _torus(X, Y, Z):
    """Torus quartic (major A, minor B) around the axis normal to the X, Y plane."""
    return '(' + _TORUS.replace('X', X).replace('Y', Y).replace('Z', Z) + ')'


def _signed_cycles(*bases):
    """All sign changes of the cyclic permutations of each base point."""
    sg = [(a, b, c) for a in (1, -1) for b in (1, -1) for c in (1, -1)]
    return sorted({(sx * v[0] + 0.0, sy * v[1] + 0.0, sz * v[2] + 0.0)
                   for base in bases for v in (base, base[1:] + base[:1], base[2:] + base[:2])
                   for sx, sy, sz in sg})


def _S(name, text, R, mode, notes, names=None, singular=(), thin=False, extra_views=None):
    return dict(name=name, text=text, names=dict(names or {}), R=R, mode=mode,
                notes=notes, singular=list(singular), thin=thin, extra_views=dict(extra_views or {}))


# Chebyshev polynomials typed by their doubling formulas (T2n = 2 Tn^2 - 1),
# the way a user would type them: well conditioned, unlike the expansion.
_T8 = "(2*(8*U^4-8*U^2+1)^2-1)"
_T12 = "(2*(2*(4*U^3-3*U)^2-1)^2-1)"


def _chebyshev_sum(t):
    """T(x) + T(y) + T(z) + 1 for a Chebyshev template in U."""
    return " + ".join(t.replace("U", v) for v in "xyz") + " + 1"


def _chebyshev_nodes(n):
    """The nodes of T_n(x) + T_n(y) + T_n(z) + 1 = 0 (n even): every
    coordinate at a critical point cos(k pi / n), 0 < k < n, exactly one of
    them with T_n = +1 (k even)."""
    even = [math.cos(k * math.pi / n) for k in range(2, n, 2)]
    odd = [math.cos(k * math.pi / n) for k in range(1, n, 2)]
    pts = set()
    for axis in range(3):
        for a in even:
            for b in odd:
                for c in odd:
                    p = [b, c]
                    p.insert(axis, a)
                    pts.add(tuple(p))
    return sorted(pts)


_Z_AXIS, _X_AXIS = ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)), ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
HARD_SURFACES = [
    _S('kummer_paper', '(x^2+y^2+z^2)*(K1*x^2+K2*y^2) - 2*z*(x^2+y^2)', 5.0, 'SURFACE',
       'Union over azimuth phi of circles r = 2 u_z / (K1 cos^2 phi + K2 sin^2 phi) '
       'through the origin (z in [0, 4]) plus the whole z axis: every term has '
       'degree >= 2 in (x, y), so the axis lies in f = 0 with grad f = 0 (singular '
       'line; double root on rays crossing it, identically 0 on a ray along it).',
       {'K1': 0.5, 'K2': 1.0}, [_Z_AXIS]),
    _S('heart', '(x^2+9/4*y^2+z^2-1)^3 - x^2*z^3 - 9/80*y^2*z^3', 1.6, 'SOLID',
       'Degree 6; cusps at (0, 0, +-1).  On the equator ellipse x^2 + 9/4 y^2 = 1, '
       'z = 0 f vanishes to third order: the zero set is smooth there but '
       'grad f = 0 and rays cross it as triple roots.',
       None, [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0), {'ellipse': ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 2.0 / 3.0, 0.0))}]),
    _S('barth_sextic', '4*(phi^2*x^2-y^2)*(phi^2*y^2-z^2)*(phi^2*z^2-x^2)'
       ' - (1+2*phi)*(x^2+y^2+z^2-1)^2', 1.8, 'SURFACE',
       'Degree 6, 65 nodes: the 50 finite ones are listed (30 at |p| = 1, 20 at '
       '|p| = sqrt 3), 15 lie at infinity; unbounded parts cut by the ball; the '
       'x axis touches f = 0 from below at (+-1, 0, 0) (double root).',
       {'phi': _PHI}, _signed_cycles((1.0, 0.0, 0.0), (1.0, 1.0, 1.0),
                                     (0.0, 1 / _PHI, _PHI), (0.5, _PHI / 2, 0.5 / _PHI))),
    _S('cayley_cubic', '4*(x^2+y^2+z^2) + 16*x*y*z - 1', 1.5, 'SOLID',
       'Cubic with 4 conical nodes, unbounded arms.', None,
       [(-0.5, -0.5, -0.5), (-0.5, 0.5, 0.5), (0.5, -0.5, 0.5), (0.5, 0.5, -0.5)]),
    _S('double_cone', 'x^2 + y^2 - z^2', 1.0, 'SOLID',
       'Node at the origin; the axis_z centre ray runs inside through the apex; '
       'axis_x rays in the planes y = +-z only touch (f = x^2 along them).',
       None, [(0.0, 0.0, 0.0)]),
    _S('whitney_umbrella', 'y^2 - z^2*x', 1.0, 'SURFACE',
       'The x axis lies in f = 0 and is singular; for x < 0 it is an isolated '
       '"handle" line (f = y^2 + |x| z^2 >= 0), seen only as double roots.',
       None, [_X_AXIS]),
    _S('pluecker_conoid', 'z*(x^2+y^2) - x^2 + y^2', 1.5, 'SURFACE',
       'Ruled cubic z = cos(2 phi) made of lines meeting the z axis, which is a '
       'singular double line (isolated for |z| > 1).', None, [_Z_AXIS]),
    _S('needle', '10000*(x^2+y^2) + z^2 - 1', 1.2, 'SOLID',
       'Hair-thin spike: ellipsoid of radius 0.01 (~1e-2 R), half-length 1; '
       '|grad f| = 200 on the side vs 2 at the tips.  Thinner than a pixel in '
       'every view: all of it lies in the silhouette band, so its depth and '
       'normal statistics are taken there.', thin=True),
    _S('saddle', 'z - x*y', 1.0, 'SURFACE',
       'Unbounded ruled sheet met at grazing angles; the x and y axes lie in it '
       '(smooth): the axis_x / ortho_x centre rays are identically zero.'),
    _S('shallow_sheet', 'z - 0.1*x^2', 1.0, 'SOLID',
       'Nearly planar sheet; axis_x rows in z = 0 graze it; the y axis lies in '
       'it (axis_y centre ray identically zero).'),
    _S('near_spheres', '((x-1.01)^2+y^2+z^2-1)*((x+1.01)^2+y^2+z^2-1)', 2.5, 'SOLID',
       'Two unit spheres 0.02 apart at the origin; f < 0 inside exactly one.  '
       'The standard views see the gap as a sixth of a pixel; the "gap" view '
       '(orthographic along y, 0.2 units high) resolves it as about five '
       'pixels, so fused spheres would fail there.',
       extra_views={'gap': dict(origin=(0.0, -7.5, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0),
                                half_height=0.1, width=63, height=47)}),
    _S('torus', _torus('x', 'y', 'z'), 1.5, 'SOLID',
       'Torus quartic, major A, minor B; up to four roots per ray.',
       {'A': 1.0, 'B': 0.35}),
    _S('shell12', '(x^2+y^2+z^2-1)^6 - 0.001', 1.5, 'SOLID',
       'Degree 12, heavy cancellation: spheres r^2 = 1 +- 0.001^(1/6) '
       '(r ~ 0.8269, 1.1472), f < 0 in the shell between.'),
    _S('torus_chain12', _torus('x+1.375', 'y', 'z') + '*' + _torus('x', 'z', 'y')
       + '*' + _torus('x-1.375', 'y', 'z'), 2.7, 'SOLID',
       'Degree 12: three linked tori (xy plane at x = -1.375, xz plane at 0, xy '
       'plane at +1.375; tube gaps 0.225 / 0.35), up to 12 roots per ray; f < 0 '
       'inside exactly one torus.', {'A': 1.0, 'B': 0.2}),
    _S('chmutov_octic', _chebyshev_sum(_T8), 1.8, 'SURFACE',
       'Degree 8, 144 nodes: T8(x) + T8(y) + T8(z) + 1 = 0 with the Chebyshev '
       'polynomial typed as T8 = 2 T4^2 - 1; the nodes are the points whose '
       'coordinates are critical points cos(k pi / 8) of T8, one with k even '
       '(T8 = 1) and two with k odd (T8 = -1).  Inside the cube |x_i| <= 1.',
       None, _chebyshev_nodes(8)),
    _S('barth_decic', '8*(x^2-phi^4*y^2)*(y^2-phi^4*z^2)*(z^2-phi^4*x^2)'
       '*(x^4+y^4+z^4-2*x^2*y^2-2*x^2*z^2-2*y^2*z^2)'
       ' + (3+5*phi)*(x^2+y^2+z^2-1)^2*(x^2+y^2+z^2-(2-phi))^2', 1.8, 'SURFACE',
       "Degree 10, 345 nodes (Barth's decic); thin folds met as pairs of close "
       'simple roots (the case that once tunnelled: the dip between two roots '
       'taken for a double root).  Nodes are not listed: the |grad f| mask '
       'leaves them out of the depth and normal statistics.',
       {'phi': _PHI}),
    _S('chmutov_dodecic', _chebyshev_sum(_T12), 1.8, 'SURFACE',
       'Degree 12, 540 nodes: T12(x) + T12(y) + T12(z) + 1 = 0, T12 typed as '
       '2 (2 T3^2 - 1)^2 - 1; nodes as for the octic (5 even, 6 odd critical '
       'points of T12 in (-1, 1)).',
       None, _chebyshev_nodes(12)),
]


# Degrees 13-16 (the parser's limit is 16): seen from near only, to show the
# widest kernels render as well as the rest.
HIGH_DEGREE = [
    _S('shell12_plane13', '((x^2+y^2+z^2-1)^6 - 0.001)*(x - 1.3)', 1.5, 'SURFACE',
       'Degree 13: the degree-12 shell times a plane that misses it (so the '
       'product has no singular curve).'),
    _S('shell14', '(x^2+y^2+z^2-1)^7 - 0.001*(z+2)', 1.5, 'SURFACE',
       'Degree 14: a shell whose two sheets are pulled apart by the z term.'),
    _S('shell14_plane15', '((x^2+y^2+z^2-1)^7 - 0.001*(z+2))*(y + 1.3)', 1.5, 'SURFACE',
       'Degree 15: the degree-14 shell times a plane that misses it.'),
    _S('shell16', '(x^2+y^2+z^2-1)^8 - 0.0001', 1.5, 'SOLID',
       'Degree 16: spheres r^2 = 1 +- 0.0001^(1/8) (r ~ 0.827, 1.147), f < 0 '
       'in the shell between.'),
]

# ------------------------------------------------------------------ cameras
class View(NamedTuple):
    """Pinhole (fov = vertical field of view, radians) or orthographic
    (half_height set, fov None) camera; width/height in pixels."""
    origin: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov: float | None
    half_height: float | None
    width: int
    height: int


def views(R: float) -> dict:
    """Named test views of the ball of radius R (odd sizes: a pixel centre
    sits exactly on the image centre)."""
    v = lambda *a: np.array(a, dtype=np.float64)
    gen = v(2.0, -3.0, 1.5) / np.linalg.norm(v(2.0, -3.0, 1.5))
    O, Z, Y = v(0, 0, 0), v(0, 0, 1), v(0, 1, 0)
    near = 2.2 * math.asin(1.0 / 3.0)
    return {
        'near': View(3 * R * gen, O, Z, near, None, 65, 49),
        'far': View(300 * R * gen, O, Z, 2.2 * math.asin(1.0 / 300.0), None, 65, 49),
        'axis_x': View(v(3 * R, 0, 0), O, Z, near, None, 63, 47),
        'axis_y': View(v(0, -3 * R, 0), O, Z, near, None, 63, 47),
        'axis_z': View(v(0, 0, 3 * R), O, Y, near, None, 63, 47),
        'ortho_x': View(v(3 * R, 0, 0), O, Z, None, 1.1 * R, 63, 47),
        'ortho_z': View(v(0, 0, 3 * R), O, Y, None, 1.1 * R, 63, 47),
    }


def entry_views(entry: dict) -> dict:
    """The standard views of an entry plus its own ``extra_views``
    (orthographic specs in absolute units)."""
    out = views(entry['R'])
    for name, spec in entry.get('extra_views', {}).items():
        out[name] = View(np.array(spec['origin'], float), np.array(spec['target'], float),
                         np.array(spec['up'], float), spec.get('fov'), spec['half_height'],
                         spec['width'], spec['height'])
    return out


def _frame(view):
    f = np.asarray(view.target, float) - np.asarray(view.origin, float)
    f /= np.linalg.norm(f)
    r = np.cross(f, np.asarray(view.up, float))
    r /= np.linalg.norm(r)
    return f, r, np.cross(r, f)


def camera_matrix(view: View) -> np.ndarray:
    """4x4 camera-to-world matrix (Blender convention: looks down local -Z,
    +Y up, +X right).  Matching Blender camera: sensor_fit VERTICAL, lens =
    sensor_height / (2 tan(fov / 2)); ORTHO: ortho_scale = 2 * half_height *
    W / H (AUTO fit, W > H), ray origins on the camera plane (clip_start 0).
    Checked against ``reference.camera_rays`` to 1e-15."""
    f, r, u = _frame(view)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = r, u, -f, view.origin
    return M


def pixel_rays(view: View):
    """(origins, unit dirs) each (H, W, 3) through pixel centres; row 0 top,
    column 0 left; right = forward x up, image up = right x forward."""
    f, r, u = _frame(view)
    W, H = view.width, view.height
    half = view.half_height if view.fov is None else math.tan(view.fov / 2)
    pix = 2.0 * half / H
    X, Y = np.meshgrid((np.arange(W) + 0.5 - 0.5 * W) * pix,
                       (0.5 * H - np.arange(H) - 0.5) * pix)
    plane = X[..., None] * r + Y[..., None] * u
    if view.fov is None:
        return np.asarray(view.origin, float) + plane, np.broadcast_to(f, plane.shape).copy()
    dirs = f + plane
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    return np.broadcast_to(np.asarray(view.origin, float), dirs.shape).copy(), dirs


def entry_terms(entry: dict) -> Terms:
    """Parsed terms of a catalogue entry."""
    return parse_poly(entry['text'], entry['names'])


if __name__ == '__main__':  # quick self-check of the catalogue
    for e in HARD_SURFACES:
        T = entry_terms(e)
        o, dd = pixel_rays(views(e['R'])['near'])
        hit, _ = first_root(T, o, dd, e['R'], e['mode'])
        print(f"{e['name']:18s} deg {degree(T):2d} terms {len(T):3d} hits {hit.mean():.3f}")
