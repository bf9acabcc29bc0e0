"""A platform's panel in one piece with its pipe and the radio unit behind it (:func:`detect._piece_frames`): the
piece is deeper, panel to unit, than the panel is wide, so its own frame takes that depth for its width; measured
first turned about its length so that its depth points away from the tower, it is the panel."""

from __future__ import annotations

from appliance_points import busy_tower_item, item_score

from towerskel.core.inventory import detect as D


def test_a_platform_panel_with_its_unit_behind_is_found_facing_away(monkeypatch):
    """The generated busy tower (layout seed 10, the noisy preset's cloud, 2 M points as in
    scripts/benchmark_appliances.py), the cloud cut to 1.5 m about the 1.0 m platform panel P13 with its radio unit
    behind: the panel found within 5 cm of its centre, 10 % of its size and 6 degrees; in the pieces' own frames only
    it is missed."""
    truth, want, crop = busy_tower_item("noisy", "P13")
    assert want.type == "panel" and want.length_m == 1.0 and "platform" in str(want.mount_ref)

    def found():
        return item_score(truth, crop, want, "panel")

    s = found()
    assert s["matched"] == 1 and s["centre_m_max"] <= 0.05 and s["size_rel_max"] <= 0.10, s
    assert s["azimuth_deg_max"] <= 6.0 and s["tilt_deg_max"] <= 6.0, s
    with monkeypatch.context() as mp:
        mp.setattr(D, "_piece_frames", lambda box, outward: [box])
        assert found()["matched"] == 0
