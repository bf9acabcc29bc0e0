"""Benchmark ``towerskel compare`` on pairs of generated surveys: planted changes found, unchanged pairs quiet.

For each case (preset x seed x noise kind) the tower (the preset with the
``light`` appliance layout drawn from the seed: panels on T-arms, radio
units, a dish, an omni antenna) is sampled three times:

* the **earlier** survey;
* an **unchanged** later survey: an independent cloud (its own seed, noise
  and density) of the same tower, with a georeference error within the
  stated accuracy (a shift of up to ``--accuracy`` and a turn about the
  vertical);
* a **changed** later survey (its own cloud and georeference error too) of
  the tower with five planted changes (``core.synthetic.deform.plant_changes``):
  a 2 cm bow on a member of 2.7-3.3 m (leg, diagonal or horizontal, drawn
  from the seed), a missing diagonal, a panel moved 0.3 m (up, down or
  sideways), another panel re-aimed by 5 degrees, an added 0.6 m dish;
* a **replaced** later survey (its own cloud and georeference error) of the
  tower with one panel replaced by one of another size on the same mount
  (:func:`replace_plan`: 0.5 m longer or shorter, its lower end where the
  earlier one's was, 2-3 cm deeper or shallower, re-tilted 2-4 degrees),
  which must be reported *replaced*, not moved, re-aimed or re-tilted.

The one job runs once on each cloud; both later surveys are compared with
the earlier one.  A planted change is *found* when the comparison reports a
change of its kind at its place (a member within 0.3 m, an appliance within
0.5 m); every other reported change is a *false* one.  The table gives, per
preset and noise kind, how often each planted change was found, the unchanged
pairs with no false change, and the false changes in the changed and replaced pairs; a second table counts
the missed planted moves, re-aims and added items by where they were lost (:func:`lost_where`: an inventory did
not find the item or mis-sized it, too few of its points registered, its registration slid, or it read under
the level), each case's line saying what the comparison read.

``--timing`` also times, in fresh processes taking turns, ``towerskel run
EARLIER --clean`` against ``towerskel compare EARLIER LATER`` (with each
``--timing-workers``: 1, the surveys one after the other; 2, the later one's
job and inventory in a second process) on the default tower at ``--points``
(the target: a pair compared in at most 2 x one run: the median and the best
of the turns, and the CPU -- user + system of the command and its second
process -- against the run's), and prints the comparison's stages (its
``compare.json`` seconds: each survey's job and inventory, the alignment, the
measurements, the appliances' changes, the writing) and the load average
around each turn.  ``--timing-results`` also
times ``towerskel compare RUN_A RUN_B`` of the two clouds' earlier results
(their folders of ``run --clean --appliances``: the stored lattices and
inventories read, not made again).  ``--timing-only`` skips
the detection cases.

    .venv/bin/python scripts/benchmark_compare.py                                # 6.2 M points, 4 presets x 3 seeds x 2 kinds
    .venv/bin/python scripts/benchmark_compare.py --points 2e6 --presets default --seeds 0 1 --kinds drone
    .venv/bin/python scripts/benchmark_compare.py --points 2e6 --cache /tmp/bc    # the surveys kept: a second run re-evaluates the rules only
    .venv/bin/python scripts/benchmark_compare.py --timing 3 --presets default --seeds 0 --kinds drone
    .venv/bin/python scripts/benchmark_compare.py --points 6.2e6 --timing 2 --timing-only --timing-workers 1 2
    .venv/bin/python scripts/benchmark_compare.py --points 6.2e6 --timing 2 --timing-only --timing-results
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from towerskel.core.cloud import PointCloud
from towerskel.core.compare import CompareParams, compare_surveys
from towerskel.core.compare.survey import load_survey
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.deform import plant_changes

#: noise kinds: the cloud options of the earlier and of the later survey, and the later one's share of points
KINDS = {
    # the preset's drone cloud; the later one noisier and sparser
    "drone": ({}, {"noise_factor": 1.33}, 0.8),
    # both blurred like the published case study (3 cm, stray matches), the later one sparser
    "blurred": ({"noise": 0.03, "fuzz_fraction": 0.006}, {"noise": 0.03, "fuzz_fraction": 0.006}, 0.7),
}
PLANTED_KINDS = ("bent", "missing", "moved", "re-aimed", "added", "replaced")
FOUND_M = {"member": 0.3, "appliance": 0.5}


def misregister(cloud: PointCloud, rng, accuracy: float) -> PointCloud:
    """The cloud with a georeference error within ``accuracy``: a shift of up to it, a turn about the
    vertical moving the top by up to it."""
    g = cloud.global_xyz()
    c = g.mean(axis=0)
    d = rng.normal(size=3)
    shift = d / np.linalg.norm(d) * rng.uniform(0.2, 1.0) * accuracy
    h = float(np.ptp(g[:, 2])) or 1.0
    a = rng.uniform(-1, 1) * accuracy / h
    R = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return PointCloud.from_global((g - c) @ R.T + c + shift, offset=cloud.offset, source=cloud.source)


def plant(truth, rng) -> list:
    """The five planted changes of the module doc, drawn from ``rng``."""
    from towerskel.core.inventory.record import ApplianceRecord

    cls = np.asarray(truth.edge_class, dtype=object)
    L = truth.edge_lengths()
    cand = np.flatnonzero(np.isin(cls, ("leg", "diagonal", "horizontal")) & (L >= 2.7) & (L <= 3.3))
    if len(cand) == 0:
        st = np.flatnonzero(np.isin(cls, ("leg", "diagonal", "horizontal")))
        cand = st[np.argsort(np.abs(L[st] - 3.0))[:5]]
    bow = int(rng.choice(cand))
    mid = 0.5 * (truth.nodes[truth.edges[:, 0]] + truth.nodes[truth.edges[:, 1]])
    diag = np.flatnonzero((cls == "diagonal") & (np.linalg.norm(mid - mid[bow], axis=1) > 3.0))
    gone = int(rng.choice(diag))
    apps = [d for d in truth.meta.get("appliances", []) if d["extra"].get("sampled_as") != "member"]
    panels = [d for d in apps if d["type"] == "panel"]
    rng.shuffle(panels)
    changes = [{"kind": "bow", "member": bow, "rise_m": 0.02}, {"kind": "missing", "member": gone}]
    if len(panels) >= 2:
        p = panels[0]
        up = np.asarray(p["up"])
        side = np.cross(up, np.asarray(p["boresight"]))
        direction = [up, -up, side / np.linalg.norm(side)][int(rng.integers(3))]
        changes.append({"kind": "move", "appliance": p["id"], "delta": tuple(0.3 * direction)})
        changes.append({"kind": "turn", "appliance": panels[1]["id"], "azimuth_deg": float(rng.choice([-5.0, 5.0]))})
    # a 0.6 m dish on the leg nearest the existing dish (or leg 0), 4 m below it, facing out
    dishes = [d for d in apps if d["type"] == "dish"]
    H = float(truth.nodes[:, 2].max() - truth.nodes[:, 2].min())
    if dishes:
        c = np.asarray(dishes[0]["centre"]) - [0.0, 0.0, 4.0]
        b = np.asarray(dishes[0]["boresight"])
    else:
        c = truth.offset + [0.0, 0.0, 0.5 * H]
        b = np.array([0.0, 1.0, 0.0])
    out = np.r_[c[:2] - truth.offset[:2], 0.0]
    out /= max(np.linalg.norm(out), 1e-9)
    c = c + 0.6 * out
    changes.append({"kind": "add", "record": ApplianceRecord(type="dish", centre=tuple(c), length_m=0.6, width_m=0.6,
                                                             depth_m=0.25, up=(0.0, 0.0, 1.0), boresight=tuple(b),
                                                             mount="pipe")})
    return changes


def replace_plan(truth, rng) -> list:
    """One panel of ``truth`` (drawn from ``rng``) replaced by one of another size on the same mount: taken away,
    and a panel 0.5 m longer (0.5 m shorter when it is over 1.6 m) added with its lower end where the earlier
    one's was (a radio unit below it stays clear), 3 cm deeper (2 cm shallower) and tilted 2-4 degrees more or
    less; [] for a tower without panels."""
    from towerskel.core.inventory.record import ApplianceRecord

    panels = [d for d in truth.meta.get("appliances", []) if d["type"] == "panel"
              and d["extra"].get("sampled_as") != "member"]
    if not panels:
        return []
    old = ApplianceRecord.from_dict(panels[int(rng.integers(len(panels)))])
    grow = old.length_m <= 1.6
    L = old.length_m + (0.5 if grow else -0.5)
    D = old.depth_m + (0.03 if grow else -0.02)
    up, b = np.asarray(old.up), np.asarray(old.boresight)
    axis = np.cross(b, up)
    axis /= np.linalg.norm(axis)
    a = math.radians(float(rng.choice([-1.0, 1.0]) * rng.uniform(2.0, 4.0)))

    def turn(v):
        return v * math.cos(a) + np.cross(axis, v) * math.sin(a) + axis * (axis @ v) * (1 - math.cos(a))

    bottom = np.asarray(old.centre) - 0.5 * old.length_m * up
    new_up, new_b = turn(up), turn(b)
    centre = bottom + 0.5 * L * new_up + 0.5 * (D - old.depth_m) * new_b  # its back on the same brackets
    new = ApplianceRecord(type="panel", centre=tuple(centre), length_m=L, width_m=old.width_m, depth_m=D,
                          up=tuple(new_up), boresight=tuple(new_b), mount=old.mount, mount_ref=old.mount_ref,
                          operator=old.operator)
    return [{"kind": "remove", "appliance": old.id}, {"kind": "add", "record": new}]


def _as_replaced(records: list) -> list:
    """The planted records of :func:`replace_plan` (a removal and an addition) as one ``replace`` record, at the
    earlier panel's centre."""
    rem = next(r for r in records if r["kind"] == "remove")
    add = next(r for r in records if r["kind"] == "add")
    return [{"kind": "replace", "appliance": rem["appliance"], "type": rem["type"], "at": rem["at"],
             "later_at": add["at"], "later_id": add["appliance"]}]


