# SPDX-License-Identifier: GPL-3.0-or-later
"""User GLSL (``obj.sdf.kind = 'CUSTOM'``): a Blender Text that defines
``float sdf(vec3 p)`` in the object's local coordinates.

The text is never executed here: it is read as GLSL tokens, checked for the
entry point, and every name it declares at global scope (functions,
constants, globals, structs) gets a prefix, so helpers called ``map``,
``sdSphere`` or ``frame`` cannot clash with the add-on's own GLSL. The
renamed code keeps every line where it was, so the compiler's line numbers
are the Text's. Blender's shader compiler is the only thing that reads it
(gpu/renderer.py compiles each Text alone first, and maps its errors back
with :func:`compile_errors`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

# What one Text may hold: plenty for a hand-written distance function, and
# far below what drivers' compilers accept.
MAX_SOURCE_CHARS = 64 * 1024

_TOKEN = re.compile(r"""
    (?P<comment>//[^\n]*|/\*.*?(?:\*/|\Z))
  | (?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?[fFuU]?)
  | (?P<id>[A-Za-z_]\w*)
  | (?P<space>\s+)
  | (?P<punct>\+\+|--|<<=?|>>=?|[-+*/%<>=!&|^]=|&&|\|\||\^\^|.)
""", re.X | re.S)

# Where a name is declared: a type or qualifier (an identifier) or an array
# size before it, and after it one of these.
_DECLARATOR_END = {"=", ";", ",", "["}
_PRECISION = {"highp", "mediump", "lowp"}
# GLSL's own words: never a user's global, whatever precedes them.
_KEYWORDS = {
    "float", "double", "int", "uint", "bool", "void", "true", "false", "struct", "const", "in", "out", "inout",
    "uniform", "buffer", "shared", "attribute", "varying", "layout", "centroid", "flat", "smooth", "noperspective",
    "invariant", "precise", "patch", "sample", "precision", "return", "if", "else", "for", "while", "do",
    "break", "continue", "discard", "switch", "case", "default", *_PRECISION,
    *(f"{p}vec{n}" for p in ("", "i", "u", "b", "d") for n in (2, 3, 4)),
    *(f"{p}mat{n}" for p in ("", "d") for n in ("2", "3", "4", "2x2", "2x3", "2x4", "3x2", "3x3", "3x4",
                                                "4x2", "4x3", "4x4")),
}


class UserCodeError(ValueError):
    """A Text that cannot become an SDF: ``line`` (1-based, in the Text) is
    None where the problem is the whole Text."""

    def __init__(self, message: str, line: int | None = None) -> None:
        super().__init__(message if line is None else f"line {line}: {message}")
        self.message = message
        self.line = line


@dataclass(frozen=True)
class UserCode:
    """A checked Text: ``source`` with every global name prefixed, line for
    line as the user wrote it, and the entry point's new name."""

    source: str
    prefix: str
    names: tuple[str, ...]  # the global names the Text declares, unprefixed

    @property
    def entry(self) -> str:
        return f"{self.prefix}sdf"


@dataclass
class _Token:
    kind: str
    text: str
    line: int
    start: int
    end: int


def _tokens(text: str) -> list[_Token]:
    out, line, pos = [], 1, 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        kind, value = m.lastgroup, m.group(0)
        if kind not in ("comment", "space"):
            out.append(_Token(kind, value, line, pos, m.end()))
        line += value.count("\n")
        pos = m.end()
    return out


def _directive_line(text: str) -> int | None:
    """The first line that is a preprocessor directive (outside comments)."""
    code = _TOKEN.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)) if m.lastgroup == "comment" else m.group(0), text)
    for i, row in enumerate(code.splitlines(), start=1):
        if row.lstrip().startswith("#"):
            return i
    return None


