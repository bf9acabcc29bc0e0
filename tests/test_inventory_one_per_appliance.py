"""One appliance found twice is one item (:func:`detect.one_per_appliance`): two items of the same type facing the same
way whose centres lie closer than half the narrower one's width are one appliance measured twice, the one on more
points kept; two real ones side by side (they cannot overlap, so their centres lie a width or more apart) stay.

* the generated light tower (layout seed 1, 1 M points, cloud seed 1: ``towerskel generate --appliances light --seed
  1 --points 1e6``), the cloud cut to 1 m about its one 0.6 m radome dish: found as a disc and again as the box of its
  cover and shroud's back (0.10 m apart, both facing 165 degrees), a false "installed but not declared" in the
  contract check; one dish, within 5 cm of its truth;
* hand-made items: dishes and radio units side by side as the busy and random layouts mount them (radio units 0.36 m
  apart, 0.32 m wide; dishes touching) stay, and so do items of another type or facing another way."""

from __future__ import annotations

import numpy as np

from towerskel.core.inventory import detect as D

AXES = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # length up, width along y, boresight +x


def _item(kind: str, centre, size, points=2000, axes=AXES) -> D.Found:
    return D.Found(kind, np.asarray(centre, float), np.asarray(axes, float), np.asarray(size, float), points, 0.9, 2)


def test_the_light_towers_radome_dish_is_one_dish():
    from towerskel.core.inventory import take_inventory
    from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
    from towerskel.core.synthetic.appliances import appliance_records

    truth = build_tower(get_preset("default", appliances="light", appliance_seed=1))
    xyz = sample_cloud(truth, 1_000_000, seed=1).xyz_at(truth.offset)
    (want,) = [w for w in appliance_records(truth) if w.type == "dish"]
    c = np.asarray(want.centre) - truth.offset
    crop = xyz[np.all(np.abs(xyz - c) <= 1.0, axis=1)]
    dishes = [r for r in take_inventory(truth, crop)["records"] if r.type == "dish"]
    assert len(dishes) == 1
    assert np.linalg.norm(np.subtract(dishes[0].centre, want.centre)) < 0.05


def test_one_dish_measured_twice_is_one_the_one_on_more_points_kept():
    disc = _item("dish", (0.0, 0.0, 0.0), (0.6, 0.6, 0.22), points=2000)
    box = _item("dish", (-0.03, 0.1, 0.0), (0.6, 0.6, 0.13), points=1200)
    for items in ([disc, box], [box, disc]):
        kept = D.one_per_appliance(items)
        assert len(kept) == 1 and kept[0] is disc


def test_appliances_side_by_side_another_type_or_facing_away_stay():
    units = [_item("rru", (0.0, y, 0.0), (0.5, 0.32, 0.16)) for y in (0.0, 0.36)]  # busy layout seed 13
    assert len(D.one_per_appliance(units)) == 2
    dishes = [_item("dish", (0.0, y, 0.0), (0.6, 0.6, 0.2)) for y in (0.0, 0.6)]  # touching rims
    assert len(D.one_per_appliance(dishes)) == 2
    unit_behind = [_item("panel", (0.0, 0.0, 0.0), (1.4, 0.3, 0.1)), _item("rru", (-0.1, 0.0, 0.0), (0.5, 0.3, 0.15))]
    assert len(D.one_per_appliance(unit_behind)) == 2
    turned = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # facing -y: another direction
    back_to_back = [_item("dish", (0.0, 0.0, 0.0), (0.6, 0.6, 0.2)),
                    _item("dish", (0.0, -0.1, 0.0), (0.6, 0.6, 0.2), axes=turned)]
    assert len(D.one_per_appliance(back_to_back)) == 2
