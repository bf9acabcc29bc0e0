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
