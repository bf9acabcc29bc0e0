"""Parameters of the lattice cleaning, each with a meaning in metres or degrees.

Every step can be switched off.  A length left at ``None`` is derived from
the voxel resolution of the raw graph (``raw.meta["resolution"]``, or the
spacing of its paths) when :func:`clean_lattice` runs; the values actually
used are written to ``lattice.meta["clean_params"]``.

Two scales.  Up to :data:`SPARSE_RESOLUTION` (0.15 m, the largest resolution
the automatic choice makes for a dense cloud) a voxel is about half a
member's width, and the lengths are the multiples written beside each field.
Above it the cloud is sparse (airborne laser scanning): the voxel stands for
the holes between the points along a member, not for its width, and the
multiples of the dense scale would swallow whole members (8 r = 6 m at
r = 0.75 m); the sparse multiples are smaller (:data:`SPARSE_MULTIPLES`).
"""

from __future__ import annotations

import math

from dataclasses import asdict, dataclass, fields, replace

from ..errors import ParameterError

#: above this resolution (m) the lengths follow the sparse multiples
SPARSE_RESOLUTION = 0.15
#: lengths as multiples of the resolution for a sparse cloud (r > SPARSE_RESOLUTION)
SPARSE_MULTIPLES = {"point_radius": 1.0, "split_deviation": 1.0, "merge_offset": 2.0, "joint_radius": 2.0,
                    "min_member_length": 2.0, "spur_length": 1.5, "face_tolerance": 1.5, "max_gap": 4.0,
                    "min_component_length": 4.0, "leg_fill_step": 4.0}


