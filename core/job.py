"""One TowerSkel run, the same for every front end: read -> parameters -> pipeline -> clean -> outputs -> report.

The command line (``towerskel run``, ``clean``, ``demo``) and the Blender
operators describe what they want as a :class:`JobSpec` and call
:func:`run_job`; they add only what their front end needs (argument parsing
and printing, or Blender objects).  The job

1. refuses before any work when an output would overwrite an input or a
   hand-edited file (:class:`~towerskel.core.export.outputs.OutputSet`);
2. reads the cloud (a path, a :class:`PointCloud`, or a function returning one);
3. chooses the resolution and threshold the spec leaves as ``None``
   (:func:`towerskel.core.autoparams.choose_parameters`);
4. runs the pipeline and, when asked, the clean lattice — or, given a raw
   lattice instead of a pipeline run, cleans that;
5. writes the requested outputs (DXF, lattice text, JSON report; for the
   clean lattice also IFC, the OpenSees script and the STAAD file, its
   members sized in the cloud), each file atomically, and records them for
   the overwrite policy;
6. returns a :class:`JobResult` with the lattices and one report dict.

``progress(stage, fraction)`` is called around every stage (``read``,
``auto_params``, ``voxelize``, ``filter``, ``skeletonize``, ``graph``,
``clean``, ``write``); a :class:`~towerskel.core.errors.Cancelled` raised
from it stops the job before the next file is written.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .cloud import PointCloud
from .errors import ParameterError
from .lattice import Lattice
from .pipeline import PipelineParams, PipelineResult, run_pipeline
from .progress import ProgressFn, StageTimer
from .report import json_safe

#: Output kinds a job can write, and the file name suffix of each.
OUTPUT_SUFFIXES = {
    "dxf": "_lattice.dxf",
    "txt": "_lattice.txt",
    "clean_dxf": "_clean.dxf",
    "clean_txt": "_clean.txt",
    "clean_ifc": "_clean.ifc",
    "clean_opensees": "_clean_opensees.py",
    "clean_std": "_clean.std",
    "json": "_report.json",
    "png": "_preview.png",
    "appliances_csv": "_appliances.csv",  # the appliance inventory (towerskel.core.inventory.stage)
    "appliances_json": "_appliances.json",
}

#: outputs written for the clean lattice only: IFC, the OpenSees script, the STAAD file
#: (:mod:`towerskel.core.export.bim`)
BIM_FORMATS = ("ifc", "opensees", "std")


def output_paths(outdir, stem: str, formats, raw: bool = True, clean: bool = False,
                 appliances: bool = False) -> dict[str, Path]:
    """The files a job writes into ``outdir`` for ``formats`` (a subset of ``dxf``, ``txt``, ``json``, and for
    the clean lattice ``ifc``, ``opensees``, ``std``); ``appliances``: also the inventory's CSV and JSON."""
    outdir = Path(outdir)
    kinds = []
    for fmt in ("dxf", "txt"):
        if fmt in formats and raw:
            kinds.append(fmt)
    for fmt in ("dxf", "txt") + BIM_FORMATS:
        if fmt in formats and clean:
            kinds.append(f"clean_{fmt}")
    if "json" in formats:
        kinds.append("json")
    if "png" in formats:  # the preview picture
        kinds.append("png")
    if appliances:
        kinds += ["appliances_csv", "appliances_json"]
    return {k: outdir / f"{stem}{OUTPUT_SUFFIXES[k]}" for k in kinds}


