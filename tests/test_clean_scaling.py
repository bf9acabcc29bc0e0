"""The cleaning scales with the raw graph: member pairs from a spatial index, bounded memory, a guard.

The joint steps used to compare every pair of members (``np.triu_indices``
and (fragments x members) matrices); they now test only the pairs a KD-tree
over points along the members finds.  The references below are the
all-pairs versions: the new steps must give exactly their results.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from dataclasses import replace

import numpy as np
import pytest

from towerskel.core.clean import CleanParams, clean_lattice
from towerskel.core.clean.geometry import close_segment_pairs
from towerskel.core.clean.joints import absorb_fragments, drop_duplicates, line_tol, pair_candidates
from towerskel.core.clean.members import Members
from towerskel.core.errors import ParameterError, TowerSkelError
from towerskel.core.synthetic.noisy_raw import noisy_raw_graph


# ----------------------------------------------------------------- all-pairs references
def ref_pair_candidates(members, keep, params):
    idx = np.flatnonzero(keep)
    if len(idx) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
    c, d = members.centre[idx], members.dir[idx]
    lo, hi = members.tmin[idx], members.tmax[idx]
    iu, ju = np.triu_indices(len(idx), k=1)
    mid = c + (0.5 * (lo + hi))[:, None] * d
    rad = 0.5 * (hi - lo) + params.max_gap + params.joint_radius
    close = np.linalg.norm(mid[iu] - mid[ju], axis=1) <= rad[iu] + rad[ju]
    iu, ju = iu[close], ju[close]
    b = (d[iu] * d[ju]).sum(axis=1)
    den = 1.0 - b * b
    ok = den > np.sin(np.radians(2.0)) ** 2
    iu, ju, b, den = iu[ok], ju[ok], b[ok], den[ok]
    w = c[iu] - c[ju]
    dd = (d[iu] * w).sum(axis=1)
    e = (d[ju] * w).sum(axis=1)
    t1 = (b * e - dd) / den
    t2 = (e - b * dd) / den
    p1 = c[iu] + t1[:, None] * d[iu]
    p2 = c[ju] + t2[:, None] * d[ju]
    gap = np.linalg.norm(p1 - p2, axis=1)
    G = params.max_gap if params.bridge_gaps else params.joint_radius
    on1 = (t1 >= lo[iu] - G) & (t1 <= hi[iu] + G)
    on2 = (t2 >= lo[ju] - G) & (t2 <= hi[ju] + G)
    sel = (gap <= line_tol(params)) & on1 & on2
    if members.across_var is not None and params.resolution <= 0.15:  # members crossing: within their widths
        w = 2.0 * np.sqrt(np.minimum(members.across_var[idx[iu]], members.across_var[idx[ju]]))
        tol = np.clip(w, line_tol(params), 2.0 * line_tol(params))
        sel |= (den > np.sin(np.radians(2.0 * params.merge_angle)) ** 2) & on1 & on2 & (gap <= tol)
    return idx[iu[sel]], idx[ju[sel]], 0.5 * (p1[sel] + p2[sel])


def ref_drop_duplicates(members, keep, params):
    keep = keep.copy()
    idx = np.flatnonzero(keep)
    if len(idx) < 2:
        return keep
    c, d = members.centre[idx], members.dir[idx]
    lo, hi = members.tmin[idx], members.tmax[idx]
    L = hi - lo
    a = c + lo[:, None] * d
    b = c + hi[:, None] * d
    iu, ju = np.triu_indices(len(idx), k=1)
    par = np.abs((d[iu] * d[ju]).sum(axis=1)) > np.cos(np.radians(2 * params.merge_angle))
    iu, ju = iu[par], ju[par]
    swap = L[iu] < L[ju]
    lg = np.where(swap, ju, iu)
    sh = np.where(swap, iu, ju)
    tol = params.merge_offset + params.resolution
    inside = np.ones(len(iu), dtype=bool)
    for end in (a, b):
        r = end[sh] - c[lg]
        t = (r * d[lg]).sum(axis=1)
        dist = np.sqrt(np.maximum((r * r).sum(axis=1) - t * t, 0))
        inside &= (dist <= tol) & (t >= lo[lg] - params.joint_radius) & (t <= hi[lg] + params.joint_radius)
    out = np.zeros(len(idx), dtype=bool)
    out[sh[inside]] = True
    keep[idx[out]] = False
    return keep


def ref_absorb_fragments(members, keep, params):
    frag = np.flatnonzero(~keep & ((members.tmax - members.tmin) >= 2 * params.resolution) & (members.support >= 10))
    kept = np.flatnonzero(keep)
    if len(frag) == 0 or len(kept) == 0:
        return 0
    fa = members.centre[frag] + members.tmin[frag, None] * members.dir[frag]
    fb = members.centre[frag] + members.tmax[frag, None] * members.dir[frag]
    c, d = members.centre[kept], members.dir[kept]
    ok = np.abs(members.dir[frag] @ d.T) > np.cos(np.radians(params.gap_angle))
    ts = []
    for e in (fa, fb):
        r = e[:, None, :] - c[None]
        t = (r * d[None]).sum(axis=2)
        ok &= np.sqrt(np.maximum((r * r).sum(axis=2) - t * t, 0)) <= params.merge_offset
        ts.append(t)
    lo_t, hi_t = np.minimum(ts[0], ts[1]), np.maximum(ts[0], ts[1])
    mlo, mhi = members.tmin[kept][None], members.tmax[kept][None]
    R = params.joint_radius
    above = (lo_t >= mhi - R) & (lo_t <= mhi + params.max_gap)
    below = (hi_t <= mlo + R) & (hi_t >= mlo - params.max_gap)
    ok &= above | below
    gap = np.where(ok, np.where(above, lo_t - mhi, mlo - hi_t), np.inf)
    n = 0
    for f in np.flatnonzero(ok.any(axis=1)):
        k = int(np.argmin(gap[f]))
        m = kept[k]
        members.tmin[m] = min(members.tmin[m], lo_t[f, k])
        members.tmax[m] = max(members.tmax[m], hi_t[f, k])
        n += 1
    return n


# ----------------------------------------------------------------- synthetic members
def crowded_members(seed=0, n=400, box=6.0):
    """Members of every kind the joint steps look for: crossings, near-duplicates, fragments beyond
    an end across a gap, exact copies, members ending exactly on another's line."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, box, (n, 3))
    d = rng.normal(size=(n, 3))
    lo = -rng.uniform(0.05, 1.5, n)
    hi = rng.uniform(0.05, 1.5, n)
    cs, ds, los, his = [c], [d], [lo], [hi]
    k = n // 4
    base = rng.choice(n, k, replace=False)
    u = d[base] / np.linalg.norm(d[base], axis=1)[:, None]
    # near-duplicates: shorter, slightly turned and offset
    cs.append(c[base] + rng.normal(scale=0.03, size=(k, 3)))
    ds.append(u + rng.normal(scale=0.02, size=(k, 3)))
    los.append(lo[base] * 0.5)
    his.append(hi[base] * 0.5)
    # fragments beyond the end, across gaps of 0 to 1.2 m
    g = rng.uniform(0.0, 1.2, k)
    L = rng.uniform(0.1, 0.35, k)
    cs.append(c[base] + (hi[base] + g + 0.5 * L)[:, None] * u + rng.normal(scale=0.02, size=(k, 3)))
    ds.append(u * rng.choice([-1, 1], k)[:, None] + rng.normal(scale=0.03, size=(k, 3)))
    los.append(-0.5 * L)
    his.append(0.5 * L)
    # exact copies (ties) and members starting exactly on another's line
    cs.append(c[base[:20]])
    ds.append(d[base[:20]])
    los.append(lo[base[:20]])
    his.append(hi[base[:20]])
    cs.append(c[base[20:60]] + 0.3 * u[20:60])
    ds.append(rng.normal(size=(40, 3)))
    los.append(np.zeros(40))
    his.append(rng.uniform(0.3, 1.0, 40))
    centre, dirs = np.vstack(cs), np.vstack(ds)
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    M = len(centre)
    return Members(piece_member=np.arange(M), centre=centre, dir=dirs, tmin=np.concatenate(los),
                   tmax=np.concatenate(his), support=rng.integers(0, 40, M).astype(float))


