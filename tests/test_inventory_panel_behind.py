"""A panel radiates through its front (:func:`detect._outside_others`, :data:`detect.BEHIND_M`): a second "panel"
behind a found panel's back, inside its outline seen along its boresight and facing the same way, is that panel's
pipe and brackets measured apart (in 3 cm noise a projections' part of the pipe, the brackets and the panel's blurred
back measures 1.0-1.7 x 0.2-0.3 x 0.07-0.19 m, a panel); a radio unit behind its panel, and panels side by side, stay."""

from __future__ import annotations

import numpy as np

from towerskel.core.inventory import detect as D

AXES = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # length up, width along y, boresight +x


def _item(kind: str, centre, size, axes=AXES) -> D.Found:
    return D.Found(kind, np.asarray(centre, float), np.asarray(axes, float), np.asarray(size, float), 2000, 0.9, 2)


def _kept(items):
    return [(f.kind, tuple(np.round(f.centre, 2))) for f in D._outside_others(items)]


def test_a_panel_behind_a_found_panel_is_its_pipe():
    panel = _item("panel", (0.0, 0.0, 0.0), (2.0, 0.35, 0.15))
    pipe = _item("panel", (-0.17, 0.02, 0.2), (1.1, 0.21, 0.09))  # 17 cm behind the panel's centre, on its outline
    assert _kept([panel, pipe]) == [("panel", (0.0, 0.0, 0.0))]
    assert _kept([pipe, panel]) == [("panel", (0.0, 0.0, 0.0))]  # whichever comes first


def test_a_unit_behind_its_panel_and_panels_side_by_side_stay():
    panel = _item("panel", (0.0, 0.0, 0.0), (1.4, 0.3, 0.1))
    unit = _item("rru", (-0.25, 0.0, 0.1), (0.5, 0.3, 0.15))
    beside = _item("panel", (-0.05, 0.45, 0.0), (1.4, 0.3, 0.1))  # the next panel of its sector, 0.45 m along
    assert len(_kept([panel, unit, beside])) == 3
    far = _item("panel", (-0.7, 0.0, 0.0), (1.4, 0.3, 0.1))  # 0.7 m behind: another mount's panel facing the same way
    assert len(_kept([panel, far])) == 2
    turned = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # facing across (-y): another sector's
    across = _item("panel", (-0.2, 0.0, 0.0), (1.4, 0.3, 0.1), turned)
    assert len(_kept([panel, across])) == 2
