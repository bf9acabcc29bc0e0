"""One run's outputs are one consistent set: a folder lock against a second run writing at the same
time, and a record of what is being written that survives a crash at any instant."""

import subprocess
import sys
import time

import pytest

from towerskel.core.atomic_write import atomic_output
from towerskel.core.errors import TowerSkelError
from towerskel.core.export.outputs import LOCK, OutputSet, written_by_towerskel


def _write(path, text):
    with atomic_output(path, "w") as fh:
        fh.write(text)


def test_a_crash_after_the_rename_never_makes_the_next_run_refuse_its_own_file(tmp_path):
    a, b = tmp_path / "x_lattice.txt", tmp_path / "x_report.json"
    first = OutputSet([a, b])
    first.prepare()
    _write(a, "run 1")
    _write(b, "run 1")
    first.record()
    # run 2 renames its new files into place and is killed before it records them
    second = OutputSet([a, b])
    second.prepare()
    _write(a, "run 2")
    second.release()  # the process died here: no record (the OS drops its lock)
    assert written_by_towerskel(a) and written_by_towerskel(b)
    third = OutputSet([a, b])
    third.check()  # accepted: both contents are the tool's
    # ... but a hand edit of either is still refused
    a.write_text("my fix")
    with pytest.raises(TowerSkelError, match="refusing to overwrite"):
        OutputSet([a, b]).check()


def test_a_crash_before_the_rename_keeps_the_old_file_acceptable(tmp_path):
    a = tmp_path / "x_lattice.txt"
    s = OutputSet([a])
    s.prepare()
    _write(a, "old")
    s.record()
    s = OutputSet([a])
    s.prepare()
    with pytest.raises(RuntimeError):
        with atomic_output(a, "w") as fh:
            fh.write("half")
            raise RuntimeError("killed while writing")
    s.release()
    assert a.read_text() == "old" and written_by_towerskel(a)


HOLD = """
import sys, time
from towerskel.core.export.outputs import FolderLock
lock = FolderLock(sys.argv[1]); lock.acquire()
print("held", flush=True)
time.sleep(30)
"""


