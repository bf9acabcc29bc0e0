"""Aligning the later survey on the earlier one: by the georeference, then on the structure's joints.

1. **Georeference**: both lattices are read in global coordinates; the later
   one is put in the earlier one's local frame (offsets are differences of
   nearby numbers: nothing of national-grid size is formed).
2. **Structure**: the *joints* (nodes where three or more leg, diagonal,
   horizontal or plan members meet) of the two clean lattices are paired,
   each later joint with its nearest earlier one within a gate, and a rigid
   transform (or a similarity, ``fit="similarity"``) is fitted to the pairs
   by least squares (:func:`towerskel.core.survey.similarity.fit_similarity`:
   Horn / Umeyama).  The gate starts at the stated georeference accuracy
   (three times it, at least :data:`MIN_GATE_M`) and shrinks to
   :data:`FINAL_GATE_SIGMAS` x the pairs' robust residual scatter as the fit
   converges; pairs farther than that are left out (a joint that moved, or
   one only one survey found, does not pull the fit).
3. **Uncertainty**: the residual scatter ``sigma0`` (robust, per axis) of
   the pairs kept, and the transform's covariance from the linearised
   normal equations (rotation about the pairs' centroid, translation, and
   the scale for a similarity): ``cov = sigma0^2 (J^T J)^-1``.  The
   alignment's error at any point ``p`` follows as ``J(p) cov J(p)^T``; the
   comparison adds it to every measured displacement's uncertainty.

Two surveys of different towers (or of the same tower in different
coordinate systems) leave most joints unpaired: :func:`align_surveys`
refuses them in one line when fewer than :data:`MIN_PAIRED_SHARE` of the
earlier survey's joints (and at least :data:`MIN_PAIRS`) are paired.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputFileError
from ..lattice import Lattice

STRUCTURAL = ("leg", "diagonal", "horizontal", "plan")
#: the first gate is at least this (m)
MIN_GATE_M = 0.15
#: the last gate: this many robust residual scatters (per axis) in 3-D
FINAL_GATE_SIGMAS = 4.0
#: the gate never shrinks below this (m): joints are found to a few mm, not better
FLOOR_GATE_M = 0.02
ITERATIONS = 12
#: the two surveys show one tower when this share of the earlier one's joints is paired
MIN_PAIRED_SHARE = 0.4
MIN_PAIRS = 6


def joint_nodes(lattice: Lattice) -> np.ndarray:
    """Ids of the nodes where three or more structural members meet."""
    cls = np.asarray(lattice.edge_class, dtype=object)
    if lattice.n_edges == 0:
        return np.zeros(0, dtype=np.int64)
    s = np.isin(cls, STRUCTURAL)
    deg = np.bincount(lattice.edges[s].ravel(), minlength=lattice.n_nodes)
    return np.flatnonzero(deg >= 3)


def _skew(v: np.ndarray) -> np.ndarray:
    """(n, 3, 3) cross-product matrices [v]x."""
    z = np.zeros(len(v))
    return np.stack([np.stack([z, -v[:, 2], v[:, 1]], 1), np.stack([v[:, 2], z, -v[:, 0]], 1),
                     np.stack([-v[:, 1], v[:, 0], z], 1)], 1)


def _jacobian(p: np.ndarray, centre: np.ndarray, scale: bool) -> np.ndarray:
    """(n, 3, 6 or 7) how a point moves with the transform's translation, small rotation (about ``centre``)
    and scale (about ``centre``)."""
    r = p - centre
    J = np.concatenate([np.broadcast_to(np.eye(3), (len(p), 3, 3)), -_skew(r)], axis=2)
    if scale:
        J = np.concatenate([J, r[:, :, None]], axis=2)
    return J


@dataclass
class Alignment:
    """The later survey's frame onto the earlier one's (both local to the earlier lattice's offset)."""

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    scale: float = 1.0
    src_centre: np.ndarray = field(default_factory=lambda: np.zeros(3))  # later frame
    dst_centre: np.ndarray = field(default_factory=lambda: np.zeros(3))  # earlier frame
    cov: np.ndarray | None = None  # (6|7, 6|7) translation, rotation (rad), [scale]
    sigma0: float = float("nan")  # robust residual scatter per axis of the joint pairs kept (m)
    rms: float = float("nan")  # RMS 3-D residual of the pairs kept (m)
    pairs: int = 0
    joints_a: int = 0
    joints_b: int = 0
    fit: str = "rigid"
    georef_shift: np.ndarray = field(default_factory=lambda: np.zeros(3))  # the joints' mean shift found (m)
    notes: list = field(default_factory=list)

    def apply(self, xyz: np.ndarray) -> np.ndarray:
        x = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        return self.scale * ((x - self.src_centre) @ self.rotation.T) + self.dst_centre

    def inverse_apply(self, xyz: np.ndarray) -> np.ndarray:
        """Earlier frame -> the later survey's own frame (local to the same offset)."""
        y = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        return ((y - self.dst_centre) / self.scale) @ self.rotation + self.src_centre

    def sigma_at(self, p: np.ndarray) -> np.ndarray:
        """(n, 3, 3) covariance of the alignment's error at points ``p`` (earlier frame)."""
        p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
        if self.cov is None:
            return np.zeros((len(p), 3, 3))
        J = _jacobian(p, self.dst_centre, self.cov.shape[0] == 7)
        return np.einsum("nij,jk,nlk->nil", J, self.cov, J)

    def summary(self) -> dict:
        from ..survey.similarity import Similarity

        s = Similarity(self.scale, self.rotation, self.src_centre, self.dst_centre)
        angle, axis = s.rotation_angle_axis()
        sig = np.sqrt(np.diag(self.cov)) if self.cov is not None else np.full(6, np.nan)
        shift = self.dst_centre - self.src_centre
        out = {"fit": self.fit, "joints_earlier": self.joints_a, "joints_later": self.joints_b,
               "joint_pairs": self.pairs,
               "residual_rms_m": self.rms,
               "residual_rms_sigma_m": self.rms / np.sqrt(2.0 * max(3 * self.pairs - len(sig), 1)),
               "residual_sigma_per_axis_m": self.sigma0,
               "translation_m": shift.tolist(), "translation_sigma_m": sig[:3].tolist(),
               "rotation_deg": angle, "rotation_axis": axis.tolist(),
               "rotation_sigma_deg": np.degrees(sig[3:6]).tolist(),
               "scale": self.scale, "scale_sigma": float(sig[6]) if len(sig) > 6 else 0.0,
               "georeference_shift_m": self.georef_shift.tolist(),
               "georeference_difference_m": float(np.linalg.norm(self.georef_shift)),
               "notes": list(self.notes)}
        return out


def _robust_sigma(res: np.ndarray) -> float:
    """Per-axis scatter of 3-D residuals from their median norm (chi with 3 degrees of freedom: median
    1.538 sigma)."""
    if len(res) == 0:
        return float("nan")
    return float(np.median(np.linalg.norm(res, axis=1)) / 1.5382)


def align_surveys(lat_a: Lattice, nodes_b: np.ndarray, lat_b: Lattice, accuracy: float, fit: str = "rigid",
                  names=("earlier", "later")) -> Alignment:
    """The transform of ``nodes_b`` (the later lattice's nodes in the earlier one's local frame) onto
    ``lat_a`` (see the module doc). ``accuracy``: the stated georeference accuracy (m) of the surveys."""
    from ..spatial import cKDTree

    from ..survey.similarity import fit_similarity

    ja, jb = joint_nodes(lat_a), joint_nodes(lat_b)
    pa, pb = lat_a.nodes[ja], nodes_b[jb]
    out = Alignment(joints_a=len(ja), joints_b=len(jb), fit=fit)
    if len(ja) < MIN_PAIRS or len(jb) < MIN_PAIRS:
        which, n = (names[0], len(ja)) if len(ja) < MIN_PAIRS else (names[1], len(jb))
        raise InputFileError(f"the {which} survey's lattice has {n} joints (nodes where three structural members "
                             f"meet): at least {MIN_PAIRS} are needed to align the surveys (is it a clean lattice "
                             "of a tower?)")
    tree = cKDTree(pa)
    gate = max(3.0 * accuracy, MIN_GATE_M)
    R, s, cs, cd = np.eye(3), 1.0, np.zeros(3), np.zeros(3)
    moved = pb.copy()
    keep = np.zeros(0, dtype=np.int64)
    near = np.zeros(0, dtype=np.int64)
    sigma = float("nan")
    for it in range(ITERATIONS):
        d, idx = tree.query(moved, distance_upper_bound=gate)
        ok = np.flatnonzero(np.isfinite(d))
        # one earlier joint to one later joint: the nearer wins
        order = ok[np.argsort(d[ok], kind="stable")]
        _, first = np.unique(idx[order], return_index=True)
        ok = np.sort(order[first])
        if len(ok) < MIN_PAIRS:
            break
        try:
            t = fit_similarity(pb[ok], pa[idx[ok]], fix_scale=1.0 if fit == "rigid" else None)
        except Exception:  # noqa: BLE001 - degenerate pairs (a line): keep the last transform
            break
        R, s, cs, cd = t.rotation, t.scale, t.src_centre, t.dst_centre
        moved = s * ((pb - cs) @ R.T) + cd
        res = pa[idx[ok]] - moved[ok]
        sigma = _robust_sigma(res)
        keep, near = ok, idx[ok]
        new_gate = max(FINAL_GATE_SIGMAS * sigma, FLOOR_GATE_M)
        if new_gate >= gate and it > 0:
            break
        gate = max(new_gate, 0.5 * gate)
    share = len(keep) / max(len(ja), 1)
    if len(keep) < MIN_PAIRS or share < MIN_PAIRED_SHARE:
        raise InputFileError(f"the two surveys do not show the same tower: {len(keep)} of the {names[0]} "
                             f"survey's {len(ja)} joints have a joint of the {names[1]} one within "
                             f"{max(3.0 * accuracy, MIN_GATE_M):.2f} m after the georeference (at least "
                             f"{int(np.ceil(MIN_PAIRED_SHARE * 100))} % are needed); if they do, give the "
                             "georeference's accuracy (--georef-accuracy M)")
    # the final fit on the pairs within the final gate
    moved = s * ((pb - cs) @ R.T) + cd
    res = pa[near] - moved[keep]
    sigma = _robust_sigma(res)
    inl = np.linalg.norm(res, axis=1) <= max(FINAL_GATE_SIGMAS * sigma, FLOOR_GATE_M)
    if inl.sum() >= MIN_PAIRS:
        keep, near = keep[inl], near[inl]
        t = fit_similarity(pb[keep], pa[near], fix_scale=1.0 if fit == "rigid" else None)
        R, s, cs, cd = t.rotation, t.scale, t.src_centre, t.dst_centre
    moved = s * ((pb[keep] - cs) @ R.T) + cd
    res = pa[near] - moved
    out.rotation, out.scale, out.src_centre, out.dst_centre = R, s, cs, cd
    out.pairs = len(keep)
    out.sigma0 = _robust_sigma(res)
    out.rms = float(np.sqrt((res * res).sum(axis=1).mean()))
    npar = 7 if fit == "similarity" else 6
    J = _jacobian(pa[near], cd, fit == "similarity").reshape(-1, npar)
    dof = max(3 * len(keep) - npar, 1)
    s2 = float((res * res).sum() / dof)
    try:
        out.cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        out.cov = None
        out.notes.append("the joint pairs do not fix the rotation (all on one line?): no alignment uncertainty")
    out.georef_shift = (pa[near] - pb[keep]).mean(axis=0)
    return out
