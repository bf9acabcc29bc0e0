"""A fleet of towers on Dask: one task per tower, results as they finish, a summary of every tower.

:func:`expand_inputs` turns what the user named — files, folders, glob
patterns, list files (``@towers.txt``, one path or URL per line) and
object-store URLs (``s3://...``, ``gs://...``, ``file://...``, through fsspec)
— into one ordered list of clouds.  :func:`run_fleet` runs the whole job
(:func:`towerskel.core.job.run_job`) on each of them as one Dask task:

* on a ``distributed.LocalCluster`` of ``workers`` processes by default (one
  thread each: the pipeline's numpy work releases the GIL, but a tower's
  memory is easiest to bound per process), each with ``memory_limit``;
* or against a running Dask scheduler (``scheduler="tcp://host:8786"``):
  the same code on a cluster;
* a task that raises (a bad file) is caught inside the task and comes back
  as a row with its error — it never stops the others; a worker that dies
  (out of memory) is retried ``retries`` times by Dask, then reported;
* ``on_result(row, done, total)`` is called for every tower as it finishes.

Each tower's outputs go to ``outdir/<stem>/`` (DXF, lattice text, JSON
report, and the clean lattice) under the usual overwrite policy.  The summary
row of a tower holds its counts, parameters, verdict, seconds per stage and
error, and :func:`write_summary` writes all rows as CSV and JSON.
"""

from __future__ import annotations

import glob
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from .errors import ParameterError

URL_SCHEMES = ("s3://", "gs://", "gcs://", "az://", "abfs://", "http://", "https://", "file://", "memory://")
#: columns of the summary table, in order
SUMMARY_COLUMNS = ["tower", "source", "status", "error", "points", "resolution", "threshold", "nodes", "beams",
                   "clean_joints", "clean_members", "verdict", "seconds", "worker"]


@dataclass
class FleetOptions:
    """What every tower's job does (see :class:`towerskel.core.job.JobSpec`)."""

    resolution: float | None = None
    threshold: int | None = None
    min_branch_length: int = 0
    clean: bool = True
    min_part_extent: float | None = None
    formats: tuple = ("dxf", "txt", "json")
    classes: list | None = None
    force: bool = False
    stream: bool | None = None  # read in blocks (JobSpec.stream)
    units: str | None = None  # the clouds' length unit (JobSpec.units)


@dataclass
class FleetResult:
    rows: list = field(default_factory=list)
    seconds: float = 0.0
    workers: int = 0
    address: str = ""

    @property
    def failed(self) -> list:
        return [r for r in self.rows if r["status"] != "ok"]


def _is_url(text: str) -> bool:
    return str(text).startswith(URL_SCHEMES)


def _is_lattice_text(path: Path) -> bool:
    from .export.text_format import SIGNATURE

    try:
        with open(path, "r", encoding="utf-8", errors="replace") as fh:
            return fh.read(len(SIGNATURE)) == SIGNATURE
    except OSError:
        return False