@dataclass
class JobSpec:
    """What one run should do.

    cloud: a path (read with :func:`~towerskel.core.io.read_cloud`), a :class:`PointCloud`, a function
        returning one (called inside the job, e.g. off Blender's main thread), or None with ``raw``;
    params: the pipeline's parameters; ``resolution`` / ``threshold`` None are chosen from the cloud;
    clean: also build the clean lattice (``clean_params`` None: the defaults for the resolution);
    raw: a raw lattice (or the path of one, .txt or .dxf) to clean instead of running the pipeline;
    classes: classification codes to keep when reading;
    outputs: kind -> path of the files to write (see :func:`output_paths`); empty writes nothing;
    force: overwrite existing outputs even when edited by hand; protect: paths never written over;
    report_extra: entries added to the report; before_report: a function of the :class:`JobResult`
        returning more entries, called after the lattices exist and before the report is written;
    min_part_extent: noise removal before thinning (m, see :class:`PipelineParams`); None: what the
        automatic choice recommends when it chose the parameters (1 m for a dense cloud), else
        ``params.min_part_extent``;
    bim: how the IFC, OpenSees and STAAD outputs model the clean lattice
        (:class:`~towerskel.core.export.bim.BimOptions`; None: its defaults);
    stream: read a cloud file in blocks and voxelize it incrementally (``towerskel.core.stream``:
        memory grows with the occupied voxels, not the points; the same lattices); None: when the
        file declares at least ``stream.STREAM_MIN_POINTS`` points.  A format that is not read in
        blocks (ascii PLY, COLMAP) is read whole, with a warning when streaming was asked for;
    units: the cloud file's length unit (``towerskel.core.units``), scaled to metres as it is read;
        None: what a LAS/LAZ file's CRS declares, else metres;
    crs: the coordinate reference system of the cloud's coordinates (e.g. "EPSG:32631", checked by
        :func:`towerskel.core.crs.check_crs`) for the IFC's georeference and the appliances' true north;
        None: the cloud file's, else the raw lattice's header;
    measured_only: the clean outputs (DXF, text, IFC, FE models, preview) hold the measured members only
        (:func:`towerskel.core.evidence.measured_only`); the report still counts the inferred ones;
    appliances: take the appliance inventory of the clean lattice in its cloud (``towerskel.core.inventory``):
        True, or a contract CSV to check it against; its files are the outputs ``appliances_csv`` and
        ``appliances_json``, and it goes into the clean DXF (a layer per type) and IFC
        (``IfcCommunicationsAppliance``).
    """

    cloud: Any = None
    params: PipelineParams = field(default_factory=lambda: PipelineParams(resolution=None, threshold=None))
    clean: bool = False
    clean_params: Any = None
    raw: Any = None
    classes: list | None = None
    outputs: dict = field(default_factory=dict)
    force: bool = False
    protect: tuple = ()
    report_extra: dict = field(default_factory=dict)
    before_report: Callable[["JobResult"], dict] | None = None
    min_part_extent: float | None = None
    bim: Any = None
    stream: bool | None = None
    units: str | None = None
    crs: str | None = None
    measured_only: bool = False
    appliances: Any = None


@dataclass
class JobResult:
    cloud: PointCloud | None
    pipeline: PipelineResult | None  # None when a given raw lattice was cleaned
    raw: Lattice
    clean: Lattice | None
    auto: Any = None  # the AutoParams when resolution or threshold were chosen
    report: dict = field(default_factory=dict)
    written: dict = field(default_factory=dict)  # kind -> path
    timings: dict = field(default_factory=dict)
    quality: dict | None = None  # towerskel.core.quality.assess: figures and a verdict
    bim: dict | None = None  # the IFC / FE outputs: member sizes, model, mechanisms (export.bim)
    appliances: dict | None = None  # the appliance inventory (towerskel.core.inventory.report.appliance_section)
    judged: dict | None = None  # a sparse cloud's points its lattice was chosen on (sparse.structure_clean)

    @property
    def params(self) -> PipelineParams | None:
        return self.pipeline.params if self.pipeline is not None else None


