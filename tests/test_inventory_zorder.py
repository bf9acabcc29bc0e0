"""The inventory's height order (``detect._zorder``): numpy's stable sort's order exactly, ties included."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core.inventory.detect import _zorder


def _stable(p):
    o = np.argsort(p[:, 2], kind="stable")
    return p[o, 2], o


@pytest.mark.parametrize("case", ["empty", "one", "distinct", "few ties", "many ties", "quantised"])
def test_zorder_is_the_stable_order(case):
    rng = np.random.default_rng(3)
    p = rng.normal(size=(20_000, 3))
    if case == "empty":
        p = p[:0]
    elif case == "one":
        p = p[:1]
    elif case == "few ties":  # under 1 %: quicksort's order with the ties put back in index order
        p[::3000, 2] = 0.5
        p[7::4001, 2] = p[11, 2]
    elif case == "many ties":  # over 1 %: the stable sort itself
        p[::50, 2] = 0.25
    elif case == "quantised":  # a file's millimetre coordinates
        p[:, 2] = np.round(p[:, 2], 3)
    zs, order = _zorder(p)
    ref_zs, ref_order = _stable(p)
    assert np.array_equal(order, ref_order)
    assert np.array_equal(zs, ref_zs)


def test_the_lazy_order_about_a_rod_gives_the_whole_orders_points():
    """``_refine_points`` on the whole cloud's height order and on the lazy order's boxes about the cubes asked
    (``_LazyOrder.about``, a box made again when a cube leaves it): the same points in the same order."""
    from towerskel.core.inventory.detect import _LazyOrder, _refine_points
    from towerskel.core.inventory.shapes import Box

    rng = np.random.default_rng(4)
    p = rng.uniform(-4, 4, size=(300_000, 3)) * [1.0, 1.0, 3.0]
    p[::7, 2] = np.round(p[::7, 2], 2)  # ties in height
    whole = _zorder(p)
    lazy = _LazyOrder(p)
    crops, n = [], 0
    for c in [np.zeros(3), [0.2, 0.0, 1.0], [0.0, 0.1, 2.4], [3.0, -3.5, 11.0], [-3.9, 3.9, -11.5], [0.3, 0.3, 0.3]]:
        for half in ([0.6, 0.1, 0.1], [0.15, 0.15, 0.15], [1.5, 0.4, 0.3]):
            ax = np.linalg.qr(rng.normal(size=(3, 3)))[0]
            box = Box(np.asarray(c, dtype=float), ax, np.asarray(half))
            want = _refine_points(p, whole, box, 0.04)
            got = _refine_points(p, lazy, box, 0.04)
            assert np.array_equal(got, want)
            n += len(want)
            crops.append(lazy.crop[0].copy())
    assert n > 1000
    assert lazy.value is None  # the whole cloud never sorted
    assert 1 < len(np.unique(np.round(crops, 6), axis=0)) < len(crops)  # boxes kept while inside, made again when left
