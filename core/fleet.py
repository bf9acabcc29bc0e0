"""A fleet of towers on Dask: one task per tower, results as they finish, a summary of every tower.

:func:`expand_inputs` turns what the user named — files, folders, glob
patterns, list files (``@towers.txt``, one path or URL per line) and
object-store URLs (``s3://...``, ``gs://...``, ``file://...``, through fsspec)
— into one ordered list of clouds.  :func:`run_fleet` runs the whole job
(:func:`towerskel.core.job.run_job`) on each of them as one Dask task:

* on a ``distributed.LocalCluster`` of ``workers`` processes by default (one
  thread each: the pipeline's numpy work releases the GIL, but a tower's
  memory is easiest to bound per process), each with ``memory_limit`` and
  its share of the cores (:func:`worker_env`: a tower's job then runs its
  thinnings and KD-tree queries on ``max(1, cores // workers)`` threads);
* or against a running Dask scheduler (``scheduler="tcp://host:8786"``):
  the same code on a cluster;
* a task that raises (a bad file) is caught inside the task and comes back
  as a row with its error — it never stops the others; a worker that dies
  (out of memory) is retried ``retries`` times by Dask, then reported;
* ``on_result(row, done, total)`` is called for every tower as it finishes.

Each tower's outputs go to ``outdir/<name>/`` (DXF, lattice text, JSON
report, and the clean lattice) under the usual overwrite policy; the name
is the cloud's file name without its extension, and clouds of one name in
different folders (``siteA/tower.ply``, ``siteB/tower.ply``: a survey
archive's layout) are told apart by the folders that differ
(``siteA_tower``, ``siteB_tower``, :func:`tower_names`), so no tower's
outputs replace another's.  The options are checked before a worker starts
(:func:`check_options`): the number of workers against the CPUs, the memory
per worker (a size Dask reads, at least :data:`MIN_WORKER_MEMORY`), the
scheduler's address (a Dask scheduler must answer its handshake: a web
server at that port would make Dask read a 3 EiB frame).  The summary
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
                   "clean_joints", "clean_members", "inferred_members", "verdict", "seconds", "worker"]
#: with appliances: a column per type (its count) after those, and ``contract_findings`` with a contract
APPLIANCE_COLUMNS = [("panels", "panel"), ("radio_units", "rru"), ("dishes", "dish"), ("omnis", "omni")]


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
    appliances: object = None  # the appliance inventory: True or a contract CSV (JobSpec.appliances)
    crs: str | None = None  # the clouds' CRS as the user gave it (JobSpec.crs: the appliances' true north)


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
            if not found:  # a folder per site: say how to name the clouds in its subfolders
                deeper = [q for q in p.rglob("*") if q.is_file() and q.suffix.lower() in SUPPORTED_EXTENSIONS
                          and not _is_lattice_text(q)]
                patterns = " ".join(f"'{p}/**/*{ext}'" for ext in sorted({q.suffix for q in deeper}))
                raise ParameterError("the folder holds no point cloud file" + (
                    f" (it has {len(deeper)} cloud{'s' if len(deeper) != 1 else ''} in its subfolders: give "
                    f"{patterns} to run them, quoted)" if deeper else ""), p)
            out.extend(found)
            continue
        out.append(item)
    seen, unique = set(), []
    for c in out:
        key = _same_file_key(c)
        if key not in seen:
            seen.add(key)
            unique.append(c)
    return unique


def _same_file_key(source: str) -> str:
    """What tells two spellings of one cloud apart: a local file (a path, ``./`` or not, or a ``file://`` URL)
    by its resolved path, any other URL as written."""
    if _is_url(source) and not source.startswith("file://"):
        return source
    if source.startswith("file://"):
        from urllib.parse import unquote, urlparse

        parsed = urlparse(source)
        if parsed.netloc not in ("", "localhost"):
            return source
        source = unquote(parsed.path)
    return os.path.realpath(source)


def tower_name(source: str) -> str:
    """The output stem of a cloud: its file name without extension (a folder's name for COLMAP)."""
    tail = source.rstrip("/").rsplit("/", 1)[-1]
    stem = Path(tail).stem if "." in tail else tail
    return stem or "cloud"


def tower_names(sources: list[str]) -> list[str]:
    """One output name per cloud, never two alike: the file's stem, with as many of its parent folders'
    names before it (joined by ``_``) as it takes to tell clouds of the same stem apart."""
    def parts(src: str) -> list[str]:
        body = src.split("://", 1)[-1] if _is_url(src) else os.path.abspath(src)
        return [q for q in body.replace("\\", "/").rstrip("/").split("/")[:-1] if q]

    names = [tower_name(s) for s in sources]
    parents = [parts(s) for s in sources]
    depth = [0] * len(sources)
    for _ in range(64):
        seen: dict[str, list[int]] = {}
        for i, n in enumerate(names):
            seen.setdefault(n, []).append(i)
        clash = [ids for ids in seen.values() if len(ids) > 1]
        if not clash:
            return names
        for ids in clash:
            for i in ids:
                if depth[i] < len(parents[i]):
                    depth[i] += 1
                    names[i] = "_".join(parents[i][-depth[i]:] + [tower_name(sources[i])])
        if all(all(depth[i] >= len(parents[i]) for i in ids) for ids in clash):
            break
    for ids in [ids for ids in _groups(names) if len(ids) > 1]:  # the same place twice: numbered
        for k, i in enumerate(ids[1:], 2):
            names[i] = f"{names[i]}_{k}"
    return names


def _groups(names: list[str]) -> list[list[int]]:
    seen: dict[str, list[int]] = {}
    for i, n in enumerate(names):
        seen.setdefault(n, []).append(i)
    return list(seen.values())


#: a local worker needs at least this much memory (bytes): Python, numpy and Dask alone take about 150 MB, and a
#: worker under its limit from the start is restarted for ever
MIN_WORKER_MEMORY = 256 * 2 ** 20
#: local workers per CPU at most (each a process: more only queue, and a thousand never start)
MAX_WORKERS_PER_CPU = 4
#: a tower is tried again at most this many times
MAX_RETRIES = 20
#: schemes of a Dask scheduler's address
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")


def _cpus() -> int:
    from .cpus import available_cpus

    return available_cpus()


def worker_env(workers: int) -> dict:
    """The environment of each local worker process: its share of the cores, ``max(1, cores // workers)``
    (:mod:`towerskel.core.cpus`), so that workers on every core do not also run a second thread each."""
    from .cpus import ENV

    return {ENV: str(max(1, _cpus() // max(1, workers)))}


def check_memory_limit(memory_limit) -> int | str:
    """The memory per local worker as bytes (Dask's "auto", or 0: no limit), or a one-line
    :class:`ParameterError`."""
    from dask.utils import parse_bytes

    text = str(memory_limit).strip()
    if text.lower() == "auto":
        return "auto"
    if not text:
        raise ParameterError("--memory-limit '' is not a size: give e.g. 4GB, 6GiB or 512MB")
    try:
        n = parse_bytes(text)
    except (ValueError, TypeError):
        raise ParameterError(f"--memory-limit {text!r} is not a size: give e.g. 4GB, 6GiB or 512MB") from None
    if n == 0:
        return 0  # Dask's "no limit"
    if not MIN_WORKER_MEMORY <= n:
        raise ParameterError(f"--memory-limit {text} is too small: a worker needs at least "
                             f"{MIN_WORKER_MEMORY // 2 ** 20} MB (it would be restarted for ever)")
    return int(n)


def check_scheduler(address: str, probe: bool = True) -> str:
    """A Dask scheduler's address, checked: ``[scheme://]host:port`` with a known scheme and a port 1-65535;
    with ``probe`` a tcp:// address must answer with a Dask handshake within a few seconds (a web server, an SSH
    daemon or a closed port is said so in one line, before Dask reads their bytes as a frame length)."""
    import socket
    import struct

    text = str(address).strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    scheme = scheme.lower()
    if scheme not in SCHEDULER_SCHEMES:
        raise ParameterError(f"--scheduler {text!r}: {scheme}:// is not a Dask scheduler's address (give "
                             "tcp://host:8786, or tls://, ws://, wss://, ucx://)")
    if scheme == "inproc":
        return text
    host, colon, port = rest.rstrip("/").rpartition(":")
    host = host.strip("[]")
    if not colon or not host or not port.isdigit() or not 0 < int(port) < 65536 or "/" in rest.rstrip("/"):
        raise ParameterError(f"--scheduler {text!r} is not host:port (e.g. tcp://10.0.0.5:8786)")
    if not probe or scheme != "tcp":
        return f"{scheme}://{rest}"
    try:
        with socket.create_connection((host, int(port)), timeout=PROBE_TIMEOUT_S) as sk:
            sk.settimeout(PROBE_TIMEOUT_S)
            head = b""
            while len(head) < 8:
                chunk = sk.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
    except socket.timeout:
        raise ParameterError(f"the server at {text} says nothing when connected to: it is not a Dask scheduler "
                             "(a web server? give the scheduler's own port, usually 8786)") from None
    except OSError as exc:
        raise ParameterError(f"cannot reach the Dask scheduler at {text}: {exc.strerror or exc}") from None
    if len(head) < 8 or not 0 < struct.unpack("<Q", head)[0] < MAX_HANDSHAKE_BYTES:
        raise ParameterError(f"the server at {text} is not a Dask scheduler: it answers "
                             f"{head[:8]!r} instead of a Dask handshake")
    return f"tcp://{rest}"


#: seconds the scheduler probe waits; a Dask handshake is a few hundred bytes
PROBE_TIMEOUT_S = 5.0
MAX_HANDSHAKE_BYTES = 1 << 20


def check_options(workers: int, scheduler: str | None, memory_limit, retries: int) -> tuple:
    """The fleet's options checked before any worker starts: (workers, scheduler, memory limit)."""
    if not isinstance(retries, int) or not 0 <= retries <= MAX_RETRIES:
        raise ParameterError(f"--retries must be a whole number from 0 to {MAX_RETRIES}, got {retries}")
    if scheduler:
        return workers, check_scheduler(scheduler), memory_limit
    most = MAX_WORKERS_PER_CPU * _cpus()
    if not isinstance(workers, int) or not 1 <= workers <= most:
        raise ParameterError(f"--workers must be a whole number from 1 to {most} ({MAX_WORKERS_PER_CPU} per CPU, "
                             f"{_cpus()} CPU(s) here), got {workers}")
    limit = check_memory_limit(memory_limit)
    return workers, None, limit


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


def process_tower(source: str, outdir: str, options: FleetOptions, name: str | None = None) -> dict:
    """One tower's whole job, as one Dask task: never raises for a bad input, returns its summary row.
    ``name``: its output folder and file stem (default :func:`tower_name`; :func:`run_fleet` gives each cloud
    its own, :func:`tower_names`)."""
    import socket
    import tempfile

    from .errors import TowerSkelError
    from .evidence import inferred_mask
    from .job import JobSpec, output_paths, run_job
    from .pipeline import PipelineParams

    name = name or tower_name(source)
    row = {c: None for c in SUMMARY_COLUMNS}
    row.update({"tower": name, "source": source, "status": "failed", "error": "",
                "worker": f"{socket.gethostname()}:{os.getpid()}"})
    t0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="towerskel-fetch-") as tmp:
            path = _fetch(source, Path(tmp)) if _is_url(source) else source
            if not _is_url(source):
                from .io.common import check_file

                check_file(path)  # a pipe or a device is refused here, before anything opens it
            paths = output_paths(Path(outdir) / name, name, options.formats, clean=options.clean,
                                 appliances=options.appliances is not None)
            job = run_job(JobSpec(
                cloud=path, classes=options.classes, clean=options.clean, outputs=paths, force=options.force,
                protect=(path,), min_part_extent=options.min_part_extent, stream=options.stream,
                units=options.units, appliances=options.appliances, crs=options.crs,
                params=PipelineParams(resolution=options.resolution, threshold=options.threshold,
                                      min_branch_length=options.min_branch_length)))
        p = job.pipeline
        row.update({"status": "ok", "points": p.n_points, "resolution": p.params.resolution,
                    "threshold": p.params.threshold, "nodes": job.raw.n_nodes, "beams": job.raw.n_edges,
                    "clean_joints": job.clean.n_nodes if job.clean is not None else None,
                    "clean_members": job.clean.n_edges if job.clean is not None else None,
                    # of those, the members the points do not back (template, bridge, unsupported, ...)
                    "inferred_members": int(inferred_mask(job.clean).sum()) if job.clean is not None else None,
                    "verdict": (job.quality or {}).get("verdict"), "timings": dict(job.timings),
                    "outputs": {k: os.fspath(v) for k, v in job.written.items()}})
        if job.appliances is not None:  # (the summary JSON; the CSV keeps its columns)
            row["appliances"] = job.appliances.get("counts", {})
            if job.appliances.get("contract"):
                row["contract_issues"] = job.appliances["contract"]["issues"]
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
    workers, scheduler, memory_limit = check_options(workers, scheduler, memory_limit, retries)
    outdir = os.fspath(Path(outdir).resolve())
    names = tower_names(sources)
    t0 = time.perf_counter()
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        except (ValueError, TypeError, RuntimeError) as exc:  # an address Dask cannot use, a failed handshake
            raise ParameterError(f"cannot use the Dask scheduler at {scheduler}: {type(exc).__name__}: "
                                 f"{str(exc).splitlines()[0] if str(exc) else ''}") from None
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, memory_limit=memory_limit,
                               dashboard_address=None, silence_logs=40, env=worker_env(workers))
        client = Client(cluster)
    result = FleetResult(address=client.scheduler.address if client.scheduler else "")
    try:
        result.workers = len(client.scheduler_info().get("workers", {}))
        if task is None:
            futures = {client.submit(process_tower, s, outdir, options, names[k], key=f"tower-{k}-{names[k]}",
                                     retries=retries, pure=False): s for k, s in enumerate(sources)}
        else:
            futures = {client.submit(task, s, outdir, options, key=f"tower-{k}-{names[k]}", retries=retries,
                                     pure=False): s for k, s in enumerate(sources)}
        for fut in as_completed(futures):
            src = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # the task never returned: its worker died every time
                row = {c: None for c in SUMMARY_COLUMNS}
                row.update({"tower": names[sources.index(src)], "source": src, "status": "failed",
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

    columns, rows = SUMMARY_COLUMNS, result.rows
    if any("appliances" in r for r in rows):  # --appliances: the counts per type (and the contract's findings)
        extra = [c for c, _ in APPLIANCE_COLUMNS]
        if any("contract_issues" in r for r in rows):
            extra.append("contract_findings")
        columns = SUMMARY_COLUMNS + extra
        rows = [{**r, **{c: (r["appliances"].get(t, 0) if "appliances" in r else None) for c, t in APPLIANCE_COLUMNS},
                 "contract_findings": r.get("contract_issues")} for r in rows]
    written = [write_csv(csv_path, columns, rows)]
    if json_path is not None:
        written.append(write_json_report({"towers": result.rows, "seconds": result.seconds, "workers": result.workers,
                                          "failed": len(result.failed)}, json_path))
    return written