def lattice_header(cloud: PointCloud | None, params: dict, stage: str, source: str = "", classes=None) -> dict:
    """The header of a lattice text file: what it is, where it came from (the cloud, and the LAS ``classes`` kept
    of it: the points counted are theirs), the parameters."""
    from . import __version__

    src = cloud.source if cloud is not None else source
    return {"stage": stage, "source": src, "source_path": _absolute_file(src),
            "points": cloud.n_total if cloud is not None else None,
            "classes": sorted(int(c) for c in classes) if classes else None,
            "crs": cloud.crs if cloud is not None else None,
            "resolution": params.get("resolution"), "threshold": params.get("threshold"),
            "min_branch_length": params.get("min_branch_length"), "tool": f"towerskel {__version__}"}


def _absolute_file(source) -> str | None:
    """``source``'s absolute path when it names a file here (a run folder read later from another working folder
    finds its cloud by it), else None."""
    if not source or not isinstance(source, (str, os.PathLike)):
        return None
    path = os.fspath(source)
    return os.path.abspath(path) if os.path.isfile(path) else None


def _load_cloud(source, classes, units=None) -> PointCloud:
    if isinstance(source, PointCloud):
        return source
    if callable(source):
        return source()
    from .io import read_cloud

    return read_cloud(source, classes=classes, units=units)


def _open_cloud(spec: JobSpec, progress=None):
    """(the cloud, None) read whole, or (an even sample of it, its :class:`~.stream.StreamedCloud`)."""
    src = spec.cloud
    if isinstance(src, PointCloud) or callable(src) or spec.stream is False:
        return _load_cloud(src, spec.classes, spec.units), None
    from . import stream

    want = spec.stream
    if want is None:
        from .io.chunks import declared_points

        n = declared_points(src)
        want = n is not None and n >= stream.STREAM_MIN_POINTS
    if not want:
        return _load_cloud(src, spec.classes, spec.units), None
    from .autoparams import sample_sizes

    sizes = sample_sizes() + (_clean_params(spec, None).max_fit_points, stream.SAMPLE_POINTS)
    try:
        sc = stream.StreamedCloud.open(src, spec.classes, sample_sizes=sizes, progress=progress, units=spec.units)
    except stream.NotStreamable:
        cloud = _load_cloud(src, spec.classes, spec.units)
        cloud.warnings.append("read whole: this format is not read in blocks (LAS/LAZ, binary PLY, .npy and "
                              "text are)")
        return cloud, None
    return sc.sample(sizes, progress), sc


def _load_raw(raw) -> Lattice:
    if isinstance(raw, Lattice):
        return raw
    if os.fspath(raw).lower().endswith(".dxf"):
        from .export.dxf import read_dxf

        return read_dxf(raw)
    from .export.text_format import read_lattice_text

    return read_lattice_text(raw)


def _clean_params(spec: JobSpec, resolution):
    from .clean import CleanParams

    cp = spec.clean_params or CleanParams()
    if cp.resolution is None and resolution is not None:
        cp = replace(cp, resolution=resolution)
    return cp


