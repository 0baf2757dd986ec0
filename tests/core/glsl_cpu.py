# SPDX-License-Identifier: GPL-3.0-or-later
"""A CPU interpreter for the subset of GLSL the generator writes, so the
generated source itself (kernels, map(), the algebraic estimators) can be
run in float64 by tests that need no Blender and no GPU.

It reads a whole fragment source (``#define``, ``#if``, structs, constants,
globals, functions) and calls one function at a time. Supported: float,
int, bool, vec2/3/4 with swizzles, fixed-size arrays (``in``/``out``/
``inout`` parameters, array constructors), structs, if/else, for loops, the built-ins the
project's GLSL uses, ``while`` and ``texelFetch`` (a sampler is an
array of texels). Values are Python floats/ints/bools and numpy vectors;
everything is evaluated in float64. It is a test tool: it trusts its input.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

_TOKEN = re.compile(r"""
    (?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)
  | (?P<id>[A-Za-z_]\w*)
  | (?P<op>\+\+|--|\+=|-=|\*=|/=|==|!=|<=|>=|&&|\|\||[-+*/%<>=!?:.,;()\[\]{}&|^~])
  | (?P<ws>\s+)
""", re.X)

VEC = {"vec2": 2, "vec3": 3, "vec4": 4}
TYPES = {"float", "int", "bool", "void", *VEC, "mat3", "mat4", "ivec2"}
_SWZ = {c: i for i, c in enumerate("xyzw")} | {c: i for i, c in enumerate("rgba")}


def _strip(src: str) -> str:
    src = re.sub(r"//[^\n]*", "", src)
    return re.sub(r"/\*.*?\*/", "", src, flags=re.S)


def _preprocess(src: str, defines: dict[str, str]) -> str:
    """#define NAME VALUE (object-like only), #if/#ifdef/#else/#endif. As in
    GLSL, a macro applies only to the lines after its #define."""
    out, stack = [], [True]

    def expand(line: str) -> str:
        for _ in range(3):  # defines may refer to defines
            line = re.sub(r"\b[A-Za-z_]\w*\b", lambda m: defines.get(m.group(0), m.group(0)), line)
        return line

    for line in src.splitlines():
        s = line.strip()
        if s.startswith("#"):
            words = s[1:].split(None, 2)
            d = words[0]
            if d == "define" and all(stack):
                defines[words[1]] = expand(words[2]) if len(words) > 2 else "1"
            elif d in ("if", "ifdef"):
                expr = words[1] if len(words) > 1 else "0"
                val = expr in defines if d == "ifdef" else bool(float(defines.get(expr, expr)))
                stack.append(val)
            elif d == "else":
                stack[-1] = not stack[-1]
            elif d == "endif":
                stack.pop()
            out.append("")
            continue
        out.append(expand(line) if all(stack) else "")
    return "\n".join(out)


def tokenize(src: str) -> list[tuple[str, str]]:
    toks, pos = [], 0
    while pos < len(src):
        m = _TOKEN.match(src, pos)
        if not m:
            raise SyntaxError(f"cannot read {src[pos:pos + 20]!r}")
        pos = m.end()
        kind = m.lastgroup
        if kind != "ws":
            toks.append((kind, m.group(0)))
    return toks


@dataclass
class Function:
    ret: str
    name: str
    params: list  # (qualifier, type, name, array size or None)
    body: list


@dataclass
class Struct:
    name: str
    members: list  # (type, name, size)