def expand_inputs(items) -> list[str]:
    """Clouds named by files, folders, glob patterns, ``@list`` files and URLs, in order, once each.

    A folder stands for the cloud files in it (TowerSkel's own lattice text files left out); a
    COLMAP model or workspace folder is one cloud.  A pattern or folder that matches nothing, and a
    list file that cannot be read, are errors (one line); a missing plain file is kept, so that its
    task reports it beside the others.
    """
    from .io import SUPPORTED_EXTENSIONS

    out: list[str] = []
    for item in items:
        item = os.fspath(item)
        if item.startswith("@"):
            lst = Path(item[1:])
            try:
                lines = lst.read_text(encoding="utf-8").splitlines()
            except (OSError, UnicodeDecodeError) as exc:
                raise ParameterError(f"cannot read the list of clouds: {getattr(exc, 'strerror', None) or exc}",
                                     lst) from None
            entries = [ln.strip() for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
            base = lst.parent
            out.extend(expand_inputs([e if _is_url(e) or os.path.isabs(e) else str(base / e) for e in entries]))
            continue
        if _is_url(item):
            out.append(item)
            continue
        p = Path(item)
        if any(ch in item for ch in "*?["):
            found = sorted(glob.glob(item, recursive=True))
            if not found:
                raise ParameterError(f"the pattern {item!r} matches no file")
            out.extend(expand_inputs(found))
            continue
        if p.is_dir() and not (p / "points3D.bin").exists() and not (p / "points3D.txt").exists() \
                and not (p / "sparse").is_dir() and not (p / "dense").is_dir():
            found = sorted(str(q) for q in p.iterdir()
                           if q.is_file() and q.suffix.lower() in SUPPORTED_EXTENSIONS and not _is_lattice_text(q))
            if not found:
                raise ParameterError("the folder holds no point cloud file", p)
            out.extend(found)
            continue
        out.append(item)
    seen, unique = set(), []
    for c in out:
        if c not in seen:
            seen.add(c)
            unique.append(c)
    return unique


def tower_name(source: str) -> str:
    """The output stem of a cloud: its file name without extension (a folder's name for COLMAP)."""
    tail = source.rstrip("/").rsplit("/", 1)[-1]
    stem = Path(tail).stem if "." in tail else tail
    return stem or "cloud"


def _fetch(url: str, folder: Path) -> Path:
    """A local copy of an object-store cloud (fsspec), for the readers that need a file."""
    try:
        import fsspec
    except ImportError:
        raise ParameterError(f"{url}: reading URLs needs fsspec (pip install fsspec and the store's package, "
                             "e.g. s3fs)") from None
    local = folder / url.rstrip("/").rsplit("/", 1)[-1]
    with fsspec.open(url, "rb") as src, open(local, "wb") as dst:
        while True:
            block = src.read(1 << 22)
            if not block:
                break
            dst.write(block)
    return local


def process_tower(source: str, outdir: str, options: FleetOptions) -> dict:
    """One tower's whole job, as one Dask task: never raises for a bad input, returns its summary row."""
    import socket
    import tempfile

    from .errors import TowerSkelError
    from .job import JobSpec, output_paths, run_job
    from .pipeline import PipelineParams

    name = tower_name(source)
    row = {c: None for c in SUMMARY_COLUMNS}
    row.update({"tower": name, "source": source, "status": "failed", "error": "",
                "worker": f"{socket.gethostname()}:{os.getpid()}"})
    t0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="towerskel-fetch-") as tmp:
            path = _fetch(source, Path(tmp)) if _is_url(source) else source
            paths = output_paths(Path(outdir) / name, name, options.formats, clean=options.clean)
            job = run_job(JobSpec(
                cloud=path, classes=options.classes, clean=options.clean, outputs=paths, force=options.force,
                protect=(path,), min_part_extent=options.min_part_extent, stream=options.stream,
                units=options.units,
                params=PipelineParams(resolution=options.resolution, threshold=options.threshold,
                                      min_branch_length=options.min_branch_length)))
        p = job.pipeline
        row.update({"status": "ok", "points": p.n_points, "resolution": p.params.resolution,
                    "threshold": p.params.threshold, "nodes": job.raw.n_nodes, "beams": job.raw.n_edges,
                    "clean_joints": job.clean.n_nodes if job.clean is not None else None,
                    "clean_members": job.clean.n_edges if job.clean is not None else None,
                    "verdict": (job.quality or {}).get("verdict"), "timings": dict(job.timings),
                    "outputs": {k: os.fspath(v) for k, v in job.written.items()}})
    except TowerSkelError as exc:
        row["error"] = str(exc)
    except MemoryError:
        row["error"] = f"{source}: out of memory on this worker (use a coarser resolution or more memory per worker)"
    except Exception as exc:  # a bug: reported for this tower, the fleet goes on
        row["error"] = f"{source}: internal error ({type(exc).__name__}: {exc})"
    row["seconds"] = round(time.perf_counter() - t0, 3)
    return row


def run_fleet(sources: list[str], outdir, options: FleetOptions | None = None, workers: int = 2,
              scheduler: str | None = None, memory_limit: str = "4GB", retries: int = 1,
              on_result=None, task=None) -> FleetResult:
    """Every cloud of ``sources`` as one Dask task (see the module doc); ``task(source, outdir, options)``: what
    each task runs (default :func:`process_tower`; e.g. :func:`towerskel.core.compare.batch.compare_task` for
    pairs of surveys), returning its summary row and never raising."""
    from distributed import Client, LocalCluster, as_completed

    options = options or FleetOptions()
    if not sources:
        raise ParameterError("no clouds to process")
    if workers < 1:
        raise ParameterError(f"--workers must be at least 1, got {workers}")
    outdir = os.fspath(Path(outdir).resolve())
    t0 = time.perf_counter()
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, memory_limit=memory_limit,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    result = FleetResult(address=client.scheduler.address if client.scheduler else "")
    try:
        result.workers = len(client.scheduler_info().get("workers", {}))
        futures = {client.submit(task or process_tower, s, outdir, options, key=f"tower-{k}-{tower_name(s)}",
                                 retries=retries, pure=False): s for k, s in enumerate(sources)}
        for fut in as_completed(futures):
            src = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # the task never returned: its worker died every time
                row = {c: None for c in SUMMARY_COLUMNS}
                row.update({"tower": tower_name(src), "source": src, "status": "failed",
                            "error": f"{src}: the worker running it died after {retries + 1} attempt(s) "
                                     f"({type(exc).__name__}: {exc}); out of memory (limit {memory_limit})?"})
            result.rows.append(row)
            if on_result is not None:
                on_result(row, len(result.rows), len(futures))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    order = {s: k for k, s in enumerate(sources)}
    result.rows.sort(key=lambda r: order.get(r["source"], len(order)))
    result.seconds = time.perf_counter() - t0
    return result


def write_summary(result: FleetResult, csv_path, json_path=None) -> list[Path]:
    """The summary table of every tower as CSV (and JSON with the timings and outputs)."""
    from .export.tables import write_csv
    from .report import write_json_report

    written = [write_csv(csv_path, SUMMARY_COLUMNS, result.rows)]
    if json_path is not None:
        written.append(write_json_report({"towers": result.rows, "seconds": result.seconds, "workers": result.workers,
                                          "failed": len(result.failed)}, json_path))
    return written