def run_job(spec: JobSpec, progress: ProgressFn | None = None) -> JobResult:
    """Run ``spec`` (see the module doc). Raises TowerSkelError on bad input, before writing anything."""
    from .export.outputs import OutputSet

    if spec.cloud is None and spec.raw is None:
        raise ParameterError("a job needs a cloud, or a raw lattice to clean")
    if spec.raw is not None and not spec.clean:
        raise ParameterError("a raw lattice given to a job is only cleaned: set clean")
    params = replace(spec.params).validate()
    from .crs import check_crs
    from .units import check_units

    check_units(spec.units)
    spec.crs = check_crs(spec.crs, "crs")
    outputs = OutputSet(spec.outputs.values(), force=spec.force, protect=spec.protect, whole=True)
    outputs.check()  # before any work: a refused run costs nothing
    from .inventory import stage as inventory_stage

    inventory = inventory_stage.options(spec.appliances)  # a bad contract is refused here, before any work
    if inventory is not None and not spec.clean:
        raise ParameterError("the appliance inventory is taken on the clean lattice: set clean")
    modules = []  # imported beside the first stages (towerskel.core.preload): what the job will need
    if spec.clean or (spec.raw is None and (params.resolution is None or params.threshold is None)):
        # the automatic parameters' and the clean stage's KD-trees (scipy's, without scipy.spatial's package)
        modules.append(f"{__package__}.spatial:cKDTree")
        modules.append(f"{__package__}.csgraph:connected_components")  # the voxels' parts (threshold, noise)
    elif spec.raw is None:  # the raw graph at given parameters
        from .voxels import second_core_free

        if second_core_free():  # beside the read, on the free core: most raw runs import it in the skeleton's
            modules.append("scipy.sparse")  # repair (its tie query's KD-tree, its pieces' shortest paths)
    if "png" in spec.outputs:  # the preview (Pillow, towerskel.core.plots.preview)
        from .plots.preview import MODULES as PREVIEW_MODULES

        modules += PREVIEW_MODULES
    if any(f"clean_{k}" in spec.outputs for k in BIM_FORMATS):
        _check_bim(spec)
    stages = StageTimer(progress)
    if modules:
        from .preload import preload

        preload(*modules)

    measuring = None  # the evidence tolerance's measurements, taken in a thread (_measure_beside)
    evidence_ahead = {}  # the evidence's points, tree and order, made beside the clean and quality stages
    if spec.raw is not None:
        result, measuring = _clean_raw(spec, params, stages)
    else:
        with stages.stage("read"):
            cloud, streamed = _open_cloud(spec, lambda f: stages.progress("read", f))
        auto = None
        if params.resolution is None or params.threshold is None:
            from .autoparams import NeedsWholeCloud, choose_parameters

            try:
                auto = stages.run("auto_params", choose_parameters, cloud, params.resolution, params.threshold,
                                  grid_at=None if streamed is None else
                                  lambda r: streamed.voxelize(r, progress=lambda f: stages.progress("auto_params", f)))
            except NeedsWholeCloud:  # a sparse cloud: small, and its choice needs every point
                with stages.stage("read_whole"):
                    cloud, streamed = _load_cloud(spec.cloud, spec.classes, spec.units), None
                auto = stages.run("auto_params", choose_parameters, cloud, params.resolution, params.threshold)
            params = replace(params, resolution=auto.resolution, threshold=auto.threshold)
            if spec.min_part_extent is None:
                params = replace(params, min_part_extent=auto.min_part_extent)
        if spec.min_part_extent is not None:
            params = replace(params, min_part_extent=spec.min_part_extent)
        if spec.clean:
            params = replace(params, clean=True, clean_params=spec.clean_params)
        grid = auto.grid if auto is not None else None
        if grid is None and streamed is not None:
            from .autoparams import preload_thinning

            preload_thinning(streamed.lo, streamed.hi, params.validate().resolution)  # beside the blocks' pass
            grid = stages.run("voxelize", streamed.voxelize, params.validate().resolution,
                              progress=lambda f: stages.progress("voxelize", f))
        start_evidence = None
        if spec.clean:
            def start_evidence():  # called by the pipeline once the raw graph is made (_evidence_beside)
                if auto is None:  # given parameters: the tolerance's measurements, beside the clean and quality
                    evidence_ahead["measuring"] = _measure_beside(cloud)  # stages (not beside the thinning)
                evidence_ahead["points"] = _evidence_beside(cloud, auto, evidence_ahead.get("measuring"))
        pr = run_pipeline(cloud, params.validate(), progress=stages.progress, grid=grid, after_graph=start_evidence)
        measuring = evidence_ahead.get("measuring")  # None without a skeleton: the evidence stage measures
        if auto is not None:
            auto.grid = None  # the pipeline result holds it
        stages.timings.update(pr.timings)
        result = JobResult(cloud=cloud, pipeline=pr, raw=pr.lattice, clean=pr.clean_lattice, auto=auto)
        sparse = spec.clean and auto is not None and auto.regime == "sparse"
        if sparse:  # the structure fitted to the points, not the voxels' outline (towerskel.core.sparse)
            from .sparse import structure_clean

            result.judged = {}
            result.clean = stages.run("structure", structure_clean, cloud, result.clean, result.raw, auto.measurements,
                                      points_out=result.judged)
        if spec.clean:
            result.quality = stages.run("quality", _assess, result)
        if sparse:
            from .sparse import structure_quality

            result.quality = structure_quality(result.quality, result.clean)

    if result.clean is not None and result.cloud is not None:  # every member's evidence in the points
        stages.run("evidence", _attach_evidence, result, measuring, evidence_ahead.get("points"))
    if inventory is not None:
        result.appliances = stages.run("appliances", inventory_stage.run, result, inventory, spec.crs)
        from .quality import without_appliance_candidates  # an appliance's points are no missed member

        result.quality = without_appliance_candidates(result.quality, result.clean, result.appliances)
    result.timings = stages.timings
    if not spec.outputs:
        result.report = build_report(spec, result)
        return result
    outputs.prepare()  # locks the output folders: one run's files are one consistent set
    try:
        with stages.stage("write"):
            result.written = _write_lattices(spec, result)
            if result.appliances is not None:
                result.written.update(inventory_stage.write(result.appliances, spec.outputs, result.written,
                                                            os.fspath(spec.cloud) if isinstance(spec.cloud, (str,
                                                                                                         os.PathLike))
                                                            else ""))
        result.report = build_report(spec, result)
        if "json" in spec.outputs:
            from .report import write_json_report

            write_json_report(result.report, spec.outputs["json"])
            result.written["json"] = spec.outputs["json"]
    except BaseException:
        outputs.abandon()  # stopped: the folder keeps the previous run's set, whole; then unlock
        raise
    outputs.record(list(result.written.values()))
    return result


