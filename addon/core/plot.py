# SPDX-License-Identifier: GPL-3.0-or-later
"""Plots without a plotting library: a built-in bitmap font, line plots (error
against cost, optionally log-log), step-count heat maps and small layout
helpers, all as (H, W, 3) uint8 numpy images with a top-left origin.

Only numpy and the standard library are used; :func:`write_png` saves a result.
"""
from __future__ import annotations

import math
import struct
import zlib
from typing import Optional, Sequence

import numpy as np

# --- font --------------------------------------------------------------------
# 5x7 glyphs on a 9-row cell (rows 7-8 hold descenders); rows are separated by
# spaces, '#' is ink. Columns are trimmed when the font is built, so the font
# is proportional.
_GLYPH_SRC = {
    "0": ".###. #...# #..## #.#.# ##..# #...# .###.", "1": "..#.. .##.. ..#.. ..#.. ..#.. ..#.. .###.",
    "2": ".###. #...# ....# ...#. ..#.. .#... #####", "3": "####. ....# ....# .###. ....# ....# ####.",
    "4": "...#. ..##. .#.#. #..#. ##### ...#. ...#.", "5": "##### #.... ####. ....# ....# #...# .###.",
    "6": "..##. .#... #.... ####. #...# #...# .###.", "7": "##### ....# ...#. ..#.. .#... .#... .#...",
    "8": ".###. #...# #...# .###. #...# #...# .###.", "9": ".###. #...# #...# .#### ....# ...#. .##..",
    "A": ".###. #...# #...# ##### #...# #...# #...#", "B": "####. #...# #...# ####. #...# #...# ####.",
    "C": ".###. #...# #.... #.... #.... #...# .###.", "D": "###.. #..#. #...# #...# #...# #..#. ###..",
    "E": "##### #.... #.... ####. #.... #.... #####", "F": "##### #.... #.... ####. #.... #.... #....",
    "G": ".###. #...# #.... #.### #...# #...# .####", "H": "#...# #...# #...# ##### #...# #...# #...#",
    "I": "###. .#.. .#.. .#.. .#.. .#.. ###.", "J": "..### ...#. ...#. ...#. ...#. #..#. .##..",
    "K": "#...# #..#. #.#.. ##... #.#.. #..#. #...#", "L": "#.... #.... #.... #.... #.... #.... #####",
    "M": "#...# ##.## #.#.# #.#.# #...# #...# #...#", "N": "#...# #...# ##..# #.#.# #..## #...# #...#",
    "O": ".###. #...# #...# #...# #...# #...# .###.", "P": "####. #...# #...# ####. #.... #.... #....",
    "Q": ".###. #...# #...# #...# #.#.# #..#. .##.#", "R": "####. #...# #...# ####. #.#.. #..#. #...#",
    "S": ".#### #.... #.... .###. ....# ....# ####.", "T": "##### ..#.. ..#.. ..#.. ..#.. ..#.. ..#..",
    "U": "#...# #...# #...# #...# #...# #...# .###.", "V": "#...# #...# #...# #...# #...# .#.#. ..#..",
    "W": "#...# #...# #...# #.#.# #.#.# #.#.# .#.#.", "X": "#...# #...# .#.#. ..#.. .#.#. #...# #...#",
    "Y": "#...# #...# .#.#. ..#.. ..#.. ..#.. ..#..", "Z": "##### ....# ...#. ..#.. .#... #.... #####",
    "a": "..... ..... .###. ....# .#### #...# .####", "b": "#.... #.... #.##. ##..# #...# #...# ####.",
    "c": "..... ..... .###. #.... #.... #...# .###.", "d": "....# ....# .##.# #..## #...# #...# .####",
    "e": "..... ..... .###. #...# ##### #.... .###.", "f": "..##. .#..# .#... ###.. .#... .#... .#...",
    "g": "..... ..... .#### #...# #...# #...# .#### ....# .###.", "h": "#.... #.... #.##. ##..# #...# #...# #...#",
    "i": ".#. ... ##. .#. .#. .#. ###", "j": "...# .... ..## ...# ...# ...# ...# #..# .##.",
    "k": "#... #... #..# #.#. ##.. #.#. #..#", "l": "##. .#. .#. .#. .#. .#. ###",
    "m": "..... ..... ##.#. #.#.# #.#.# #.#.# #.#.#", "n": "..... ..... #.##. ##..# #...# #...# #...#",
    "o": "..... ..... .###. #...# #...# #...# .###.", "p": "..... ..... ####. #...# #...# #...# ####. #.... #....",
    "q": "..... ..... .#### #...# #...# #...# .#### ....# ....#", "r": "..... ..... #.##. ##..# #.... #.... #....",
    "s": "..... ..... .###. #.... .###. ....# ####.", "t": ".#... .#... ###.. .#... .#... .#..# ..##.",
    "u": "..... ..... #...# #...# #...# #..## .##.#", "v": "..... ..... #...# #...# #...# .#.#. ..#..",
    "w": "..... ..... #...# #...# #.#.# #.#.# .#.#.", "x": "..... ..... #...# .#.#. ..#.. .#.#. #...#",
    "y": "..... ..... #...# #...# #...# #...# .#### ....# .###.", "z": "..... ..... ##### ...#. ..#.. .#... #####",
    ".": ".. .. .. .. .. ## ##", ",": ".. .. .. .. .. ## ## .# #.", ":": ".. ## ## .. ## ## ..",
    ";": ".. ## ## .. ## ## .# #.", "-": "... ... ... ### ... ... ...", "_": "..... ..... ..... ..... ..... ..... ..... #####",
    "+": "..... ..#.. ..#.. ##### ..#.. ..#.. .....", "=": "..... ..... ##### ..... ##### ..... .....",
    "(": "..# .#. #.. #.. #.. .#. ..#", ")": "#.. .#. ..# ..# ..# .#. #..",
    "[": "### #.. #.. #.. #.. #.. ###", "]": "### ..# ..# ..# ..# ..# ###",
    "/": "....# ....# ...#. ..#.. .#... #.... #....", "%": "##... ##..# ...#. ..#.. .#... #..## ...##",
    "<": "...# ..#. .#.. #... .#.. ..#. ...#", ">": "#... .#.. ..#. ...# ..#. .#.. #...",
    "'": "# # # . . . .", "*": "..... ..#.. #.#.# .###. #.#.# ..#.. .....",
    "#": ".#.#. .#.#. ##### .#.#. ##### .#.#. .#.#.", "^": "..#.. .#.#. #...# ..... ..... ..... .....",
    "!": "# # # # # . #", "?": ".###. #...# ....# ...#. ..#.. ..... ..#..", "|": "# # # # # # # # #",
}
CELL_H = 9  # rows in a glyph cell, descenders included
CAP_H = 7  # height of capitals and digits
LINE_GAP = 3  # extra rows between lines of multi-line text


