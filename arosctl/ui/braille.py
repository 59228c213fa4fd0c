"""A dot canvas drawn with Unicode braille: each character cell holds 2 × 4 dots.

Dots are addressed (px, py) from the top-left, px < 2·columns, py < 4·rows. Every dot belongs to
a layer (a small int, higher wins); a cell takes the colour of the highest layer among its dots,
so a wall cell touched by a sonar return shows in the sonar's colour. Rows come out as lists of
(text, layer) runs, ready to be styled.
"""

from __future__ import annotations

import math

# Dot (column, row) inside a cell → its bit in U+2800..U+28FF.
_BITS = ((0x01, 0x02, 0x04, 0x40), (0x08, 0x10, 0x20, 0x80))
BLANK = 0


class Canvas:
    def __init__(self, columns: int, rows: int) -> None:
        self.columns, self.rows = max(1, columns), max(1, rows)
        self.width, self.height = 2 * self.columns, 4 * self.rows  # in dots
        self._bits = [0] * (self.columns * self.rows)
        self._layer = [BLANK] * (self.columns * self.rows)

    def dot(self, px: int, py: int, layer: int) -> None:
        if 0 <= px < self.width and 0 <= py < self.height:
            i = (py >> 2) * self.columns + (px >> 1)
            self._bits[i] |= _BITS[px & 1][py & 3]
            if layer > self._layer[i]:
                self._layer[i] = layer

    def line(self, x0: float, y0: float, x1: float, y1: float, layer: int) -> None:
        """Dots along a segment (dot coordinates, floats), clipped to the canvas."""
        clipped = _clip(x0, y0, x1, y1, -1.0, -1.0, self.width + 1.0, self.height + 1.0)
        if clipped is None:
            return
        x0, y0, x1, y1 = clipped
        steps = max(1, math.ceil(max(abs(x1 - x0), abs(y1 - y0))))
        dx, dy = (x1 - x0) / steps, (y1 - y0) / steps
        dot = self.dot
        for k in range(steps + 1):
            dot(math.floor(x0 + dx * k), math.floor(y0 + dy * k), layer)

    def cell_layer(self, column: int, row: int) -> int:
        return self._layer[row * self.columns + column]

    def cell_char(self, column: int, row: int) -> str:
        bits = self._bits[row * self.columns + column]
        return chr(0x2800 + bits) if bits else " "

    def runs(self, row: int) -> list[tuple[str, int]]:
        """One row as (text, layer) runs. An empty cell (a space) joins the run before it, whatever
        that run's layer, so a row has as few runs as it has changes of colour."""
        out: list[tuple[str, int]] = []
        base = row * self.columns
        bits, layers = self._bits, self._layer
        text: list[str] = []
        current = BLANK
        for i in range(base, base + self.columns):
            b = bits[i]
            if not b:
                text.append(" ")
                continue
            layer = layers[i]
            if layer != current:
                if text:
                    out.append(("".join(text), current))
                    text = []
                current = layer
            text.append(chr(0x2800 + b))
        if text:
            out.append(("".join(text), current))
        return out

def _clip(x0: float, y0: float, x1: float, y1: float, xmin: float, ymin: float, xmax: float,
          ymax: float) -> tuple[float, float, float, float] | None:
    """Liang–Barsky: the part of a segment inside a rectangle, or None."""
    dx, dy = x1 - x0, y1 - y0
    lo, hi = 0.0, 1.0
    for p, q in ((-dx, x0 - xmin), (dx, xmax - x0), (-dy, y0 - ymin), (dy, ymax - y0)):
        if p == 0:
            if q < 0:
                return None
            continue
        t = q / p
        if p < 0:
            if t > hi:
                return None
            lo = max(lo, t)
        else:
            if t < lo:
                return None
            hi = min(hi, t)
    return (x0 + dx * lo, y0 + dy * lo, x0 + dx * hi, y0 + dy * hi)