def _check_bim(spec: JobSpec) -> None:
    """The IFC / FE outputs' options and libraries, checked before any work."""
    from .export.bim import BimOptions

    if not spec.clean:
        raise ParameterError("the IFC, OpenSees and STAAD outputs are of the clean lattice: set clean")
    (spec.bim or BimOptions()).validate()
    if "clean_ifc" in spec.outputs:
        from .export.ifc import import_ifcopenshell

        import_ifcopenshell()


def _write_bim(spec: JobSpec, result: JobResult, source: str) -> dict:
    from .export.bim import write_bim_outputs

    outs = {k: spec.outputs[f"clean_{k}"] for k in BIM_FORMATS if f"clean_{k}" in spec.outputs}
    cloud = result.cloud
    if spec.crs:
        crs, crs_source = spec.crs, "given by the user (--crs)"
    elif cloud is not None and cloud.crs:
        crs, crs_source = cloud.crs, "from the point cloud's file"
    else:
        crs, crs_source = result.clean.meta.get("crs") or result.raw.meta.get("crs"), "from the lattice file's header"
    title = cloud.source if cloud is not None and cloud.source else source
    written, result.bim = write_bim_outputs(_clean_output(spec, result), outs, cloud=cloud, crs=crs, options=spec.bim,
                                            title=os.path.basename(os.fspath(title)) if title else "",
                                            crs_source=crs_source)
    return {f"clean_{k}": p for k, p in written.items()}


def _clean_raw(spec: JobSpec, params: PipelineParams, stages: StageTimer) -> JobResult:
    from .clean import clean_lattice

    with stages.stage("read"):
        raw = _load_raw(spec.raw)
        cloud = _open_cloud(spec)[0] if spec.cloud is not None else None
    if cloud is not None and raw.n_nodes:
        _check_same_place(raw, cloud, spec)
    cp = _clean_params(spec, params.resolution)
    measuring = _measure_beside(cloud) if cloud is not None else None
    clean = stages.run("clean", clean_lattice, raw, cloud, cp, progress=stages.progress)
    return JobResult(cloud=cloud, pipeline=None, raw=raw, clean=clean), measuring


