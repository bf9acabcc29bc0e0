"""What the command line prints: results on stdout, warnings on stderr, the method's tables.

Tables are the method's two: voxel statistics per resolution
(:data:`VOXEL_HEADERS`) and counts per resolution and threshold
(:data:`COUNT_COLUMNS`), from :class:`~towerskel.core.stats.VoxelStats` or
the sweep's rows.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from .console import format_table

VOXEL_HEADERS = ["resolution m", "dims X x Y x Z", "active voxels", "mean pts/voxel", "max pts/voxel"]
VOXEL_CSV = ["resolution", "nx", "ny", "nz", "active_voxels", "mean_points_per_voxel", "max_points_per_voxel"]
COUNT_COLUMNS = [
    ("resolution", "resolution m"),
    ("threshold", "threshold"),
    ("accepted_points", "accepted points"),
    ("rejected_points", "rejected points"),
    ("nodes", "nodes"),
    ("beams", "beams"),
]


def out(text: str = "") -> None:
    """Results go to stdout."""
    print(text, file=sys.stdout, flush=True)


def warn(text: str) -> None:
    print(f"warning: {text}", file=sys.stderr, flush=True)


def elapsed(t0: float) -> float:
    return time.perf_counter() - t0


def describe_cloud(cloud) -> str:
    off = cloud.offset
    text = f"{cloud.source or 'cloud'}: {cloud.n_total:,} points"
    if cloud.dropped_nonfinite:
        text += f" ({cloud.dropped_nonfinite:,} with NaN/inf coordinates dropped)"
    if any(off):
        text += f", local offset {off[0]:.3f} {off[1]:.3f} {off[2]:.3f} m"
    if cloud.crs:
        text += f", {cloud.crs}"
    return text


def warn_cloud(cloud) -> None:
    """The reader's notes on the data (e.g. float32 rounding far from the origin), and a height that is
    implausible for a tower in the unit read (``towerskel.core.units.size_warning``)."""
    from ..units import cloud_size_warning

    size = cloud_size_warning(cloud) if cloud is not None else None
    for w in (list(cloud.warnings) + ([size] if size else [])) if cloud is not None else ():
        warn(f"{cloud.source}: {w}")


def voxel_row(stats) -> dict:
    """A :class:`VoxelStats` as a row of the voxel table / CSV (the sweep's resolution rows have these keys)."""
    nx, ny, nz = stats.dims
    return {"resolution": float(stats.resolution), "nx": nx, "ny": ny, "nz": nz, "active_voxels": stats.active_voxels, "mean_points_per_voxel": stats.mean_points_per_voxel,
            "max_points_per_voxel": stats.max_points_per_voxel}


def _fmt_res(r: float) -> str:
    return f"{r:g}"


def voxel_table(rows: list[dict]) -> str:
    return format_table(VOXEL_HEADERS,
                        [[_fmt_res(r["resolution"]), f"{r['nx']}x{r['ny']}x{r['nz']}", r["active_voxels"], round(r["mean_points_per_voxel"], 2),
                          r["max_points_per_voxel"]] for r in rows])


def count_table(rows: list[dict]) -> str:
    return format_table([h for _, h in COUNT_COLUMNS],
                        [[_fmt_res(r["resolution"]), r["threshold"], r["accepted_points"], r["rejected_points"],
                          r["nodes"], r["beams"]] for r in rows])


def print_parameters(job) -> None:
    if job.auto is not None:
        p = job.params
        out(f"parameters: r = {p.resolution:g} m, t = {p.threshold} ({job.auto.reason})")


def print_run_summary(job, t_start: float) -> None:
    """Cloud, the two tables, the clean lattice, warnings, seconds and the files written."""
    result, cleaned, cloud = job.pipeline, job.clean, job.cloud
    out(describe_cloud(cloud))
    out()
    out(voxel_table([voxel_row(result.voxel_stats)]))
    out()
    fs = result.filter_stats
    out(count_table([{"resolution": result.voxel_stats.resolution, "threshold": fs.threshold,
                      "accepted_points": fs.accepted_points, "rejected_points": fs.rejected_points,
                      "nodes": result.lattice.n_nodes, "beams": result.lattice.n_edges}]))
    if cleaned is not None:
        out()
        print_clean_summary(cleaned, result.lattice, noun="joints",
                            left_out=bool(((getattr(job, "report", None) or {}).get("evidence") or {})
                                          .get("measured_only_outputs")))
    print_quality(job)
    print_appliance_summary(getattr(job, "appliances", None))
    for w in result.warnings:
        warn(w)
    if result.lattice.n_edges == 0 and not result.warnings:
        warn(empty_graph_hint(result))
    print_timings(job.timings, t_start)
    out()
    for p in job.written.values():
        out(f"wrote {p}")
    print_earlier_files(job.written.values())


def print_earlier_files(written) -> None:
    """A warning per output folder that also holds files of an earlier run (not this run's set: an IFC of a run
    with ``--formats ... ifc`` beside a later run's lattice, which it need not match)."""
    from ..export.outputs import earlier_files

    for folder in sorted({Path(p).parent for p in written}):
        older = earlier_files(folder)
        if older:
            warn(f"{folder}: {len(older)} file(s) there are an earlier run's, not this run's, and need not match "
                 f"its lattice: {', '.join(older)} (delete them, or write to another folder)")


def print_appliance_summary(section) -> None:
    """The inventory in one line (counts per type, which north), the contract's findings, and a warning when the
    north is not what the cloud's CRS should give (a CRS that does not fit the coordinates, pyproj missing)."""
    if not section:
        return
    if not section.get("measured"):
        warn(f"appliances: {section.get('reason', 'not measured')}")
        return
    from ..inventory.report import counts_text

    out(f"appliances: {counts_text(section.get('counts'))} (azimuths from {section.get('north', '')})")
    north = section.get("north", "")
    if section.get("north_note") and north != "true north" and not north.startswith("the cloud's +y axis"):
        warn(f"appliances: {section['north_note']}")
    print_contract(section.get("contract"))


def print_contract(c) -> None:
    """The contract check's findings, then a line per operator and the items nobody declared (run and inspect print
    the same; 'run --contract' printed the count alone, the findings only in the JSON)."""
    if not c:
        return
    out(f"contract {c.get('contract', '')}: {c['issues']} finding(s)")
    for op, o in (c.get("summary") or {}).items():
        out(f"  {op}: declared {o['declared']}, conforming {o['conforming']}, not declared {o['undeclared']}, not "
            f"found {o['not_found']}, out of band {o['out_of_band']}, out of sector {o['out_of_sector']}, over size "
            f"{o['over_size']}")
    if c.get("undeclared"):
        out(f"  declared by no operator: {', '.join(str(x.get('id', '?')) for x in c['undeclared'])}")


def print_quality(job) -> None:
    q = job.quality
    if not q or q.get("verdict") in (None, "not assessed"):
        return
    if q["verdict"] == "ok":
        out(f"quality: {q['verdict_text']}")
    else:
        warn(f"quality: {q['verdict_text']}")
    clean = getattr(job, "clean", None)
    ev = (clean.meta.get("evidence") if clean is not None else None) or {}
    from ..evidence_review import review_table

    for table in review_table(ev):  # the largest missed candidates and unbacked members (all in the JSON report)
        out()
        out(table)


def inferred_text(lattice) -> str:
    """``"32 of them inferred (18 template, 13 unsupported, 1 bridge): the points do not back them"``, or ``""``
    for a lattice whose members the points back (or that carries no evidence)."""
    from ..evidence import inferred_mask, origins

    inferred = inferred_mask(lattice)
    if not inferred.any():
        return ""
    why: dict = {}
    for o in origins(lattice)[inferred].tolist():
        why[o] = why.get(o, 0) + 1
    return (f"{int(inferred.sum())} of them inferred ("
            + ", ".join(f"{n} {o}" for o, n in sorted(why.items(), key=lambda kv: (-kv[1], kv[0])))
            + "): the points do not back them")


def print_clean_summary(cleaned, raw=None, noun: str = "nodes", left_out: bool = False) -> None:
    """The clean lattice's line; ``left_out``: the inferred members are not in the outputs (--measured-only)."""
    by = cleaned.class_counts()
    if cleaned.n_edges:
        inferred = inferred_text(cleaned)
        out(f"clean lattice: {cleaned.n_nodes} {noun}, {cleaned.n_edges} members ("
            + ", ".join(f"{k} {v}" for k, v in sorted(by.items())) + ")"
            # the counts hold the members the points do not back: say how many, as every output does
            + (f"; {inferred}" + ("; left out of the clean outputs (--measured-only)" if left_out else "")
               if inferred else ""))
        return
    out("clean lattice: empty")
    if raw is not None and raw.n_edges:
        warn(f"the cleaning kept none of the raw graph's {raw.n_edges} beams "
             "(too sparse or too fragmented: every piece looked like a spur or noise)")


def print_bim_summary(bim: dict) -> None:
    """How the IFC / FE outputs sized the members, and the mechanisms their model has."""
    m = bim["members"]
    where = {"cloud": "measured in the cloud", "ifc": "from the IFC profiles"}.get(m["source"])
    if where is None:
        out(f"members sized: all {m['members']} by class defaults (give the cloud to measure them)")
    elif not m["measured"]:  # the cloud was given: none of its members holds enough points (a sparse scan)
        out(f"members sized: all {m['members']} by class defaults ("
            + ("no member has enough points in the cloud to be measured" if m["source"] == "cloud"
               else "the IFC holds no member profile") + ")")
    else:
        out(f"members sized: {m['measured']} of {m['members']} {where}"
            + (", the others by class defaults" if m["measured"] < m["members"] else ""))
    for w in bim.get("warnings") or ():
        warn(w)
    mech = bim.get("mechanisms") or {}
    model = bim.get("model") or {}
    left = int(model.get("left_out") or 0)
    analysis = [w for k, w in (("opensees", "the OpenSees script"), ("std", "the STAAD file"),
                               ("ifc", "the IFC's analysis view")) if k in (bim.get("analysis_outputs") or ())]
    if mech:
        # the analysis models hold only the part the supports hold: say how many members they leave out
        where = ", ".join(analysis[:-1]) + " and " + analysis[-1] if len(analysis) > 1 else "".join(analysis)
        gone = (f"; {left} of its {model.get('elements', '?')} members no support holds are left out of {where}"
                if left and analysis else "")
        warn("the frame model has mechanisms (" + ", ".join(f"{v} {k}" for k, v in mech.items())
             + f"){gone}: towerskel analyse lists them")


def print_timings(timings: dict, t_start: float) -> None:
    if timings:
        out()
        parts = [f"{k} {v:.2f} s" for k, v in timings.items() if isinstance(v, (int, float))]
        out("seconds: " + ", ".join(parts) + f"; total {elapsed(t_start):.2f} s")


def empty_graph_hint(result) -> str:
    fs, vs = result.filter_stats, result.voxel_stats
    t, mx = fs.threshold, vs.max_points_per_voxel
    if fs.kept_voxels == 0 or t > mx:
        return (f"no voxel holds {t} or more points (the fullest holds {mx}): the graph is empty; "
                f"lower the threshold -t or use a coarser resolution -r")
    return "the skeleton has no beams (the kept voxels are too few or isolated); lower -t or use a coarser -r"
