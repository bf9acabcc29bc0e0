"""One survey of a comparison: its clean lattice, its cloud, and the ids an earlier comparison gave it.

A survey is given as

* a **cloud** (any format :func:`towerskel.core.io.read_cloud` reads): the one
  job (:func:`towerskel.core.job.run_job`) runs on it with the clean lattice,
  parameters automatic unless given; nothing of the job is written (the
  comparison writes the lattice with its ids);
* a **lattice** (a clean lattice ``.txt`` or ``.dxf``) with its cloud: the
  cloud given beside it, else the one its header names (``source``, as
  ``towerskel run`` writes it; looked for as written and beside the lattice);
* a **folder**: a comparison's output folder (``compare.json``: its later
  survey's lattice with ids, so a third survey matches the same ids), or a
  run's output folder (its one ``*_clean.txt``).

A lattice carrying member ids (``edge_attrs["member_id"]``, what a
comparison writes) keeps them: the comparison matches the next survey to
those ids.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..cloud import PointCloud
from ..errors import InputFileError
from ..lattice import Lattice

#: the per-beam attribute that holds a member's stable id
ID_ATTR = "member_id"
#: the file a comparison writes its summary into (what a folder given as a survey is recognised by)
COMPARE_JSON = "compare.json"


@dataclass
class SurveyOptions:
    """How a survey's cloud is read and run (see :class:`towerskel.core.job.JobSpec`)."""

    resolution: float | None = None
    threshold: int | None = None
    min_branch_length: int = 0
    min_part_extent: float | None = None
    classes: list | None = None
    units: str | None = None
    stream: bool | None = None