def _declarations(toks: list[_Token]) -> tuple[set[str], list[tuple[int, int]], set[str]]:
    """Names declared at global scope, the token ranges of struct bodies,
    and the struct type names."""
    names: set[str] = set()
    struct_bodies: list[tuple[int, int]] = []
    structs: set[str] = set()
    depth = paren = 0
    struct_open: int | None = None
    pending_struct = False
    after_struct = False  # just past a struct body: `} name;` declares a global
    for i, t in enumerate(toks):
        prev = toks[i - 1] if i > 0 else None
        nxt = toks[i + 1] if i + 1 < len(toks) else None
        if t.text == "{":
            if depth == 0 and pending_struct:
                struct_open = i
            depth += 1
            pending_struct = False
            continue
        if t.text == "}":
            depth = max(depth - 1, 0)
            if depth == 0 and struct_open is not None:
                struct_bodies.append((struct_open, i))
                struct_open = None
                after_struct = True
            continue
        if t.text == "(":
            paren += 1
        elif t.text == ")":
            paren = max(paren - 1, 0)
        if depth or paren or t.kind != "id" or t.text in _KEYWORDS or t.text.startswith("sampler"):
            if t.text == ";":
                after_struct = False
            continue
        if prev is not None and prev.text == "struct":
            names.add(t.text)
            structs.add(t.text)
            pending_struct = True
            continue
        if nxt is None or prev is None:
            continue
        typed = prev.kind == "id" or prev.text == "]"
        if nxt.text == "(" and typed:
            names.add(t.text)  # a function (or its prototype)
        elif nxt.text in _DECLARATOR_END and (typed or prev.text == "," or (after_struct and prev.text == "}")):
            names.add(t.text)  # a global or constant
    return names, struct_bodies, structs


def _entry_problem(toks: list[_Token]) -> UserCodeError | None:
    """None when the Text defines ``float sdf(vec3 p)`` at global scope."""
    depth, found = 0, []
    for i, t in enumerate(toks):
        if t.text == "{":
            depth += 1
        elif t.text == "}":
            depth -= 1
        elif depth == 0 and t.text == "sdf" and i + 1 < len(toks) and toks[i + 1].text == "(":
            found.append(i)
    for i in found:
        j, params = i + 2, []
        while j < len(toks) and toks[j].text != ")":
            params.append(toks[j].text)
            j += 1
        ret = [toks[k].text for k in range(max(i - 2, 0), i) if toks[k].kind == "id" and toks[k].text not in _PRECISION]
        words = [w for w in params if w not in ("in", "const") and w not in _PRECISION]
        if ret and ret[-1] == "float" and len(words) == 2 and words[0] == "vec3":
            return None
    if found:
        return UserCodeError("sdf() must be declared as float sdf(vec3 p)", toks[found[0]].line)
    return UserCodeError("it defines no float sdf(vec3 p): the distance from p, in the object's local "
                         "coordinates, to the surface")


def prepare(text: str, prefix: str) -> UserCode:
    """Check a Text and prefix its global names; raises UserCodeError."""
    if len(text) > MAX_SOURCE_CHARS:
        raise UserCodeError(f"it holds {len(text)} characters; an SDF Text may hold {MAX_SOURCE_CHARS}")
    toks = _tokens(text)
    if not toks:
        raise UserCodeError("the Text is empty: define float sdf(vec3 p) in it")
    line = _directive_line(text)
    if line is not None:
        raise UserCodeError("preprocessor directives (#define, #if, ...) are not supported in SDF Texts; "
                            "use const values and functions", line)
    problem = _entry_problem(toks)
    if problem is not None:
        raise problem
    names, struct_bodies, structs = _declarations(toks)
    in_struct = set()
    for a, b in struct_bodies:
        in_struct.update(range(a, b + 1))
    pieces, at = [], 0
    for i, t in enumerate(toks):
        if t.kind != "id" or t.text not in names:
            continue
        if i > 0 and toks[i - 1].text == ".":
            continue  # a member or swizzle, not the global of that name
        if i in in_struct and t.text not in structs:
            continue  # a struct member's own name
        pieces += [text[at:t.start], prefix + t.text]
        at = t.end
    pieces.append(text[at:])
    return UserCode("".join(pieces), prefix, tuple(sorted(names)))


# A line of the wrapper around a Text in its check shader (far past any Text).
WRAPPER_LINE = 1_000_000