class _Parser:
    def __init__(self, toks, structs=None):
        self.t, self.i = toks, 0
        self.structs = structs if structs is not None else {}

    def peek(self, k=0):
        return self.t[self.i + k] if self.i + k < len(self.t) else ("end", "")

    def take(self, expect=None):
        tok = self.peek()
        if expect is not None and tok[1] != expect:
            raise SyntaxError(f"expected {expect!r}, got {tok[1]!r} near {self.t[self.i - 3:self.i + 3]}")
        self.i += 1
        return tok

    def accept(self, val):
        if self.peek()[1] == val:
            self.i += 1
            return True
        return False

    # -- top level ---------------------------------------------------------
    def program(self, structs):
        funcs, globals_ = {}, []
        while self.peek()[0] != "end":
            if self.accept("struct"):
                name = self.take()[1]
                self.take("{")
                members = []
                while not self.accept("}"):
                    typ = self.take()[1]
                    mname = self.take()[1]
                    size = self.array_size()
                    self.take(";")
                    members.append((typ, mname, size))
                self.take(";")
                structs[name] = Struct(name, members)
                continue
            self.accept("const")
            typ = self.take()[1]
            if typ not in TYPES and typ not in structs:
                raise SyntaxError(f"unknown type {typ!r}")
            name = self.take()[1]
            if self.peek()[1] == "(":
                params = self.params()
                if self.accept(";"):
                    continue  # prototype
                funcs[name] = Function(typ, name, params, self.block())
            else:
                size = self.array_size()
                init = self.expr() if self.accept("=") else None
                self.take(";")
                globals_.append(("decl", typ, name, size, init))
        return funcs, globals_

    def array_size(self):
        if self.accept("["):
            size = self.expr()
            self.take("]")
            return size
        return None

    def params(self):
        self.take("(")
        out = []
        while not self.accept(")"):
            qual = "in"
            if self.peek()[1] in ("in", "out", "inout"):
                qual = self.take()[1]
            typ = self.take()[1]
            if typ not in TYPES and typ not in self.structs:
                raise SyntaxError(f"unknown type {typ!r}")
            name = self.take()[1]
            out.append((qual, typ, name, self.array_size()))
            self.accept(",")
        return out

    # -- statements ----------------------------------------------------------
    def block(self):
        self.take("{")
        body = []
        while not self.accept("}"):
            body.append(self.statement())
        return body

    def body(self):
        return self.block() if self.peek()[1] == "{" else [self.statement()]

    def statement(self):
        kind, val = self.peek()
        if val == "{":
            return ("block", self.block())
        if val == "if":
            self.take()
            self.take("(")
            cond = self.expr()
            self.take(")")
            then = self.body()
            other = self.body() if self.accept("else") else []
            return ("if", cond, then, other)
        if val == "for":
            self.take()
            self.take("(")
            init = self.simple()
            self.take(";")
            cond = self.expr()
            self.take(";")
            step = self.simple()
            self.take(")")
            return ("for", init, cond, step, self.body())
        if val == "while":
            self.take()
            self.take("(")
            cond = self.expr()
            self.take(")")
            nothing = ("expr", ("num", 0))
            return ("for", nothing, cond, nothing, self.body())
        if val == "return":
            self.take()
            e = None if self.peek()[1] == ";" else self.expr()
            self.take(";")
            return ("return", e)
        if val in ("break", "continue"):
            self.take()
            self.take(";")
            return (val,)
        st = self.simple()
        self.take(";")
        return st

    def simple(self):
        kind, val = self.peek()
        if kind == "id" and (val in TYPES or val == "const" or val in self.structs):
            self.accept("const")
            typ = self.take()[1]
            decls = []
            while True:
                name = self.take()[1]
                size = self.array_size()
                init = self.expr() if self.accept("=") else None
                decls.append(("decl", typ, name, size, init))
                if not self.accept(","):
                    break
            return decls[0] if len(decls) == 1 else ("block", decls)
        target = self.expr()
        op = self.peek()[1]
        if op in ("=", "+=", "-=", "*=", "/="):
            self.take()
            return ("assign", op, target, self.expr())
        if op in ("++", "--"):
            self.take()
            return ("assign", "+=" if op == "++" else "-=", target, ("num", 1))
        return ("expr", target)

    # -- expressions ---------------------------------------------------------
    _BIN = [("||",), ("&&",), ("&",), ("==", "!="), ("<", ">", "<=", ">="), ("+", "-"), ("*", "/", "%")]

    def expr(self):
        cond = self.binary(0)
        if self.accept("?"):
            a = self.expr()
            self.take(":")
            b = self.expr()
            return ("cond", cond, a, b)
        return cond

    def binary(self, level):
        if level == len(self._BIN):
            return self.unary()
        left = self.binary(level + 1)
        while self.peek()[1] in self._BIN[level] and self.peek()[0] == "op":
            op = self.take()[1]
            left = ("bin", op, left, self.binary(level + 1))
        return left

    def unary(self):
        if self.peek()[1] in ("-", "!", "+"):
            op = self.take()[1]
            return ("un", op, self.unary())
        return self.postfix()

    def postfix(self):
        node = self.atom()
        if node[0] == "name" and node[1] in TYPES and self.peek()[1] == "[":
            # an array constructor, T[N](a, b, ...)
            self.array_size()
            node = ("array", node[1], self.arguments())
        while True:
            if self.accept("["):
                idx = self.expr()
                self.take("]")
                node = ("index", node, idx)
            elif self.accept("."):
                node = ("member", node, self.take()[1])
            elif self.peek()[1] == "(" and node[0] == "name":
                node = ("call", node[1], self.arguments())
            else:
                return node

    def arguments(self):
        """A parenthesised, comma-separated list of expressions."""
        self.take("(")
        args = []
        while not self.accept(")"):
            args.append(self.expr())
            self.accept(",")
        return args

    def atom(self):
        kind, val = self.take()
        if kind == "num":
            return ("num", float(val) if any(c in val for c in ".eE") else int(val))
        if val == "(":
            e = self.expr()
            self.take(")")
            return e
        if val in ("true", "false"):
            return ("num", val == "true")
        if kind == "id":
            return ("name", val)
        raise SyntaxError(f"unexpected {val!r}")


