"""The structural check of a lattice: self weight and a lateral load in OpenSees, and its mechanisms.

:func:`analyse` lists the model's mechanisms (:mod:`.mechanisms`), leaves out
the parts that no support holds (they would make the stiffness singular) and
solves two linear static load cases with OpenSees (:mod:`.opensees`):

1. **self weight** — the steel's weight of every member, lumped half to each
   end; the report compares the sum of the vertical reactions with the
   model's weight (they agree to the solver's precision when the model is
   sound);
2. **lateral** — ``lateral_force`` newtons (default :data:`LATERAL_FORCE_N`)
   horizontal at ``azimuth_deg`` (from +x towards +y), shared equally by the
   top nodes; the report gives the reactions and the top nodes' mean
   displacement along the load (and the lateral stiffness it implies).

A solver that returns is not yet a solution: OpenSees' banded solver
factors a stiffness matrix that is singular to rounding (a joint nothing
holds across its truss members) without a complaint and returns
displacements of 1e18 mm with reactions that do not balance the loads.
Every case is therefore checked (:func:`check_solution`): the reactions
must balance the applied loads in all three directions (to
:data:`EQUILIBRIUM_TOL` of the load), and no part may move far more than
the rest (:data:`MAX_DISPLACEMENT_SHARE` of the model's size while
:data:`LOCAL_RATIO` times the nodes' median displacement, or ever
:data:`BLOWUP_RATIO` times it: a part a mechanism lets go; a sound model
under a huge load moves as a whole); a case failing either is reported as not
solved ("did not converge": singular model), with the numbers and the
nodes that moved most, never as converged.

A case that passes may still be a near-mechanism or a broken model: a
steel lattice tower under its own weight moves millimetres (its legs
shorten by about a ten-thousandth of the height), so a self-weight case
whose nodes move more than :data:`SELF_WEIGHT_SHARE` of the model's height is
reported solved but suspect (``warning``: how far, against what), not as a
sound result.

The result is a JSON-ready dict (:func:`summary_lines` prints it).
"""

from __future__ import annotations

import math
import statistics

import numpy as np

from .mechanisms import analysed_part, dangling_mask, find_mechanisms
from .model import FRAME, TRUSS, FrameModel, inferred_words
from .opensees import run_case

#: the lateral check's default load: 10 kN at the top (the order of an antenna platform's wind load)
LATERAL_FORCE_N = 10e3
#: the reactions must balance the loads to this share of the total load (a sound model: about 1e-12)
EQUILIBRIUM_TOL = 1e-6
#: no node of a solved linear model moves more than this share of the model's size while moving more than
#: LOCAL_RATIO times the nodes' median displacement (a part that a mechanism lets go), nor ever more than
#: BLOWUP_RATIO times it; a sound model under a huge load moves as a whole and passes
MAX_DISPLACEMENT_SHARE = 0.1
LOCAL_RATIO = 50.0
BLOWUP_RATIO = 1e4
#: a self-weight case whose nodes move more than this share of the model's height is suspect: a near-mechanism
#: or a broken model (a sound steel lattice tower's legs shorten by about 1e-4 of it under its own weight)
SELF_WEIGHT_SHARE = 1e-3


def solution_problems(applied, scale, reactions, norms, size, node_ids) -> list:
    """Why a solved case is no solution, in plain Python (the written OpenSees script holds this function too):
    ``applied`` and ``reactions`` the summed loads and support reactions (x, y, z, N), ``scale`` the loads'
    total size, ``norms`` every node's displacement (m), ``size`` the model's size (m), ``node_ids`` the
    nodes' names; [] when the reactions balance the loads and no part runs away from the rest."""
    problems = []
    imbalance = [float(r) + float(a) for r, a in zip(reactions, applied)]
    if not all(math.isfinite(v) for v in imbalance) or max(abs(v) for v in imbalance) > EQUILIBRIUM_TOL * scale:
        problems.append(f"the reactions ({', '.join(f'{v / 1e3:.3f}' for v in reactions)} kN) do not balance the "
                        f"loads ({', '.join(f'{-v / 1e3:.3f}' for v in applied)} kN)")
    norms = [float(v) for v in norms]
    finite = all(math.isfinite(v) for v in norms)
    typical = statistics.median(norms) if norms and finite else 0.0
    if norms and (not finite or (max(norms) > MAX_DISPLACEMENT_SHARE * size and max(norms) > LOCAL_RATIO * typical)
                  or max(norms) > BLOWUP_RATIO * max(typical, 1e-300)):
        worst = sorted(range(len(norms)), key=lambda i: -(norms[i] if math.isfinite(norms[i]) else math.inf))[:3]
        where = ", ".join(f"node {node_ids[i]} {norms[i] * 1e3:.3g} mm" for i in worst)
        most = max((v for v in norms if not math.isnan(v)), default=math.nan)
        problems.append(f"nodes move up to {most * 1e3:.3g} mm in a {size:.1f} m model ({where})")
    return problems