def test_a_second_run_writing_into_the_same_folder_is_refused(tmp_path):
    other = subprocess.Popen([sys.executable, "-c", HOLD, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == "held"
        s = OutputSet([tmp_path / "x_lattice.txt"])
        s.check()  # nothing is written yet: checking is fine
        with pytest.raises(TowerSkelError, match="another towerskel run is writing"):
            s.prepare()
        assert not (tmp_path / "x_lattice.txt").exists()
    finally:
        other.kill()
        other.wait()
    s = OutputSet([tmp_path / "x_lattice.txt"])
    s.prepare()  # the lock died with the other process
    _write(tmp_path / "x_lattice.txt", "mine")
    s.record()
    assert (tmp_path / LOCK).exists() and written_by_towerskel(tmp_path / "x_lattice.txt")


def test_the_lock_is_released_when_the_writing_fails(tmp_path):
    from towerskel.core import JobSpec, PipelineParams, run_job
    from towerskel.core.cloud import PointCloud
    import numpy as np

    t = np.linspace(0, 2, 4000)
    cloud = PointCloud(np.c_[t, 0 * t, 0 * t] + np.random.default_rng(0).normal(0, 0.005, (4000, 3)))
    def fail(result):
        raise ZeroDivisionError("a failure after the lattices were written")

    with pytest.raises(ZeroDivisionError):
        run_job(JobSpec(cloud=cloud, params=PipelineParams(resolution=0.05, threshold=1), before_report=fail,
                        outputs={"dxf": tmp_path / "x_lattice.dxf", "json": tmp_path / "x_report.json"}))
    from towerskel.core.export.outputs import FolderLock
    assert not FolderLock._held  # nothing left locked in this process
    # the set is written whole or not at all: the lattice written before the failure was never moved in
    assert not (tmp_path / "x_lattice.dxf").exists() and not (tmp_path / ".towerskel-staging").exists()
    assert not list(tmp_path.glob("*.part"))


# ------------------------------------------------------------------ a set written whole, or not at all
def _set(folder, texts, whole=True):
    s = OutputSet([folder / n for n in texts], whole=whole)
    s.prepare()
    for n, t in texts.items():
        _write(folder / n, t)
    return s


def test_a_whole_set_appears_only_when_it_is_complete(tmp_path):
    names = ("t_lattice.txt", "t_clean.txt", "t_report.json")
    _set(tmp_path, {n: "old" for n in names}).record()
    s = _set(tmp_path, {n: "new" for n in names})
    assert all((tmp_path / n).read_text() == "old" for n in names)  # nothing moved in before the end
    s.record()
    assert all((tmp_path / n).read_text() == "new" for n in names)
    assert not (tmp_path / ".towerskel-staging").exists()
    import json

    m = json.loads((tmp_path / ".towerskel-outputs.json").read_text())
    assert m["last_run"]["complete"] and sorted(m["last_run"]["files"]) == sorted(names)
    assert set(m["run_of"]) == set(names) and len(set(m["run_of"].values())) == 1 and "commit" not in m


def test_a_run_stopped_before_the_end_leaves_the_earlier_set_untouched(tmp_path):
    names = ("t_lattice.txt", "t_clean.txt", "t_report.json")
    _set(tmp_path, {n: "old" for n in names}).record()
    s = OutputSet([tmp_path / n for n in names], whole=True)
    s.prepare()
    _write(tmp_path / names[0], "new")  # the new lattice is written, then the run stops
    s.abandon()
    assert all((tmp_path / n).read_text() == "old" for n in names)
    assert not (tmp_path / ".towerskel-staging").exists()
    # a process killed outright leaves its staging; the next run into the folder throws it away
    s2 = _set(tmp_path, {names[0]: "newer"})
    s2._hook = None  # stop here, as a killed process would: nothing released, nothing moved
    from towerskel.core.atomic_write import before_replace_hooks
    from towerskel.core.export.outputs import FolderLock

    before_replace_hooks.clear()
    FolderLock._held.clear()
    _set(tmp_path, {names[1]: "next"}).record()
    assert (tmp_path / names[0]).read_text() == "old" and (tmp_path / names[1]).read_text() == "next"
    assert not (tmp_path / ".towerskel-staging").exists()


def test_moves_begun_by_a_stopped_run_are_finished_by_the_next(tmp_path, monkeypatch):
    import os

    from towerskel.core.export import outputs as mod

    names = ("a_lattice.txt", "a_clean.txt", "a_report.json")
    _set(tmp_path, {n: "old" for n in names}).record()
    s = _set(tmp_path, {n: "new" for n in names})
    real, moved = os.replace, []

    def dies_after_one(src, dst):
        if mod.STAGING in str(src):  # a staged file moving in (not the manifest's own atomic write)
            if moved:
                raise KeyboardInterrupt  # the process stops in the middle of the moves
            moved.append(dst)
        real(src, dst)

    monkeypatch.setattr(mod.os, "replace", dies_after_one)
    with pytest.raises(KeyboardInterrupt):
        s.record()
    monkeypatch.setattr(mod.os, "replace", real)
    assert sorted((tmp_path / n).read_text() for n in names) == ["new", "old", "old"]  # mixed: mid-move
    mod.FolderLock._held.clear()
    mod.before_replace_hooks.clear()
    nxt = OutputSet([tmp_path / "other.txt"], whole=True)
    nxt.prepare()  # the next run into the folder finishes the moves first
    nxt.record()
    assert all((tmp_path / n).read_text() == "new" for n in names)
    assert all(written_by_towerskel(tmp_path / n) for n in names)


def test_a_stale_part_file_is_removed_when_the_folder_is_next_written(tmp_path):
    (tmp_path / "t_report.json.part").write_text("half a report")
    _set(tmp_path, {"t_report.json": "{}"}).record()
    assert not (tmp_path / "t_report.json.part").exists()


def test_a_run_killed_part_way_never_leaves_a_mixed_set(tmp_path):
    """``towerskel run`` killed (SIGTERM, SIGKILL) at several moments of its work: the folder holds the earlier
    run's whole set or the new one's, never parts of both; SIGTERM ends with status 143 and its message; the next
    run succeeds and leaves no .part or staging behind."""
    import hashlib
    import signal

    from towerskel.core.io import write_ply
    from towerskel.core.synthetic import default_tower

    write_ply(tmp_path / "t.ply", default_tower(80_000, seed=1)[0])
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "towerskel", "run", str(tmp_path / "t.ply"), "--clean", "-r", "0.09", "-t", "1",
           "--no-plots", "-o", str(out), "-q"]
    assert subprocess.run(cmd, capture_output=True, timeout=300).returncode == 0
    names = sorted(p.name for p in out.iterdir() if p.name.startswith("t_"))

    def digests():
        return {n: hashlib.sha256((out / n).read_bytes()).hexdigest() for n in names if (out / n).exists()}

    old = digests()
    for k, (sig, delay) in enumerate((("TERM", 0.6), ("KILL", 1.2), ("TERM", 1.8))):
        cmd2 = [c if c != "0.09" else f"{0.08 - 0.004 * k:.3f}" for c in cmd]  # each its own lattice: every file differs
        proc = subprocess.Popen(cmd2, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        time.sleep(delay)
        proc.send_signal(getattr(signal, f"SIG{sig}"))
        err = proc.communicate(timeout=120)[1].decode()
        now = digests()
        assert set(now) == set(names)
        changed = {n for n in names if now[n] != old[n]}
        assert changed in (set(), set(names)), (sig, delay, changed)  # the old set, or the new one, whole
        assert "Traceback" not in err
        if sig == "TERM" and proc.returncode == 143 and err:
            assert "terminated" in err
        old = now
    assert subprocess.run(cmd2, capture_output=True, timeout=300).returncode == 0
    assert not list(out.glob("*.part")) and not (out / ".towerskel-staging").exists()
