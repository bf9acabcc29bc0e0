"""A family of random towers: the shapes real lattice towers have, drawn from a seed.

:func:`random_spec` draws a tower's geometry -- height 20-60 m, section
(square, rectangular or triangular), base width growing with the height,
taper, level count, bracing (X, K, single diagonal or a mix per face),
member profile and sizes, pole, antennas, ladder, orientation -- and keeps
the cloud options of the spec it starts from (a preset), so any preset's
look can be put on any shape, and its crossings (:mod:`.crossings`: with a
preset such as ``bolted-x`` the X panels' crossings are drawn by the seed).
The same seed gives the same tower.

:func:`x_tower_spec` draws from a narrower family: towers with X bracing in
tapered faces, the crossings of real towers (diagonals bolted back to back,
one cut at the crossing, a horizontal or a redundant member through it),
taper ratios, panel heights and angle widths (50-150 mm) of their own.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import ParameterError
from .crossings import CROSSING_FIELDS, has_variety
from .tower import BRACINGS, CLOUD_FIELDS, TowerSpec

#: Mixed into the seed so that a tower's shape and its cloud (drawn with the same seed) are independent.
_SHAPE_STREAM = 0x746F776572


def random_spec(seed: int, base: TowerSpec | None = None) -> TowerSpec:
    """A random tower; cloud options (and the georeferencing) from ``base`` (default: the defaults)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be a whole number >= 0, got {seed!r}")
    base = base or TowerSpec()
    rng = np.random.default_rng([int(seed), _SHAPE_STREAM])
    height = round(float(rng.uniform(20.0, 60.0)), 1)
    section = str(rng.choice(["square", "rectangular", "triangular"], p=[0.45, 0.2, 0.35]))
    width = round(float(np.clip(height * rng.uniform(0.09, 0.18), 2.0, 10.0)), 2)
    depth = round(width * float(rng.uniform(0.8, 0.95)), 2) if section == "rectangular" else width
    top = round(float(min(rng.uniform(1.0, 2.4), 0.8 * min(width, depth))), 2)
    n_levels = int(np.clip(round(height / rng.uniform(1.6, 3.6)), 4, 30))
    straight = int(round(n_levels * rng.uniform(0.0, 0.5)))
    taper = n_levels - straight
    share = round(float(rng.uniform(0.5, 0.8)), 2)
    pick = rng.random()
    if pick < 0.1:  # a different pattern per face
        n_faces = 3 if section == "triangular" else 4
        bracing: str | tuple[str, ...] = tuple(str(b) for b in rng.choice(BRACINGS, n_faces))
    else:
        bracing = str(rng.choice(BRACINGS, p=[0.55, 0.28, 0.17]))
    profile = str(rng.choice(["angle", "round", "box"], p=[0.7, 0.2, 0.1]))
    leg = round(float(np.clip(0.05 + 0.0025 * height + rng.uniform(-0.01, 0.02), 0.06, 0.25)), 3)
    brace = round(float(np.clip(0.4 * leg + rng.uniform(0.0, 0.02), 0.04, 0.10)), 3)
    pole = bool(rng.random() < 0.7)
    ladder = bool(rng.random() < 0.8)
    spec = TowerSpec(
        height=height, base=(width, depth), top=(top, top), taper_levels=taper, straight_levels=straight,
        taper_height_share=share, section=section, bracing=bracing,
        horizontals=bool(rng.random() < 0.9 or bracing == "K"), base_horizontals=bool(rng.random() < 0.3),
        leg_width=(leg, round(leg * float(rng.uniform(0.6, 0.9)), 3)), diagonal_width=brace,
        horizontal_width=round(brace * float(rng.uniform(0.9, 1.2)), 3), plan_width=round(brace * 0.85, 3),
        profile=profile, pole=pole, pole_length=round(float(rng.uniform(1.5, 5.0)), 1),
        arms=int(rng.choice([0, 3, 3, 4, 6])), ladder=ladder, azimuth_deg=round(float(rng.uniform(0, 360)), 1),
        tilt_deg=round(float(rng.uniform(0.0, 2.0)), 2) if rng.random() < 0.2 else 0.0,
        tilt_azimuth_deg=round(float(rng.uniform(0, 360)), 1), origin=base.origin,
    )
    spec = replace(spec, **{name: getattr(base, name) for name in CLOUD_FIELDS + CROSSING_FIELDS})
    return replace(spec, crossing_seed=int(seed)) if has_variety(base) else spec