def check_solution(model: FrameModel, loads: np.ndarray, case) -> str:
    """Why the solved ``case`` (:class:`.opensees.CaseResult` of ``loads``) is no solution of ``model``: the
    reactions do not balance the loads, or nodes move beyond any linear analysis; "" when it is one."""
    applied = np.asarray(loads, dtype=np.float64).reshape(-1, 3).sum(axis=0)
    scale = float(np.abs(loads).sum()) or 1.0
    size = float(np.linalg.norm(np.ptp(model.nodes, axis=0))) if model.n_nodes else 1.0
    problems = solution_problems(applied.tolist(), scale, case.reactions.sum(axis=0).tolist(),
                                 np.linalg.norm(case.displacements, axis=1).tolist(), size,
                                 [int(v) for v in model.node_of])
    if not problems:
        return ""
    trusses = TRUSS in model.element_type  # a frame model's joints are held already: no word of --bracing frame
    return NOT_SOLVED + "; ".join(problems) + (NOT_SOLVED_HINT + TRUSS_HINT if trusses else NOT_SOLVED_HINT)


#: how a case that is no solution is said (the written OpenSees script says it so too)
NOT_SOLVED = "the stiffness matrix is singular or nearly so (a mechanism): "
NOT_SOLVED_HINT = ". The mechanisms below say where"
#: added for a model with truss elements (a frame model's joints are all rigid: the advice would be wrong there)
TRUSS_HINT = "; --bracing frame holds joints that truss members alone do not"
#: added when a truss model that does not solve has members with a free end or pieces hanging on one node
LOOSE_HINT = ("; in a truss model a member with a free end or a piece hanging on one node (listed below) is a "
              "mechanism: join them to the lattice or delete them, or analyse without them (--leave-out-hanging)")


def self_weight_warning(model: FrameModel, displacements: np.ndarray) -> str:
    """Why a solved self-weight case of ``model`` is suspect (its nodes move more than :data:`SELF_WEIGHT_SHARE`
    of the model's height: a near-mechanism or a broken model), "" when it is not."""
    norms = np.linalg.norm(np.asarray(displacements, dtype=np.float64).reshape(-1, 3), axis=1)
    height = float(np.ptp(model.nodes[:, 2])) if model.n_nodes else 0.0
    if not len(norms) or height <= 0:
        return ""
    worst = int(np.argmax(norms))
    if norms[worst] <= SELF_WEIGHT_SHARE * height:
        return ""
    return (f"nodes move up to {norms[worst] * 1e3:.1f} mm under the model's own weight (node "
            f"{int(model.node_of[worst])}), more than {SELF_WEIGHT_SHARE:g} of its {height:.1f} m height "
            f"({SELF_WEIGHT_SHARE * height * 1e3:.1f} mm; a sound steel tower moves millimetres): a near-mechanism "
            f"or a broken model -- its figures are not a tower's")


def percent_words(pct) -> str:
    """A relative difference in per cent as printed: "difference below 1e-7 %" below what the figure holds (it is
    rounded to 1e-9 %; "-0.0e+00 %" said nothing), else three significant figures with a sign."""
    if pct is None:
        return "no weight to compare"
    if abs(pct) < 1e-7:
        return "difference below 1e-7 %"
    return f"{pct:+.3g} %"


def _kn(v) -> list[float]:
    return [round(float(x) / 1e3, 6) for x in v]


def _mm(v) -> list[float]:
    return [round(float(x) * 1e3, 6) for x in v]


def inferred_legs(model: FrameModel) -> list[dict]:
    """The inferred elements classed leg, longest first (``[{"member": 38, "name": "leg 38 inferred (template)",
    "length_m": 7.448}, ...]``): the tower's load path the points do not show, the members to check first."""
    inf = model.inferred()
    names = model.names()
    el = model.elements
    out = []
    for k in np.flatnonzero(inf):
        if model.member_class[k] != "leg":
            continue
        length = float(np.linalg.norm(model.nodes[el[k, 1]] - model.nodes[el[k, 0]]))
        out.append({"member": int(model.edge_of[k]), "name": names[k], "length_m": round(length, 3)})
    return sorted(out, key=lambda d: -d["length_m"])