def _where(rec: dict) -> tuple[str, np.ndarray]:
    if rec["kind"] in ("bow", "missing"):
        return "member", 0.5 * (np.asarray(rec["from"]) + np.asarray(rec["to"]))
    key = {"move": "from", "turn": "at", "add": "at", "remove": "at", "replace": "at"}[rec["kind"]]
    return "appliance", np.asarray(rec[key], dtype=float)


KIND_OF = {"bow": "bent", "missing": "missing", "move": "moved", "turn": "re-aimed", "add": "added",
           "replace": "replaced"}


def score(report: dict, planted: list) -> dict:
    """Which planted changes were found, and how many reported changes are false."""
    found = {}
    used = set()
    changes = report["changes"]
    for rec in planted:
        what, at = _where(rec)
        kind = KIND_OF[rec["kind"]]
        hit = None
        for i, c in enumerate(changes):
            if i in used or c["kind"] != kind or c["what"] != what or c["x"] is None:
                continue
            if np.linalg.norm(np.array([c["x"], c["y"], c["z"]], dtype=float) - at) <= FOUND_M[what]:
                hit = i
                break
        if hit is not None:
            used.add(hit)
        found[kind] = hit is not None
    return {"found": found, "false": [c for i, c in enumerate(changes) if i not in used]}


