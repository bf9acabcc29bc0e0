"""A small raster canvas drawn with Pillow: panels of equal scale with ticks, a grid, points, lines, text
and a legend -- what ``towerskel run``'s preview needs, without matplotlib.

matplotlib takes 0.2-0.3 s to import and 0.2 s to draw the preview (its artists, text layout and
tick machinery are Python); the same picture drawn here costs a few tens of milliseconds.  The
layout follows matplotlib's defaults (sizes in points at :data:`~.canvas.DPI`, ticks from the
1-2-2.5-5-10 steps, tick marks outward, labels 3.5 pt from them, titles 6 pt above the panel), so
the pictures look alike.  Marks are drawn at :data:`SUPERSAMPLE` times the resolution and scaled
down (antialiased edges); the text is drawn at the final size by FreeType.

Pillow is always there (scikit-image needs it, the extension bundles it).  The font is matplotlib's
DejaVu Sans when matplotlib is installed (found, not imported), else Pillow's own scalable font.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..atomic_write import atomic_output
from .canvas import DPI, PNG_COMPRESS_LEVEL

#: marks (points, lines, the grid) are drawn at this many times the picture's resolution, then scaled down
SUPERSAMPLE = 2
#: matplotlib's defaults, in points: tick length, tick label pad, axis label pad, title pad, line widths
TICK_LENGTH, TICK_PAD, LABEL_PAD, TITLE_PAD, SPINE_WIDTH, GRID_WIDTH = 3.5, 3.5, 4.0, 6.0, 0.8, 0.5
WHITE = (255, 255, 255)
BLACK = (0, 0, 0)


def px(points: float) -> float:
    """Points (1/72 inch) to pixels."""
    return points * DPI / 72.0


def rgb(colour) -> tuple[int, int, int]:
    """An RGB triple from ``#rrggbb``, a grey level as a string (``"0.13"``, matplotlib's) or a triple."""
    if isinstance(colour, str):
        if colour.startswith("#") and len(colour) == 7:
            return tuple(int(colour[i:i + 2], 16) for i in (1, 3, 5))
        g = int(round(float(colour) * 255))
        return (g, g, g)
    return tuple(int(c) for c in colour[:3])


@lru_cache(maxsize=None)
def _font_file() -> str | None:
    """matplotlib's DejaVu Sans, when matplotlib is installed (its file, found without importing it)."""
    import importlib.util

    try:
        spec = importlib.util.find_spec("matplotlib")
    except (ImportError, ValueError):
        return None
    for folder in (spec.submodule_search_locations or []) if spec else []:
        f = Path(folder) / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if f.is_file():
            return str(f)
    return None


@lru_cache(maxsize=None)
def font(points: float):
    """The font at ``points`` (pixels: :func:`px`)."""
    from PIL import ImageFont

    size = max(1, int(round(px(points))))
    path = _font_file()
    if path:
        try:
            return ImageFont.truetype(path, size)
        except OSError:
            pass
    try:
        return ImageFont.load_default(size)  # Pillow >= 10.1 with FreeType: a scalable font
    except TypeError:
        return ImageFont.load_default()


def _drawable(text: str, f) -> str:
    """``text`` as the font can draw it: Pillow's bitmap font (no FreeType) knows Latin-1 only, so the minus
    sign becomes a hyphen and anything else outside Latin-1 a question mark."""
    from PIL import ImageFont

    if isinstance(f, ImageFont.FreeTypeFont):
        return text
    return text.replace("\u2212", "-").encode("latin-1", "replace").decode("latin-1")


def minus(text: str) -> str:
    """A leading hyphen as the minus sign (U+2212) where the font has it, as matplotlib writes numbers."""
    return text.replace("-", "\u2212") if _font_file() else text


