"""The pylon's plan frame (core/sparse/frame.py): arms along u, the line along t, whatever the wires do."""

import math

import numpy as np

from towerskel.core.sparse.frame import pylon_frame


def _line(a, b, step=0.15):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(int(np.linalg.norm(b - a) / step), 1)
    return a + np.linspace(0, 1, n + 1)[:, None] * (b - a)


def _column(cx, cy, half, height):
    """Four vertical legs of a square column with a diagonal on each face."""
    out = []
    corners = [(cx - half, cy - half), (cx + half, cy - half), (cx + half, cy + half), (cx - half, cy + half)]
    for k, (x, y) in enumerate(corners):
        out.append(_line((x, y, 0), (x, y, height)))
        x2, y2 = corners[(k + 1) % 4]
        for z in np.arange(0, height - 2, 2.0):
            out.append(_line((x, y, z), (x2, y2, z + 2)))
    return out


def _turned(pts, deg):
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.c_[pts[:, 0] * c - pts[:, 1] * s, pts[:, 0] * s + pts[:, 1] * c, pts[:, 2]]


def _axis_error(angle, want_deg):
    """Plan angle difference modulo 180 degrees, in degrees."""
    d = (math.degrees(angle) - want_deg) % 180.0
    return min(d, 180.0 - d)


def _portal(wire_reach):
    """A portal: two columns 18 m apart along x, a beam across their tops, three conductors and two earth
    wires along y between the columns, reaching ``wire_reach`` m each way."""
    parts = _column(-9, 0, 1.0, 20) + _column(9, 0, 1.0, 20)
    for dz in (0.0, 1.5):
        for dy in (-1.0, 1.0):
            parts.append(_line((-10, dy, 20 - dz), (10, dy, 20 - dz)))
    for x in (-5, 0, 5):
        parts.append(_line((x, -wire_reach, 15), (x, wire_reach, 15), 0.2))
    for x in (-8, 8):
        parts.append(_line((x, -wire_reach, 21), (x, wire_reach, 21), 0.2))
    return np.vstack(parts)


def test_a_portals_beam_is_its_arm_axis_with_its_wires_running_on_between_the_columns():
    # an unclassified scan: the wires run on through it (their stubs alone, a few metres beside the beam,
    # outnumber the beam's ends and turn the frame: a limit, see docs/sparse-pylons.md)
    for turn in (0.0, 30.0, 115.0):
        frame = pylon_frame(_turned(_portal(30.0), turn), 1.0, 0.3)[0]
        assert _axis_error(frame.angle, turn) < 2.0, (turn, math.degrees(frame.angle))


def test_a_pylons_arms_stay_its_arm_axis_with_earth_wires_running_on_along_the_line():
    parts = _column(0, 0, 2.0, 30)
    for z in (18.0, 24.0):  # arms 8 m each way along x, conductors hanging at their tips along y
        for dy in (-0.6, 0.6):
            parts.append(_line((-10, dy, z), (10, dy, z)))
        for x in (-9.5, 9.5):
            parts.append(_line((x, -30, z - 3), (x, 30, z - 3), 0.2))
    parts.append(_line((0, -30, 30), (0, 30, 30), 0.2))  # the earth wire over the peak, inside the body's width
    pts = np.vstack(parts)
    for turn in (0.0, 50.0):
        frame = pylon_frame(_turned(pts, turn), 1.0, 0.3)[0]
        assert _axis_error(frame.angle, turn) < 2.0, (turn, math.degrees(frame.angle))