#: the planted appliance changes whose misses :func:`lost_where` sorts by cause
LOST_KINDS = ("moved", "re-aimed", "added")
#: an inventory's box this much (a share) longer or shorter than the item drew it mis-sized
MIS_SIZED = 0.25


def lost_where(report: dict, rec: dict, truth_apps: list) -> str:
    """Where a missed planted move, turn or addition ``rec`` (a ``planted_changes`` record) was lost, from the
    comparison's appliance rows (``report["appliances"]["rows"]``): ``"inventory: ..."`` (the earlier inventory --
    the later one for an added item -- did not find it within 0.5 m, or drew its box 25 % or more longer or
    shorter than the item), ``"not measured: ..."`` (found, but registered on too few of its points, its aim not
    measured), ``"registration slid: ..."`` (a move taken for a slide along its own shape, unmoved) or ``"under the
    level: ..."`` (measured, read under the level of detection or the resolution); the text after the colon says
    what the row read."""
    rows = [r for r in report.get("appliances", {}).get("rows", []) if r["type"] == rec["type"]]
    _, at = _where(rec)

    def near(r, tag):
        c = r.get(f"{tag}_centre")
        return c is not None and np.linalg.norm(np.asarray(c, dtype=float) - at) <= FOUND_M["appliance"]

    if rec["kind"] == "add":
        later = [r for r in rows if not r["earlier_id"] and near(r, "later")]
        if not later:
            return "inventory: the later inventory holds no such item there"
        r = later[0]
        return f"under the level: {r['state']}, {r['change'] or 'no change'} ({r['note'][:60]})"
    truth = next((d for d in truth_apps if d.get("id") == rec["appliance"]), None)
    earlier = [r for r in rows if r["earlier_id"] and near(r, "earlier")]
    if not earlier:
        later = [r for r in rows if not r["earlier_id"] and near(r, "later")]
        return "inventory: the earlier inventory holds no such item there" + \
            (f" (the later one does: {later[0]['state']}, {later[0]['change'] or 'no change'})" if later else "")
    r = min(earlier, key=lambda w: np.linalg.norm(np.asarray(w["earlier_centre"], dtype=float) - at))
    if truth is not None and abs(r["earlier_size_m"][0] - truth["length_m"]) > MIS_SIZED * truth["length_m"]:
        return f"inventory: the earlier box {r['earlier_size_m'][0]:.2f} m long for {truth['length_m']:.2f} m"
    share = r.get("found_share", float("nan"))
    if rec["kind"] == "move":
        if "move_m" not in r:
            return f"not measured: {r['state']}, {100 * share:.0f} % of its points registered"
        if "slid" in r.get("note", ""):
            return f"registration slid: {100 * r['move_m']:.1f} cm, taken as unmoved"
        return f"under the level: read {100 * r['move_m']:.1f} cm ({r['change'] or 'no change'})"
    if "azimuth_change_deg" not in r:
        return f"not measured: {r['state']}, {100 * share:.0f} % of its points registered, its aim not measured"
    level = r["azimuth_sigma_deg"] * r.get("threshold_sigmas", float("nan"))
    return f"under the level: read {r['azimuth_change_deg']:+.2f} deg, level {level:.2f} deg"