class _Return(Exception):
    def __init__(self, value):
        self.value = value


class _Break(Exception):
    pass


class _Continue(Exception):
    pass


@dataclass
class StructValue:
    type: str
    fields: dict = field(default_factory=dict)

    def __getattr__(self, name):
        try:
            return self.__dict__["fields"][name]
        except KeyError:
            raise AttributeError(name) from None


def _default(typ, structs):
    if typ in VEC:
        return np.zeros(VEC[typ])
    if typ == "int":
        return 0
    if typ == "bool":
        return False
    if typ in structs:
        return StructValue(typ, {n: _default(t, structs) for t, n, _ in structs[typ].members})
    return 0.0


def _index(i):
    """An array index as GLSL allows it: an int, not negative."""
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
        raise TypeError(f"GLSL array index {i!r} is not an int")
    if i < 0:
        raise IndexError(f"GLSL array index {i} is negative")
    return int(i)


class Mat:
    """A GLSL matrix (column-major semantics: M * v is the matrix product)."""

    __array_ufunc__ = None  # numpy defers to us in v * M

    def __init__(self, m):
        self.m = np.asarray(m, dtype=np.float64)

    def __mul__(self, other):
        return Mat(self.m @ other.m) if isinstance(other, Mat) else self.m @ np.asarray(other, dtype=np.float64)

    def __rmul__(self, other):
        return np.asarray(other, dtype=np.float64) @ self.m


def _vec(n, args):
    parts = []
    for a in args:
        parts.extend(np.atleast_1d(np.asarray(a, dtype=np.float64)).tolist())
    if len(parts) == 1:
        parts = parts * n
    assert len(parts) == n, (n, parts)
    return np.array(parts, dtype=np.float64)


def _num(x):
    return float(x) if not isinstance(x, np.ndarray) else x


_BUILTINS = {
    "abs": lambda x: np.abs(x) if isinstance(x, np.ndarray) else abs(x),
    "min": lambda a, b: np.minimum(a, b) if isinstance(a, np.ndarray) or isinstance(b, np.ndarray) else min(a, b),
    "max": lambda a, b: np.maximum(a, b) if isinstance(a, np.ndarray) or isinstance(b, np.ndarray) else max(a, b),
    "clamp": lambda x, lo, hi: np.clip(x, lo, hi) if isinstance(x, np.ndarray) else min(max(x, lo), hi),
    "sqrt": lambda x: np.sqrt(x) if isinstance(x, np.ndarray) else math.sqrt(x),
    "length": lambda v: float(np.linalg.norm(v)) if isinstance(v, np.ndarray) else abs(v),
    "dot": lambda a, b: float(np.dot(a, b)),
    "normalize": lambda v: v / np.linalg.norm(v),
    "pow": lambda a, b: np.power(a, b) if isinstance(a, np.ndarray) else math.pow(a, b),
    "mod": lambda a, b: a - b * np.floor(np.asarray(a) / b) if isinstance(a, np.ndarray) else a - b * math.floor(a / b),
    "sign": lambda x: np.sign(x) if isinstance(x, np.ndarray) else float(np.sign(x)),
    "step": lambda e, x: np.where(np.asarray(x) < e, 0.0, 1.0) if isinstance(x, np.ndarray) else (0.0 if x < e else 1.0),
    "mix": lambda a, b, t: a * (1 - t) + b * t,
    "fract": lambda x: x - np.floor(x),
    "floor": lambda x: np.floor(x) if isinstance(x, np.ndarray) else float(math.floor(x)),
    "exp": lambda x: np.exp(x) if isinstance(x, np.ndarray) else math.exp(x),
    "log": lambda x: np.log(x) if isinstance(x, np.ndarray) else math.log(x),
    "sin": lambda x: np.sin(x) if isinstance(x, np.ndarray) else math.sin(x),
    "cos": lambda x: np.cos(x) if isinstance(x, np.ndarray) else math.cos(x),
    "acos": lambda x: np.arccos(x) if isinstance(x, np.ndarray) else math.acos(x),
    "asin": lambda x: np.arcsin(x) if isinstance(x, np.ndarray) else math.asin(x),
    "atan": lambda y, x: np.arctan2(y, x) if isinstance(y, np.ndarray) else math.atan2(y, x),
    "float": lambda x: float(x),
    "int": lambda x: int(x),
    "bool": lambda x: bool(x),
    "smoothstep": lambda a, b, x: (lambda t: t * t * (3 - 2 * t))(min(max((x - a) / (b - a), 0.0), 1.0)),
    "exp2": lambda x: np.exp2(x) if isinstance(x, np.ndarray) else 2.0 ** x,
    "cross": lambda a, b: np.cross(a, b),
    "tan": lambda x: np.tan(x) if isinstance(x, np.ndarray) else math.tan(x),
    "all": lambda v: bool(np.all(v)),
    "any": lambda v: bool(np.any(v)),
}