def check_source(code: UserCode) -> str:
    """A fragment shader holding only the Text (first, so its lines are
    numbered as in the Text) and a main() that calls its entry point: what
    Blender compiles to check one Text on its own, where no add-on name is
    visible to it. (No ``#line 1``: Blender 5.0 numbers a log from the
    fragment source's start anyway, and 4.5 echoed the wrong source line
    with it.)"""
    return (f"{code.source}\n#line {WRAPPER_LINE}\n"
            f"void main()\n{{\n  out_color = vec4({code.entry}(vec3(0.0)));\n}}\n")


# Blender's normalised compiler log (":3:10: Error: ...") and drivers' own
# forms ("0:3(10): error: ...", "ERROR: 0:3: ...").
_LOG_LINE = (
    re.compile(r":(\d+):(\d+): (?:Error|error): (.+)"),
    re.compile(r"\b\d+:(\d+)\((\d+)\): (?:error|Error): (.+)"),
    re.compile(r"ERROR: \d+:(\d+)():? (.+)"),
)


# Blender 4.5's log: errors without numbers ("| Error: ..."), some after
# the source line they concern, echoed as "  258 |   return lenght(p);".
_LOG_ECHO = re.compile(r"^\s*(\d+) \| (.*)$")
_LOG_BARE = re.compile(r"\|\s*(?:Error|error): (.+)$")


def _echoed_line(text: str, source: str | None) -> int | None:
    """The Text's line whose text a log echoed (first match), or None."""
    if source is None or not text.strip():
        return None
    for i, row in enumerate(source.splitlines(), start=1):
        if row.rstrip() == text.rstrip():
            return i
    return None


def compile_errors(log: str, prefix: str, source: str | None = None) -> list[tuple[int | None, str]]:
    """The errors in a compiler log of :func:`check_source`: (line in the
    Text, or 0 for the wrapper's call of sdf(), message with the prefix
    removed). ``source``, the prefixed Text, places the errors of logs that
    only echo the source line (Blender 4.5); an error before any echo takes
    the next echoed line, and one with none is left without a line."""
    out: list[tuple[int | None, str]] = []
    pending: list[str] = []
    echoed: int | None = None
    for row in log.splitlines():
        if re.match(r"^\s*\|\s*$", row):  # an empty echo: the errors after it have no line
            echoed = None
            continue
        m = _LOG_ECHO.match(row)
        if m and not any(p.search(row) for p in _LOG_LINE):
            echoed = _echoed_line(m.group(2), source)
            if echoed is not None:
                out += [(echoed, msg) for msg in pending if (echoed, msg) not in out]
                pending = []
            continue
        bare = _LOG_BARE.search(row)
        if bare and not any(p.search(row) for p in _LOG_LINE):
            message = bare.group(1).replace("\0", "").replace(prefix, "").strip()
            if echoed is not None:
                if (echoed, message) not in out:
                    out.append((echoed, message))
            else:
                pending.append(message)
            continue
        for pattern in _LOG_LINE:
            m = pattern.search(row)
            if m is None:
                continue
            line, message = int(m.group(1)), m.groups()[-1].replace("\0", "").strip()
            message = message.replace(prefix, "")
            item = (line if line < WRAPPER_LINE else 0, message)
            if item not in out:
                out.append(item)
            break
    out += [(None, msg) for msg in pending if (None, msg) not in out]
    return out


def error_text(text_name: str, errors: list[tuple[int | None, str]]) -> str:
    """One message for the N-panel and the CLI: the Text, the line and the
    compiler's first error, and the other lines with errors. Line None: the
    error has no line; 0: the call of sdf() failed."""
    if not errors:
        return f"Text '{text_name}' does not compile (the compiler gave no message)"
    line, message = errors[0]
    where = f"Text '{text_name}' line {line}" if line else f"Text '{text_name}'"
    if line == 0:
        message = f"sdf() cannot be called as float sdf(vec3 p): {message}"
    others = sorted({n for n, _ in errors if n and n != line})
    more = f" (more errors on line{'s' if len(others) > 1 else ''} {', '.join(map(str, others))})" if others else ""
    return f"{where}: {message}{more}"