def _build_font() -> dict[str, np.ndarray]:
    font = {}
    for ch, src in _GLYPH_SRC.items():
        rows = src.split()
        g = np.zeros((CELL_H, max(len(r) for r in rows)), dtype=bool)
        for i, r in enumerate(rows):
            g[i, : len(r)] = [c == "#" for c in r]
        font[ch] = g
    font[" "] = np.zeros((CELL_H, 3), dtype=bool)
    box = np.zeros((CELL_H, 4), dtype=bool)
    box[1:7, [0, 3]] = box[[1, 6], :] = True
    font["\0"] = box  # drawn for unknown characters
    return font


_FONT = _build_font()


def _line_mask(line: str) -> np.ndarray:
    space = np.zeros((CELL_H, 1), dtype=bool)  # one column between glyphs
    parts = [p for c in line for p in (_FONT.get(c, _FONT["\0"]), space)][:-1]
    return np.concatenate(parts, axis=1) if parts else np.zeros((CELL_H, 0), dtype=bool)


def text_mask(text: str, scale: int = 1) -> np.ndarray:
    """The ink of ``text`` as a bool array; '\\n' starts a new line (left aligned)."""
    lines = [_line_mask(s) for s in text.split("\n")]
    w = max(m.shape[1] for m in lines)
    out = np.zeros((len(lines) * (CELL_H + LINE_GAP) - LINE_GAP, w), dtype=bool)
    for i, m in enumerate(lines):
        y = i * (CELL_H + LINE_GAP)
        out[y : y + CELL_H, : m.shape[1]] = m
    s = max(1, int(scale))
    return np.repeat(np.repeat(out, s, axis=0), s, axis=1) if s > 1 else out


