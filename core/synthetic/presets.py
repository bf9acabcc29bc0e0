"""Named towers: the default, the published case study's look-alike, and variants across shapes and noise.

``PRESETS[name]`` is a :class:`TowerSpec`; :func:`get_preset` returns a copy
(with optional overrides) and raises :class:`ParameterError` for an unknown name.
"""

from __future__ import annotations

from dataclasses import replace

from ..errors import ParameterError
from .tower import TowerSpec

PRESETS: dict[str, TowerSpec] = {
    # the default: 35 m, 4 x 3.57 m at the ground, five tapering levels to 1.80 m, four straight ones
    "default": TowerSpec(),
    # calibrated to the method's published case-study cloud (38 m, 6.19 M points, 6.5 x 8.2 m box; see
    # docs/case-study.md): its voxel statistics at 5-20 cm and the shape of its threshold sweep.  Members
    # blurred by 3 cm of matching noise plus 0.6 % stray matches, points no closer than a 1.2 cm grid (as a
    # dense cloud subsampled by space), overlaps at joints merged, compact blobs a little off the members,
    # very few outliers, inside the tower's box
    "case-study": TowerSpec(height=34.6, base=(6.0, 7.6), top=(1.8, 1.8), taper_levels=12, straight_levels=6,
                            plan_levels=(3, 6, 9, 12, 15, 18), noise=0.03, fuzz_fraction=0.006, fuzz_sigma=0.08,
                            blob_fraction=0.04, blob_sigma=(0.015, 0.05), blob_offset=(0.03, 0.2), blob_spacing=0.5,
                            outlier_fraction=0.0003, outlier_margin=0.0, density_falloff=0.2, density_variation=0.0,
                            merge_overlaps=True, spacing=0.012),
    # three legs, 4 m sides tapering to 1.8 m, Y plan bracing
    "triangular": TowerSpec(section="triangular", base=(4.0, 4.0), top=(1.8, 1.8)),
    # K bracing: both diagonals of a panel meet at mid-height of a leg
    "k-brace": TowerSpec(bracing="K"),
    # one diagonal per panel, alternating direction from panel to panel
    "single-diagonal": TowerSpec(bracing="single"),
    # 50 m, square 3.5 m base to 1.2 m, 6 + 6 levels
    "tall-slender": TowerSpec(height=50.0, base=(3.5, 3.5), top=(1.2, 1.2), section="square", taper_levels=6,
                              straight_levels=6, taper_height_share=0.55, plan_levels=(3, 6, 9, 12),
                              leg_width=(0.11, 0.07)),
    # 20 m, 6 m square base to 3 m, 3 + 2 levels, K bracing low and X high is not possible per face: mixed faces
    "short-wide": TowerSpec(height=20.0, base=(6.0, 6.0), top=(3.0, 3.0), section="square", taper_levels=3,
                            straight_levels=2, taper_height_share=0.65, plan_levels=(2, 3, 5),
                            leg_width=(0.14, 0.10), bracing=("X", "K", "X", "K")),
    # a tilted axis (3 degrees) and the faces turned 25 degrees
    "tilted": TowerSpec(tilt_deg=3.0, tilt_azimuth_deg=40.0, azimuth_deg=25.0),
    # georeferenced: base centre at UTM-like coordinates
    "georef": TowerSpec(origin=(500000.0, 5400000.0, 100.0)),
    # for inspections: 0.5 degree tilt, 1.5 degrees twist, a 3 cm bow on leg 1, panels tilted down 2, 4 and 6 degrees
    "inspection": TowerSpec(tilt_deg=0.5, tilt_azimuth_deg=30.0, twist_deg=1.5, bow_m=0.03, bow_leg=1, bow_level=2,
                            antenna_downtilt_deg=(2.0, 4.0, 6.0)),
    # a poor reconstruction: 3 cm noise, many blobs and outliers, more gaps
    "noisy": TowerSpec(noise=0.03, blob_fraction=0.08, outlier_fraction=0.02, gap_fraction=0.25,
                       gap_length=(0.15, 0.5), density_falloff=0.7, density_variation=0.5),
    # the tower on its site: ground around the base (15 % of the points), 2 cm noise, more blobs
    "site": TowerSpec(ground_fraction=0.15, noise=0.02, blob_fraction=0.05),
    # an ideal one: 5 mm noise, no blobs, outliers or gaps, even density
    "clean": TowerSpec(noise=0.005, blob_fraction=0.0, outlier_fraction=0.0, gap_fraction=0.0,
                       density_falloff=0.0, density_variation=0.0),
    # --- hard cases
    # heavy clutter: a fifth of the points in blobs, 5 % scattered outliers, 2.5 cm noise
    "cluttered": TowerSpec(noise=0.025, blob_fraction=0.20, outlier_fraction=0.05, gap_fraction=0.2),
    # the tower on an overgrown site: ground (12 %) and bushes up to 2 m around the legs' feet (10 %)
    "overgrown": TowerSpec(ground_fraction=0.12, vegetation_fraction=0.10, noise=0.02),
    # the flight stopped below the top: nothing above 24 m (the truth stops there too)
    "top-missing": TowerSpec(cut_height=24.0),
    # one side not photographed: no bracing on face 1 (+x); the truth leaves it out, the legs stay
    "open-face": TowerSpec(missing_face=1),
    # a sparse cloud (0.5 M points) that thins out strongly with height
    "sparse": TowerSpec(density_falloff=0.8, noise=0.02),
    # as a LAS file stores it: georeferenced, coordinates rounded to millimetres
    "las-mm": TowerSpec(origin=(500000.0, 5400000.0, 100.0), quantize=0.001),
    # --- other shapes
    # 60 m, three legs of round tubes, 6 m sides to 1.5 m, 10 + 10 levels, K bracing
    "tall-triangular": TowerSpec(height=60.0, section="triangular", base=(6.0, 6.0), top=(1.5, 1.5), taper_levels=10,
                                 straight_levels=10, taper_height_share=0.6, bracing="K", profile="round",
                                 leg_width=(0.20, 0.12), diagonal_width=0.08, horizontal_width=0.08, plan_width=0.06,
                                 pole_length=4.0),
    # --- X crossings as real towers have them (see .crossings): the default tower with wide diagonals
    # (15 cm angles at the base to 8 cm at the top), 70 % of the X panels bolted back to back (axes 8-10 cm
    # apart low down), 30 % with one diagonal cut at the crossing, 15 % with a horizontal and 15 % with a
    # redundant member through the crossing
    "bolted-x": TowerSpec(diagonal_width=0.15, diagonal_width_top=0.08, crossing_back_to_back=0.7,
                          crossing_split=0.3, crossing_horizontal=0.15, crossing_redundant=0.15),
    # --- appliances of operators (see .appliances)
    # a busy telecom tower: 4 operators (a platform at the top, T-arms, the pole), 27 panels, 13 radio units,
    # 8 dishes, 5 omni antennas, a cable tray
    "busy-telecom": TowerSpec(appliances="busy"),
    # a telecom tower of 1-4 operators drawn from the appliance seed
    "telecom": TowerSpec(appliances="random"),
    # a 45 m triangular mast of constant 1.2 m section, zig-zag single diagonals of round tubes, no ladder
    "mast": TowerSpec(height=45.0, section="triangular", base=(1.2, 1.2), top=(1.2, 1.2), taper_levels=0,
                      straight_levels=30, bracing="single", profile="round", leg_width=(0.09, 0.09),
                      diagonal_width=0.04, horizontal_width=0.04, plan_width=0.04, plan_levels=(10, 20, 30),
                      ladder=False, arms=3, arm_length=0.8),
}