def _measure_beside(cloud: PointCloud):
    """The cloud's spacing, noise and member width for the evidence tolerance
    (:func:`towerskel.core.evidence.measure_tolerance`), measured in a thread
    (:class:`~towerskel.core.background.Background`) when no automatic choice measures them (the
    parameters were given): the same function on the same points, so the same figures.  A pipeline run
    starts it once the raw graph is made, beside the clean and quality stages, whose second core is idle
    but for the fit cells' end (beside the graph stage it would share the interpreter with it and the fit
    cells); beside the voxel passes and the two Lee thinnings (both cores) it slowed them -- the
    kernel takes the GIL for every candidate voxel, and a thread running Python beside it made one
    thinning 1.6 times as long.  The evidence stage takes its result (or its error).  None when the run
    has one core (:func:`towerskel.core.cpus.usable_cpus`)."""
    from .background import Background
    from .cpus import usable_cpus
    from .evidence import measure_tolerance

    if usable_cpus() < 2:  # one core for this run (a fleet's worker): measured in the evidence stage
        return None
    return Background(measure_tolerance, cloud, name="towerskel-tolerance")


def _assess(result: JobResult) -> dict:
    from .quality import assess

    pr = result.pipeline
    dropped = pr.filter_stats.rejected_points + (pr.noise_stats.points_removed if pr.noise_stats is not None else 0)
    meas = result.auto.measurements if result.auto is not None else None
    isolated = None
    if pr.grid is not None and pr.grid.n_active:
        g = pr.grid
        isolated = int(g.counts[g.isolated()].sum())  # found once per grid (the automatic threshold too)
    raw_length = pr.graph_stats.total_path_length_m if pr.graph_stats is not None and result.raw is pr.lattice else None
    return assess(result.raw, result.clean, pr.params.resolution, dropped, pr.n_points, meas, isolated_points=isolated,
                  raw_length=raw_length)  # the raw graph's length from its statistics: measured once


def _check_same_place(raw: Lattice, cloud: PointCloud, spec: JobSpec) -> None:
    """Refuse a cloud that does not overlap the raw lattice (not the cloud it was made from)."""
    from .voxels import min_max

    g = raw.nodes + raw.offset
    llo, lhi = g.min(axis=0), g.max(axis=0)
    clo, chi = min_max(cloud.xyz)
    clo, chi = clo + cloud.offset, chi + cloud.offset
    gap = np.maximum(0.0, np.maximum(llo - chi, clo - lhi))  # per-axis distance between the two boxes
    margin = max(1.0, 0.05 * float(np.max(lhi - llo)))
    if float(np.linalg.norm(gap)) > margin:
        from .errors import InputFileError

        raise InputFileError(f"the cloud lies {np.linalg.norm(gap):,.1f} m away from the raw lattice "
                             f"{os.fspath(spec.raw) if not isinstance(spec.raw, Lattice) else ''}: it is not the "
                             "cloud the lattice was made from (or one of them is in another coordinate system)",
                             cloud.source or None)


def _run_params(result: JobResult) -> dict:
    if result.pipeline is not None:
        p = result.pipeline.params
        return {"resolution": float(p.resolution), "threshold": int(p.threshold),
                "min_branch_length": int(p.min_branch_length)}
    meta = result.raw.meta
    return {k: meta.get(k) for k in ("resolution", "threshold", "min_branch_length")}