@dataclass
class Survey:
    """One survey: its clean lattice and cloud (the lattice's local frame), and where they came from."""

    name: str
    source: str  # what was given
    lattice: Lattice
    cloud: PointCloud | None
    cloud_source: str = ""
    ids: list | None = None  # per beam: the stable member id an earlier comparison gave it (None: none)
    resolution: float | None = None
    job: object = None  # the JobResult when the job ran on a cloud
    seconds: dict = field(default_factory=dict)
    #: its appliance inventory (records, how they were found) once taken: a survey compared with several
    #: others is searched once (:func:`.compare._inventory`)
    inventory: tuple | None = field(default=None, repr=False)
    #: the file the inventory was read from (the run's ``NAME_appliances.json``, :func:`stored_inventory`), "" if
    #: it was or will be searched for in the cloud
    inventory_file: str = ""
    _voxel_grid: object = field(default=None, repr=False)

    def voxels(self, offset):
        """(voxel centres local to ``offset``, voxel side, each cloud point's voxel) from the job's voxel grid,
        or None (a lattice read from a file, a cloud read in blocks)."""
        import numpy as np

        pr = getattr(self.job, "pipeline", None)
        g = getattr(pr, "grid", None)
        if g is None and self.job is None:  # a lattice read from a file: its cloud's grid at the run's resolution
            g = self._grid()
        if g is None or g.point_voxel is None or self.cloud is None or self.cloud.is_sample \
                or len(g.point_voxel) != len(self.cloud):
            return None
        centres = g.origin + (g.ijk() + 0.5) * g.resolution + (self.cloud.offset - np.asarray(offset, dtype=float))
        return centres, float(g.resolution), g.point_voxel

    def _grid(self):
        """The voxel grid of the cloud at the survey's resolution (made once): the grid the job that made the
        lattice voxelized the same cloud on (:func:`towerskel.core.voxels.voxelize` of the whole cloud, the
        same voxels and each point's), so a lattice read from a run's folder is measured as its cloud would be;
        None without a cloud or a resolution.  Started beside the loading by :meth:`start_grid`."""
        from ..background import Background

        if isinstance(self._voxel_grid, Background):
            self._voxel_grid = self._voxel_grid.result()
        if self._voxel_grid is None and self._can_grid():
            self._voxel_grid = self._voxelize()
        return self._voxel_grid or None

    def start_grid(self) -> None:
        """Start :meth:`_grid`'s voxelization in a thread, beside what the comparison does before it measures
        (the other survey's reading, the alignment, the members' model), when a second core is free
        (:func:`towerskel.core.voxels.second_core_free`): the same function on the same points, so the same grid."""
        if self._voxel_grid is None and self._can_grid():
            from ..voxels import second_core_free

            if second_core_free():
                from ..background import Background

                self._voxel_grid = Background(self._voxelize, name="towerskel-compare-voxels")

    def prepare_voxels(self) -> "Survey":
        """Make the voxels its measurement uses now (a lattice read with its cloud, :meth:`_grid`; a job's survey
        has its job's): while the comparison waits for the other survey's second process or thread.  Returns
        the survey."""
        if self.job is None:
            self._grid()
        return self

    def _can_grid(self) -> bool:
        return self.cloud is not None and not self.cloud.is_sample and bool(self.resolution)

    def _voxelize(self):
        from ..errors import TowerSkelError
        from ..voxels import voxelize

        try:
            return voxelize(self.cloud.xyz, self.resolution)
        except TowerSkelError:  # a grid too large for memory: measured without one
            return False

    def portable(self, folder: str | None = None) -> "Survey":
        """This survey with only what a comparison uses of its job (its voxel grid without the points, the
        parameters, timings and report): what a second process hands back (:func:`.compare._later_task`);
        ``folder``: its cloud's and voxels' large arrays go as files there (:mod:`.handover`), not in the
        pickle."""
        from dataclasses import replace
        from types import SimpleNamespace

        job = self.job
        if job is None:  # a lattice read with its cloud: the cloud and its voxel grid, made here (in the second
            g = self._grid()  # process, beside the first) if not started beside the loading
            if g is not None:
                g = _handed_over_grid(replace(g, xyz=None), folder)  # the points are the cloud's
            return replace(self, cloud=_handed_over_cloud(self.cloud, folder), _voxel_grid=g)
        g = getattr(job.pipeline, "grid", None) if job.pipeline is not None else None
        if g is not None:
            g = _handed_over_grid(replace(g, xyz=None, _sums=None, _pairs=None, _isolated=None), folder)
        slim = SimpleNamespace(pipeline=SimpleNamespace(grid=g, params=job.params), params=job.params,
                               timings=dict(job.timings), report=job.report)
        return replace(self, job=slim, cloud=_handed_over_cloud(self.cloud, folder))

    def describe(self) -> dict:
        return {"name": self.name, "source": self.source, "cloud": self.cloud_source,
                "points": self.cloud.n_total if self.cloud is not None else 0,
                "lattice": {"nodes": self.lattice.n_nodes, "members": self.lattice.n_edges,
                            "by_class": self.lattice.class_counts()},
                "resolution_m": self.resolution, "ids_from_earlier_comparison": self.ids is not None,
                **({"inventory_from": self.inventory_file} if self.inventory_file else {}),
                "crs": (self.cloud.crs if self.cloud is not None else None) or self.lattice.meta.get("crs")}


#: a cloud's per-point arrays (what :func:`_handed_over_cloud` hands over)
POINT_ARRAYS = ("xyz", "colors", "intensity", "classification", "sample_index")
#: a voxel grid's arrays a comparison uses (what :func:`_handed_over_grid` hands over)
GRID_ARRAYS = ("linear", "counts", "point_voxel")


def _handed_over_cloud(cloud: PointCloud | None, folder: str | None) -> PointCloud | None:
    """A copy of ``cloud`` whose large per-point arrays are files of ``folder`` (:func:`.handover.hand_over`;
    the cloud itself without a folder): it unpickles as the same cloud."""
    if cloud is None or folder is None:
        return cloud
    import copy

    from .handover import hand_over

    out = copy.copy(cloud)  # not dataclasses.replace: no __post_init__ on the handles
    for name in POINT_ARRAYS:
        setattr(out, name, hand_over(getattr(cloud, name), folder))
    b = getattr(cloud, "_bounds", None)
    if b is not None and b[0] is cloud.xyz:  # the bounds name the same array: one handle, one array back
        out._bounds = (out.xyz, b[1], b[2])
    return out


def _handed_over_grid(grid, folder: str | None):
    """``grid`` (a copy of the survey's) with its per-voxel and per-point arrays as files of ``folder``."""
    from .handover import hand_over

    for name in GRID_ARRAYS:
        setattr(grid, name, hand_over(getattr(grid, name), folder))
    return grid


