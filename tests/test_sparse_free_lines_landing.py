"""A free brace's landings looked for only among the joints and members about the ray's reach
(``free_lines._about``) are those the whole lattice gives, to the last bit: the same joint or member, the same
distance and fraction -- on random lattices and rays, with rays passing through joints, along members and off
everything, and a lattice about a ray holding a single member or joint (a one-row product is worked out
otherwise than a row of a longer one)."""

from __future__ import annotations

import math

import numpy as np

from towerskel.core.sparse import backed, free_lines


def _landing_all(x, u, reach, arrays, tol):
    """The landing over every node and live edge (as the search looked before ``_about``)."""
    N, live, A, B, _, _ = arrays
    rel = N - x
    t = rel @ u
    side = np.linalg.norm(rel - np.outer(t, u), axis=1)
    ok = (t > -tol) & (t <= reach) & (side <= tol)
    best = (float(t[ok].min()), int(np.flatnonzero(ok)[np.argmin(t[ok])]), None, None) if ok.any() else None
    if len(live):
        s, f, hit = backed._seg_hits(x, u, reach, A, B, tol, lo=-tol)
        if hit.any():
            i = int(np.argmin(np.where(hit, s, np.inf)))
            if best is None or s[i] < best[0] - tol:
                best = (float(s[i]), None, int(live[i]), float(f[i]))
    return best


def _near_all(x, u, reach, arrays, near):
    N, live, A, B, _, _ = arrays
    rel = N - x
    t = rel @ u
    side = np.linalg.norm(rel - np.outer(t, u), axis=1)
    ok = (t > -near) & (t <= reach) & (side <= near)
    best = None
    if ok.any():
        k = int(np.flatnonzero(ok)[np.argmin(t[ok])])
        best = (float(t[k]), k, None, None, N[k])
    if len(live):
        s, f, hit = backed._seg_hits(x, u, reach, A, B, near, lo=-near)
        D = B - A
        crossing = np.abs(D @ u) <= math.cos(math.radians(free_lines.NEAR_ANGLE)) * np.maximum(
            np.linalg.norm(D, axis=1), 1e-12)
        hit &= crossing
        if hit.any():
            i = int(np.argmin(np.where(hit, s, np.inf)))
            if best is None or s[i] < best[0] - near:
                best = (float(s[i]), None, int(live[i]), float(f[i]), A[i] + f[i] * D[i])
    return best


def _same(a, b):
    if a is None or b is None:
        return a is None and b is None
    return all((p is None and q is None) or (p is not None and q is not None and np.array_equal(p, q))
               for p, q in zip(a, b)) and len(a) == len(b)


def _lattice(rng, n_nodes):
    nodes = [p for p in rng.uniform(-4, 4, size=(n_nodes, 3))]
    edges = [tuple(int(v) for v in rng.choice(n_nodes, 2, replace=False)) for _ in range(2 * n_nodes)]
    edges[1] = None  # an edge gone (split): left out of the live edges
    return nodes, edges


def test_landings_about_the_ray_are_those_of_the_whole_lattice():
    rng = np.random.default_rng(5)
    tol, reach = 0.15, 0.8
    landed = near_landed = 0
    for trial in range(60):
        nodes, edges = _lattice(rng, int(rng.integers(2, 40)))
        arrays = free_lines._arrays(nodes, edges)
        N, live, A, B, _, _ = arrays
        for _ in range(40):
            kind = rng.integers(3)
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            if kind == 0:  # towards a joint
                x = N[rng.integers(len(N))] - rng.uniform(0, reach) * u + rng.normal(scale=0.05, size=3)
            elif kind == 1:  # towards a point of a member
                j = rng.integers(len(live))
                x = A[j] + rng.uniform(0.1, 0.9) * (B[j] - A[j]) - rng.uniform(0, reach) * u
            else:
                x = rng.uniform(-5, 5, size=3)
            got = free_lines._landing(x, u, reach, arrays, tol)
            assert _same(got, _landing_all(x, u, reach, arrays, tol))
            landed += got is not None
            got = free_lines._near_landing(x, u, 2 * reach, arrays, 2 * tol)
            assert _same(got, _near_all(x, u, 2 * reach, arrays, 2 * tol))
            near_landed += got is not None
    assert landed > 200 and near_landed > 300  # the rays do meet the lattice, at joints and members


def test_a_lone_member_about_the_ray_is_measured_as_among_many():
    rng = np.random.default_rng(1)
    tol, reach = 0.15, 0.8
    for _ in range(200):
        far = [p for p in rng.uniform(20, 30, size=(6, 3))]
        a, b = rng.uniform(-1, 1, size=3), rng.uniform(-1, 1, size=3)
        nodes = far + [a, b]
        edges = [(0, 1), (2, 3), (4, 5), (6, 7)]
        arrays = free_lines._arrays(nodes, edges)
        kn, ke = free_lines._about(0.5 * (a + b), reach + tol, arrays)
        assert len(ke) >= 2 and 3 in ke  # the lone member near, with a row beside it
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        x = a + rng.uniform(0.2, 0.8) * (b - a) - 0.5 * reach * u
        assert _same(free_lines._landing(x, u, reach, arrays, tol), _landing_all(x, u, reach, arrays, tol))