#: Mixed into the seed of :func:`x_tower_spec` (a family of its own: not the shapes of :func:`random_spec`).
_X_STREAM = 0x78746F776572


def x_tower_spec(seed: int, base: TowerSpec | None = None) -> TowerSpec:
    """A random tower with X bracing in tapered faces and the crossings of real towers; cloud options
    (and the georeferencing) from ``base`` (default: the defaults).

    Height 20-60 m; square, rectangular or triangular; the base 10-20 % of the height wide, the top
    1-2.5 m and at most 60 % of the base (taper ratios 1.7-6); panels 1.5-4 m high, up to 40 % of the
    levels straight at the top; angle sections throughout, legs 8-25 cm, diagonals 7-15 cm at the base
    to 5-9 cm at the top; 40-90 % of the X panels with their diagonals bolted back to back, up to
    60 % of the rest with one diagonal cut at the crossing, up to a quarter with a horizontal and up to
    a quarter with a redundant member through the crossing (:mod:`.crossings`, drawn by the seed)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be a whole number >= 0, got {seed!r}")
    base = base or TowerSpec()
    rng = np.random.default_rng([int(seed), _X_STREAM])
    height = round(float(rng.uniform(20.0, 60.0)), 1)
    section = str(rng.choice(["square", "rectangular", "triangular"], p=[0.5, 0.2, 0.3]))
    width = round(float(np.clip(height * rng.uniform(0.10, 0.20), 2.5, 10.0)), 2)
    depth = round(width * float(rng.uniform(0.8, 0.95)), 2) if section == "rectangular" else width
    top = round(float(min(rng.uniform(1.0, 2.5), 0.6 * min(width, depth))), 2)
    n_levels = int(np.clip(round(height / rng.uniform(1.5, 4.0)), 5, 30))
    straight = int(round(n_levels * rng.uniform(0.0, 0.4)))
    share = round(float(rng.uniform(0.5, 0.9)), 2)
    leg = round(float(np.clip(0.06 + 0.0025 * height + rng.uniform(-0.01, 0.03), 0.08, 0.25)), 3)
    diag = round(float(rng.uniform(0.07, 0.15)), 3)
    diag_top = round(float(min(rng.uniform(0.05, 0.09), diag)), 3)
    b2b = round(float(rng.uniform(0.4, 0.9)), 2)
    split = round(float((1.0 - b2b) * rng.uniform(0.0, 0.6)), 2)
    spec = TowerSpec(
        height=height, base=(width, depth), top=(top, top), taper_levels=n_levels - straight,
        straight_levels=straight, taper_height_share=share, section=section, bracing="X",
        horizontals=bool(rng.random() < 0.85), base_horizontals=bool(rng.random() < 0.3),
        leg_width=(leg, round(leg * float(rng.uniform(0.6, 0.9)), 3)), diagonal_width=diag,
        diagonal_width_top=diag_top, horizontal_width=round(diag_top * float(rng.uniform(0.9, 1.2)), 3),
        plan_width=round(diag_top * 0.85, 3), profile="angle",
        crossing_back_to_back=b2b, crossing_split=split,
        crossing_horizontal=round(float(rng.uniform(0.0, 0.25)), 2),
        crossing_redundant=round(float(rng.uniform(0.0, 0.25)), 2), crossing_seed=int(seed),
        pole=bool(rng.random() < 0.7), pole_length=round(float(rng.uniform(1.5, 5.0)), 1),
        arms=int(rng.choice([0, 3, 3, 4, 6])), ladder=bool(rng.random() < 0.8),
        azimuth_deg=round(float(rng.uniform(0, 360)), 1),
        tilt_deg=round(float(rng.uniform(0.0, 2.0)), 2) if rng.random() < 0.2 else 0.0,
        tilt_azimuth_deg=round(float(rng.uniform(0, 360)), 1), origin=base.origin,
    )
    return replace(spec, **{name: getattr(base, name) for name in CLOUD_FIELDS})