# what the GPU provides that the source does not define: built-in functions
# and variables, and the create-info's interface (see addon/gpu/renderer.py)
GLSL_BUILTINS = set(_BUILTINS) | {"texelFetch", "texture", "textureSize", "ivec2", "mat3", "mat4", "discard"}
INTERFACE = {"gl_FragCoord", "gl_FragDepth", "gl_Position", "pos", "frame", "scene", "points", "out_color",
             "out_geometry", "out_stats", "out_albedo", "color_tex", "depth_tex", "source_tex", "target_size", "weight",
             "srgb_target", "scale", "scene_data"}


def _names_and_calls(node, names, calls):
    if isinstance(node, tuple):
        if node and node[0] == "name":
            names.add(node[1])
        elif node and node[0] == "call":
            calls.append(node[1])
            for a in node[2]:
                _names_and_calls(a, names, calls)
            return
        elif node and node[0] == "member":
            _names_and_calls(node[1], names, calls)
            return
        for part in node[1:]:
            _names_and_calls(part, names, calls)
    elif isinstance(node, list):
        for part in node:
            _names_and_calls(part, names, calls)


def _declared(body, out):
    for st in body:
        if isinstance(st, tuple) and st:
            if st[0] == "decl":
                out.add(st[2])
            elif st[0] == "block":
                _declared(st[1], out)
            elif st[0] == "if":
                _declared(st[2], out)
                _declared(st[3], out)
            elif st[0] == "for":
                _declared([st[1]], out)
                _declared(st[4], out)
    return out