def causes_table(results: list) -> str:
    """The missed planted moves, re-aims and added items of ``results`` counted by where they were lost
    (:func:`lost_where`'s words before the colon)."""
    counts: dict = {}
    for r in results:
        for kind, why in r.get("lost", {}).items():
            cause = why.split(":")[0]
            counts.setdefault(cause, {k: 0 for k in LOST_KINDS})[kind] += 1
    lines = ["| lost where | " + " | ".join(f"{k} (missed)" for k in LOST_KINDS) + " |",
             "|---|" + "---|" * len(LOST_KINDS)]
    for cause in sorted(counts):
        lines.append(f"| {cause} | " + " | ".join(str(counts[cause][k]) for k in LOST_KINDS) + " |")
    return "\n".join(lines)


def _surveys_of(clouds: dict, appliances: bool) -> dict:
    """Each cloud's survey (its job's clean lattice) with its appliance inventory taken: what a comparison starts
    from, before its own rules."""
    from towerskel.core.compare.appliances import survey_appliances
    from towerskel.core.compare.survey import SurveyOptions

    out = {}
    for tag, cloud in clouds.items():
        s = load_survey(cloud, options=SurveyOptions(), name="earlier" if tag == "earlier" else None,
                        role="earlier" if tag == "earlier" else "later")
        if appliances:
            s.inventory = survey_appliances(s.lattice, s.cloud)
        out[tag] = s.portable()
    return out