def copy_members(m):
    return replace(m, centre=m.centre.copy(), dir=m.dir.copy(), tmin=m.tmin.copy(), tmax=m.tmax.copy(),
                   support=m.support.copy())


PARAM_CASES = {
    "dense defaults": dict(),
    "gaps off": dict(bridge_gaps=False),
    "offset beyond twice the joint radius": dict(merge_offset=0.5),  # the bounding-sphere pre-filter decides
    "joint radius beyond the gap": dict(joint_radius=1.5, max_gap=0.2),
    "sparse scale": dict(resolution=0.5),
}


@pytest.mark.parametrize("case", sorted(PARAM_CASES))
@pytest.mark.parametrize("seed", [0, 1])
def test_joint_steps_give_exactly_the_all_pairs_results(case, seed):
    over = dict(PARAM_CASES[case])
    res = over.pop("resolution", 0.05)
    p = replace(CleanParams(), **over).resolved(res)
    members = crowded_members(seed)
    keep = (members.tmax - members.tmin) >= p.min_member_length
    assert 50 < keep.sum() < len(keep) - 50

    got = pair_candidates(members, keep, p)
    want = ref_pair_candidates(members, keep, p)
    assert len(want[0]) > 20
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)
    # members with a spread: those crossing each other also count within their widths
    spread = copy_members(members)
    spread.across_var = (np.random.default_rng(seed).uniform(0.0, 2.5, len(members)) * p.merge_offset) ** 2
    got = pair_candidates(spread, keep, p)
    want = ref_pair_candidates(spread, keep, p)
    more = len(want[0]) - len(pair_candidates(members, keep, p)[0])
    assert more > 0 if p.resolution <= 0.15 else more == 0  # (a sparse cloud's line tolerance spans more)
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)

    got = drop_duplicates(members, keep, p)
    want = ref_drop_duplicates(members, keep, p)
    assert (want != keep).sum() >= 5
    np.testing.assert_array_equal(got, want)

    m_new, m_ref = copy_members(members), copy_members(members)
    n_new, n_ref = absorb_fragments(m_new, keep, p), ref_absorb_fragments(m_ref, keep, p)
    if case != "sparse scale":  # fragments (< 2 r) are too short to be absorbed at r = 0.5 m
        assert n_ref >= 5
    assert n_new == n_ref
    np.testing.assert_array_equal(m_new.tmin, m_ref.tmin)
    np.testing.assert_array_equal(m_new.tmax, m_ref.tmax)