def nice_ticks(lo: float, hi: float, most: int, fewest: int = 2) -> np.ndarray:
    """Ticks inside [lo, hi] as matplotlib's MaxNLocator places them with its default steps: the smallest
    step of 1, 2, 2.5, 5 x 10^k at least (hi - lo) / ``most``, then smaller ones until ``fewest`` ticks fall
    inside the limits."""
    span = hi - lo
    if not (np.isfinite(span) and span > 0):
        return np.array([lo])
    raw = span / max(int(most), 1)
    scale = 10.0 ** math.floor(math.log10(raw))
    steps = np.array([0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0, 20.0]) * scale
    first_large = int(np.flatnonzero(steps >= raw * (1 - 1e-9))[0])
    ticks = np.array([lo])
    for step in steps[:first_large + 1][::-1]:
        ticks = np.arange(math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9) + 1) * step
        if len(ticks) >= fewest:
            break
    return ticks


def tick_labels(ticks: np.ndarray) -> list[str]:
    """Tick labels with the fewest decimals that tell them apart (as matplotlib's ScalarFormatter)."""
    if len(ticks) < 2:
        return [minus(f"{t:g}") for t in ticks]
    step = float(np.min(np.diff(ticks)))
    decimals = 0
    # the step's decimals, and the ticks' own (every second of 2.5 m ticks: -2.5 and 2.5 are 5 m apart)
    while decimals < 6 and (abs(step * 10 ** decimals - round(step * 10 ** decimals)) > 1e-6 * 10 ** decimals
                            or np.any(np.abs(ticks * 10 ** decimals - np.round(ticks * 10 ** decimals))
                                      > 1e-6 * 10 ** decimals)):
        decimals += 1
    return [minus(f"{0.0 if abs(t) < step * 1e-9 else t:.{decimals}f}") for t in ticks]


class Raster:
    """A white picture of ``width`` x ``height`` pixels."""

    def __init__(self, width: int, height: int):
        from PIL import Image, ImageDraw

        self.width, self.height = int(width), int(height)
        self.image = Image.new("RGB", (self.width, self.height), WHITE)
        self.draw = ImageDraw.Draw(self.image)

    def text(self, xy, text: str, points: float, anchor: str = "mm", colour=BLACK, vertical: bool = False) -> None:
        """``text`` at ``xy`` (pixels; ``anchor``: Pillow's, e.g. ``mm`` middle, ``mt`` top centre, ``rm``
        right middle); ``vertical``: turned a quarter left (reading upwards), ``xy`` its middle."""
        if not text:
            return
        f = font(points)
        text = _drawable(text, f)
        if not vertical:
            try:
                self.draw.text(xy, text, fill=rgb(colour), font=f, anchor=anchor)
            except ValueError:  # a bitmap font (Pillow without FreeType) takes no anchor: its box placed by hand
                left, top, right, bottom = self.draw.textbbox((0, 0), text, font=f)
                x = xy[0] - {"l": 0.0, "m": (right - left) / 2, "r": float(right - left)}[anchor[0]]
                y = xy[1] - {"a": 0.0, "t": 0.0, "m": (bottom - top) / 2}.get(anchor[1], float(bottom - top))
                self.draw.text((x, y), text, fill=rgb(colour), font=f)
            return
        from PIL import Image, ImageDraw

        left, top, right, bottom = ImageDraw.Draw(Image.new("L", (1, 1))).textbbox((0, 0), text, font=f)
        mask = Image.new("L", (max(1, right - left + 2), max(1, bottom - top + 2)), 0)
        ImageDraw.Draw(mask).text((1 - left, 1 - top), text, fill=255, font=f)
        mask = mask.transpose(Image.Transpose.ROTATE_90)
        x, y = int(round(xy[0] - mask.width / 2)), int(round(xy[1] - mask.height / 2))
        self.image.paste(Image.new("RGB", mask.size, rgb(colour)), (x, y), mask)

    def text_width(self, text: str, points: float) -> float:
        f = font(points)
        return float(f.getlength(_drawable(text, f)))

    def save_png(self, path) -> Path:
        """Write the picture to ``path`` as PNG, all at once or not at all. Returns the path."""
        path = Path(path)
        with atomic_output(path, "wb") as fh:
            self.image.save(fh, format="PNG", compress_level=PNG_COMPRESS_LEVEL)
        return path