def run_case(preset: str, seed: int, kind: str, points: int, accuracy: float, appliances: bool,
             workers: int = 1, cache: str | None = None) -> dict:
    """One case (see the module doc).  ``cache``: a folder keeping each case's surveys (the jobs' lattices and
    the inventories, :func:`_surveys_of`) once made, so the comparison's rules are evaluated again in minutes;
    what the jobs or the inventory make is taken from it as it was when the case was first run (delete the
    folder after changing those)."""
    rng = np.random.default_rng([seed, 7])
    spec = get_preset(preset, appliances="light", appliance_seed=seed)
    truth = build_tower(spec)
    opts_a, opts_b, share = KINDS[kind]
    opts_b = dict(opts_b)
    if "noise_factor" in opts_b:
        opts_b["noise"] = spec.noise * opts_b.pop("noise_factor")
    planted_truth = plant_changes(truth, plant(truth, rng))
    swap = replace_plan(truth, np.random.default_rng([seed, 8]))  # its own draws: the five above as before
    replaced_truth = plant_changes(truth, swap) if swap else None
    t0 = time.perf_counter()
    surveys = None
    if cache:
        import pickle

        stored = Path(cache) / f"{preset}_{kind}_{seed}_{points}_{accuracy:g}{'' if appliances else '_noapp'}.pkl"
        surveys = pickle.loads(stored.read_bytes()) if stored.is_file() else None
    if not cache or surveys is None:
        earlier = sample_cloud(truth, points, seed=1000 + seed, source=f"{preset} {seed} earlier", **opts_a)
        same = misregister(sample_cloud(truth, int(share * points), seed=2000 + seed, source="unchanged", **opts_b),
                           rng, accuracy)
        changed = misregister(sample_cloud(planted_truth, int(share * points), seed=3000 + seed, source="changed",
                                           **opts_b), rng, accuracy)
        clouds = {"earlier": earlier, "unchanged": same, "changed": changed}
        if replaced_truth is not None:
            clouds["replaced"] = misregister(sample_cloud(replaced_truth, int(share * points), seed=4000 + seed,
                                                          source="replaced", **opts_b), rng, accuracy)
        if cache:
            surveys = _surveys_of(clouds, appliances)
            stored.parent.mkdir(parents=True, exist_ok=True)
            stored.write_bytes(pickle.dumps(surveys, protocol=5))
        else:
            surveys = dict(clouds)
    t_gen = time.perf_counter() - t0
    params = CompareParams(georef_accuracy=accuracy, appliances=appliances, workers=workers)
    t0 = time.perf_counter()
    a = surveys["earlier"] if cache else load_survey(surveys["earlier"], options=params.survey, name="earlier")
    t_a = time.perf_counter() - t0
    rows = {}
    for tag in ("unchanged", "changed", "replaced"):
        if tag not in surveys:
            continue
        t0 = time.perf_counter()
        cmp = compare_surveys(a, surveys[tag], params)
        rows[tag] = {"report": cmp.report, "seconds": time.perf_counter() - t0, "stages": dict(cmp.seconds)}
    s_same = score(rows["unchanged"]["report"], [])
    s_chg = score(rows["changed"]["report"], planted_truth.meta["planted_changes"])
    found, replaced_false, planted = dict(s_chg["found"]), [], list(planted_truth.meta["planted_changes"])
    lost = {KIND_OF[p["kind"]]: lost_where(rows["changed"]["report"], p, truth.meta.get("appliances", []))
            for p in planted if KIND_OF.get(p["kind"]) in LOST_KINDS and not found.get(KIND_OF[p["kind"]])}
    if replaced_truth is not None:
        swapped = _as_replaced(replaced_truth.meta["planted_changes"])
        s_rep = score(rows["replaced"]["report"], swapped)
        found.update(s_rep["found"])
        replaced_false = [_brief(c) for c in s_rep["false"]]
        planted += swapped
    return {"preset": preset, "seed": seed, "kind": kind, "points": points,
            "unchanged_false": [_brief(c) for c in s_same["false"]], "found": found,
            "changed_false": [_brief(c) for c in s_chg["false"]], "replaced_false": replaced_false, "lost": lost,
            "planted": planted, "seconds": {"generate": t_gen, "earlier_job": t_a,
                                                                          "unchanged": rows["unchanged"]["seconds"],
                                                                          "changed": rows["changed"]["seconds"]},
            "stages": rows["changed"]["stages"],
            "alignment": {t: rows[t]["report"]["alignment"]["residual_rms_m"] for t in rows},
            "appliances_found": {t: (rows[t]["report"]["appliances"].get("earlier_found"),
                                     rows[t]["report"]["appliances"].get("later_found")) for t in rows}}


def _brief(c: dict) -> str:
    v = "" if c["value"] is None else (f" {100 * c['value']:.1f} cm" if c["unit"] == "m" else f" {c['value']:+.1f} deg")
    return f"{c['kind']} {c['what']} {c['id']} ({c['class']}){v}"