def survey_name(source) -> str:
    p = Path(os.fspath(source))
    name = p.name if p.is_dir() else p.stem
    for tail in ("_members", "_clean"):
        if name.endswith(tail) and len(name) > len(tail):
            name = name[: -len(tail)]
    return name or "survey"


def _is_lattice(path: Path) -> bool:
    from ..export.text_format import SIGNATURE

    if path.suffix.lower() == ".dxf":
        return True
    if path.suffix.lower() != ".txt" or not path.is_file():
        return False
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        return fh.readline().startswith(SIGNATURE)


def _folder_lattice(folder: Path) -> Path:
    """The lattice a folder stands for (see the module doc)."""
    summary = folder / COMPARE_JSON
    if summary.is_file():
        try:
            later = json.loads(summary.read_text(encoding="utf-8"))["outputs"]["later_members"]
        except (OSError, ValueError, KeyError, TypeError):
            raise InputFileError(f"{COMPARE_JSON} does not name the later survey's lattice (outputs.later_members)",
                                 summary) from None
        path = folder / Path(later).name
        if not path.is_file():
            raise InputFileError(f"the comparison's later lattice {Path(later).name} is not in the folder", folder)
        return path
    found = sorted(p for p in folder.glob("*_clean.txt") if _is_lattice(p))
    if len(found) == 1:
        return found[0]
    if not found:
        raise InputFileError("the folder holds neither a comparison (compare.json) nor a run's clean lattice "
                             "(*_clean.txt)", folder)
    raise InputFileError(f"the folder holds {len(found)} clean lattices ({', '.join(p.name for p in found[:3])}"
                         f"{', ...' if len(found) > 3 else ''}): name the one to compare", folder)


def _cloud_of(lattice: Lattice, path: Path) -> str:
    """The cloud a lattice file names (its header's ``source``), found as written or beside the file."""
    src = lattice.meta.get("source") or lattice.meta.get("cloud_source") or ""
    if not src or str(src).startswith("synthetic"):
        raise InputFileError("the lattice does not name the cloud it was made from: give the cloud beside it "
                             "(--cloud-a / --cloud-b)", path)
    where = [Path(lattice.meta["source_path"])] if lattice.meta.get("source_path") else []  # as the run found it
    for cand in (*where, Path(src), path.parent / src, path.parent / Path(src).name):
        if cand.exists():
            return os.fspath(cand)
    raise InputFileError(f"the lattice was made from the cloud {src}, which is not there (nor beside the lattice): "
                         "give it with --cloud-a / --cloud-b", path)


def load_survey(source, cloud=None, options: SurveyOptions | None = None, progress=None, name: str | None = None,
                role: str = "survey") -> Survey:
    """The survey ``source`` (a cloud, a lattice file, a folder, a :class:`PointCloud`, or a :class:`Survey`
    loaded already) with its clean lattice (see the module doc); ``cloud``: the cloud of a lattice (a path or
    a PointCloud)."""
    import time

    from ..io.common import check_file

    options = options or SurveyOptions()
    t0 = time.perf_counter()
    if isinstance(source, Survey):  # loaded already (one earlier survey against several later ones)
        return source
    if isinstance(source, PointCloud):
        return _run(source, options, progress, name or survey_name(source.source or role), source.source or role, t0)
    path = Path(os.fspath(source))
    check_file(path)
    if path.is_dir() and not _looks_like_colmap(path):
        path = _folder_lattice(path)
    if path.is_file() and _is_lattice(path):
        return _lattice_survey(path, cloud, options, name or survey_name(source), os.fspath(source), t0)
    if cloud is not None:
        raise InputFileError("is a cloud: --cloud-a / --cloud-b go with a lattice (.txt / .dxf)", path)
    return _run(os.fspath(path), options, progress, name or survey_name(path), os.fspath(source), t0)