@dataclass
class CleanParams:
    #: voxel side of the raw graph (m); None: taken from the raw lattice
    resolution: float | None = None

    # -- line fitting -------------------------------------------------------
    #: fit each chain with a robust least-squares line on its cloud points;
    #: off: the straight line through the chain's own path vertices
    fit_lines: bool = True
    #: cloud points within this distance of a chain's path support its line (m); None: 2.5 x resolution
    point_radius: float | None = None
    #: at most this many cloud points (an even subset) are used for fitting.  A line is known to
    #: about scatter x sqrt(12 / n) / length: on a blurred cloud (5 cm scatter) 100 k points of a
    #: 2 M cloud left the short pieces of a crowded panel 3-35 points, directions off by more than
    #: the merge angle, and the pieces never became members (docs/clean-lattice.md)
    max_fit_points: int = 1_000_000
    #: the fitting points are gathered into cubes of this side (in voxels), each fitted as its points
    #: (count, centroid, covariance: the same least-squares line) and assigned and trimmed as one;
    #: 0: point by point.  1 voxel: the clean stage 2-5 x faster, the scores of 32 towers (presets,
    #: noise kinds, random towers) the same on average (docs/benchmarks.md "Line fits on cells")
    fit_cell: float = 1.0
    #: robust fit: drop points farther than trim_factor x the mean inlier distance, per iteration
    trim_factor: float = 2.0
    #: trimming passes of the robust fit
    fit_iterations: int = 2

    # -- splitting at bends -------------------------------------------------
    #: split a chain where it deviates from a straight line (Douglas-Peucker)
    split_bends: bool = True
    #: max deviation of a chain from its chord before it is split (m); None: 2 x resolution
    split_deviation: float | None = None
    #: a split is kept only where the chain turns by more than this (degrees)
    split_angle: float = 8.0

    # -- merging collinear pieces -------------------------------------------
    #: join consecutive pieces (also through junction clusters) that continue straight
    merge_collinear: bool = True
    #: max angle between two pieces that are one member (degrees)
    merge_angle: float = 6.0
    #: max lateral offset between two pieces that are one member, and how far a member's
    #: line may pass from the joint it meets (m); None: 2 x resolution
    merge_offset: float | None = None

    # -- joints --------------------------------------------------------------
    #: place joints at the least-squares intersection of the members that meet
    #: (off: at the mean of the members' closest-approach points)
    place_joints: bool = True
    #: junction nodes closer than this are one cluster; joint candidates and joints
    #: closer than this are one joint (m); None: max(3 x resolution, 0.1)
    joint_radius: float | None = None

    #: members shorter than this are fragments of a junction cluster and are dropped;
    #: the long members are extended to the joints instead (m); None: max(8 x resolution, 0.4)
    min_member_length: float | None = None

    # -- spurs and noise -----------------------------------------------------
    #: remove dangling pieces shorter than spur_length and small isolated parts
    remove_spurs: bool = True
    #: dangling pieces shorter than this are spurs (m); None: max(6 x resolution, 0.25)
    spur_length: float | None = None
    #: connected parts with less total member length than this are noise (m); None: 1.0
    min_component_length: float | None = None

    # -- gaps ----------------------------------------------------------------
    #: bridge gaps where the cloud was thin: collinear dangling ends facing each
    #: other, short fragments continuing a member, member ends up to max_gap short of a joint
    bridge_gaps: bool = True
    #: longest gap that is bridged (m); None: 1.0
    max_gap: float | None = None
    #: max angle between a gap and the members it joins (degrees)
    gap_angle: float = 10.0

    # -- classification ------------------------------------------------------
    #: classify members as leg / diagonal / horizontal / plan / other
    classify: bool = True
    #: a leg is within this angle of the tower axis (degrees)
    leg_angle: float = 15.0
    #: a horizontal or plan brace is within this angle of the plane across the axis (degrees)
    horizontal_angle: float = 10.0
    #: a member lies in a face when both ends are this close to the face plane, and a horizontal's
    #: two ends lie this close to one height (m); None: max(4 x resolution, 0.15)
    face_tolerance: float | None = None
    #: the tower axis as a direction (x, y, z); None: estimated from the cloud and members
    axis: tuple | None = None
    #: drop "other" and "plan" members lying at the legs' foot or below (the ground around the base)
    drop_ground: bool = True
    #: how far above the legs' foot the ground band reaches (m)
    ground_band: float = 0.3

    # -- classification: axis, legs and plan braces (tuning) -----------------
    #: the cloud's principal direction is the first guess of the axis when its variance
    #: is more than this many times the next one (else the z axis)
    axis_elongation: float = 2.0
    #: the cloud is thinned to every (n // axis_sample_points)-th point for its principal direction
    axis_sample_points: int = 20_000
    #: the axis is refined once per angle, as the length-weighted principal direction of the
    #: members within that angle of it (degrees; wide to narrow)
    axis_refine_angles: tuple = (25.0, 15.0)
    #: near-axis members are chained up the tower across gaps of up to this share of their
    #: height span (a leg broken where the cloud was thin)
    leg_gap_share: float = 0.25
    #: a leg is kept when its pieces span (foot to top) at least this share of the tallest leg's
    #: height; the chains spanning this share of the tallest chain's make the section's hull
    leg_span_share: float = 0.25
    #: a chain lies on the outside of the section when it is on the plan convex hull of those tall
    #: chains at its height (the ones spanning it; with fewer than three, the ones within
    #: max(hull_window_share x the tallest chain's span, hull_window_min) of it); the axis line
    #: is fitted through the cloud's mean plan positions in slabs of that window's height
    hull_window_share: float = 0.1
    #: the least half-height of that window (m); chains spanning less are not leg candidates
    hull_window_min: float = 1.0
    #: a chain is outside when at least this share of its length lies on the hull
    leg_hull_share: float = 0.5
    #: a chain is cut where a member turns about the axis by more than this, and leg pieces whose
    #: azimuths about the axis differ by less than this are one leg (degrees)
    leg_merge_angle: float = 20.0
    #: leg pieces at least this long make a leg's line; shorter ones are leg members when they
    #: lie along it (m)
    leg_piece_length: float = 2.0
    #: fill in the stretches of legs the lattice lost (a wide or box-section leg thins to a net of
    #: short pieces, dropped as fragments) where the cloud shows the leg along its line, and build
    #: the lattice again with them (needs ``bridge_gaps`` and ``classify``)
    fill_legs: bool = True
    #: drop a joint where every member reaches from beyond its end and the cloud holds next to no points
    #: (lines extended across open space meeting there: :func:`.joints.drop_joints_in_air`)
    drop_air_joints: bool = True
    #: a stretch is filled in when the points of its line cover at least this share of it ...
    leg_fill_coverage: float = 0.8
    #: ... in steps of this length (m); None: 5 x resolution
    leg_fill_step: float | None = None
    #: a plan member's line passes near the axis when it is within
    #: max(face_tolerance, plan_axis_share x the distance from the axis to a leg)
    plan_axis_share: float = 0.15

    def resolved(self, resolution: float) -> "CleanParams":
        """A copy with every None length filled in from ``resolution``."""
        r = float(resolution)
        if not 0 < r < float("inf"):
            raise ParameterError(f"clean: resolution must be > 0, got {resolution}")
        if r > SPARSE_RESOLUTION:
            derived = {k: m * r for k, m in SPARSE_MULTIPLES.items()}
        else:
            derived = {"point_radius": 2.5 * r, "split_deviation": 2.0 * r, "merge_offset": 2.0 * r,
                       "joint_radius": max(3.0 * r, 0.1), "min_member_length": max(8.0 * r, 0.4),
                       "spur_length": max(6.0 * r, 0.25), "face_tolerance": max(4.0 * r, 0.15),
                       "max_gap": 1.0, "min_component_length": 1.0, "leg_fill_step": 5.0 * r}
        given = {k: getattr(self, k) for k in derived if getattr(self, k) is not None}
        out = replace(self, resolution=r, **{**derived, **given})
        out.check()
        return out

    def check(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or v is None or f.name == "axis":
                continue
            if isinstance(v, (int, float)) and not v >= 0:  # also NaN
                raise ParameterError(f"clean: {f.name} must be >= 0, got {v}")
        for name in ("merge_angle", "split_angle", "gap_angle", "leg_angle", "horizontal_angle", "leg_merge_angle"):
            if not 0 <= getattr(self, name) < 90:
                raise ParameterError(f"clean: {name} must be in degrees between 0 and 90, got {getattr(self, name)}")
        angles = self.axis_refine_angles
        if not isinstance(angles, (tuple, list)) or not all(
                isinstance(a, (int, float)) and not isinstance(a, bool) and 0 <= a < 90 for a in angles):
            raise ParameterError(f"clean: axis_refine_angles must be angles in degrees between 0 and 90, got {angles}")
        for name in ("leg_gap_share", "leg_span_share", "hull_window_share", "leg_hull_share", "plan_axis_share",
                     "leg_fill_coverage"):
            if not 0 <= getattr(self, name) <= 1:
                raise ParameterError(f"clean: {name} must be a share between 0 and 1, got {getattr(self, name)}")
        if self.leg_fill_step is not None and not self.leg_fill_step > 0:
            raise ParameterError(f"clean: leg_fill_step must be > 0, got {self.leg_fill_step}")
        if not self.axis_elongation >= 1:
            raise ParameterError(f"clean: axis_elongation must be a ratio >= 1, got {self.axis_elongation}")
        n = self.axis_sample_points
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ParameterError(f"clean: axis_sample_points must be a whole number >= 1, got {n}")
        if self.fit_iterations > 20:
            raise ParameterError("clean: fit_iterations must be <= 20")
        if self.axis is not None and (len(self.axis) != 3 or not all(math.isfinite(float(a)) for a in self.axis)
                                      or not any(float(a) for a in self.axis)):
            raise ParameterError(f"clean: axis must be a non-zero (x, y, z) direction, got {self.axis}")

    def as_dict(self) -> dict:
        d = asdict(self)
        if d["axis"] is not None:
            d["axis"] = [float(a) for a in d["axis"]]
        d["axis_refine_angles"] = [float(a) for a in d["axis_refine_angles"]]
        return d