def _write_lattices(spec: JobSpec, result: JobResult) -> dict:
    from .export.dxf import write_dxf
    from .export.text_format import write_lattice_text

    pdict = _run_params(result)
    source = os.fspath(spec.raw) if spec.raw is not None and not isinstance(spec.raw, Lattice) else ""
    written = {}
    preview = None
    if "png" in spec.outputs:  # drawn in a thread while the lattice files are written; its error surfaces below
        from .background import Background

        preview = Background(_write_preview, spec, result, name="towerskel-preview")
    try:
        for kind, lattice, stage in (("", result.raw, "raw skeleton graph"),
                                     ("clean_", _clean_output(spec, result), "clean lattice")):
            if lattice is None or (kind == "" and spec.raw is not None):
                continue
            coords = None  # both files of the lattice: its coordinates' texts made once (export.coord_text)
            if f"{kind}dxf" in spec.outputs and f"{kind}txt" in spec.outputs:
                from .export.coord_text import CoordinateText

                coords = CoordinateText(lattice)
            if f"{kind}dxf" in spec.outputs:
                written[f"{kind}dxf"] = write_dxf(lattice, spec.outputs[f"{kind}dxf"], coords=coords)
            if f"{kind}txt" in spec.outputs:
                header = lattice_header(result.cloud, pdict, stage, source=source, classes=spec.classes)
                written[f"{kind}txt"] = write_lattice_text(lattice, spec.outputs[f"{kind}txt"], header=header,
                                                           coords=coords)
        if result.clean is not None and any(f"clean_{k}" in spec.outputs for k in BIM_FORMATS):
            written.update(_write_bim(spec, result, source))
    finally:
        if preview is not None:
            preview.join()  # also when a write failed: nothing is staged after the set is thrown away
    if preview is not None:
        written["png"] = preview.result()
    return written


def _write_preview(spec: JobSpec, result: JobResult):
    """Three views of the clean lattice (else the raw graph) over the thinned cloud."""
    from .plots import write_preview

    lattice = _clean_output(spec, result) if result.clean is not None else result.raw
    name = os.path.basename(os.fspath(result.cloud.source)) if result.cloud is not None and result.cloud.source else ""
    return write_preview(spec.outputs["png"], lattice, result.cloud, title=name)


def build_report(spec: JobSpec, result: JobResult) -> dict:
    """The run report: every statistic, the parameters and why, the clean lattice, timings, outputs."""
    cloud = result.cloud
    report = result.pipeline.report() if result.pipeline is not None else {"source": os.fspath(spec.raw)
                                                                           if not isinstance(spec.raw, Lattice)
                                                                           else "", "params": {}}
    if cloud is not None:
        report.setdefault("cloud", {}).update({"source": cloud.source, "points": cloud.n_total,
                                               "dropped_nonfinite": cloud.dropped_nonfinite,
                                               "warnings": list(cloud.warnings),
                                               "offset": cloud.offset.tolist(), "crs": cloud.crs,
                                               "source_unit": cloud.source_unit or "m",
                                               # the LAS classes kept (--classes): the points counted are theirs
                                               "classes": sorted(int(c) for c in spec.classes)
                                               if spec.classes else None})
        if cloud.is_sample:  # read in blocks: what stood in for the points
            report["cloud"].update({"read_in_blocks": True, "sample_points": len(cloud)})
    report["timings"] = dict(result.timings)
    report["total_seconds"] = sum(v for v in result.timings.values() if isinstance(v, (int, float)))
    if result.clean is not None:
        report["clean"] = {"nodes": result.clean.n_nodes, "beams": result.clean.n_edges,
                           "beams_by_class": result.clean.class_counts(), "meta": json_safe(result.clean.meta)}
    report["outputs"] = {k: os.fspath(p) for k, p in spec.outputs.items()}
    if result.quality is not None:
        report["quality"] = result.quality
    if result.clean is not None and result.clean.meta.get("evidence"):
        report["evidence"] = dict(result.clean.meta["evidence"], measured_only_outputs=bool(spec.measured_only))
    if result.bim is not None:
        report["bim"] = result.bim
    if result.appliances is not None:
        report["appliances"] = result.appliances
    if result.auto is not None:
        report["parameters_reason"] = result.auto.reason
        report["auto_measurements"] = result.auto.measurements
    report.update(spec.report_extra)
    if spec.before_report is not None:
        report.update(spec.before_report(result))
    return json_safe(report)


