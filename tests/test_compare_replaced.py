"""A panel replaced by one of another size on the same mount is reported *replaced* -- not moved, re-aimed or
re-tilted (the earlier panel registers onto part of the larger one, and its "motion" read as a +5 degree re-tilt),
while an unchanged pair whose later inventory states other sizes (an occluded end, a merged neighbour) reports
nothing: the stated sizes alone decide nothing."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from compare_pairs import points_near, structural_mask_of
from towerskel.core.compare.align import Alignment
from towerskel.core.compare.appliances import REPLACED_M, Frame, compare_appliances
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.appliances import appliance_records
from towerskel.core.synthetic.deform import plant_changes

N = 2_000_000  # the whole tower's points; only those about the appliances are kept


def _replace_plan():
    spec = importlib.util.spec_from_file_location(
        "benchmark_compare", Path(__file__).resolve().parents[1] / "scripts" / "benchmark_compare.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.replace_plan


@pytest.fixture(scope="module")
def scene():
    truth = build_tower(get_preset("default", appliances="light", appliance_seed=3))
    swap = _replace_plan()(truth, np.random.default_rng([3, 8]))
    replaced = plant_changes(truth, swap)
    old = next(r for r in appliance_records(truth) if r.id == swap[0]["appliance"])
    recs = {name: [r for r in appliance_records(t) if r.extra.get("sampled_as") != "member"]
            for name, t in (("earlier", truth), ("replaced", replaced))}
    new = next(r for r in recs["replaced"] if r.id == replaced.meta["planted_changes"][-1]["appliance"])
    centres = np.array([r.centre for r in recs["earlier"] + [new]]) - truth.offset

    def near_appliances(cloud):
        return points_near(cloud, truth.offset, centres, 1.8)

    structural = structural_mask_of(truth)

    clouds = {"earlier": near_appliances(sample_cloud(truth, N, seed=61)),
              "replaced": near_appliances(sample_cloud(replaced, int(0.8 * N), seed=62, noise=0.02)),
              "same": near_appliances(sample_cloud(truth, int(0.8 * N), seed=63, noise=0.02))}
    align = Alignment(cov=np.diag([1e-6] * 3 + [1e-9] * 3), sigma0=0.0015, pairs=80)
    return dict(truth=truth, recs=recs, old=old, new=new, clouds=clouds, structural=structural, align=align)


def _compare(scene, earlier, later, recs_a, recs_b):
    return compare_appliances(recs_a, recs_b, Frame(scene["clouds"][earlier]), Frame(scene["clouds"][later]),
                              scene["truth"].offset, scene["align"], structural=scene["structural"], tol=0.05)


def test_the_replacement_plan_is_another_size_on_the_same_mount(scene):
    old, new = scene["old"], scene["new"]
    assert abs(new.length_m - old.length_m) == pytest.approx(0.5)
    bottom = lambda r: np.asarray(r.centre) - 0.5 * r.length_m * np.asarray(r.up)  # noqa: E731
    assert np.linalg.norm(bottom(new) - bottom(old)) < 0.05
    assert 2.0 <= abs(new.tilt_deg - old.tilt_deg) <= 4.0


def test_a_longer_panel_on_the_same_mount_is_replaced_not_re_tilted(scene):
    old, new = scene["old"], scene["new"]
    assert new.length_m > old.length_m  # the plan lengthens a panel of 1.6 m or less (the layout's are 1.3 m)
    out = _compare(scene, "earlier", "replaced", scene["recs"]["earlier"], scene["recs"]["replaced"])
    rows = {r["id"]: r for r in out["rows"]}
    row = rows[old.id]
    assert row["change"] == "replaced", row  # without the rule: 're-tilted'
    assert row["later_id"] and row["earlier_id"]  # the two inventories' items, paired
    assert row["length_change_m"] == pytest.approx(0.5, abs=0.2), row
    assert row["later_found_share"] < 0.85  # the earlier cloud shows only part of the later body
    # what its registration onto the other one read (a re-tilt) is said, not reported as its change
    assert row["note"].startswith("another panel on its mount") and "re-tilted" in row["note"], row["note"]
    others = [r for r in out["rows"] if r["id"] != old.id and r["change"]]
    assert not others, others


def test_unchanged_items_with_other_stated_sizes_are_not_replaced(scene):
    """The later inventory states each item 30 % shorter, its box shifted to one end (an occluded end), or 30 %
    longer (a neighbour merged): the clouds show the same bodies, so nothing changed."""
    later = []
    for k, r in enumerate(scene["recs"]["earlier"]):
        f = 0.7 if k % 2 else 1.3
        dL = (f - 1.0) * r.length_m
        later.append(r.with_(length_m=f * r.length_m,
                             centre=tuple(np.asarray(r.centre) + 0.5 * dL * np.asarray(r.up)), id=""))
    out = _compare(scene, "earlier", "same", scene["recs"]["earlier"], later)
    changed = [r for r in out["rows"] if r["change"]]
    assert not changed, changed
    measured = [r for r in out["rows"] if "length_change_m" in r]
    assert len(measured) >= len(later) - 1
    assert max(abs(r["length_change_m"]) for r in measured) < REPLACED_M


def test_a_shorter_panel_on_the_same_mount_is_replaced_not_moved(scene):
    """The same pair the other way round (1.8 m -> 1.3 m): the earlier, longer body registers whole, slid 0.45 m
    along its length onto the shorter panel and the unit below it, and turned (read moved + re-tilted, both
    bodies registering onto the other on over 85 % of their points); moved where it registered it runs past the
    later body's seen end by as much -- another body, not one moved."""
    old, new = scene["new"], scene["old"]  # earlier: the longer panel, later: the shorter one on its mount
    assert new.length_m < old.length_m
    out = _compare(scene, "replaced", "earlier", scene["recs"]["replaced"], scene["recs"]["earlier"])
    row = next(r for r in out["rows"] if r["earlier_id"] == old.id)
    assert row["change"] == "replaced", row  # without the overhang rule: 'moved, re-tilted'
    assert row["found_share"] >= 0.85 and row["later_found_share"] >= 0.85, row  # the older tests do not hold
    assert abs(row["move_along_length_m"]) >= REPLACED_M, row
    assert row["length_change_m"] == pytest.approx(-0.5, abs=0.2), row
    assert row["length_overhang_m"] >= REPLACED_M, row
    assert "moved" in row["note"] and "re-tilted" in row["note"], row["note"]
    assert not [r for r in out["rows"] if r is not row and r["change"] == "replaced"]


def test_an_overhang_with_a_move_alone_is_no_replacement():
    """A move alone whose moved body overhangs the later span (its end lost into the unit below's box) stays a
    move: tall-slender blurred 3's planted 0.31 m move of the cached pairs (its row's figures)."""
    from towerskel.core.compare.appliances import _replaced

    row = {"length_change_m": -0.301, "earlier_size_m": [1.399, 0.332, 0.127], "later_size_m": [1.114, 0.348, 0.173],
           "found_share": 0.968, "later_found_share": 0.997, "move_along_length_m": -0.307, "length_overhang_m": 0.307}
    assert not _replaced(row, ["moved"])
    assert _replaced(row, ["moved", "re-tilted"])