class Panel:
    """A panel of equal scale in x and y: data limits ``xlim`` x ``ylim`` in the cell ``(left, top, right,
    bottom)`` (pixels), shrunk to the data's aspect and centred (matplotlib's ``set_aspect("equal",
    adjustable="box")``).  Marks are collected on a supersampled layer; :meth:`finish` puts it on the
    picture with the frame, ticks, labels and title."""

    def __init__(self, raster: Raster, cell, xlim, ylim):
        self.raster = raster
        left, top, right, bottom = cell
        self.xlim, self.ylim = (float(xlim[0]), float(xlim[1])), (float(ylim[0]), float(ylim[1]))
        dx, dy = self.xlim[1] - self.xlim[0], self.ylim[1] - self.ylim[0]
        w, h = right - left, bottom - top
        if dy / dx > h / w:  # tall data: the full height, narrower
            w = h * dx / dy
        else:
            h = w * dy / dx
        cx, cy = (left + right) / 2, (top + bottom) / 2
        self.box = (int(round(cx - w / 2)), int(round(cy - h / 2)), int(round(cx + w / 2)), int(round(cy + h / 2)))
        l, t, r, b = self.box
        s = SUPERSAMPLE
        self.size = ((r - l) * s, (b - t) * s)
        self.scale = (self.size[0] / dx, self.size[1] / dy)
        self._arr = np.full((self.size[1], self.size[0], 3), 255, dtype=np.uint8)  # marks stamped with numpy
        self._img = None  # ... or drawn by Pillow: one of the two holds the layer
        self._draw = None
        self.xticks = self._apart(nice_ticks(*self.xlim, max(1, min(9, int((r - l) / (px(8) * 3))))))
        self.yticks = nice_ticks(*self.ylim, max(1, min(9, int((b - t) / (px(8) * 2)))))

    def _apart(self, ticks: np.ndarray) -> np.ndarray:
        """x ticks whose labels stand apart: every second one left out while two neighbours' labels would touch
        (a narrow panel's "-2.5", "0.0", "2.5" ran into one another); at least two are kept."""
        l, _, r, _ = self.box
        per_unit = (r - l) / (self.xlim[1] - self.xlim[0])
        while len(ticks) > 2:
            widths = np.array([self.raster.text_width(t, 8) for t in tick_labels(ticks)])
            room = np.diff(ticks) * per_unit
            if np.all(room >= (widths[:-1] + widths[1:]) / 2 + px(4)):
                break
            ticks = ticks[::2]
        return ticks

    # ---------------------------------------------------------------- coordinates
    def to_layer(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Data coordinates to the layer's pixel coordinates (y down)."""
        return ((np.asarray(x, dtype=np.float64) - self.xlim[0]) * self.scale[0],
                (self.ylim[1] - np.asarray(y, dtype=np.float64)) * self.scale[1])

    # ---------------------------------------------------------------- marks
    def _array(self) -> np.ndarray:
        if self._arr is None:
            self._arr = np.array(self._img)
            self._img = self._draw = None
        return self._arr

    def _drawing(self):
        if self._img is None:
            from PIL import Image, ImageDraw

            self._img = Image.fromarray(self._arr)
            self._draw = ImageDraw.Draw(self._img)
            self._arr = None
        return self._draw

    def layer(self):
        """The marks as a Pillow image (supersampled)."""
        self._drawing()
        return self._img

    def grid(self, colour="#e6e6e6") -> None:
        """Light lines at the ticks, under everything else."""
        w = max(1, int(round(px(GRID_WIDTH) * SUPERSAMPLE)))
        arr = self._array()
        X, _ = self.to_layer(self.xticks, np.zeros(len(self.xticks)))
        _, Y = self.to_layer(np.zeros(len(self.yticks)), self.yticks)
        c = rgb(colour)
        for x in np.floor(X - (w - 1) / 2).astype(int):
            arr[:, max(x, 0):max(x + w, 0)] = c
        for y in np.floor(Y - (w - 1) / 2).astype(int):
            arr[max(y, 0):max(y + w, 0), :] = c

    def points(self, x, y, colour, diameter: float) -> None:
        """Round dots of ``diameter`` pixels (of the final picture) at the data coordinates."""
        if not len(x):
            return
        X, Y = self.to_layer(x, y)
        r = diameter * SUPERSAMPLE / 2.0
        k = int(math.ceil(r))
        oy, ox = np.mgrid[-k:k + 1, -k:k + 1]
        inside = ox ** 2 + oy ** 2 <= max(r * r, 0.25)
        ox, oy = ox[inside], oy[inside]
        cx, cy = np.floor(X).astype(np.int64), np.floor(Y).astype(np.int64)
        xs = (cx[:, None] + ox[None, :]).ravel()
        ys = (cy[:, None] + oy[None, :]).ravel()
        ok = (xs >= 0) & (xs < self.size[0]) & (ys >= 0) & (ys < self.size[1])
        self._array()[ys[ok], xs[ok]] = rgb(colour)

    def polylines(self, lines, colour, width_points: float, dashes: tuple | None = None) -> None:
        """Lines through the (n_i, 2) data coordinates of each item of ``lines``; ``dashes`` (on, off) in
        multiples of the line width (matplotlib's dash patterns, scaled by the width)."""
        lines = [np.asarray(xy, dtype=np.float64).reshape(-1, 2) for xy in lines]
        lines = [xy for xy in lines if len(xy) >= 2]
        if not lines:
            return
        w = max(1, int(round(px(width_points) * SUPERSAMPLE)))
        c = rgb(colour)
        draw = self._drawing()
        allxy = np.concatenate(lines)
        X, Y = self.to_layer(allxy[:, 0], allxy[:, 1])  # all at once, then cut into the lines
        cuts = np.cumsum([len(xy) for xy in lines])[:-1]
        if dashes is None:
            flat = np.column_stack([X, Y])
            for piece in np.split(flat, cuts):
                draw.line(piece.ravel().tolist(), fill=c, width=w, joint="curve")
            return
        for xs, ys in zip(np.split(X, cuts), np.split(Y, cuts)):
            for piece in _dash(xs, ys, dashes[0] * w, dashes[1] * w):
                draw.line(piece, fill=c, width=w)

    def segments(self, seg: np.ndarray, colour, width_points: float, dashes: tuple | None = None) -> None:
        """Straight (n, 2, 2) data segments."""
        if dashes is not None:
            self.polylines(list(seg), colour, width_points, dashes)
            return
        if not len(seg):
            return
        w = max(1, int(round(px(width_points) * SUPERSAMPLE)))
        c = rgb(colour)
        draw = self._drawing()
        X, Y = self.to_layer(seg[:, :, 0], seg[:, :, 1])
        for xy in np.stack([X[:, 0], Y[:, 0], X[:, 1], Y[:, 1]], axis=1).tolist():
            draw.line(xy, fill=c, width=w)

    # ---------------------------------------------------------------- frame and text
    def finish(self, title: str = "", xlabel: str = "", ylabel: str = "") -> None:
        from PIL import Image

        l, t, r, b = self.box
        layer = self.layer()
        small = layer.reduce(SUPERSAMPLE) if SUPERSAMPLE > 1 else layer
        if small.size != (r - l, b - t):
            small = small.resize((r - l, b - t), Image.Resampling.BOX)
        R = self.raster
        R.image.paste(small, (l, t))
        d = R.draw
        sw = max(1, int(round(px(SPINE_WIDTH))))
        d.rectangle([l, t, r, b], outline=BLACK, width=sw)
        tick = px(TICK_LENGTH)
        X, _ = self.to_layer(self.xticks, np.zeros(len(self.xticks)))
        _, Y = self.to_layer(np.zeros(len(self.yticks)), self.yticks)
        X, Y = l + X / SUPERSAMPLE, t + Y / SUPERSAMPLE
        label_top = b + tick + px(TICK_PAD)
        for x, text in zip(X, tick_labels(self.xticks)):
            d.line([(x, b), (x, b + tick)], fill=BLACK, width=sw)
            R.text((x, label_top), text, 8, anchor="mt")
        widest = 0.0
        for y, text in zip(Y, tick_labels(self.yticks)):
            d.line([(l - tick, y), (l, y)], fill=BLACK, width=sw)
            R.text((l - tick - px(TICK_PAD), y), text, 8, anchor="rm")
            widest = max(widest, R.text_width(text, 8))
        if xlabel:
            R.text(((l + r) / 2, label_top + px(8) * 1.2 + px(LABEL_PAD)), xlabel, 9, anchor="mt")
        if ylabel:
            R.text((l - tick - px(TICK_PAD) - widest - px(LABEL_PAD) - px(9) * 0.6, (t + b) / 2), ylabel, 9,
                   vertical=True)
        if title:
            R.text(((l + r) / 2, t - px(TITLE_PAD)), title, 10, anchor="ms")


def _dash(X: np.ndarray, Y: np.ndarray, on: float, off: float):
    """The dashes (lists of two points) of the polyline X, Y (pixels): ``on`` pixels drawn, ``off`` left,
    the pattern running on across the vertices."""
    seg = np.hypot(np.diff(X), np.diff(Y))
    total = float(seg.sum())
    if total <= 0 or on <= 0:
        return []
    cum = np.r_[0.0, np.cumsum(seg)]
    period = on + off
    starts = np.arange(0.0, total, period)
    ends = np.minimum(starts + on, total)

    def at(s):
        i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        f = np.where(seg[i] > 0, (s - cum[i]) / np.where(seg[i] > 0, seg[i], 1.0), 0.0)
        return X[i] + f * (X[i + 1] - X[i]), Y[i] + f * (Y[i + 1] - Y[i])

    x0, y0 = at(starts)
    x1, y1 = at(ends)
    return [[(a, b), (c, d)] for a, b, c, d in zip(x0.tolist(), y0.tolist(), x1.tolist(), y1.tolist())]


def legend(raster: Raster, entries, bottom: float, points: float = 10, columns: int = 4) -> None:
    """A legend without a frame, centred, its lowest row ending ``bottom`` pixels from the top: ``entries``
    are (kind, colour, label, width or size, dashes) with kind ``line`` or ``dot``; filled column by column
    (as matplotlib's), at most ``columns`` columns."""
    if not entries:
        return
    fs = px(points)
    ncol = max(1, min(columns, len(entries)))
    nrow = -(-len(entries) // ncol)
    cols = [entries[c * nrow:(c + 1) * nrow] for c in range(ncol)]
    cols = [c for c in cols if c]
    handle, pad, gap, row_h = 2.0 * fs, 0.8 * fs, 2.0 * fs, 1.5 * fs  # handle length, text pad, column gap
    widths = [handle + pad + max(raster.text_width(e[2], points) for e in col) for col in cols]
    total = sum(widths) + gap * (len(cols) - 1)
    x = (raster.width - total) / 2
    top = bottom - nrow * row_h
    d = raster.draw
    for col, wcol in zip(cols, widths):
        for k, (kind, colour, label, size, dashes) in enumerate(col):
            y = top + (k + 0.5) * row_h
            c = rgb(colour)
            if kind == "line":
                w = max(1, int(round(px(size))))
                if dashes:
                    for piece in _dash(np.array([x, x + handle]), np.array([y, y]), dashes[0] * w, dashes[1] * w):
                        d.line(piece, fill=c, width=w)
                else:
                    d.line([(x, y), (x + handle, y)], fill=c, width=w)
            else:
                _dot(raster, x + handle / 2, y, px(size), c)
            raster.text((x + handle + pad, y), label, points, anchor="lm")
        x += wcol + gap


def _dot(raster: Raster, x: float, y: float, diameter: float, colour) -> None:
    """An antialiased round dot (drawn at four times the size on a patch of the picture, scaled down)."""
    from PIL import Image, ImageDraw

    k = 4
    half = int(math.ceil(diameter / 2)) + 1
    left, top = int(round(x)) - half, int(round(y)) - half
    box = (left, top, left + 2 * half, top + 2 * half)
    patch = raster.image.crop(box).resize((2 * half * k, 2 * half * k), Image.Resampling.NEAREST)
    r = diameter * k / 2
    cx, cy = (x - left) * k, (y - top) * k
    ImageDraw.Draw(patch).ellipse([cx - r, cy - r, cx + r, cy + r], fill=colour)
    raster.image.paste(patch.reduce(k), box[:2])