def segment_distance(p0, p1, q0, q1, n=400):
    """Distance between two segments, by dense sampling of one and exact projection on the other."""
    t = np.linspace(0, 1, n)[:, None]
    x = p0 + t * (p1 - p0)
    d = q1 - q0
    s = np.clip(((x - q0) @ d) / max(d @ d, 1e-300), 0, 1)[:, None]
    return float(np.linalg.norm(x - (q0 + s * d), axis=1).min())


def test_close_segment_pairs_misses_no_pair_within_the_radius():
    rng = np.random.default_rng(3)
    n = 300
    a = rng.uniform(0, 4, (n, 3))
    b = a + rng.normal(scale=0.8, size=(n, 3))
    b[:10] = a[:10]  # points
    radius = 0.1
    i, j = close_segment_pairs(a, b, radius)
    assert np.all(i < j)
    key = i * n + j
    assert np.all(np.diff(key) > 0)  # unique, by i then j
    got = set(zip(i.tolist(), j.tolist()))
    near = {(x, y) for x in range(n) for y in range(x + 1, n)
            if segment_distance(a[x], b[x], a[y], b[y]) <= radius - 1e-3}
    assert len(near) > 30
    assert near <= got
    # and not much more: nothing beyond the search radius (radius + spacing = 2 radius)
    assert all(segment_distance(a[x], b[x], a[y], b[y]) <= 2 * radius + 1e-2 for x, y in got)
    # two sets: the pairs across them
    i2, j2 = close_segment_pairs(a[:150], b[:150], radius, a[150:], b[150:])
    got2 = set(zip(i2.tolist(), (j2 + 150).tolist()))
    assert {(x, y) for x, y in near if x < 150 <= y} <= got2