#: One line per preset for --help.
PRESET_NOTES: dict[str, str] = {
    "default": "35 m, 4 x 3.57 m to 1.80 m over 5 levels + 4 straight, X bracing",
    "case-study": "the published case study's cloud: 37.6 m with the pole, 6 x 7.6 m base, 12 + 6 levels, 3 cm blur, "
                  "1.2 cm point spacing, 6,192,088 points",
    "triangular": "three legs, 4 m sides to 1.8 m, Y plan bracing",
    "k-brace": "K bracing: a panel's diagonals meet at mid-height of a leg",
    "single-diagonal": "one diagonal per panel, alternating direction",
    "tall-slender": "50 m, square 3.5 m to 1.2 m, 6 + 6 levels",
    "short-wide": "20 m, square 6 m to 3 m, 3 + 2 levels, X and K on alternate faces",
    "tilted": "axis tilted 3 degrees, faces turned 25 degrees",
    "georef": "base centre at 500000 5400000 100 (georeferenced coordinates)",
    "inspection": "tilt 0.5 degree, twist 1.5 degrees, a 3 cm bow on leg 1, panels tilted down 2, 4, 6 degrees",
    "noisy": "3 cm noise, 8 % blobs, 2 % outliers, gaps in 25 % of members",
    "site": "ground around the base (15 % of the points), 2 cm noise, 5 % blobs",
    "clean": "5 mm noise, no blobs, outliers or gaps, even density",
    "cluttered": "20 % blobs, 5 % scattered outliers, 2.5 cm noise, gaps in 20 % of members",
    "overgrown": "ground (12 %) and bushes up to 2 m around the legs' feet (10 %, not in the truth)",
    "top-missing": "no points above 24 m (the truth stops there too)",
    "open-face": "no bracing on face 1 (+x side; the truth leaves it out, the legs stay)",
    "sparse": "0.5 M points, the top at 20 % of the ground density",
    "las-mm": "georeferenced, coordinates rounded to 1 mm as a LAS file stores them",
    "tall-triangular": "60 m, three legs of round tubes, 6 m to 1.5 m, 10 + 10 levels, K bracing",
    "mast": "45 m triangular mast, constant 1.2 m section, 30 levels, zig-zag diagonals",
    "bolted-x": "the default tower with the crossings of real towers: diagonals 15-8 cm bolted back to back "
                "(70 %) or one cut at the crossing (30 %), a horizontal or a redundant member through 30 %",
    "busy-telecom": "the default tower with 4 operators: 27 panels, 13 radio units, 8 dishes, 5 omni antennas",
    "telecom": "the default tower with 1-4 operators' appliances drawn from --appliance-seed (--seed)",
}


#: Point count of a preset's cloud when --points is not given (else the default tower's 6.2 M).
PRESET_POINTS: dict[str, int] = {"case-study": 6_192_088, "sparse": 500_000}


def get_preset(name: str, **overrides) -> TowerSpec:
    key = str(name).strip().lower().replace("_", "-")
    if key not in PRESETS:
        raise ParameterError(f"unknown tower preset {name!r}; choose one of {', '.join(PRESETS)}")
    return replace(PRESETS[key], **overrides) if overrides else replace(PRESETS[key])