def model_summary(model: FrameModel) -> dict:
    frames = sum(1 for t in model.element_type if t == FRAME)
    return {"nodes": model.n_nodes, "elements": model.n_elements, "frames": frames,
            "trusses": model.n_elements - frames, "supports": len(model.support_nodes), "support": model.support,
            "bracing": model.bracing, "top_nodes": len(model.top_nodes), "weight_kN": round(model.weight() / 1e3, 6),
            "steel": model.steel.as_dict(), "sections": [s.as_dict() for s in model.sections],
            "offset": [float(v) for v in model.offset], "crs": model.crs,
            "inferred_elements": int(model.inferred().sum()), "inferred_by_origin": model.inferred_origins(),
            "inferred_legs": inferred_legs(model),
            "continuous_joints": len(model.continuous_nodes),
            "continuous_nodes": [int(model.node_of[i]) for i in model.continuous_nodes],
            "rigid_joints": [int(model.node_of[i]) for i in model.rigid_joints]}


def analyse(model: FrameModel, lateral_force: float = LATERAL_FORCE_N, azimuth_deg: float = 0.0,
            leave_out_hanging: bool = False) -> dict:
    """Mechanisms, then the self-weight and lateral cases of the supported part of ``model``; with
    ``leave_out_hanging`` without the pieces that hang on one node and the members with a free end
    (:func:`.mechanisms.dangling_mask`), listed in ``analysed.left_out_hanging`` and said in a warning."""
    mechanisms = find_mechanisms(model)
    sub, left_out = analysed_part(model)
    out = {"model": model_summary(model), "mechanisms": [m.as_dict() for m in mechanisms],
           "analysed": {"elements": sub.n_elements, "left_out_members": left_out}}
    if leave_out_hanging:
        hanging = dangling_mask(sub)
        if hanging.any():
            weight = sub.weight()
            out["analysed"]["left_out_hanging"] = [int(e) for e in sub.edge_of[hanging]]
            sub = sub.subset(~hanging)
            out["analysed"]["elements"] = sub.n_elements
            out["analysed"]["warning"] = (
                f"left out of the analysis as asked: {int(hanging.sum())} member(s) hanging on one node or with a "
                f"free end ({(weight - sub.weight()) / 1e3:.3f} kN): the figures are the rest's, the written "
                "files hold them")
    # a truss member's free end, or a piece on one node, is a mechanism no solver gets past: say how to leave it out
    loose = (LOOSE_HINT if sub.bracing == "truss" and not leave_out_hanging and dangling_mask(sub).any() else "")
    weight = sub.weight()
    sw_loads = sub.self_weight_loads()
    sw = run_case(sub, sw_loads)
    why = check_solution(sub, sw_loads, sw) if sw.converged else ""
    if why:
        sw.converged, sw.message = False, why
    case = {"converged": sw.converged, "weight_kN": round(weight / 1e3, 6)}
    if sw.converged:
        r = sw.reactions.sum(axis=0)
        top = sw.displacements[sub.top_nodes].mean(axis=0) if len(sub.top_nodes) else np.zeros(3)
        case.update({"reaction_kN": _kn(r), "difference_pct": round(100.0 * (r[2] - weight) / weight, 9) if weight else None,
                     "top_displacement_mm": _mm(top),
                     "max_displacement_mm": round(float(np.linalg.norm(sw.displacements, axis=1).max()) * 1e3, 6)})
        warning = self_weight_warning(sub, sw.displacements)
        if warning:
            case["warning"] = warning
    else:
        case["message"] = sw.message + loose
    out["self_weight"] = case
    direction = np.array([np.cos(np.radians(azimuth_deg)), np.sin(np.radians(azimuth_deg)), 0.0])
    lat_loads = sub.lateral_loads(lateral_force, azimuth_deg)
    lat = run_case(sub, lat_loads)
    why = check_solution(sub, lat_loads, lat) if lat.converged and lateral_force > 0 else ""
    nowhere = lateral_force > 0 and not len(sub.top_nodes)  # the load had nowhere to go: 0 mm is no answer
    if nowhere:
        why = ("no top node in the part the supports hold (no leg reaches the top there): the lateral load was "
               "applied to nothing")
    if why:
        lat.converged, lat.message = False, why
    case = {"converged": lat.converged, "load_kN": lateral_force / 1e3, "azimuth_deg": azimuth_deg,
            "top_nodes": len(sub.top_nodes)}
    if lat.converged:
        top = lat.displacements[sub.top_nodes] if len(sub.top_nodes) else np.zeros((1, 3))
        along = float((top @ direction).mean())
        case.update({"reaction_kN": _kn(lat.reactions.sum(axis=0)), "top_displacement_mm": round(along * 1e3, 6),
                     "max_top_displacement_mm": round(float(np.linalg.norm(top, axis=1).max()) * 1e3, 6),
                     "stiffness_kN_per_mm": round(lateral_force / 1e3 / (along * 1e3), 6) if along > 0 else None})
    else:
        case["message"] = lat.message + ("" if nowhere else loose)
        if nowhere:
            case["not_analysed"] = True
    out["lateral"] = case
    return out