def table(results: list) -> str:
    groups: dict = {}
    for r in results:
        groups.setdefault((r["preset"], r["kind"]), []).append(r)
    groups[("all", "")] = results
    head = ["preset", "noise", "pairs"] + [f"{k} found" for k in PLANTED_KINDS] + \
           ["unchanged 0 false", "false (changed)", "false (replaced)", "s / pair"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (p, k), rs in groups.items():
        n = len(rs)
        cells = [p, k, str(n)]
        for kind in PLANTED_KINDS:
            hits = [r["found"].get(kind) for r in rs if kind in r["found"]]
            cells.append(f"{sum(hits)}/{len(hits)}" if hits else "-")
        cells.append(f"{sum(1 for r in rs if not r['unchanged_false'])}/{n}")
        cells.append(str(sum(len(r["changed_false"]) for r in rs)))
        cells.append(str(sum(len(r.get("replaced_false", [])) for r in rs)))
        cells.append(f"{statistics.median(r['seconds']['changed'] for r in rs):.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def timing(points: int, runs: int, accuracy: float, workers=(1,), results: bool = False) -> dict:
    """``towerskel run A --clean`` against ``towerskel compare A B --workers W`` in fresh processes, taking
    turns; per compare its stages (``compare.json`` seconds) and the 1-minute load average around each turn.
    ``results``: also ``towerskel compare RUN_A RUN_B --workers 1`` of the two clouds' earlier results (run
    folders of ``run --clean --appliances``, made once before the turns: what a fleet compares)."""
    import os

    from towerskel.core.io import write_ply

    rng = np.random.default_rng(5)
    truth = build_tower(get_preset("default", appliances="light", appliance_seed=0))
    with tempfile.TemporaryDirectory(prefix="towerskel-bench-compare-") as d:
        d = Path(d)
        write_ply(d / "a.ply", sample_cloud(truth, points, seed=1))
        write_ply(d / "b.ply", misregister(sample_cloud(truth, points, seed=2), rng, accuracy))
        exe = [sys.executable, "-m", "towerskel"]
        cmds = {"run --clean": exe + ["run", str(d / "a.ply"), "--clean", "-q", "-o", str(d / "run"), "--force"]}
        for w in workers:  # 0: the command's default (no --workers; a tree from before the option too)
            cmds[f"compare --workers {w}" if w else "compare"] = \
                exe + ["compare", str(d / "a.ply"), str(d / "b.ply"), "-q", "-o", str(d / f"cmp{w}"), "--force"] + \
                (["--workers", str(w)] if w else [])
        if results:
            for s in ("a", "b"):
                subprocess.run(exe + ["run", str(d / f"{s}.ply"), "--clean", "--appliances", "-q", "-o",
                                      str(d / f"run_{s}"), "--force"], check=True, stdout=subprocess.DEVNULL)
            cmds["compare results"] = exe + ["compare", str(d / "run_a"), str(d / "run_b"), "-q", "-o",
                                             str(d / "cmpR"), "--force", "--workers", "1"]
        times: dict = {k: [] for k in cmds}
        cpu: dict = {k: [] for k in cmds}  # user + system seconds of the process and its own (a second survey's)
        stages: dict = {k: [] for k in cmds if k != "run --clean"}
        ratios: dict = {k: [] for k in stages}
        cpu_ratios: dict = {k: [] for k in stages}
        loads = []
        for _ in range(runs):
            pair, pair_cpu = {}, {}
            for k, c in cmds.items():
                loads.append(os.getloadavg()[0])
                u0 = _children_cpu()
                t0 = time.perf_counter()
                subprocess.run(c, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                pair[k] = time.perf_counter() - t0
                pair_cpu[k] = _children_cpu() - u0
                times[k].append(pair[k])
                cpu[k].append(pair_cpu[k])
                if k in stages:
                    w = k.rsplit(" ", 1)[1] if "--workers" in k else "R" if k == "compare results" else "0"
                    rep = json.loads((d / f"cmp{w}" / "compare.json").read_text())
                    stages[k].append(rep["seconds"])
            loads.append(os.getloadavg()[0])
            for k in ratios:
                ratios[k].append(pair[k] / pair["run --clean"])
                cpu_ratios[k].append(pair_cpu[k] / max(pair_cpu["run --clean"], 1e-9))
    med_stages = {k: {s: statistics.median(r.get(s, 0.0) for r in v) for s in v[0]} for k, v in stages.items()}
    return {"points": points, "runs": runs, "median_s": {k: statistics.median(v) for k, v in times.items()},
            "ratio_median": {k: statistics.median(v) for k, v in ratios.items()}, "ratios": ratios,
            "ratio_best": {k: min(times[k]) / min(times["run --clean"]) for k in ratios},
            "cpu_s": cpu, "cpu_ratios": cpu_ratios,
            "stages_median_s": med_stages, "load": [min(loads), max(loads)]}


def _children_cpu() -> float:
    """User + system seconds of this process's ended children (and theirs) so far."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _print_timing(t: dict) -> None:
    print(f"\ntiming at {t['points']:,} points, {t['runs']} turns, load {t['load'][0]:.1f}-{t['load'][1]:.1f}: "
          f"run --clean {t['median_s']['run --clean']:.1f} s (median)")
    for k, r in t["ratio_median"].items():
        print(f"  {k}: {t['median_s'][k]:.1f} s, compare / run = {r:.2f} "
              f"(turns: {', '.join(f'{x:.2f}' for x in t['ratios'][k])}; best of each {t['ratio_best'][k]:.2f}); "
              f"CPU (user + system) / run's: {statistics.median(t['cpu_ratios'][k]):.2f} "
              f"(turns: {', '.join(f'{x:.2f}' for x in t['cpu_ratios'][k])})")
    keys = []
    for st in t["stages_median_s"].values():
        keys += [s for s in st if s not in keys]
    head = ["stage (s, median)"] + list(t["stages_median_s"])
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for s in keys:
        print(f"| {s} | " + " | ".join(f"{st[s]:.2f}" if s in st else "-" for st in t["stages_median_s"].values())
              + " |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=float, default=6.2e6)
    ap.add_argument("--presets", nargs="+", default=["default", "triangular", "k-brace", "tall-slender"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--kinds", nargs="+", default=list(KINDS), choices=list(KINDS))
    ap.add_argument("--accuracy", type=float, default=0.1, help="stated georeference accuracy, m (default 0.1)")
    ap.add_argument("--no-appliances", dest="appliances", action="store_false")
    ap.add_argument("--timing", type=int, default=0, metavar="RUNS", help="also time run vs compare, RUNS turns")
    ap.add_argument("--timing-workers", type=int, nargs="+", default=[1], choices=(0, 1, 2), metavar="W",
                    help="the compare's --workers to time (default 1; 1 2 times both; 0: without --workers, the "
                         "command's default)")
    ap.add_argument("--timing-only", action="store_true", help="only the timing, no detection cases")
    ap.add_argument("--timing-results", action="store_true",
                    help="also time 'compare RUN_A RUN_B' of the two clouds' run folders (run --clean --appliances)")
    ap.add_argument("--workers", type=int, default=1, choices=(1, 2),
                    help="the detection cases' CompareParams.workers (default 1; 2 must give the same answers)")
    ap.add_argument("--json", metavar="FILE", help="write every case's result as JSON")
    ap.add_argument("--cache", metavar="DIR",
                    help="keep each case's surveys (the jobs' lattices and both inventories) in DIR and read them "
                         "from there when present: the comparison's rules evaluated again without the jobs")
    args = ap.parse_args(argv)
    results = []
    for preset in [] if args.timing_only else args.presets:
        for kind in args.kinds:
            for seed in args.seeds:
                r = run_case(preset, seed, kind, int(args.points), args.accuracy, args.appliances, args.workers,
                             args.cache)
                results.append(r)
                miss = [k for k, v in r["found"].items() if not v]
                print(f"{preset:14s} {kind:8s} seed {seed}: missed {miss or 'none'}; false (unchanged) "
                      f"{r['unchanged_false'] or 'none'}; false (changed) {r['changed_false'] or 'none'}; "
                      f"false (replaced) {r['replaced_false'] or 'none'}; "
                      f"{r['seconds']['changed']:.1f} s", flush=True)
                for lost, why in r["lost"].items():  # not ``kind``: the loop's noise kind
                    print(f"    {lost} lost -- {why}")
    if results:
        print()
        print(table(results))
        print()
        print(causes_table(results))
    out = {"results": results}
    if args.timing:
        out["timing"] = timing(int(args.points), args.timing, args.accuracy, args.timing_workers, args.timing_results)
        _print_timing(out["timing"])
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
