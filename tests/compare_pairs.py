"""The generated survey pair the comparison's tests share: the default tower with light appliances, and a later
survey of it with its first panel moved 0.3 m up (fewer points, more noise)."""

from __future__ import annotations

from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.deform import plant_changes


def moved_panel_pair(n: int, seeds: tuple[int, int]):
    """(earlier cloud, later cloud) of ``n`` and ``0.8 n`` points, sampled with ``seeds``."""
    truth = build_tower(get_preset("default", appliances="light", appliance_seed=0))
    panels = [d for d in truth.meta["appliances"] if d["type"] == "panel"]
    changed = plant_changes(truth, [{"kind": "move", "appliance": panels[0]["id"], "delta": (0.0, 0.0, 0.3)}])
    return (sample_cloud(truth, n, seed=seeds[0], source="earlier"),
            sample_cloud(changed, int(0.8 * n), seed=seeds[1], noise=0.02, source="later"))


def points_near(cloud, offset, centres, reach: float):
    """``cloud``'s points (in the frame of ``offset``) within ``reach`` (m, per axis) of any of ``centres``
    (that frame's): the appliances' neighbourhoods, so an appliance test registers on a small cloud."""
    import numpy as np

    xyz = cloud.xyz_at(offset)
    keep = np.zeros(len(xyz), dtype=bool)
    for c in centres:
        keep |= np.all(np.abs(xyz - c) <= reach, axis=1)
    return xyz[keep]


def structural_mask_of(truth):
    """A function of points (truth's local frame) -> True where a point lies on one of truth's structural
    members (within 0.15 m of its chord): what the comparison leaves out of an appliance's points."""
    import numpy as np

    from towerskel.core.compare.evidence import ChordGrid, Chords
    from towerskel.core.compare.members import structural_edges

    st = structural_edges(truth)
    grid = ChordGrid(Chords(truth.nodes[truth.edges[st, 0]], truth.nodes[truth.edges[st, 1]]), 0.15)

    def structural(p):
        mask = np.zeros(len(p), dtype=bool)
        mask[grid.assign(p)[0]] = True
        return mask

    return structural