def summary_lines(result: dict, name: str = "") -> list[str]:
    """What the ``analyse`` command prints: the model, the two cases, the mechanisms."""
    m = result["model"]
    lines = [f"{name + ': ' if name else ''}{m['nodes']} nodes, {m['elements']} elements ({m['frames']} frames, "
             f"{m['trusses']} trusses), {m['supports']} {m['support']} supports, steel {m['steel']['name']}, "
             f"weight {m['weight_kN']:.3f} kN"]
    if m.get("inferred_elements"):  # members the points do not back are analysed too: never as if measured
        lines.append(f"inferred: {m['inferred_elements']} of the {m['elements']} elements are members the points do "
                     f"not back ({inferred_words(m['inferred_by_origin'])}): the analysis assumes them")
        legs = m.get("inferred_legs") or []
        if legs:  # the load path the points do not show: what to check before trusting a figure
            shown = ", ".join(f"{d['name'].split(' inferred')[0]} ({d['length_m']:.2f} m)" for d in legs[:6])
            lines[-1] += (f"; {len(legs)} of them legs, {sum(d['length_m'] for d in legs):.1f} m of the tower's load "
                          f"path: check them first, longest first: {shown}"
                          + (f" and {len(legs) - 6} more" if len(legs) > 6 else ""))
    left = result["analysed"]["left_out_members"]
    sw = result["self_weight"]
    if left:  # the weight analysed is then less than the model's: say by how much, so the two figures add up
        lines.append(f"left out of the analysis: {len(left)} member(s) no support holds "
                     f"({m['weight_kN'] - sw['weight_kN']:.3f} kN of the {m['weight_kN']:.3f} kN)")
    if result["analysed"].get("warning"):
        lines.append(f"warning: {result['analysed']['warning']}")
    if m.get("continuous_joints") or m.get("rigid_joints"):
        rigid = m.get("rigid_joints") or []
        lines.append(f"truss bracing: {m['continuous_joints']} joint(s) that truss members alone meet in one plane or "
                     "on one line are held by the member running straight through them (frame elements there, "
                     "pin-ended at their other ends)"
                     + (f"; {len(rigid)} with three members or more, none in line, made rigid (node "
                        f"{', '.join(str(v) for v in rigid[:6])}{' ...' if len(rigid) > 6 else ''})" if rigid else ""))
    part = bool(left or result["analysed"].get("left_out_hanging"))
    if sw["converged"]:
        said = f"solved but suspect: {sw['warning']}; " if sw.get("warning") else "converged; "
        lines.append(f"self weight: {said}vertical reactions {sw['reaction_kN'][2]:.3f} kN for a weight of "
                     f"{sw['weight_kN']:.3f} kN{' (the part analysed)' if part else ''} "
                     f"({percent_words(sw['difference_pct'])}); top displacement "
                     f"{sw['top_displacement_mm'][2]:.3f} mm vertical")
    else:
        lines.append(f"self weight: did not converge: {sw['message']}")
    lat = result["lateral"]
    if lat["converged"]:
        stiff = f" (stiffness {lat['stiffness_kN_per_mm']:.3g} kN/mm)" if lat.get("stiffness_kN_per_mm") else ""
        lines.append(f"lateral {lat['load_kN']:g} kN at the top ({lat['top_nodes']} nodes, {lat['azimuth_deg']:g} deg "
                     f"from +x towards +y): converged; horizontal reactions {lat['reaction_kN'][0]:.3f}, "
                     f"{lat['reaction_kN'][1]:.3f} kN; top displacement {lat['top_displacement_mm']:.3f} mm{stiff}")
    else:
        lines.append(f"lateral: {'not analysed' if lat.get('not_analysed') else 'did not converge'}: {lat['message']}")
    mech = result["mechanisms"]
    lines.append(f"mechanisms: {len(mech)}" + ("" if mech else " (none found)"))
    lines += [f"  {x['kind']}: {x['text']}" for x in mech]
    return lines