class Program:
    """A parsed GLSL source; ``call(name, *args)`` runs one function.
    ``uniforms`` gives the values of uniform blocks and other names the
    source reads but does not define (``scene``, ``frame``...). The syntax
    tree is compiled into Python closures once, so running it is cheap."""

    def __init__(self, source: str, uniforms: dict[str, Any] | None = None, defines: dict[str, str] | None = None):
        self.defines = dict(defines or {})
        text = _preprocess(_strip(source), self.defines)
        self.structs: dict[str, Struct] = {}
        self.functions, globals_ = _Parser(tokenize(text), self.structs).program(self.structs)
        self._global_names = [g[2] for g in globals_]
        self.globals: dict[str, Any] = dict(uniforms or {})
        self.calls = 0
        self._compiled: dict[str, Any] = {}
        for st in globals_:
            self._cs(st)(self.globals)
        # globals a function may write (counters such as g_inner_steps)
        self._scalars = [k for k, v in self.globals.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]

    def link_problems(self) -> list[str]:
        """What a GLSL compiler would refuse: a call to a function not
        defined above it, a name nothing declares."""
        problems = []
        order = list(self.functions)
        known = set(self._global_names) | set(self.structs) | INTERFACE | set(VEC) | GLSL_BUILTINS
        for i, (name, fn) in enumerate(self.functions.items()):
            names, calls = set(), []
            _names_and_calls(fn.body, names, calls)
            _names_and_calls([p[3] for p in fn.params if p[3] is not None], names, calls)
            local = _declared(fn.body, {p[2] for p in fn.params})
            for c in calls:
                if c in self.functions:
                    if order.index(c) >= i:
                        problems.append(f"{name} calls {c} before it is defined")
                elif c not in known:
                    problems.append(f"{name} calls undefined {c}")
            for n in names - local - known - set(self.functions):
                problems.append(f"{name} reads undefined {n}")
        return problems

    # -- running -------------------------------------------------------------
    def call(self, name: str, *args):
        fn = self.functions[name]
        body = self._compiled.get(name)
        if body is None:
            body = self._compiled[name] = [self._cs(st) for st in fn.body]
        self.calls += 1
        env = dict(self.globals)
        outs = []
        for (qual, typ, pname, size), arg in zip(fn.params, args):
            if size is not None:
                value = arg if qual != "in" else list(arg)
            else:
                value = arg.copy() if isinstance(arg, np.ndarray) else arg
                if typ in VEC:
                    value = _vec(VEC[typ], [value])
                elif typ == "float":
                    value = float(value)
            env[pname] = value
            if qual != "in":
                outs.append(pname)
        result = None
        try:
            for st in body:
                st(env)
        except _Return as r:
            result = r.value
        for k in self._scalars:
            self.globals[k] = env[k]
        if fn.ret == "float" and result is not None:
            result = float(result)
        return (result, *[env[p] for p in outs]) if outs else result

    # -- statements ----------------------------------------------------------
    def _cs(self, st):
        kind = st[0]
        if kind == "decl":
            _, typ, name, size, init = st
            iv = self._cx(init) if init is not None else None
            structs = self.structs
            if size is not None:
                sz = self._cx(size)

                def decl_array(env):
                    env[name] = list(iv(env)) if iv else [_default(typ, structs) for _ in range(int(sz(env)))]
                return decl_array
            conv = ((lambda v: _vec(VEC[typ], [v])) if typ in VEC else float if typ == "float"
                    else int if typ == "int" else (lambda v: v))

            def decl(env):
                env[name] = conv(iv(env)) if iv else _default(typ, structs)
            return decl
        if kind == "assign":
            _, op, target, e = st
            value = self._cx(e)
            store = self._store(target)
            if op == "=":
                return lambda env: store(env, value(env))
            old = self._cx(target)
            f = {"+=": lambda a, b: a + b, "-=": lambda a, b: a - b, "*=": lambda a, b: a * b,
                 "/=": lambda a, b: a / b}[op]
            return lambda env: store(env, f(old(env), value(env)))
        if kind == "expr":
            return self._cx(st[1])
        if kind == "if":
            cond, then, other = self._cx(st[1]), [self._cs(x) for x in st[2]], [self._cs(x) for x in st[3]]

            def if_(env):
                for x in (then if cond(env) else other):
                    x(env)
            return if_
        if kind == "for":
            _, init, cond, step, body = st
            init, cond, step, body = self._cs(init), self._cx(cond), self._cs(step), [self._cs(x) for x in body]

            def for_(env):
                init(env)
                guard = 0
                while cond(env):
                    guard += 1
                    assert guard < 100000, "runaway loop"
                    try:
                        for x in body:
                            x(env)
                    except _Break:
                        break
                    except _Continue:
                        pass
                    step(env)
            return for_
        if kind == "return":
            value = self._cx(st[1]) if st[1] is not None else (lambda env: None)

            def return_(env):
                raise _Return(value(env))
            return return_
        if kind == "block":
            body = [self._cs(x) for x in st[1]]

            def block(env):
                for x in body:
                    x(env)
            return block
        if kind in ("break", "continue"):
            exc = _Break if kind == "break" else _Continue

            def jump(env):
                raise exc()
            return jump
        raise NotImplementedError(kind)

    def _store(self, target):
        """A closure (env, value) that assigns to an lvalue."""
        kind = target[0]
        if kind == "name":
            name = target[1]

            def store_name(env, value):
                old = env.get(name)
                if isinstance(old, np.ndarray):
                    value = _vec(len(old), [value])
                elif isinstance(old, list) and isinstance(value, list):
                    value = list(value)
                elif isinstance(old, float):
                    value = float(value)
                elif isinstance(old, int) and not isinstance(old, bool):
                    value = int(value)
                env[name] = value
            return store_name
        if kind == "index":
            base, idx = self._cx(target[1]), self._cx(target[2])

            def store_index(env, value):
                base(env)[_index(idx(env))] = _num(value)
            return store_index
        if kind == "member":
            base, name = self._cx(target[1]), target[2]

            def store_member(env, value):
                b = base(env)
                if isinstance(b, StructValue):
                    b.fields[name] = value
                else:  # swizzle assignment on a vector, in place
                    for k, c in enumerate(name):
                        b[_SWZ[c]] = np.atleast_1d(value)[k] if len(name) > 1 else value
            return store_member
        raise NotImplementedError(kind)

    # -- expressions ---------------------------------------------------------
    _OPS = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b, "%": lambda a, b: a % b,
            "<": lambda a, b: a < b, ">": lambda a, b: a > b, "<=": lambda a, b: a <= b, ">=": lambda a, b: a >= b,
            "==": lambda a, b: a == b, "!=": lambda a, b: a != b, "&": lambda a, b: a & b}

    def _cx(self, e):
        kind = e[0]
        if kind == "num":
            v = e[1]
            return lambda env: v
        if kind == "name":
            name = e[1]

            def load(env):
                try:
                    return env[name]
                except KeyError:
                    raise NameError(f"GLSL name {name!r} is not defined") from None
            return load
        if kind == "bin":
            op, a, b = e[1], self._cx(e[2]), self._cx(e[3])
            if op == "&&":
                return lambda env: bool(a(env)) and bool(b(env))
            if op == "||":
                return lambda env: bool(a(env)) or bool(b(env))
            if op == "/":
                def div(env):
                    x, y = a(env), b(env)
                    if isinstance(x, int) and isinstance(y, int) and not isinstance(x, bool):
                        return int(x / y)  # integer division truncates towards zero
                    return x / y
                return div
            f = self._OPS[op]
            return lambda env: f(a(env), b(env))
        if kind == "un":
            v = self._cx(e[2])
            if e[1] == "-":
                return lambda env: -v(env)
            if e[1] == "!":
                return lambda env: not v(env)
            return v
        if kind == "cond":
            c, a, b = self._cx(e[1]), self._cx(e[2]), self._cx(e[3])
            return lambda env: a(env) if c(env) else b(env)
        if kind == "index":
            base, idx = self._cx(e[1]), self._cx(e[2])

            def index(env):
                i = _index(idx(env))
                return base(env)[i]
            return index
        if kind == "member":
            base, name = self._cx(e[1]), e[2]
            idx = [_SWZ.get(c) for c in name]

            def member(env):
                b = base(env)
                if isinstance(b, np.ndarray):
                    return float(b[idx[0]]) if len(idx) == 1 else b[idx].copy()
                if isinstance(b, StructValue):
                    return b.fields[name]
                if isinstance(b, dict):
                    return b[name]
                return getattr(b, name)
            return member
        if kind == "call":
            return self._cc(e[1], e[2])
        if kind == "array":
            items = [self._cx(a) for a in e[2]]
            return lambda env: [item(env) for item in items]
        raise NotImplementedError(kind)

    def _cc(self, name, arg_exprs):
        args = [self._cx(a) for a in arg_exprs]
        if name == "mat3":
            return lambda env: Mat(args[0](env).m[:3, :3])
        if name == "mat4" and len(args) == 16:  # 16 scalars, column by column
            return lambda env: Mat(np.array([float(a(env)) for a in args], dtype=np.float64).reshape(4, 4).T)
        if name == "ivec2":
            return lambda env: tuple(int(a(env)) for a in args)
        if name == "texelFetch":
            # a sampler is given as an array of texels, rows first: (height, width, 4)
            sampler, coord = args[0], args[1]
            return lambda env: np.array(sampler(env)[coord(env)[1]][coord(env)[0]], dtype=np.float64)
        if name in VEC:
            n = VEC[name]
            return lambda env: _vec(n, [a(env) for a in args])
        if name in self.structs:
            names = [m[1] for m in self.structs[name].members]
            return lambda env: StructValue(name, {m: a(env) for m, a in zip(names, args)})
        if name in self.functions:
            fn = self.functions[name]
            stores = [self._store(t) for (q, _, _, _), t in zip(fn.params, arg_exprs) if q in ("out", "inout")]

            def user(env):
                res = self.call(name, *[a(env) for a in args])
                if stores:
                    for store, v in zip(stores, res[1:]):
                        store(env, v)
                    return res[0]
                return res
            return user
        if name in _BUILTINS:
            f = _BUILTINS[name]
            if len(args) == 1:
                a0 = args[0]
                return lambda env: f(a0(env))
            if len(args) == 2:
                a0, a1 = args
                return lambda env: f(a0(env), a1(env))
            return lambda env: f(*[a(env) for a in args])
        raise NameError(f"GLSL function {name!r} is not defined")
