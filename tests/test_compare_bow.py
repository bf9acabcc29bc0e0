"""The bow's change between two surveys (``core.compare.evidence.change_fit``): fitted on the two surveys'
slice-by-slice differences over the whole chord, each slice median's error from its own points' quantiles.

The members here are angle sections (two flanges, as the generator draws them) sampled like a 2 M-point
cloud of a tower: a couple of hundred points per 10 cm slice, a few millimetres of noise, and at either end
the points of the joint's other members, the same in both surveys."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core.compare.evidence import ChordGrid, Chords, _median_variance, change_fit, measure

RADIUS = 0.09
LENGTH = 3.0
RISE = 0.02  # the bow planted on member 0 in the later survey


def _chords(n: int) -> Chords:
    """``n`` parallel 3 m members 1 m apart."""
    a = np.stack([np.arange(n, dtype=float), np.zeros(n), np.zeros(n)], axis=1)
    return Chords(a, a + [0.0, 0.0, LENGTH])


def _angle(rng, n: int, w: float = 0.08, first_share: float = 0.5) -> np.ndarray:
    """(n, 2) points on the faces of an equal-leg angle (heel at (-w/4, -w/4)), across the member;
    ``first_share`` of them on the flange edge-on along the second component."""
    heel = -0.25 * w
    along = heel + rng.uniform(0, w, n)
    first = rng.uniform(size=n) < first_share
    return np.where(first[:, None], np.stack([along, np.full(n, heel)], 1), np.stack([np.full(n, heel), along], 1))


def _survey(ch: Chords, rng, rise: np.ndarray, per_member: int = 6000, noise: float = 0.006) -> np.ndarray:
    pts = []
    for k in range(len(ch)):
        t = rng.uniform(0, 1, per_member)
        d = _angle(rng, per_member)
        d[:, 0] += rise[k] * 4 * t * (1 - t)
        p = ch.a[k] + np.outer(t * ch.length[k], ch.u[k]) + d[:, :1] * ch.e1[k] + d[:, 1:] * ch.e2[k]
        # the joint's other members at either end: a brace's points 4-8 cm off the member over its last 8 %,
        # not so many that a slice reads as a blob
        m = per_member // 40
        te = np.where(rng.uniform(size=m) < 0.5, rng.uniform(0, 0.08, m), rng.uniform(0.92, 1.0, m))
        off = rng.uniform(0.04, 0.08, m)
        pe = ch.a[k] + np.outer(te * ch.length[k], ch.u[k]) + off[:, None] * ch.e2[k]
        pts += [p, pe]
    xyz = np.vstack(pts)
    return xyz + rng.normal(0, noise, xyz.shape)


@pytest.fixture(scope="module")
def pair():
    ch = _chords(12)
    rise = np.zeros(len(ch))
    grid = ChordGrid(ch, RADIUS)
    ea = measure(grid, _survey(ch, np.random.default_rng(1), rise))
    rise_b = rise.copy()
    rise_b[0] = RISE
    eb = measure(grid, _survey(ch, np.random.default_rng(2), rise_b))
    return ea, eb


def test_the_change_fit_finds_a_2_cm_bow_with_a_smaller_error_than_two_bows(pair):
    """The bow's change from the slices' differences over the whole chord (the joints' braces at the ends
    cancel): the planted 2 cm read within its error and well beyond the detection level of a tower's members
    (about 4.5 standard errors), the straight members within it; the difference of the two surveys' own bows
    (each fitted on the middle of the chord only) has an error over 1.25 x larger."""
    ea, eb = pair
    bow, sig = change_fit(ea, eb).bow()
    z = np.hypot(*bow.T) / sig
    assert bow[0, 0] == pytest.approx(RISE, abs=3 * sig[0])
    assert z[0] > 6.0
    assert np.all(z[1:] < 3.5), z
    old_sig = np.hypot(ea.bow()[1], eb.bow()[1])
    assert sig[0] < 0.8 * old_sig[0], (sig[0], old_sig[0])


def test_the_change_fit_errors_say_how_far_unchanged_members_scatter():
    """Two surveys of twenty straight members: the bows' changes in units of their errors scatter about as a
    unit Gaussian would (robust spread of the components 0.6-1.4; none beyond 4), with errors a fifth or more
    smaller than those of the difference of the two surveys' own bows."""
    ch = _chords(20)
    grid = ChordGrid(ch, RADIUS)
    zero = np.zeros(len(ch))
    ea = measure(grid, _survey(ch, np.random.default_rng(3), zero))
    eb = measure(grid, _survey(ch, np.random.default_rng(4), zero))
    bow, sig = change_fit(ea, eb).bow()
    z = bow / sig[:, None]
    spread = 1.4826 * np.median(np.abs(z))
    assert 0.6 < spread < 1.4, spread
    assert np.hypot(*z.T).max() < 4.0
    assert np.median(sig / np.hypot(ea.bow()[1], eb.bow()[1])) < 0.8


def test_a_median_error_from_its_quantiles_follows_the_distribution_not_its_spread():
    """A slice of an angle's points whose one flange, the better seen, is edge-on (its points on one value,
    blurred 2 mm) has its median's scatter over many draws well under what the points' spread says
    (pi/2 sigma^2 / n, the error the slices had before): the quantiles' error is within 30 % of the scatter
    measured; a Gaussian slice's is too."""
    rng = np.random.default_rng(5)
    n, draws, width, lo = 200, 400, 0.001, -0.09
    nb = int(round(2 * abs(lo) / width))
    for kind in ("angle", "gauss"):
        if kind == "angle":
            x = _angle(rng, n * draws, first_share=0.7)[:, 1] + rng.normal(0, 0.002, n * draws)
        else:
            x = rng.normal(0, 0.01, n * draws)
        x = x.reshape(draws, n)
        hist = np.stack([np.bincount(np.clip(((r - lo) / width).astype(int), 0, nb - 1), minlength=nb) for r in x])
        var = _median_variance(hist.astype(float), lo, width, np.full(draws, float(n)))
        scatter = np.std(np.median(x, axis=1))
        assert np.sqrt(np.median(var)) == pytest.approx(scatter, rel=0.3), kind
        if kind == "angle":
            assert np.sqrt(np.pi / 2 * np.var(x) / n) > 2 * scatter
