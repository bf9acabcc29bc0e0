"""clean.legs._at_leg_distance: the same answers as the per-piece matrix copy it replaced, in linear memory
(found by trying 'towerskel run 07CZ2_14.laz --clean' on the whole AHN tile without --classes: over 15 minutes
and 1.1 GB in this one function)."""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np

from towerskel.core.clean import legs


def _reference(edges, fr, pieces, seen, centre, long_span):
    """The function as it was (every piece's row, the matrix copied without row k for each piece)."""
    if not len(seen) or not len(pieces):
        return np.ones(len(pieces), dtype=bool)
    nodes = [np.unique(edges[ks].ravel()) for ks in pieces]
    allh = np.concatenate([fr.h[q] for q in nodes])
    dist = [np.linalg.norm(fr.P[q] - centre.at(fr.h[q]), axis=1) for q in nodes]
    ref = np.full((len(pieces), len(allh)), np.nan)
    for k, q in enumerate(nodes):
        if np.ptp(fr.h[q]) < long_span:
            continue
        o = np.argsort(fr.h[q])
        span = (allh >= fr.h[q][o][0]) & (allh <= fr.h[q][o][-1])
        ref[k, span] = np.interp(allh[span], fr.h[q][o], dist[k][o])
    out = []
    for k, (q, r) in enumerate(zip(nodes, dist)):
        others = np.delete(ref, k, axis=0)
        spanned = np.isfinite(others).any(axis=0)
        if not spanned.any():
            out.append(True)
            continue
        o = np.argsort(allh[spanned])
        far = np.interp(fr.h[q], allh[spanned][o], np.nanmax(others[:, spanned], axis=0)[o])
        out.append(float(np.mean(r < legs._LEG_DISTANCE_SHARE * far)) <= 0.5)
    return np.array(out, dtype=bool)


def _case(seed: int, n_pieces: int, n_long: int):
    rng = np.random.default_rng(seed)
    h, P, edges, pieces = [], [], [], []
    for k in range(n_pieces):
        m = int(rng.integers(2, 6))
        z0 = rng.uniform(0, 30)
        zs = z0 + np.sort(rng.uniform(0, 12 if k < n_long else 1.5, m))
        r = rng.uniform(0.5, 3.0)
        a = rng.uniform(0, 2 * np.pi)
        base = len(h)
        h.extend(zs)
        P.extend(np.c_[r * np.cos(a) + rng.normal(0, 0.05, m), r * np.sin(a) + rng.normal(0, 0.05, m)])
        e0 = len(edges)
        edges.extend([[base + i, base + i + 1] for i in range(m - 1)])
        pieces.append(np.arange(e0, len(edges)))
    fr = SimpleNamespace(h=np.array(h), P=np.array(P))
    centre = SimpleNamespace(at=lambda z: np.zeros((len(np.atleast_1d(z)), 2)))
    return np.array(edges), fr, pieces, centre


def test_same_answers_as_the_matrix_copy():
    for seed, n, n_long in ((0, 40, 6), (1, 60, 1), (2, 25, 0), (3, 80, 30), (4, 3, 3)):
        edges, fr, pieces, centre = _case(seed, n, n_long)
        want = _reference(edges, fr, pieces, [0], centre, 5.0)
        got = legs._at_leg_distance(edges, fr, pieces, [0], centre, 5.0)
        assert np.array_equal(got, want), (seed, got, want)


def test_many_pieces_take_linear_memory_and_time():
    edges, fr, pieces, centre = _case(5, 3000, 8)
    t = time.process_time()
    legs._at_leg_distance(edges, fr, pieces, [0], centre, 5.0)
    assert time.process_time() - t < 5.0  # the matrix copy: about 3000 x 3000 x 10,000 bytes copied


def test_leg_fill_crops_the_cloud_once_per_stretch_with_the_same_members(monkeypatch):
    """legfill._fit_stretch's tries each went through the whole cloud (on the whole AHN tile: the clean stage
    201 s of a 4 min 20 s run, now 39 s of 1 min 9 s, the same lattice); the crop to the stretch's box keeps
    every point a try can take: the same filled members as without it."""
    from towerskel.core.clean import clean_lattice
    from towerskel.core.clean import legfill
    from towerskel.core.pipeline import PipelineParams, run_pipeline
    from towerskel.core.synthetic import default_tower, random_spec

    cloud, _ = default_tower(n_points=400_000, seed=5, spec=random_spec(5))  # box legs the skeleton loses
    res = run_pipeline(cloud, PipelineParams(resolution=None, threshold=None))
    cropped = clean_lattice(res.lattice, cloud)
    monkeypatch.setattr(legfill, "_near_stretch", lambda xyz, *a: xyz)
    whole = clean_lattice(res.lattice, cloud)
    assert cropped.meta["clean_stats"].get("leg_members_filled", 0) >= 3
    assert np.array_equal(cropped.nodes, whole.nodes) and np.array_equal(cropped.edges, whole.edges)
    assert list(cropped.edge_class) == list(whole.edge_class)