def _clean_output(spec: JobSpec, result: JobResult):
    """The clean lattice the outputs hold: its measured members only with ``spec.measured_only``."""
    if not spec.measured_only or result.clean is None:
        return result.clean
    from .evidence import measured_only

    return measured_only(result.clean)


def _evidence_beside(cloud: PointCloud, auto, measuring):
    """The evidence's points, their KD-tree and their order (:class:`towerskel.core.evidence.EvidencePoints`)
    made in a thread beside the clean and quality stages when a second core is free, for the tolerance the
    evidence stage will take from the automatic choice's measurements (or from those measured beside the
    pipeline, :func:`_measure_beside`); None otherwise.  The evidence stage uses them only when they are for
    its points, tolerance and offset (a sparse cloud's evidence is measured on other points)."""
    from .evidence import EvidencePoints, tolerance_from_measurements

    if auto is not None:
        meas = auto.measurements
        if meas.get("regime") == "sparse" or not meas.get("spacing"):
            return None
        return EvidencePoints.beside(cloud, tolerance_from_measurements(meas)[0], meas.get("spacing"), cloud.offset)
    if measuring is None:
        return None
    from .background import Background
    from .voxels import second_core_free

    if not second_core_free():
        return None

    def make():  # in the thread: waits for the measurements (their error is the evidence stage's, as before)
        meas = measuring.result()[2]
        tol = tolerance_from_measurements(meas)[0]
        return EvidencePoints(cloud, tol, meas.get("spacing"), cloud.offset)

    return Background(make, name="towerskel-evidence-points")


def _attach_evidence(result: JobResult, measuring=None, ahead=None) -> None:
    """The evidence of every member of the clean lattice (:func:`towerskel.core.evidence.attach_evidence`),
    the tolerance from the automatic choice's measurements (measured on the cloud when the parameters were
    given), on the points the lattice was made of (a sparse cloud's: those its lattice was chosen on -- its
    pylon class without the ground, the fit's wires and the parts apart from the tower; a dense cloud's: all,
    an even subset of a large one); the quality then
    counts the inferred members apart (:func:`towerskel.core.quality.with_evidence`)."""
    from .evidence import attach_evidence, measure_tolerance, tolerance_from_measurements
    from .quality import with_evidence

    cloud, clean = result.cloud, result.clean
    meas = result.auto.measurements if result.auto is not None else None
    if not (meas and meas.get("spacing")):  # measured in a thread when one was started (_measure_beside)
        meas = (measuring.result() if measuring is not None else measure_tolerance(cloud))[2]
    pts = cloud
    judged = result.judged or {}
    if meas.get("regime") == "sparse" and not cloud.is_sample and judged.get("xyz") is not None:
        pts = judged["xyz"] + (cloud.offset - clean.offset)  # the points the lattice was chosen on (wires out)
        meas = dict(meas, spacing=judged["spacing"]) if judged.get("spacing", 0) > 0 else meas
    elif meas.get("regime") == "sparse" and not cloud.is_sample:
        try:  # the structure fit's points and their spacing (towerskel.core.sparse.fit.fitted_points)
            from .sparse.fit import fitted_points

            xyz, _, spacing = fitted_points(cloud)
            pts = xyz + (cloud.offset - clean.offset)
            meas = dict(meas, spacing=spacing) if spacing > 0 else meas
        except (ImportError, ValueError):
            pts = cloud
    tol, how = tolerance_from_measurements(meas)
    choice = clean.meta.get("lattice_choice") or {}
    if choice.get("tolerance_m"):  # the sparse mode chose the lattice by the evidence: the same tolerance
        tol = float(choice["tolerance_m"])
        how = f"the tolerance the lattice was chosen with: {how}"
    attach_evidence(clean, pts, tol, spacing=meas.get("spacing"), how=how, ahead=ahead)  # ahead: _evidence_beside
    result.quality = with_evidence(result.quality, clean)
