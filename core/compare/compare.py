"""``compare_surveys``: what changed on a tower between two surveys (see docs/compare.md).

1. Each survey is loaded (:mod:`.survey`): a cloud runs through the one job
   (:func:`towerskel.core.job.run_job`, the clean lattice), a lattice is read
   with its cloud.
2. The later survey is aligned on the earlier one (:mod:`.align`): by the
   georeference, then on the structure's joints.
3. The members of both lattices become one model with stable ids, and both
   clouds are measured against it (:mod:`.members`, :mod:`.evidence`).
4. Members missing, added, displaced or bent are decided from those
   measurements and their errors; appliances added, removed, moved, re-aimed
   or re-tilted likewise (:mod:`.appliances`).

The result (:class:`Comparison`) holds everything the outputs need
(:mod:`.outputs`: JSON, CSV, the change lattice as text and DXF, each
survey's lattice with its ids, the HTML report).
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputFileError, ParameterError
from .survey import Survey, SurveyOptions, _same_file, check_source, load_survey, read_only, refuse_other_crs

#: the measuring radius about a member is this many voxels of the run's resolution ...
RADIUS_VOXELS = 3.0
#: ... or this (m) when the resolution is not known
DEFAULT_RADIUS_M = 0.15
#: what the comparison itself imports once the surveys are loaded (the alignment's, the chords' and the
#: registrations' KD-tree alone, :mod:`towerskel.core.spatial`; scipy.special's binomial for the members' points),
#: imported beside the surveys' loading -- a run's folder is a lattice and a cloud read, numpy and file work that
#: leaves the interpreter free.  Not the packages scipy.spatial, scipy.ndimage, scipy.optimize and scipy.stats:
#: nothing of the comparison needs more of them than it loads itself (0.8 s of CPU together)
PRELOAD = ("towerskel.core.spatial:cKDTree", "scipy.special._ufuncs")
#: a later survey whose georeference differs from the earlier one's by more than this many stated accuracies
#: (after the structural fit) gets a warning
GEOREF_WARN_FACTOR = 3.0


@dataclass
class CompareParams:
    """The comparison's settings (every threshold follows from the measurements' errors; see docs/compare.md).

    georef_accuracy: the surveys' stated georeference accuracy (m): the first joint gate is 3x it;
    fit: ``rigid`` (default) or ``similarity`` (also a scale: photogrammetry without control);
    min_bow_ratio: a bow change under ``length / min_bow_ratio`` is never reported (the straightness
        tolerance of steel members, L/1000); 0 reports any significant one;
    min_displacement: a displacement under this (m) is never reported (default 0: any significant one);
    alpha: the false-change probability of a whole comparison the detection level is set for;
    appliances: also compare the appliances;
    radius: the measuring radius about a member (m); None: 3 voxels of the run's resolution;
    survey: how the clouds are read and run (resolution, threshold, classes, units, ...);
    workers: 1 (default): everything one after the other in this process; 2: the later survey's job and
        appliance inventory in a second process while this one runs the earlier survey's, and the two clouds
        measured in two threads, the appliances' registrations and the HTML's elevations shared with a forked
        process (:mod:`.forked`) (the same answers: the same code on the same data; see
        :func:`default_workers` for when the command line asks for it).
    """

    georef_accuracy: float = 0.1
    fit: str = "rigid"
    min_bow_ratio: float = 1000.0
    min_displacement: float = 0.0
    alpha: float = 0.01
    appliances: bool = True
    radius: float | None = None
    survey: SurveyOptions = field(default_factory=SurveyOptions)
    workers: int = 1

    def validate(self) -> "CompareParams":
        if not (np.isfinite(self.georef_accuracy) and 0 < self.georef_accuracy <= 100):
            raise ParameterError(f"--georef-accuracy must be a length in (0, 100] m, got {self.georef_accuracy:g}")
        if self.fit not in ("rigid", "similarity"):
            raise ParameterError(f"--fit must be rigid or similarity, not {self.fit!r}")
        if not (np.isfinite(self.min_bow_ratio) and self.min_bow_ratio >= 0):
            raise ParameterError(f"--min-bow-ratio must be 0 or more, got {self.min_bow_ratio:g}")
        if not (np.isfinite(self.min_displacement) and self.min_displacement >= 0):
            raise ParameterError(f"--min-displacement must be a length >= 0 m, got {self.min_displacement:g}")
        if not 0 < self.alpha < 1:
            raise ParameterError(f"--alpha must lie strictly between 0 and 1, got {self.alpha:g}")
        if not (isinstance(self.workers, int) and 1 <= self.workers <= 2):
            raise ParameterError(f"--workers must be 1 or 2 for one pair, got {self.workers!r}")
        if self.radius is not None and not (np.isfinite(self.radius) and 0.01 <= self.radius <= 2.0):
            raise ParameterError(f"--radius must lie in [0.01, 2] m, got {self.radius:g}")
        return self


@dataclass
class Comparison:
    earlier: Survey
    later: Survey
    alignment: object
    model: object
    members: object
    appliances: dict
    offset: np.ndarray
    params: CompareParams
    radius: float
    later_edge_model: np.ndarray  # per later edge: its model member, -1 for none
    seconds: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    report: dict = field(default_factory=dict)
    appliance_records: dict = field(default_factory=dict)  # "earlier" / "later": records with stable ids
    _frames: dict = field(default_factory=dict, repr=False)

    def frame(self, which: str):
        """The :class:`~.appliances.Frame` of the ``earlier`` or ``later`` survey's points (made once)."""
        if which not in self._frames:
            from .appliances import Frame

            s = self.earlier if which == "earlier" else self.later
            xyz = s.cloud.xyz_at(self.offset)
            self._frames[which] = Frame(xyz) if which == "earlier" else \
                Frame(xyz, self.alignment.inverse_apply, self.alignment.rotation.T, self.alignment.apply)
        return self._frames[which]

    def points_near(self, which: str, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The ``which`` survey's points (earlier frame, local) in the box ``lo``..``hi`` (earlier frame)."""
        fr = self.frame(which)
        c = 0.5 * (np.asarray(lo) + np.asarray(hi))
        r = 0.5 * float(np.max(np.asarray(hi) - np.asarray(lo))) * 1.05
        c_own = fr.to_own(c)[0]
        p = fr.xyz[fr.index.cube(c_own, r)]
        if which == "later":
            p = self.alignment.apply(p)
        return p[np.all((p >= lo) & (p <= hi), axis=1)]

    @property
    def changes(self) -> list:
        return self.report.get("changes", [])


def _stage(progress, name, fraction):
    if progress is not None:
        progress(name, fraction)


def compare_surveys(earlier, later, params: CompareParams | None = None, cloud_a=None, cloud_b=None,
                    progress=None, imports: tuple = ()) -> Comparison:
    """Compare two surveys of one tower (see the module doc); ``earlier`` / ``later``: a cloud, a lattice
    file (with ``cloud_a`` / ``cloud_b``, else the cloud its header names), a folder, or a PointCloud.
    ``imports``: modules the caller needs afterwards (the writing's), imported in a thread beside the
    surveys' jobs (:func:`towerskel.core.preload.preload`; after the second process is started)."""
    with collector_paused():
        return _compare_surveys(earlier, later, params, cloud_a, cloud_b, progress, imports)


@contextmanager
def collector_paused():
    """Python's cyclic garbage collector off while the comparison runs (as it was afterwards): it found next to
    nothing to free there (the arrays go when their last reference does) and took 0.3-0.5 s of a comparison's
    CPU going over the live objects; the forked processes (:mod:`.forked`, the later survey's) inherit it off, so
    none of them writes into the pages it shares with this one either.  Only the speed depends on it."""
    import gc

    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _refuse_other_crs(a, b) -> None:
    """Two surveys whose clouds name different CRSs are refused (their coordinates are compared as they are):
    the command line and Blender ask the files' headers before any work; ``--pairs`` and the Python call learn
    it here, once both clouds are read."""
    refuse_other_crs(*_named_crs(a), *_named_crs(b))


def _named_crs(s) -> tuple[str, str | None]:
    """(what a survey or a cloud is called, the CRS its cloud names or None)."""
    from ..cloud import PointCloud

    if isinstance(s, PointCloud):
        return str(s.source or "the cloud"), s.crs
    if isinstance(s, Survey):
        return str(s.cloud_source or s.source or s.name), (s.cloud.crs if s.cloud is not None else None)
    return str(s), None  # a path: its header is asked by the command line and Blender before any work


def _compare_surveys(earlier, later, params, cloud_a, cloud_b, progress, imports) -> Comparison:
    from .align import align_surveys
    from .evidence import ChordGrid, measure
    from .members import decide, earlier_model, match_members, add_later_members

    params = (params or CompareParams()).validate()
    if earlier is later and isinstance(earlier, Survey):
        raise ParameterError("the earlier and the later survey are the same survey")
    check_source(earlier, cloud_a)
    check_source(later, cloud_b)
    _refuse_other_crs(earlier, later)  # clouds given as such: before any work
    seconds = {}
    t0 = time.perf_counter()
    a, b, found = _load_both(earlier, later, cloud_a, cloud_b, params, progress, seconds, imports)
    seconds["surveys"] = round(time.perf_counter() - t0, 3)
    if a is b:
        raise ParameterError("the earlier and the later survey are the same survey")
    if a.cloud_source and b.cloud_source and _same_file(a.cloud_source, b.cloud_source):
        # a run folder and the cloud it ran on: a survey compared with itself shows no change whatever happened
        raise InputFileError("both surveys are of this one cloud: a survey compared with itself shows no change "
                             "whatever happened to the tower; give the later survey's cloud or run folder",
                             a.cloud_source)
    _refuse_other_crs(a, b)
    _stage(progress, "align", 0.0)
    t0 = time.perf_counter()
    off = a.lattice.offset.copy()
    nodes_b = b.lattice.nodes + (b.lattice.offset - off)
    align = align_surveys(a.lattice, nodes_b, b.lattice, params.georef_accuracy, params.fit,
                          names=(f"earlier ({a.source or a.name})", f"later ({b.source or b.name})"))
    notes = []
    shift = float(np.linalg.norm(align.georef_shift))
    if shift > GEOREF_WARN_FACTOR * params.georef_accuracy:
        notes.append(f"the two georeferences differ by {100 * shift:.1f} cm on the joints, more than "
                     f"{GEOREF_WARN_FACTOR:g} x the stated accuracy ({100 * params.georef_accuracy:.1f} cm): the "
                     "structural fit took it out")
    seconds["align"] = round(time.perf_counter() - t0, 3)
    t0 = time.perf_counter()
    res = a.resolution or b.resolution
    radius = params.radius or (RADIUS_VOXELS * max(a.resolution or 0, b.resolution or 0) if res else DEFAULT_RADIUS_M)
    if params.radius is None and not res:
        notes.append(f"the runs' resolution is not known: members measured within {DEFAULT_RADIUS_M} m")
    moved_b = align.apply(nodes_b)
    model = earlier_model(a.lattice, a.ids)
    matched = match_members(model, b.lattice, moved_b, radius)
    add_later_members(model, b.lattice, moved_b, matched)
    _stage(progress, "measure", 0.1)
    grid = ChordGrid(model.chords, radius)
    xa, xb_local = a.cloud.xyz_at(off), b.cloud.xyz_at(off)

    def measure_b(_):
        if abs(align.scale - 1.0) < 1e-9:  # the later cloud measured where it is, the chords moved there
            grid_b = grid.with_chords(model.chords.moved(align.inverse_apply, align.rotation.T))
            return measure(grid_b, xb_local, voxels=b.voxels(off))
        return measure(grid, xb_local, align.apply)

    (ea, _), (eb, _) = _both(params.workers, None, lambda _: measure(grid, xa, voxels=a.voxels(off)), measure_b)
    seconds["measure"] = round(time.perf_counter() - t0, 3)
    _stage(progress, "measure", 1.0)
    t0 = time.perf_counter()
    mc = decide(model, ea, eb, align, params.min_bow_ratio, params.min_displacement, params.alpha, off)
    # the later edges' model members (after folding displaced members)
    later_edge_model = np.full(b.lattice.n_edges, -1, dtype=np.int64)
    for j, edges in enumerate(model.b_edges):
        for e in edges:
            later_edge_model[e] = j
    seconds["members"] = round(time.perf_counter() - t0, 3)
    appl = {"compared": False, "rows": [], "reason": "not asked for (--no-appliances)"}
    records, frames = {}, {}
    if params.appliances:
        _stage(progress, "appliances", 0.0)
        t0 = time.perf_counter()
        appl, records = _appliances(a, b, align, off, ea, eb, params.alpha, progress, frames, found, grid,
                                    seconds, (xa, xb_local), params.workers)
        seconds["appliances"] = round(time.perf_counter() - t0, 3)
    cmp = Comparison(earlier=a, later=b, alignment=align, model=model, members=mc, appliances=appl, offset=off,
                     params=params, radius=float(radius), later_edge_model=later_edge_model, seconds=seconds,
                     notes=notes, appliance_records=records, _frames=frames)
    from .outputs import build_report

    cmp.report = build_report(cmp)
    return cmp


def default_workers() -> int:
    """2 when this process may use two cores and the machine's load leaves (about) two of them free, else 1:
    the number of processes the command line compares one pair in unless ``--workers`` says."""
    import os

    from ..cpus import available_cpus

    cores = available_cpus()
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        load = 0.0
    return 2 if cores >= 2 and cores - load >= 1.5 else 1


def _inventory(s: Survey) -> tuple[list, str]:
    """The survey's appliances (records, how found): taken once per survey, kept on it."""
    from .appliances import survey_appliances

    if s.inventory is None:
        s.inventory = survey_appliances(s.lattice, s.cloud)
    return s.inventory


def _later_task(conn, later, cloud_b, options: SurveyOptions, appliances: bool, folder: str | None = None) -> None:
    """The later survey's part, in the second process; sends back (its survey made portable, its large arrays as
    files of ``folder`` (:mod:`.handover`), or None when it was given loaded; its inventory or None; the seconds
    of each), or a TowerSkelError for bad input."""
    from ..errors import TowerSkelError

    _share_cores()
    try:
        t0 = time.perf_counter()
        s = later if isinstance(later, Survey) else load_survey(later, cloud_b, options, None, role="later")
        t_job = round(time.perf_counter() - t0, 3)
        t0 = time.perf_counter()
        found = _inventory(s) if appliances else None
        t_inv = round(time.perf_counter() - t0, 3)
        out = (None if s is later else s.portable(folder)), found, t_job, t_inv
    except TowerSkelError as exc:
        out = TowerSkelError(str(exc))
    except Exception:  # noqa: BLE001 - anything else (out of memory, a bug): the parent runs it again itself
        out = None
    conn.send(out)
    conn.close()


def _share_cores() -> str | None:
    """This process's share of the cores while the other survey runs beside it: half of them
    (:data:`towerskel.core.cpus.ENV`, what its threaded steps follow; a smaller value set already is kept);
    returns the value it replaced (None: unset)."""
    import os

    from ..cpus import ENV, available_cpus, usable_cpus

    old = os.environ.get(ENV)
    os.environ[ENV] = str(max(1, min(usable_cpus(), available_cpus() // 2)))
    return old


def _load_both(earlier, later, cloud_a, cloud_b, params: CompareParams, progress, seconds: dict,
               imports: tuple = ()):
    """(earlier survey, later survey, inventories taken: tag -> (records, how)).  With ``workers`` 2 the later
    survey's job and inventory run in a second process (forked where the system can) beside the earlier's;
    ``imports`` start in a thread after it (a fork in the middle of an import could leave the child waiting on
    the import's lock)."""
    from ..preload import preload

    found = {}
    nothing_to_do = isinstance(later, Survey) and (not params.appliances or later.inventory is not None)
    if params.workers >= 2 and not nothing_to_do and read_only(earlier, cloud_a, params.appliances) \
            and read_only(later, cloud_b, params.appliances):
        # two run folders with their inventories: each read, with its voxel grid, in a thread beside the other's
        preload(*PRELOAD, *imports)

        def read(source, cloud, role):
            return lambda pr: load_survey(source, cloud, params.survey, pr, role=role).prepare_voxels()

        (a, seconds["earlier"]), (b, seconds["later"]) = _both(2, progress, read(earlier, cloud_a, "earlier"),
                                                               read(later, cloud_b, "later"))
        return a, b, found
    if params.workers < 2 or nothing_to_do:
        preload(*PRELOAD, *imports)
        (a, seconds["earlier"]), (b, seconds["later"]) = _both(
            1, progress, lambda pr: load_survey(earlier, cloud_a, params.survey, pr, role="earlier"),
            lambda pr: load_survey(later, cloud_b, params.survey, pr, role="later"))
        return a, b, found
    import multiprocessing as mp

    from . import handover

    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    here, there = ctx.Pipe(duplex=False)
    folder = handover.make_folder()  # the later survey's cloud comes back as files there, not through the pipe
    proc = ctx.Process(target=_later_task, args=(there, later, cloud_b, params.survey, params.appliances, folder),
                       name="towerskel-compare-later", daemon=True)
    proc.start()
    there.close()
    preload(*PRELOAD, *imports)
    import os

    from ..cpus import ENV

    before = _share_cores()
    try:
        t0 = time.perf_counter()
        a = load_survey(earlier, cloud_a, params.survey, progress, role="earlier")
        seconds["earlier"] = round(time.perf_counter() - t0, 3)
        if params.appliances:
            t0 = time.perf_counter()
            found["earlier"] = _inventory(a)
            seconds["inventory_earlier"] = round(time.perf_counter() - t0, 3)
        a.prepare_voxels()  # a run folder's: while the second process reads the later survey and makes its own
        _stage(progress, "later", 0.0)
        try:
            got = here.recv()  # None: it failed other than on bad input; the later survey is then run here
        except (EOFError, OSError):  # the second process died (out of memory?): the later survey here
            got = None
    except BaseException:
        proc.terminate()
        raise
    finally:
        if before is None:
            os.environ.pop(ENV, None)
        else:
            os.environ[ENV] = before
        here.close()
        proc.join()
        handover.remove_folder(folder)
    if isinstance(got, Exception):
        raise got
    if got is None:
        t0 = time.perf_counter()
        b = load_survey(later, cloud_b, params.survey, progress, role="later")
        seconds["later"] = round(time.perf_counter() - t0, 3)
        return a, b, found
    b, found_b, seconds["later"], t_inv = got
    if b is None:  # given loaded
        b = later
        if found_b is not None:
            b.inventory = found_b
    if found_b is not None:
        found["later"] = found_b
        seconds["inventory_later"] = t_inv
    _stage(progress, "later", 1.0)
    return a, b, found


def _both(threads: int, progress, first, second):
    """``((first(progress), seconds), (second(progress), seconds))``, side by side in two threads when
    ``threads`` is 2 (each gets ``progress`` behind one lock; an error of either is raised after both end)."""
    import threading

    lock = threading.Lock()

    def guarded(stage, fraction):
        with lock:
            progress(stage, fraction)

    pr = guarded if progress is not None else None

    def timed(fn):
        t0 = time.perf_counter()
        out = fn(pr)
        return out, round(time.perf_counter() - t0, 3)

    if threads < 2:
        return timed(first), timed(second)
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2, thread_name_prefix="towerskel-compare") as ex:
        fa, fb = ex.submit(timed, first), ex.submit(timed, second)
        errors = [f.exception() for f in (fa, fb)]
    for e in errors:
        if e is not None:
            raise e
    return fa.result(), fb.result()


def _density_ratio(ea, eb) -> float:
    ok = (ea.points > 0) & (eb.points > 0) & ea.fitted & eb.fitted
    if ok.sum() < 5:
        return 1.0
    return float(np.median(eb.points[ok] / ea.points[ok]))


def _appliances(a: Survey, b: Survey, align, off, ea, eb, alpha, progress, frames: dict, found: dict, grid,
                seconds: dict, xyz: tuple, workers: int = 1) -> tuple[dict, dict]:
    """The appliances compared; ``found``: ``"earlier"`` / ``"later"`` -> (records, how) of the inventories
    taken already (beside the surveys' jobs), the others are taken here; ``xyz``: both clouds local to
    ``off`` (the later one in its own frame), as the measurement had them; ``workers`` 2: the items'
    registrations in two processes."""
    from .appliances import Frame, compare_appliances, to_earlier_frame

    for tag, s in (("earlier", a), ("later", b)):
        if tag not in found:
            t0 = time.perf_counter()
            found[tag] = _inventory(s)
            seconds[f"inventory_{tag}"] = round(time.perf_counter() - t0, 3)
    (ra, how), (rb, _) = found["earlier"], found["later"]
    _stage(progress, "appliances", 0.8)
    t0 = time.perf_counter()
    rb_a = to_earlier_frame(rb, align, off)
    # both clouds' height indexes, side by side in two threads with two workers (numpy sorts without the GIL)
    (fa, _), (fb, _) = _both(workers, None, lambda _: Frame(xyz[0]),
                             lambda _: Frame(xyz[1], align.inverse_apply, align.rotation.T, align.apply))
    frames["earlier"], frames["later"] = fa, fb

    def structural(p):
        mask = np.zeros(len(p), dtype=bool)
        mask[grid.assign(p)[0]] = True
        return mask

    if workers >= 2 and (ra or rb):
        grid.cells()  # the structural test's cells made once here, not again in the process sharing the items

    out = compare_appliances(ra, rb_a, fa, fb, off, align, _density_ratio(ea, eb), alpha, structural=structural,
                             tol=a.resolution or b.resolution or 0.05, workers=workers)
    seconds["appliance_changes"] = round(time.perf_counter() - t0, 3)
    out.update({"compared": True, "method": how, "earlier_found": len(ra), "later_found": len(rb)})
    later = [r.with_(id=out["later_ids"].get(j, r.id)) for j, r in enumerate(rb)]
    out.pop("later_ids")
    _stage(progress, "appliances", 1.0)
    return out, {"earlier": ra, "later": later}