# ----------------------------------------------------------------- bounded memory
CHILD = textwrap.dedent("""
    import json, resource, sys, time
    limit = int(float(sys.argv[1]) * 1e9)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import numpy, scipy.spatial, scipy.sparse.csgraph  # these must import under the limit
    from towerskel.core.synthetic.noisy_raw import noisy_raw_graph
    from towerskel.core.clean import CleanParams, clean_lattice
    raw, cloud = noisy_raw_graph(int(sys.argv[2]), points_per_m=40.0)
    t0 = time.perf_counter()
    out = clean_lattice(raw, cloud, CleanParams(max_fit_points=10_000_000))
    from towerskel.core.budget import own_peak_mb  # this process's own peak, not the forking worker's
    print(json.dumps({"nodes": raw.n_nodes, "beams": raw.n_edges, "seconds": time.perf_counter() - t0,
                      "kept": out.meta["clean_stats"]["members_kept"], "edges": out.n_edges,
                      "peak_mb": own_peak_mb()}))
""")

#: address space of the child (GB): numpy and scipy import in 0.3 GB; the all-pairs joint steps
#: needed 4.9 GB resident for this graph (and failed with MemoryError under 3 GB)
CHILD_LIMIT_GB = 1.0


def test_noisy_raw_graph_of_15000_beams_cleans_in_seconds_under_1_gb():
    p = subprocess.run([sys.executable, "-c", CHILD, str(CHILD_LIMIT_GB), "15000"], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["beams"] == 15_000 and r["nodes"] >= 19_000
    assert r["kept"] > 10_000  # most of the noise becomes members: the joint steps see them all
    assert r["peak_mb"] < 1000
    assert r["seconds"] < 120  # about 10 s alone on the machine


# ----------------------------------------------------------------- the guard
def test_a_raw_graph_beyond_the_memory_limit_is_refused_in_one_line(monkeypatch):
    raw, cloud = noisy_raw_graph(2000, points_per_m=10.0)
    monkeypatch.setenv("TOWERSKEL_MEMORY_LIMIT_GB", "0.01")
    with pytest.raises(ParameterError) as e:
        clean_lattice(raw, cloud)
    msg = str(e.value)
    assert "\n" not in msg
    assert "2,000 beams" in msg and "limit 10 MB" in msg
    assert "higher threshold" in msg and "coarser resolution" in msg and "noise" in msg
    monkeypatch.setenv("TOWERSKEL_MEMORY_LIMIT_GB", "1")
    assert clean_lattice(raw, cloud).n_edges > 0


def test_members_crowding_beyond_the_memory_limit_are_refused(monkeypatch):
    # 3000 copies of one 2 m segment: nine million sample pairs
    a = np.zeros((3000, 3))
    b = np.tile([2.0, 0.0, 0.0], (3000, 1))
    monkeypatch.setenv("TOWERSKEL_MEMORY_LIMIT_GB", "0.05")
    with pytest.raises(TowerSkelError, match=r"^clean: 3,000 members crowd so closely .*\(limit 50 MB\)"):
        close_segment_pairs(a, b, 0.1, what="members")
    monkeypatch.setenv("TOWERSKEL_MEMORY_LIMIT_GB", "4")
    i, j = close_segment_pairs(a[:100], b[:100], 0.1, what="members")
    assert len(i) == 100 * 99 // 2


def test_the_clean_command_refuses_it_as_a_one_line_error(tmp_path, monkeypatch, capsys):
    from towerskel.core.cli import main
    from towerskel.core.export.text_format import write_lattice_text

    raw, _ = noisy_raw_graph(2000)
    path = write_lattice_text(raw, tmp_path / "raw.txt")
    monkeypatch.setenv("TOWERSKEL_MEMORY_LIMIT_GB", "0.01")
    assert main(["clean", "--raw", str(path), "-q", "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: clean: the raw graph has 2,000 beams") and err.count("\n") == 1, err
    assert not (tmp_path / "out" / "raw_clean.txt").exists()
