"""Points on hand-built appliance shapes as a drone survey samples them (the inventory's rule tests share it):
the faces of a box and the surface of a pipe, at ``RHO`` points per square metre with ``NOISE`` m of jitter."""

from __future__ import annotations

import numpy as np

NOISE = 0.015
RHO = 3000.0  # points per square metre, as on the towers' appliances at 2 M points


def box_points(rng, centre, size, axes=np.eye(3), rho=RHO, noise=NOISE, hole=None, caps=1.0):
    """Points on the six faces of a box (``size`` along the rows of ``axes``), jittered; ``hole``: (centre,
    radius) of a sphere whose points are left out (an occlusion); ``caps``: the share of the density on the two
    faces across the last axis (ends facing another item closely are barely seen)."""
    c, h, ax = np.asarray(centre, float), 0.5 * np.asarray(size, float), np.asarray(axes, float)
    out = []
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        n = max(int(rho * 4 * h[i] * h[j] * (caps if k == 2 else 1.0)), 1)
        for s in (-1, 1):
            u = rng.uniform(-1, 1, (n, 2))
            out.append(c + s * h[k] * ax[k] + np.outer(u[:, 0] * h[i], ax[i]) + np.outer(u[:, 1] * h[j], ax[j]))
    p = np.vstack(out)
    if hole is not None:
        p = p[np.linalg.norm(p - np.asarray(hole[0]), axis=1) > hole[1]]
    return p + rng.normal(0, noise, p.shape)


def pipe_points(rng, a, b, d, rho=RHO, noise=NOISE):
    """Points on the surface of a pipe of diameter ``d`` from ``a`` to ``b``, jittered (no end caps)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    L = np.linalg.norm(b - a)
    ax = (b - a) / L
    u = np.cross(ax, [0, 0, 1.0]) if abs(ax[2]) < 0.9 else np.cross(ax, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(ax, u)
    n = int(rho * np.pi * d * L)
    t, phi = rng.uniform(0, L, n), rng.uniform(0, 2 * np.pi, n)
    p = a + np.outer(t, ax) + 0.5 * d * (np.outer(np.cos(phi), u) + np.outer(np.sin(phi), v))
    return p + rng.normal(0, noise, p.shape)


def busy_tower_item(look: str, item_id: str, seed: int = 10, half: float = 1.5):
    """The generated busy tower (layout ``seed``, the ``look`` preset's cloud, 2 M points as in
    scripts/benchmark_appliances.py) cut to ``half`` metres about its appliance ``item_id``: the truth lattice, that
    item's truth record and the cropped points (at the truth's local origin)."""
    from dataclasses import replace

    from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
    from towerskel.core.synthetic.appliances import appliance_records
    from towerskel.core.synthetic.tower import CLOUD_FIELDS

    spec = get_preset("default", appliances="busy", appliance_seed=seed)
    look_spec = get_preset(look)
    truth = build_tower(replace(spec, **{f: getattr(look_spec, f) for f in CLOUD_FIELDS}))
    xyz = sample_cloud(truth, 2_000_000, seed=7).xyz_at(truth.offset)
    want = [w for w in appliance_records(truth) if w.id == item_id]
    assert len(want) == 1, item_id
    c = np.asarray(want[0].centre) - truth.offset
    return truth, want[0], xyz[np.all(np.abs(xyz - c) <= half, axis=1)]


def item_score(truth, crop, want, kind: str) -> dict:
    """The inventory of ``crop`` scored against the one truth record ``want``, for its type ``kind``."""
    from towerskel.core.inventory import score_inventory, take_inventory

    recs = take_inventory(truth, crop)["records"]
    return score_inventory([want], [r for r in recs if r.type == kind])[kind]
