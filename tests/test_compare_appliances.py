"""The appliances' comparison on generated clouds of a tower's appliances: a panel moved 0.3 m, another re-aimed
5 degrees and a dish added are found -- the moved and re-aimed ones in the later cloud itself, which no
inventory record points to -- and an unchanged pair reports nothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from compare_pairs import points_near, structural_mask_of
from towerskel.core.compare.align import Alignment
from towerskel.core.compare.appliances import Frame, compare_appliances
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.appliances import appliance_records
from towerskel.core.synthetic.deform import plant_changes

N = 6_200_000  # the whole tower's points (the benchmark's size); only those about the appliances are kept


@pytest.fixture(scope="module")
def scene():
    truth = build_tower(get_preset("default", appliances="light", appliance_seed=3))
    recs = [r for r in appliance_records(truth) if r.extra.get("sampled_as") != "member"]
    panels = [r for r in recs if r.type == "panel"]
    dish = next(r for r in recs if r.type == "dish")
    new = dish.with_(centre=tuple(np.asarray(dish.centre) - [0.0, 0.0, 4.0]), length_m=0.6, width_m=0.6,
                     depth_m=0.25, id="")
    changed = plant_changes(truth, [{"kind": "move", "appliance": panels[0].id, "delta": (0.0, 0.0, 0.3)},
                                    {"kind": "turn", "appliance": panels[1].id, "azimuth_deg": 5.0},
                                    {"kind": "add", "record": new}])
    added = [r for r in appliance_records(changed) if r.id == changed.meta["planted_changes"][-1]["appliance"]]
    centres = np.array([r.centre for r in recs] + [new.centre]) - truth.offset

    def near_appliances(cloud):
        return points_near(cloud, truth.offset, centres, 1.6)

    structural = structural_mask_of(truth)

    earlier = near_appliances(sample_cloud(truth, N, seed=51))
    later = {"changed": near_appliances(sample_cloud(changed, int(0.8 * N), seed=52, noise=0.02)),
             "same": near_appliances(sample_cloud(truth, int(0.8 * N), seed=53, noise=0.02))}
    align = Alignment(cov=np.diag([1e-6] * 3 + [1e-9] * 3), sigma0=0.0015, pairs=80)
    return dict(truth=truth, recs=recs, panels=panels, added=added, earlier=earlier, later=later,
                structural=structural, align=align)


def _compare(scene, which, later_records):
    return compare_appliances(scene["recs"], later_records, Frame(scene["earlier"]), Frame(scene["later"][which]),
                              scene["truth"].offset, scene["align"], structural=scene["structural"], tol=0.05)


def test_moved_reaimed_and_added_are_found(scene):
    out = _compare(scene, "changed", scene["added"])
    rows = {r["id"]: r for r in out["rows"]}
    moved, turned = scene["panels"][0].id, scene["panels"][1].id
    assert rows[moved]["change"] == "moved", rows[moved]
    assert rows[moved]["move_along_length_m"] == pytest.approx(0.3, abs=0.03)  # up its pipe
    assert "re-aimed" in rows[turned]["change"], rows[turned]
    assert rows[turned]["azimuth_change_deg"] == pytest.approx(5.0, abs=1.0)  # turned 5 degrees clockwise
    new = [r for r in out["rows"] if r["change"] == "added"]
    assert len(new) == 1 and new[0]["type"] == "dish"
    others = [r for r in out["rows"] if r["id"] not in (moved, turned) and r["change"] not in ("", "added")]
    assert not others, others
    assert all(r["state"] == "measured" for r in out["rows"])


def test_unchanged_appliances_report_nothing(scene):
    out = _compare(scene, "same", [])
    assert [r for r in out["rows"] if r["change"]] == []
    assert sum(r["state"] == "measured" for r in out["rows"]) >= len(scene["recs"]) - 1
    assert out["k"] > 3.0


def test_a_reaimed_panel_partly_hidden_in_the_later_cloud_is_found_on_its_front_face(scene):
    # the lower quarter of the turned panel is not in the later cloud (occluded): too few of its points register
    # to measure its motion, but its front face still shows the turn
    turned = scene["panels"][1]
    ax, half = turned.axes(), 0.5 * np.array(turned.size)
    later = scene["later"]["changed"]
    q = (later - (np.asarray(turned.centre) - scene["truth"].offset)) @ ax.T
    hidden = np.all(np.abs(q) <= half + 0.1, axis=1) & (q[:, 0] < -0.5 * half[0])
    scene = dict(scene, later=dict(scene["later"], hidden=later[~hidden]))
    out = _compare(scene, "hidden", scene["added"])
    row = {r["id"]: r for r in out["rows"]}[turned.id]
    assert row["found_share"] < 0.85 and "front face" in row["note"], row
    assert "re-aimed" in row["change"] and row["azimuth_change_deg"] == pytest.approx(5.0, abs=1.0), row
    assert "move_m" not in row  # its motion is not measured


def _panel_cloud(rng, centre, axes, size, noise, n=20_000):
    """Points on the surface of a box (rows of ``axes``: length, width, depth) with a pipe behind it, blurred."""
    L, W, D = size
    u = rng.uniform(-0.5, 0.5, (n, 3)) * [L, W, D]
    face = rng.choice(3, n, p=np.array([W * D, L * D, L * W]) / (W * D + L * D + L * W))
    side = rng.choice([-0.5, 0.5], n)
    u[np.arange(n), face] = side * np.array([L, W, D])[face]
    pipe = np.c_[rng.uniform(-0.6, 0.6, n // 4) * L, 0.04 * np.cos(t := rng.uniform(0, 2 * np.pi, n // 4)),
                 -0.5 * D - 0.08 + 0.04 * np.sin(t)]
    q = np.vstack([u, pipe])
    return centre + q @ axes + rng.normal(0.0, noise, (len(q), 3))


def test_a_long_panel_moved_down_its_pipe_is_moved_not_slid():
    """A 2.6 m panel moved 0.3 m down its pipe (the pipe behind it stays): where it was, 88-90 % of its points still
    find a later point, so a move must find less than the fixed 10 % more to count (half of the 12 % such a move
    leaves where the body was); before, its registration was taken for a slide along its own length."""
    from towerskel.core.compare.appliances import _register
    from towerskel.core.inventory.record import ApplianceRecord

    size = (2.6, 0.45, 0.18)
    up, b = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    axes = np.array([up, np.cross(up, b), b])
    centre = np.array([0.0, 0.0, 30.0])
    rec = ApplianceRecord(type="panel", centre=tuple(centre), length_m=size[0], width_m=size[1], depth_m=size[2],
                          up=tuple(up), boresight=tuple(b))
    none = lambda p: np.zeros(len(p), dtype=bool)  # noqa: E731
    for seed in range(3):
        rng = np.random.default_rng(seed)
        earlier = _panel_cloud(rng, centre, axes, size, 0.015, 12_000)
        later = _panel_cloud(rng, centre - [0.0, 0.0, 0.3], axes, size, 0.015, 9_000)
        # the pipe stays: the later cloud keeps the earlier pipe's points beside the moved panel's
        q = (earlier - centre) @ axes.T
        later = np.vstack([later, earlier[q[:, 2] < -0.5 * size[2] - 0.03]])
        reg = _register(rec, Frame(earlier), Frame(later), np.zeros(3), none, 0.05)
        assert not reg["ambiguous"] and reg["t"] @ axes[0] == pytest.approx(-0.3, abs=0.02), (seed, reg["t"])
        assert reg["unmoved_share"] > 0.85
        same = _register(rec, Frame(earlier), Frame(_panel_cloud(rng, centre, axes, size, 0.015, 9_000)), np.zeros(3),
                         none, 0.05)
        assert np.linalg.norm(same["t"]) < 0.02


def _box_cloud(rng, centre, size, noise, n, drop_face=None):
    """Points on the surface of an axis-aligned box (length along z, width along x, depth along y), blurred;
    ``drop_face``: the depth faces ('front' +y) the scan did not see."""
    W, D, L = size[1], size[2], size[0]
    u = rng.uniform(-0.5, 0.5, (n, 3)) * [W, D, L]
    face = rng.choice(3, n, p=np.array([D * L, W * L, W * D]) / (D * L + W * L + W * D))
    side = rng.choice([-0.5, 0.5], n)
    u[np.arange(n), face] = side * np.array([W, D, L])[face]
    if drop_face == "front":
        u = u[~((face == 1) & (side > 0))]
    return centre + u + rng.normal(0.0, noise, u.shape)


def test_a_unit_still_where_it_was_does_not_jump_onto_the_body_above_it():
    """A radio unit 0.4 m long, unchanged, with a body of its size 0.45 m above it that neither inventory holds
    (a clamp block, a unit both missed), the later scan not seeing the unit's front: from a start shifted 0.45 m
    up its length, the registration finds the body above whole and more of it than of the half-seen unit where
    it was -- a 45 cm 'move' (the false moves of benchmark_compare's unchanged pairs).  A start leaving less than
    half of the body over where it was is a jump, not a slide, and is not tried; a unit truly moved up by
    0.45 m is still found, from where the later inventory found it."""
    from towerskel.core.compare.appliances import _register
    from towerskel.core.inventory.record import ApplianceRecord

    size = (0.4, 0.3, 0.14)
    up, b = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    centre = np.array([0.0, 0.0, 30.0])
    above = centre + [0.0, 0.0, 0.45]
    rec = ApplianceRecord(type="rru", centre=tuple(centre), length_m=size[0], width_m=size[1], depth_m=size[2],
                          up=tuple(up), boresight=tuple(b))
    none = lambda p: np.zeros(len(p), dtype=bool)  # noqa: E731
    for seed in range(3):
        rng = np.random.default_rng(seed)
        earlier = np.vstack([_box_cloud(rng, centre, size, 0.01, 4000), _box_cloud(rng, above, size, 0.01, 4000)])
        later = np.vstack([_box_cloud(rng, centre, size, 0.01, 3000, drop_face="front"),
                           _box_cloud(rng, above, size, 0.01, 3000)])
        same = _register(rec, Frame(earlier), Frame(later), np.zeros(3), none, 0.05)
        assert np.linalg.norm(same["t"]) < 0.05, (seed, same["t"], same["share"], same["unmoved_share"])
        # truly moved up 0.45 m, its old place empty, the later inventory finding it there
        moved = _box_cloud(rng, above, size, 0.01, 3000)
        reg = _register(rec, Frame(earlier[:4000]), Frame(moved), np.zeros(3), none, 0.05,
                        partner_shift=above - centre)
        assert reg["t"][2] == pytest.approx(0.45, abs=0.03) and not reg["ambiguous"], (seed, reg["t"])


def test_a_panel_whose_top_the_later_scan_missed_does_not_slide_down_over_the_gap():
    """A 1.36 m panel, unchanged, 0.16 m above a radio unit, the later scan missing its upper 0.2 m (an occluder):
    slid 0.3 m down its pipe, over the gap and into the unit's box (whose points are left out), the fit finds
    more of it than where it was -- a 15-30 cm 'move' (the default drone pair's false 14.9 cm slide of P01).  A
    body moved along its length runs past where its end was in the later cloud; this one's lower end is where it
    was, so it is measured unmoved.  The panel truly moved 0.3 m down is still moved."""
    from towerskel.core.compare.appliances import _register
    from towerskel.core.inventory.record import ApplianceRecord

    size, usize = (1.36, 0.31, 0.10), (0.44, 0.28, 0.12)
    up, b = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    axes = np.array([up, np.cross(up, b), b])
    centre = np.array([0.0, 0.0, 30.0])
    below = centre - [0.0, 0.0, 0.5 * size[0] + 0.16 + 0.5 * usize[0]]
    rec = ApplianceRecord(type="panel", centre=tuple(centre), length_m=size[0], width_m=size[1], depth_m=size[2],
                          up=tuple(up), boresight=tuple(b))
    unit = ApplianceRecord(type="rru", centre=tuple(below), length_m=usize[0], width_m=usize[1], depth_m=usize[2],
                           up=tuple(up), boresight=tuple(b))
    none = lambda p: np.zeros(len(p), dtype=bool)  # noqa: E731
    for seed in range(3):
        rng = np.random.default_rng(seed)

        def scan(at, n, hide_top=0.0):
            p = _panel_cloud(rng, at, axes, size, 0.015, n)
            p = p[p[:, 2] < at[2] + 0.5 * size[0] - hide_top]
            return np.vstack([p, _box_cloud(rng, below, usize, 0.015, n // 4)])

        earlier, hidden, lower = scan(centre, 12_000), scan(centre, 9000, 0.2), scan(centre - [0.0, 0.0, 0.3], 9000)
        same = _register(rec, Frame(earlier), Frame(hidden), np.zeros(3), none, 0.05, others=[unit])
        assert same["unbacked"] and abs(same["t"] @ up) > 0.1, (seed, same["t"])  # the slide, kept for _decide
        moved = _register(rec, Frame(earlier), Frame(lower), np.zeros(3), none, 0.05, others=[unit])
        assert moved["t"] @ up == pytest.approx(-0.3, abs=0.02) and not moved["unbacked"], (seed, moved["t"])
        align = Alignment(cov=np.diag([1e-6] * 3 + [1e-9] * 3), sigma0=0.0015, pairs=80)
        for later, change in ((hidden, ""), (lower, "moved")):
            out = compare_appliances([rec, unit], [], Frame(earlier), Frame(later), np.zeros(3), align,
                                     structural=none, tol=0.05)
            row = next(r for r in out["rows"] if r["type"] == "panel")
            assert row["change"] == change and "_slid" not in row, (seed, row)
            assert row["move_m"] < 0.02 if not change else row["move_along_length_m"] == pytest.approx(-0.3, abs=0.02)


def _measured(items):
    """(row, z) of registered items as compare_appliances measures them: (id, type, move in m, z of each kind)."""
    return [({"id": i, "type": t, "move_m": m}, z) for i, t, m, z in items]


def test_two_changed_panels_of_three_do_not_set_their_own_level():
    """The default tower's drone pair, seed 1 (the cached benchmark's figures): of its three panels one moved
    0.25 m (planted) and one slid a false 0.149 m along its length.  The median of the three is the slide's own
    change (a factor of 77.6), which hid the move; calibrated on the items it reads unchanged, the move is
    reported and the slide, against the quiet panel's scatter and its own, is not."""
    from towerskel.core.compare.appliances import _calibration, _decide
    measured = _measured([("P01", "panel", 0.149, {"move": 119.33, "azimuth": 0.92, "tilt": 0.06}),
                          ("P02", "panel", 0.248, {"move": 202.0, "azimuth": 0.65, "tilt": 0.97}),
                          ("P03", "panel", 0.008, {"move": 6.33, "azimuth": 1.69, "tilt": 12.54}),
                          ("R01", "rru", 0.004, {"move": 2.64}), ("R02", "rru", 0.005, {"move": 3.92}),
                          ("R03", "rru", 0.001, {"move": 1.05}), ("O01", "omni", 0.006, {"move": 4.96})])
    k = math.sqrt(2.0 * math.log(3 * len(measured) / 0.01))
    cal = _calibration(measured, k)
    _decide(measured, k, cal, tol=0.05)
    rows = {r["id"]: r for r, _ in measured}
    assert rows["P02"]["change"] == "moved", cal
    assert rows["P01"]["change"] == "", cal
    assert rows["P03"]["change"] == "re-tilted", cal  # a false re-tilt of the pair before and after the rule
    assert cal["panel"]["move"] < 202.0 / k  # not the slide's own change over the Gaussian median (77.6)
    assert all(not r["change"] for i, r in rows.items() if i[0] in "RO")


def test_a_reaimed_panel_of_three_does_not_hide_behind_another_one_s_scatter():
    """The triangular tower's drone pair, seed 0: the panel turned 5 degrees reads 8.2 of its errors, another
    panel 2.4 (it reads 2.4 in the unchanged pair too), the third (moved 0.3 m, planted) 0.0.  The median of the three (2.4: a factor of
    3.5, the level 13.7 errors) hid the turn; left out against the other two, it is re-aimed and they are not."""
    from towerskel.core.compare.appliances import _calibration, _decide
    measured = _measured([("P01", "panel", 0.004, {"move": 2.67, "azimuth": 2.39, "tilt": 1.54}),
                          ("P02", "panel", 0.297, {"move": 212.04, "azimuth": 0.01, "tilt": 2.55}),
                          ("P03", "panel", 0.002, {"move": 1.29, "azimuth": 8.16, "tilt": 0.29}),
                          ("R01", "rru", 0.002, {"move": 1.28}), ("R02", "rru", 0.003, {"move": 2.15}),
                          ("R03", "rru", 0.002, {"move": 1.29})])
    k = math.sqrt(2.0 * math.log(3 * len(measured) / 0.01))
    cal = _calibration(measured, k)
    _decide(measured, k, cal, tol=0.05)
    changes = {r["id"]: r["change"] for r, _ in measured}
    assert changes == {"P01": "", "P02": "moved", "P03": "re-aimed", "R01": "", "R02": "", "R03": ""}, cal