def text_width(text: str, scale: int = 1) -> int:
    """Width in pixels of ``text`` drawn at ``scale``."""
    return text_mask(text, scale).shape[1]


def text_height(text: str = "", scale: int = 1) -> int:
    """Height in pixels from the top of the capitals to the last baseline."""
    return (text.count("\n") * (CELL_H + LINE_GAP) + CAP_H) * max(1, int(scale))


def _blit(img: np.ndarray, mask: np.ndarray, x: int, y: int, color) -> None:
    h, w = mask.shape
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, img.shape[1]), min(y + h, img.shape[0])
    if x0 < x1 and y0 < y1:
        img[y0:y1, x0:x1][mask[y0 - y : y1 - y, x0 - x : x1 - x]] = color


def draw_text(img: np.ndarray, x: int, y: int, text: str, color=(0, 0, 0), scale: int = 1,
              *, anchor: str = "lt", rotate: bool = False) -> None:
    """Draw ``text`` into ``img`` in place. ``anchor`` places (x, y): first
    letter l/m/r (left, middle, right), second t/m/b (cap top, middle of the
    capitals, baseline). ``rotate`` turns the text 90 degrees counter-clockwise
    (reading upwards); the anchor then refers to the rotated box."""
    mask = text_mask(text, scale)
    bottom = text_height(text, scale)  # the capitals' extent: rows 0 to bottom
    if rotate:
        mask = np.rot90(mask)
        bottom = mask.shape[0]
    w = mask.shape[1]
    dx = {"l": 0, "m": w // 2, "r": w}[anchor[0]]
    dy = {"t": 0, "m": bottom // 2, "b": bottom}[anchor[1]]
    _blit(img, mask, int(round(x)) - dx, int(round(y)) - dy, np.asarray(color, dtype=np.uint8))


# --- anti-aliased shapes -------------------------------------------------------

def _paint(img, box, color, coverage_fn) -> None:
    """Blend ``color`` into ``img`` over the pixel box (x0, y0, x1, y1), with
    coverage in [0, 1] from ``coverage_fn(xs, ys)`` (pixel-centre coordinates)."""
    x0, y0, x1, y1 = (int(v) for v in box)
    if x0 >= x1 or y0 >= y1:
        return
    ys, xs = np.mgrid[y0:y1, x0:x1].astype(np.float32)
    a = np.clip(coverage_fn(xs, ys), 0.0, 1.0)[..., None]
    region = img[y0:y1, x0:x1].astype(np.float32)
    img[y0:y1, x0:x1] = (region * (1 - a) + np.asarray(color, np.float32) * a + 0.5).astype(np.uint8)


def _clip_box(x0, y0, x1, y1, clip) -> tuple[int, int, int, int]:
    return (max(math.floor(x0), clip[0]), max(math.floor(y0), clip[1]),
            min(math.ceil(x1) + 1, clip[2]), min(math.ceil(y1) + 1, clip[3]))


def _segment(img, p, q, color, width, clip) -> None:
    (ax, ay), (bx, by) = p, q
    r = width / 2 + 1
    vx, vy = bx - ax, by - ay
    ll = max(vx * vx + vy * vy, 1e-12)

    def cov(xs, ys):
        t = np.clip(((xs - ax) * vx + (ys - ay) * vy) / ll, 0, 1)
        return width / 2 + 0.5 - np.hypot(xs - ax - t * vx, ys - ay - t * vy)

    _paint(img, _clip_box(min(ax, bx) - r, min(ay, by) - r, max(ax, bx) + r, max(ay, by) + r, clip), color, cov)


def _marker(img, cx, cy, kind, color, r, clip) -> None:
    def sd(xs, ys):  # signed distance (pixels) to the marker's outline
        dx, dy = xs - cx, ys - cy
        if kind == "s":
            return np.maximum(abs(dx), abs(dy)) - 0.85 * r
        if kind == "^":
            R = 1.25 * r
            return np.maximum.reduce([dy - R / 2, 0.866 * dx - 0.5 * dy - R / 2, -0.866 * dx - 0.5 * dy - R / 2])
        if kind == "x":
            arms = np.minimum(abs(dx - dy), abs(dx + dy)) / math.sqrt(2) - max(1.0, r / 4)
            return np.maximum(arms, np.maximum(abs(dx), abs(dy)) - r)
        return np.hypot(dx, dy) - r

    _paint(img, _clip_box(cx - r - 2, cy - r - 2, cx + r + 2, cy + r + 2, clip), color, lambda x, y: 0.5 - sd(x, y))


# --- line plots ----------------------------------------------------------------

DEFAULT_COLORS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
                  (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]
DEFAULT_MARKERS = ["o", "s", "^", "x"]


def _fmt(v: float, step: Optional[float] = None) -> str:
    """A compact tick label: fixed point where short, else like 2.5e-4."""
    if v == 0:
        return "0"
    if step is not None and 1e-4 <= step and abs(v) < 1e6:
        return f"{v:.{max(0, -math.floor(math.log10(step) + 1e-9))}f}"
    k = math.floor(math.log10(abs(v)) + 1e-9)
    if -1 <= k <= 3:
        return f"{v:.4g}"
    m = f"{v / 10.0 ** k:.3g}"
    if abs(float(m)) >= 10:  # 9.999e-5 rounds up to the next decade
        k, m = k + 1, f"{v / 10.0 ** (k + 1):.3g}"
    return f"{m}e{k}"


def _linear_ticks(lo: float, hi: float, n: int = 6) -> list[tuple[float, str]]:
    raw = (hi - lo) / n
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw * 0.999)
    ticks = [i * step for i in range(math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9) + 1)]
    return [(t, _fmt(t, step)) for t in ticks]


