"""The "<family>+heavy" pylons: the "+real" variant with the heavy body of scanned 500 kV towers (plan widths
drawn 1.5-2 times the family's) and legs built up of four angles in a cross (FamilySpec.leg_cross), which a UAV
scan shows as a band of points some decimetres across."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import cKDTree

from towerskel.core.errors import ParameterError
from towerskel.core.synthetic.pylon_families import (HEAVY_LEG_FLANGE, HEAVY_WIDTHS, build_family, family_spec,
                                                     is_scanned_like)
from towerskel.core.synthetic.uav import UavScan, dense_scan, sample_uav_pylon, uav_pylon_spec


@pytest.mark.parametrize("family,seed", [("wineglass", 0), ("cathead", 3), ("double", 1), ("tension", 2)])
def test_a_heavy_pylon_is_its_real_variant_widened_with_built_up_legs(family, seed):
    real = family_spec(f"{family}+real", seed)
    heavy = family_spec(f"{family}+heavy", seed)
    k = np.array(heavy.base) / np.array(real.base)
    assert HEAVY_WIDTHS[0] <= k[0] <= HEAVY_WIDTHS[1] and abs(k[0] - k[1]) < 1e-3
    for name in ("waist", "top"):
        assert np.allclose(np.array(getattr(heavy, name)) / np.array(getattr(real, name)), k[0], atol=1e-3)
    assert HEAVY_LEG_FLANGE[0] <= heavy.leg_cross <= HEAVY_LEG_FLANGE[1]
    assert real.leg_cross == 0.0 and "leg_cross" not in real.to_dict()  # the +real variants as they were
    same = replace(real, base=heavy.base, waist=heavy.waist, top=heavy.top, peak_top=heavy.peak_top)
    a, _ = build_family(heavy)
    b, _ = build_family(same)
    assert np.array_equal(a.nodes, b.nodes) and np.array_equal(a.edges, b.edges)  # the truth: the lines alone
    cross = a.meta["leg_cross"]
    legs = np.flatnonzero(np.asarray(a.edge_class) == "leg")
    assert cross["edges"] == legs.tolist() and "leg_cross" not in b.meta
    F = np.asarray(cross["flanges"]).reshape(len(legs), 2, 3)
    d = a.nodes[a.edges[legs, 1]] - a.nodes[a.edges[legs, 0]]
    d /= np.linalg.norm(d, axis=1)[:, None]
    assert np.allclose(np.linalg.norm(F, axis=2), 1.0) and np.abs((F * d[:, None]).sum(axis=2)).max() < 1e-5
    assert is_scanned_like(f"{family}+heavy") and not is_scanned_like(family)


def test_heavy_variants_are_scanned_under_the_dense_flight_and_the_portal_has_none():
    from towerskel.core.synthetic.uav import heavy_scan

    assert uav_pylon_spec("delta+heavy", 4).scan == heavy_scan(dense_scan(4), 4)
    with pytest.raises(ParameterError, match="portal"):
        family_spec("portal+heavy", 0)
    for bad in (-0.1, 0.6, float("nan")):
        with pytest.raises(ParameterError, match="leg_cross"):
            replace(family_spec("donau"), leg_cross=bad)


def _leg_spread(spec, seed=0):
    """The median distance of the leg members' own points from their leg's line, and the 95th percentile."""
    cloud, truth, _, lab = sample_uav_pylon(spec, seed, with_labels=True)
    legs = np.flatnonzero(np.asarray(truth.edge_class) == "leg")
    own = np.isin(lab, legs)
    p = cloud.xyz[own] + cloud.offset - truth.offset
    e = lab[own]
    a, b = truth.nodes[truth.edges[e, 0]], truth.nodes[truth.edges[e, 1]]
    u = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    rel = p - a
    r = np.linalg.norm(rel - (rel * u).sum(axis=1)[:, None] * u, axis=1)
    return float(np.median(r)), float(np.percentile(r, 95)), int(own.sum())


def test_a_built_up_leg_is_scanned_as_a_band_of_points_its_flanges_wide():
    flight = UavScan(passes=((14.0, 12.0),), ground=False, vegetation=0, bushes=0, noise=0.005, jitter=0.0)
    plain = replace(family_spec("single", 1), leg_extension=0.0)
    med0, p95_0, n0 = _leg_spread(uav_pylon_spec("single", pylon=plain, scan=flight))
    built = replace(plain, leg_cross=0.25)
    med1, p95_1, n1 = _leg_spread(uav_pylon_spec("single", pylon=built, scan=flight))
    half = 0.5 * plain.leg_width
    assert med0 <= half + 0.02 and p95_0 <= half + 0.05  # a single member: points on its surface
    assert med1 > med0 + 0.07 and med1 < 0.25 + 0.05 and p95_1 <= 0.25 + 0.05  # the flanges, out to 0.25 m
    assert n1 > n0  # the flanges take more of the beam


def test_the_benchmark_sums_the_clouds_judge_per_chosen_path_held_out_seeds_apart(capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "scripts" / "benchmark_pylons.py"
    spec = importlib.util.spec_from_file_location("benchmark_pylons", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    row = lambda case, seed, chose, judge, rec: {"case": case, "run": "default", "seed": seed, "chose": chose,  # noqa: E731
                                                 "rec": rec, "prec": 0.9, "judge": judge}
    rows = [row("uav+heavy a s0", 0, "framed", (3, 1, 2), 0.9), row("uav+heavy b s1", 1, "framed", (1, 1, 0), 0.7),
            row("uav+heavy a s3", 3, "framed", (0, 4, 0), 0.5), row("uav+heavy b s0", 0, "traced", (2, 0, 2), 0.8)]
    bench.by_path(rows, {3})
    out = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| uav+heavy")]
    cells = [[c.strip() for c in ln.strip("|").split("|")] for ln in out]
    by = {(c[1], c[2]): c for c in cells}
    tuned = by[("framed", "tuned 0 1")]
    assert tuned[3] == "2" and tuned[5] == "0.80"  # two runs, the median recall
    assert tuned[-5:] == ["4", "2", "2", "0.67", "0.67"]  # both 3+1, cloud only 1+1, truth only 2+0
    held = by[("framed", "held out 3")]
    assert held[-5:-2] == ["0", "4", "0"] and held[-2] == "0.00"
    assert by[("traced", "tuned 0")][-2:] == ["1.00", "0.50"]


def test_gaps_along_members_take_out_whole_stretches_and_nothing_else():
    from towerskel.core.synthetic.uav import HEAVY_GAP_LENGTH, HEAVY_GAPS, MAX_GAPS, heavy_scan

    flight = UavScan(passes=((14.0, 12.0),), ground=False, vegetation=0, bushes=0)
    pylon = family_spec("single", 2)
    full, truth, _, lab0 = sample_uav_pylon(uav_pylon_spec("single", pylon=pylon, scan=flight), 3, with_labels=True)
    gapped = replace(flight, gaps=0.1, gap_length=1.5)
    part, _, _, lab1 = sample_uav_pylon(uav_pylon_spec("single", pylon=pylon, scan=gapped), 3, with_labels=True)
    a, b = full.xyz + full.offset, part.xyz + part.offset
    d, idx = cKDTree(a).query(b)
    assert d.max() < 1e-9 and np.array_equal(lab0[idx], lab1)  # the same points, fewer of them
    gone = np.ones(len(a), dtype=bool)
    gone[idx] = False
    assert (lab0[gone] >= 0).all() and 0.02 < gone.mean() < 0.5  # only members' points, some of them
    p = a - truth.offset
    A, B = truth.nodes[truth.edges[:, 0]], truth.nodes[truth.edges[:, 1]]
    for e in np.unique(lab0[gone])[:40]:  # each member's lost points: at most MAX_GAPS stretches of a gap's length
        u = (B[e] - A[e]) / np.linalg.norm(B[e] - A[e])
        t_gone = np.sort((p[gone & (lab0 == e)] - A[e]) @ u)
        t_kept = (p[~gone & (lab0 == e)] - A[e]) @ u
        runs = np.split(t_gone, np.flatnonzero(np.diff(t_gone) > 0.3) + 1)
        assert len(runs) <= MAX_GAPS
        for r in runs:
            assert r[-1] - r[0] <= 1.5 * 1.5 * MAX_GAPS + 1e-9
            assert not ((t_kept > r[0] + 1e-6) & (t_kept < r[-1] - 1e-6)).any()  # nothing kept inside a gap
    s = heavy_scan(dense_scan(7), 7)
    assert HEAVY_GAPS[0] <= s.gaps <= HEAVY_GAPS[1] and HEAVY_GAP_LENGTH[0] <= s.gap_length <= HEAVY_GAP_LENGTH[1]
    assert uav_pylon_spec("delta+heavy", 7).scan == s and uav_pylon_spec("delta+real", 7).scan.gaps == 0.0
    with pytest.raises(ParameterError, match="gaps"):
        UavScan(gaps=0.9)