def check_source(source, cloud=None) -> None:
    """Refuse, before either survey's job runs, a survey that :func:`load_survey` would refuse on its file's
    name or header (missing, of an unknown type, not a PLY / LAS header; a lattice's cloud given as a path
    likewise): a mistyped later survey is said at once, not after the earlier survey's job."""
    if isinstance(source, (Survey, PointCloud)):
        return
    from ..io.common import check_file
    from ..io.read import probe_cloud

    path = Path(os.fspath(source))
    check_file(path)
    if path.is_dir():
        return
    if _is_lattice(path):
        if cloud is not None and not isinstance(cloud, PointCloud):
            probe_cloud(cloud)
        return
    probe_cloud(path)


def _looks_like_colmap(p: Path) -> bool:
    return (p / "points3D.bin").exists() or (p / "points3D.txt").exists() or (p / "sparse").is_dir() \
        or (p / "dense").is_dir()


def _run(cloud, options: SurveyOptions, progress, name: str, source: str, t0: float) -> Survey:
    import time

    from ..job import JobSpec, run_job
    from ..pipeline import PipelineParams

    spec = JobSpec(cloud=cloud, clean=True, classes=options.classes, units=options.units, stream=options.stream,
                   min_part_extent=options.min_part_extent,
                   params=PipelineParams(resolution=options.resolution, threshold=options.threshold,
                                         min_branch_length=options.min_branch_length))
    job = run_job(spec, progress)
    if job.clean is None or job.clean.n_edges == 0:
        raise InputFileError("the clean lattice of this cloud is empty: nothing to compare", source)
    ids = _ids(job.clean)
    return Survey(name=name, source=source, lattice=job.clean, cloud=job.cloud,
                  cloud_source=job.cloud.source if job.cloud is not None else "", ids=ids,
                  resolution=float(job.params.resolution) if job.params is not None else None, job=job,
                  seconds={"job": round(time.perf_counter() - t0, 3)})


def _lattice_survey(path: Path, cloud, options: SurveyOptions, name: str, source: str, t0: float) -> Survey:
    import time

    from ..io import read_cloud
    from ..job import _load_raw

    lattice = _load_raw(os.fspath(path))
    if lattice.n_edges == 0:
        raise InputFileError("the lattice has no members: nothing to compare", path)
    if all(not c for c in lattice.edge_class):
        raise InputFileError("the lattice's members are not classified (leg, diagonal, ...): give a clean lattice "
                             "(towerskel run --clean writes <name>_clean.txt)", path)
    if isinstance(cloud, PointCloud):
        pc, csrc = cloud, cloud.source
    else:
        csrc = os.fspath(cloud) if cloud is not None else _cloud_of(lattice, path)
        classes = options.classes
        if classes is None and cloud is None and lattice.meta.get("classes"):
            classes = list(lattice.meta["classes"])  # the run's own cloud, as the run read it (--classes 15 of a tile)
        # mapped from its file where it is a plain binary PLY (read_cloud's ``mapped``): the comparison only reads
        # the points, and the file's pages are the page cache's, not 150 MB of new memory for 6 M points
        pc = read_cloud(csrc, classes=classes, units=options.units, mapped=True)
    from ..job import _check_same_place

    class _Spec:  # the job's check names the lattice it was given
        raw = os.fspath(path)

    _check_same_place(lattice, pc, _Spec)
    res = lattice.meta.get("resolution")
    if res is None and isinstance(lattice.meta.get("clean_params"), dict):
        res = lattice.meta["clean_params"].get("resolution")
    s = Survey(name=name, source=source, lattice=lattice, cloud=pc, cloud_source=csrc, ids=_ids(lattice),
               resolution=float(res) if res is not None else None)
    s.start_grid()  # its measurement's voxels, made beside what comes before it when a core is free
    s.inventory, s.inventory_file = stored_inventory(path, lattice, pc, csrc)
    s.seconds = {"read": round(time.perf_counter() - t0, 3)}
    return s