def _log_ticks(lo: float, hi: float) -> tuple[list[tuple[float, str]], list[float]]:
    """Labelled ticks and unlabelled minor ticks for log10 range [lo, hi]."""
    decades = range(math.floor(lo), math.ceil(hi) + 1)
    inside = lambda u: lo - 1e-9 <= u <= hi + 1e-9
    for mults in ((1,), (1, 2, 5), (1, 2, 3, 5), range(1, 10)):  # label more until three show
        major = [(k + math.log10(m), _fmt(m * 10.0 ** k)) for k in decades for m in mults if inside(k + math.log10(m))]
        if len(major) >= 3:
            break
    minor = [k + math.log10(m) for k in decades for m in range(2, 10) if inside(k + math.log10(m))]
    return major, minor


def _axis_range(vals: list[float], log: bool) -> tuple[float, float]:
    if not vals:
        return (0.0, 1.0)
    lo, hi = min(vals), max(vals)
    if hi - lo < 1e-12 * max(1.0, abs(hi)):
        d = 0.5 if log else max(abs(hi) * 0.1, 1.0)
        return lo - d, hi + d
    pad = 0.05 * (hi - lo)
    return lo - pad, hi + pad


def line_plot(series: Sequence[dict], *, title: str = "", xlabel: str = "", ylabel: str = "",
              logx: bool = False, logy: bool = False, width: int = 900, height: int = 600) -> np.ndarray:
    """Render series ``{label, x, y[, color][, marker]}`` as lines through the
    points in the given order, with markers, axes, ticks, labels, title and
    legend. Points that are non-finite (or non-positive on a log axis) are
    skipped and break the line. Returns an (height, width, 3) uint8 image."""
    s = max(1, round(min(width, height) / 250))
    img = np.full((height, width, 3), 255, dtype=np.uint8)
    tx = (lambda v: math.log10(v)) if logx else float
    ty = (lambda v: math.log10(v)) if logy else float
    polys = []  # per series: list of runs of (u, v) in axis space
    for ser in series:
        runs, run = [], []
        for x, y in zip(ser.get("x", ()), ser.get("y", ())):
            x, y = float(x), float(y)
            ok = math.isfinite(x) and math.isfinite(y) and (x > 0 or not logx) and (y > 0 or not logy)
            if ok:
                run.append((tx(x), ty(y)))
            elif run:
                runs, run = runs + [run], []
        polys.append(runs + [run] if run else runs)
    us = [p[0] for runs in polys for r in runs for p in r]
    vs = [p[1] for runs in polys for r in runs for p in r]
    ux, vy = _axis_range(us, logx), _axis_range(vs, logy)
    xt, xminor = _log_ticks(*ux) if logx else (_linear_ticks(*ux), [])
    yt, yminor = _log_ticks(*vy) if logy else (_linear_ticks(*vy), [])

    pad, tick, gap = 6 * s, 3 * s, 3 * s
    left = pad + (CAP_H * s + 2 * gap if ylabel else 0) + max([text_width(t, s) for _, t in yt] + [0]) + tick + gap
    top = pad + ((CAP_H + 4) * (s + 1) if title else 2 * s)
    bottom = pad + tick + gap + CELL_H * s + (CELL_H * s + gap if xlabel else 0)
    x0, y0, x1, y1 = left, top, width - 4 * pad, height - bottom
    px = lambda u: x0 + (u - ux[0]) / (ux[1] - ux[0]) * (x1 - x0)
    py = lambda v: y1 - (v - vy[0]) / (vy[1] - vy[0]) * (y1 - y0)
    ink, grid = (40, 40, 40), (228, 228, 228)
    for u, _ in xt:
        img[y0:y1, int(round(px(u)))] = grid
    for v, _ in yt:
        img[int(round(py(v))), x0:x1] = grid

    clip = (x0 + 1, y0 + 1, x1, y1)
    lw, mr = 1.0 + 0.5 * s, 2.0 + s
    styles = []
    for i, (ser, runs) in enumerate(zip(series, polys)):
        color = tuple(int(c) for c in (DEFAULT_COLORS[i % len(DEFAULT_COLORS)] if ser.get("color") is None else ser["color"]))
        marker = ser.get("marker") or DEFAULT_MARKERS[i % len(DEFAULT_MARKERS)]
        styles.append((str(ser.get("label", f"series {i + 1}")), color, marker))
        for run in runs:
            pts = [(px(u), py(v)) for u, v in run]
            for a, b in zip(pts, pts[1:]):
                _segment(img, a, b, color, lw, clip)
            for cx, cy in pts:
                _marker(img, cx, cy, marker, color, mr, clip)

    img[y0, x0:x1 + 1] = img[y1, x0:x1 + 1] = ink
    img[y0:y1 + 1, x0] = img[y0:y1 + 1, x1] = ink
    for ticks, minor, horizontal in ((xt, xminor, True), (yt, yminor, False)):
        pos = [px(t) if horizontal else py(t) for t, _ in ticks]
        every = 1  # thin the labels until they no longer overlap
        widths = [text_width(t, s) if horizontal else CAP_H * s for _, t in ticks]
        while len(pos) > every and min(abs(b - a) for a, b in zip(pos[::every], pos[every::every])) < max(widths) + 4 * s:
            every += 1
        for j, ((_, label), p) in enumerate(zip(ticks, pos)):
            p = int(round(p))
            if horizontal:
                img[y1 + 1 : y1 + 1 + tick, p - (s > 1) : p + 1] = ink
                if j % every == 0:
                    draw_text(img, p, y1 + tick + gap, label, ink, s, anchor="mt")
            else:
                img[p - (s > 1) : p + 1, x0 - tick : x0] = ink
                if j % every == 0:
                    draw_text(img, x0 - tick - gap, p, label, ink, s, anchor="rm")
        for m in minor:
            if horizontal:
                img[y1 + 1 : y1 + 1 + tick // 2 + 1, int(round(px(m)))] = ink
            else:
                img[int(round(py(m))), x0 - tick // 2 - 1 : x0] = ink

    if title:
        draw_text(img, (x0 + x1) // 2, pad, title, (0, 0, 0), s + 1, anchor="mt")
    if xlabel:
        draw_text(img, (x0 + x1) // 2, height - pad - CELL_H * s, xlabel, ink, s, anchor="mt")
    if ylabel:
        draw_text(img, pad, (y0 + y1) // 2, ylabel, ink, s, anchor="lm", rotate=True)
    if styles:
        _legend(img, styles, polys, px, py, (x0, y0, x1, y1), s, lw, mr)
    return img


def _legend(img, styles, polys, px, py, frame, s, lw, mr) -> None:
    """A boxed legend in whichever inner corner of the plot covers fewest points."""
    x0, y0, x1, y1 = frame
    row, sample, pad = (CELL_H + 3) * s, 8 + 8 * s, 4 * s
    bw = pad * 3 + sample + max(text_width(lbl, s) for lbl, _, _ in styles)
    bh = pad * 2 + row * len(styles) - 3 * s
    m = 4 * s
    pts = []
    for runs in polys:  # sample the drawn polylines densely
        for run in runs:
            xy = [(px(u), py(v)) for u, v in run]
            pts += [(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])) for a, b in zip(xy, xy[1:]) for t in np.linspace(0, 1, 12)]
            pts += xy
    pts = np.array(pts).reshape(-1, 2)
    corners = [(x1 - m - bw, y0 + m), (x0 + m, y0 + m), (x1 - m - bw, y1 - m - bh), (x0 + m, y1 - m - bh)]
    score = lambda c: int(np.sum((pts[:, 0] >= c[0] - mr) & (pts[:, 0] <= c[0] + bw + mr) &
                                 (pts[:, 1] >= c[1] - mr) & (pts[:, 1] <= c[1] + bh + mr)))
    bx, by = (max(0, int(v)) for v in min(corners, key=score))
    img[by : by + bh, bx : bx + bw] = 255
    img[by, bx : bx + bw] = img[by + bh - 1, bx : bx + bw] = (150, 150, 150)
    img[by : by + bh, bx] = img[by : by + bh, bx + bw - 1] = (150, 150, 150)
    full = (0, 0, img.shape[1], img.shape[0])
    for i, (label, color, marker) in enumerate(styles):
        cy = by + pad + i * row + CAP_H * s / 2
        _segment(img, (bx + pad, cy), (bx + pad + sample, cy), color, lw, full)
        _marker(img, bx + pad + sample / 2, cy, marker, color, mr, full)
        draw_text(img, bx + 2 * pad + sample, cy, label, (20, 20, 20), s, anchor="lm")


# --- heat maps and layout --------------------------------------------------------

_HEAT_STOPS = np.array([0.0, 0.3, 0.6, 0.8, 1.0])
_HEAT_COLORS = np.array([(170, 220, 255), (80, 195, 110), (245, 225, 60), (245, 140, 40), (220, 30, 30)], float)
MISSING_COLOR = (128, 128, 128)


def heatmap(steps: np.ndarray, *, low: float = 1, high: float = 70) -> np.ndarray:
    """Colour sphere-tracing step counts: light blue at ``low``, through green
    and yellow, to red at ``high`` and above; steps <= 0 or NaN are mid-grey."""
    steps = np.asarray(steps, dtype=np.float64)
    t = np.clip((np.nan_to_num(steps, nan=0.0) - low) / max(high - low, 1e-12), 0.0, 1.0)
    out = np.stack([np.interp(t, _HEAT_STOPS, _HEAT_COLORS[:, c]) for c in range(3)], axis=-1)
    out = (out + 0.5).astype(np.uint8)
    out[~(steps > 0)] = MISSING_COLOR
    return out


def heatmap_legend(width: int = 240, height: int = 44, low: float = 1, high: float = 70) -> np.ndarray:
    """A horizontal colour bar from ``low`` to ``high`` labelled "1" and ">=70"."""
    s = max(1, min(3, height // 22))
    img = np.full((height, width, 3), 255, dtype=np.uint8)
    p = 2 * s
    bx0, bx1, by0, by1 = p, width - p, p, max(p + 2, height - CELL_H * s - 2 * p)
    ramp = low + (high - low) * np.linspace(0.0, 1.0, bx1 - bx0)
    img[by0:by1, bx0:bx1] = heatmap(np.broadcast_to(ramp, (by1 - by0, bx1 - bx0)), low=low, high=high)
    img[[by0 - 1, by1], bx0 - 1 : bx1 + 1] = 60
    img[by0 - 1 : by1 + 1, [bx0 - 1, bx1]] = 60
    draw_text(img, bx0, by1 + p, _fmt(low), (0, 0, 0), s, anchor="lt")
    draw_text(img, bx1, by1 + p, ">=" + _fmt(high), (0, 0, 0), s, anchor="rt")
    return img


def _rgb(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img)
    return np.repeat(img[..., None], 3, axis=2).astype(np.uint8) if img.ndim == 2 else img[..., :3].astype(np.uint8)


def hstack_images(images: Sequence[np.ndarray], gap: int = 4, background: int = 255) -> np.ndarray:
    """Place images left to right, top aligned, ``gap`` pixels apart."""
    images = [_rgb(i) for i in images]
    h = max(i.shape[0] for i in images)
    w = sum(i.shape[1] for i in images) + gap * (len(images) - 1)
    out = np.full((h, w, 3), background, dtype=np.uint8)
    x = 0
    for i in images:
        out[: i.shape[0], x : x + i.shape[1]] = i
        x += i.shape[1] + gap
    return out


def vstack_images(images: Sequence[np.ndarray], gap: int = 4, background: int = 255) -> np.ndarray:
    """Place images top to bottom, centred horizontally, ``gap`` pixels apart."""
    images = [_rgb(i) for i in images]
    w = max(i.shape[1] for i in images)
    out = np.full((sum(i.shape[0] for i in images) + gap * (len(images) - 1), w, 3), background, dtype=np.uint8)
    y = 0
    for i in images:
        x = (w - i.shape[1]) // 2
        out[y : y + i.shape[0], x : x + i.shape[1]] = i
        y += i.shape[0] + gap
    return out


def label_image(img: np.ndarray, text: str, scale: int = 2, color=(0, 0, 0), background: int = 255) -> np.ndarray:
    """The image with a caption strip above it (widened if the caption is wider)."""
    img = _rgb(img)
    pad = 2 * scale
    strip_h = text_mask(text, scale).shape[0] + 2 * pad
    w = max(img.shape[1], text_width(text, scale) + 2 * pad)
    out = np.full((strip_h + img.shape[0], w, 3), background, dtype=np.uint8)
    x = (w - img.shape[1]) // 2
    out[strip_h:, x : x + img.shape[1]] = img
    draw_text(out, w // 2, pad, text, color, scale, anchor="mt")
    return out


def write_png(path: str, img: np.ndarray) -> None:
    """Save an (H, W, 3) or (H, W) uint8 image as an 8-bit RGB PNG."""
    img = _rgb(img)
    h, w = img.shape[:2]
    raw = np.zeros((h, 1 + 3 * w), dtype=np.uint8)  # filter byte 0 per row
    raw[:, 1:] = img.reshape(h, -1)

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)) + chunk(b"IEND", b""))
