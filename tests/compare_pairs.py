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