def stored_inventory(path: Path, lattice: Lattice, cloud: PointCloud, cloud_source: str):
    """((records, how found), its file) of the appliance inventory the run that wrote the clean lattice ``path``
    took beside it (``towerskel run --clean --appliances``: ``NAME_appliances.json`` next to ``NAME_clean.txt``),
    or (None, "") when there is none this survey can use as it is: the file must have been written by the same
    run as the lattice, neither changed since (the folder's manifest, :mod:`towerskel.core.export.outputs`),
    from the cloud this survey reads (the same file, as many points as the lattice's header says the run
    read: not a class subset), and measured.  Its records are those :func:`.appliances.survey_appliances`
    takes of the same lattice and cloud (the job's inventory stage is that search; JSON keeps every float
    exactly), so a comparison of earlier results does not search the clouds again."""
    from ..export.outputs import written_in_one_run

    inv = _inventory_beside(path)
    if inv is None or cloud is None or cloud.is_sample or not written_in_one_run(path, inv):
        return None, ""
    try:
        data = json.loads(inv.read_text(encoding="utf-8"))
        if data.get("format") != "towerskel appliances 1" or not data.get("measured"):
            return None, ""
        src = (data.get("source") or {}).get("cloud") or ""
        same = bool(src) and _same_file(_beside(src, path), cloud_source)
        if not same or lattice.meta.get("points") != cloud.n_total:
            return None, ""
        from ..inventory.report import records_of

        records = records_of(data)
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return None, ""
    return (records, f"towerskel.core.inventory (azimuths from {data.get('north')})"), os.fspath(inv)


def _inventory_beside(path: Path) -> Path | None:
    """The appliance inventory a run wrote beside its clean lattice ``path`` (``NAME_appliances.json`` next to
    ``NAME_clean.txt``), if there is one (whether it can be used: :func:`stored_inventory`)."""
    stem = path.name[: -len(path.suffix)] if path.suffix else path.name
    if not stem.endswith("_clean"):
        return None
    inv = path.parent / f"{stem[:-len('_clean')]}_appliances.json"
    return inv if inv.is_file() else None


def read_only(source, cloud=None, appliances: bool = True) -> bool:
    """Whether :func:`load_survey` of ``source`` only reads: a lattice (a file, a run's or a comparison's folder)
    and its cloud, and with ``appliances`` the inventory its run wrote beside it (or a :class:`Survey` loaded
    with its inventory) -- no job and no inventory search, file and numpy work that a thread beside the other
    survey's does without a second process and without handing the cloud over (:func:`.compare._load_both`).
    False for anything it cannot tell so from the names (a cloud, a folder that is not a lattice's, a lattice
    given with a cloud of its own when the appliances are compared: the run's inventory is of the run's cloud)."""
    if isinstance(source, Survey):
        return not appliances or source.inventory is not None
    if isinstance(source, PointCloud) or (appliances and cloud is not None):
        return False
    try:
        path = Path(os.fspath(source))
        if path.is_dir():
            if _looks_like_colmap(path):
                return False
            path = _folder_lattice(path)
        if not (path.is_file() and _is_lattice(path)):
            return False
    except (InputFileError, OSError, TypeError):
        return False
    return not appliances or _inventory_beside(path) is not None


def _beside(src: str, lattice_path: Path) -> str:
    """A cloud path a run recorded (relative to where it ran): as written, else beside the lattice."""
    for cand in (Path(src), lattice_path.parent / src, lattice_path.parent / Path(src).name):
        if cand.exists():
            return os.fspath(cand)
    return src


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _ids(lattice: Lattice) -> list | None:
    ids = (lattice.edge_attrs or {}).get(ID_ATTR)
    if ids is None:
        return None
    out = [str(v) if v is not None and str(v) not in ("", "nan", "None") else "" for v in ids]
    return out if any(out) else None


def refuse_other_crs(cloud_a, crs_a, cloud_b, crs_b) -> None:
    """Refuse two surveys whose clouds name different CRSs: their coordinates are compared as they are, so a
    tower in EPSG:32632 and the same numbers in EPSG:32633 (500 km apart) were compared as one place, with no
    word of it (the command line and Blender's Compare both ask, before any work)."""
    if crs_a and crs_b and crs_a != crs_b:
        raise InputFileError(f"the surveys' clouds are in different CRSs: {cloud_a} in {crs_a}, this one in "
                             f"{crs_b}; their coordinates are compared as they are: reproject one into the "
                             "other's CRS (e.g. PDAL's filters.reprojection) and compare again", cloud_b)
