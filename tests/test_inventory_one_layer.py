"""A panel's or a radio unit's box is two faces apart (:func:`detect._one_layer`): its points spread in depth over
more than its front face's own scatter.  In 3 cm noise a ladder's rails and rungs (0.4 m apart, flat 6 x 1.2 cm rails,
2.5 cm rungs) blur into one flat sheet that the faces box 1.8 x 0.4-0.5 x 0.05 m: a "panel" of one layer."""

from __future__ import annotations

import numpy as np
import pytest
from appliance_points import box_points, pipe_points

from towerskel.core.inventory import detect as D
from towerskel.core.inventory.shapes import Box

NOISY = 0.03  # the noisy preset's noise (m)


class _Body:
    """The tower body :func:`detect._measure` asks the outward direction of: a tower at the origin's far side."""

    def centre_at(self, z):
        return np.array([-3.0, 0.0])


def _ladder(seed: int, length: float = 1.8, width: float = 0.4) -> np.ndarray:
    """Points on a ladder standing in the plane x = 0: two flat rails and round rungs every 0.3 m, 3 cm of noise."""
    rng = np.random.default_rng(seed)
    parts = [box_points(rng, (0.0, s * width / 2, 0.0), (0.012, 0.06, length), noise=NOISY) for s in (-1, 1)]
    for z in np.arange(-length / 2 + 0.15, length / 2, 0.3):
        parts.append(pipe_points(rng, (0.0, -width / 2, z), (0.0, width / 2, z), 0.025, noise=NOISY))
    return np.vstack(parts)


def _panel(seed: int, depth: float, back: float = 1.0) -> np.ndarray:
    """A 1.0 x 0.26 m panel ``depth`` deep facing +x, its pipe 7 cm behind it, 3 cm of noise; ``back``: the share
    of its back face's points kept (the rest hidden by the pipe and brackets)."""
    rng = np.random.default_rng(seed)
    p = box_points(rng, (0.0, 0.0, 0.0), (depth, 0.26, 1.0), noise=NOISY)
    if back < 1.0:
        p = p[~((p[:, 0] < -depth / 2 + 0.03) & (rng.uniform(size=len(p)) > back))]
    x_pipe = -depth / 2 - 0.07
    return np.vstack([p, pipe_points(rng, (x_pipe, 0.0, -0.6), (x_pipe, 0.0, 0.6), 0.076, noise=NOISY)])


def _measure(p: np.ndarray, half) -> D.Found | None:
    """The item measured from a first box about the origin, length up, boresight +x."""
    zorder = (np.sort(p[:, 2]), np.argsort(p[:, 2], kind="stable"))
    box = Box(np.zeros(3), np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]), np.asarray(half, float))
    return D._measure("box", p, box, p, zorder, 0.015, _Body(), 0.04)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_ladder_blurred_into_one_sheet_is_no_panel(seed, monkeypatch):
    p = _ladder(seed)
    assert _measure(p, [0.9, 0.23, 0.03]) is None
    with monkeypatch.context() as mp:  # without the rule the sheet is a panel
        mp.setattr(D, "_one_layer", lambda p, m: False)
        f = _measure(p, [0.9, 0.23, 0.03])
        assert f is not None and f.kind == "panel" and f.size[2] < 0.06


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("depth, back", [(0.1, 1.0), (0.1, 0.3), (0.08, 1.0)])
def test_a_thin_panel_in_noise_is_kept(seed, depth, back):
    f = _measure(_panel(seed, depth, back), [0.5, 0.13, depth / 2])
    assert f is not None and f.kind == "panel"
    assert f.size[0] == pytest.approx(1.0, rel=0.1) and f.size[1] == pytest.approx(0.26, rel=0.15)
    assert np.linalg.norm(f.centre[1:]) <= 0.05


def test_one_layer_compares_the_depth_spread_with_the_front_scatter():
    """The rule on its own, the front's residual 2 cm: points of one plane blurred by 2.5 cm are one layer; two planes
    10 cm apart blurred by 2 cm are not."""
    from towerskel.core.inventory.measure import Measured

    rng = np.random.default_rng(0)

    sheet = np.c_[rng.normal(0, 0.025, 2000), rng.uniform(-0.15, 0.15, 2000), rng.uniform(-0.5, 0.5, 2000)]
    box = np.c_[np.where(rng.uniform(size=2000) < 0.5, -0.05, 0.05) + rng.normal(0, 0.02, 2000),
                rng.uniform(-0.15, 0.15, 2000), rng.uniform(-0.5, 0.5, 2000)]
    m = Measured(np.zeros(3), np.eye(3)[[2, 1, 0]], np.array([1.0, 0.3, 0.1]), 2, 0.02, 2000, True)
    assert D._one_layer(sheet, m)
    assert not D._one_layer(box, m)
    nan = Measured(np.zeros(3), np.eye(3)[[2, 1, 0]], np.array([1.0, 0.3, 0.1]), 2, float("nan"), 2000, True)
    assert not D._one_layer(sheet, nan)  # no front plane measured: nothing to compare with
