"""Every Blender version the archives claim, in its real ``bpy`` module with the numpy it ships.

For each version of ``blender_versions.BLENDERS`` this run selects (one of every range by default, a
different one each day; ``TOWERSKEL_BLENDER_VERSIONS=all`` for the whole matrix): a throwaway virtualenv with
only that ``bpy`` and that numpy (made once, kept under
``blender_versions.CACHE``), the linux-x64 archive of the build's range for
it installed with Blender's installer into an empty user folder, and the
round trip a modeller makes — import, Choose Parameters, Run (raw skeleton +
clean lattice), Export DXF — from the installed copy.  The results must
equal the core's on the same cloud in this checkout's environment.  One
version also gets the newer scipy / scikit-image under its older numpy and
must say which library needs which numpy; Blender's installer must refuse
an archive of another range.
"""

from __future__ import annotations

import tomllib
import zipfile
from pathlib import Path

import pytest

import blender_versions as bv
from blender_helpers import ROOT, SCENARIOS, VERSION_SCENARIOS, run_py, run_scenario

INSTALL = """
import sys, bpy
from bl_pkg import bl_extension_cli
sys.exit(bl_extension_cli.cli_extension_handler(sys.argv[1:]))
"""


@pytest.fixture(scope="module")
def archives() -> dict[str, Path]:
    return bv.built_archives()


EXPECTED = """
import importlib.util, json, sys
root, path = sys.argv[1], sys.argv[2]
spec = importlib.util.spec_from_file_location("towerskel", root + "/__init__.py", submodule_search_locations=[root])
pkg = importlib.util.module_from_spec(spec); sys.modules["towerskel"] = pkg; spec.loader.exec_module(pkg)
from towerskel.core.autoparams import choose_parameters
from towerskel.core.io import read_cloud
from towerskel.core.job import JobSpec, run_job
from towerskel.core.pipeline import PipelineParams
auto = choose_parameters(read_cloud(path))
job = run_job(JobSpec(cloud=path, params=PipelineParams(resolution=auto.resolution, threshold=auto.threshold), clean=True,
                      min_part_extent=getattr(auto, "min_part_extent", 0.0)))  # Choose Parameters sets it too
print(json.dumps({"resolution": auto.resolution, "threshold": auto.threshold, "raw": job.raw.n_nodes,
                  "clean": [job.clean.n_nodes, job.clean.n_edges], "core": pkg.__file__}))
"""


@pytest.fixture(scope="module")
def cloud(tmp_path_factory, archives) -> dict:
    """The small synthetic tower, and what the archives' core makes of it in this checkout's environment: the
    parameters it chooses, and the lattices of a run with those two (what Choose Parameters then Run does).

    The core is taken from an archive, not from the working tree, so the expectation is the code that the
    Blender versions run even while the tree changes."""
    import json

    folder = tmp_path_factory.mktemp("cloud")
    res = run_py(["-c", "import sys; sys.path.insert(0, sys.argv[1]); import scenarios as s; "
                        "from pathlib import Path; print(s.small_cloud(Path(sys.argv[2])))", SCENARIOS.parent, folder])
    assert res.returncode == 0, res.stderr
    path = folder / "tower.ply"
    package = folder / "towerskel"
    with zipfile.ZipFile(next(iter(archives.values()))) as zf:
        zf.extractall(package, [n for n in zf.namelist() if not n.startswith("wheels/")])
    res = run_py(["-c", EXPECTED, package, path])
    assert res.returncode == 0, res.stderr[-3000:]
    expected = json.loads(res.stdout.strip().splitlines()[-1])
    assert Path(expected.pop("core")).is_relative_to(package)
    return {"path": path, **expected}


def _env(blender: bv.Blender) -> Path:
    try:
        return bv.ensure_env(blender)
    except LookupError as ex:  # no interpreter of that Python on this machine
        pytest.skip(str(ex))


def _install(python: Path, archive: Path, user: Path):
    user.mkdir(parents=True, exist_ok=True)
    return run_py(["-c", INSTALL, "install-file", archive, "--repo", "user_default", "--enable"], python=python,
                  env={"BLENDER_USER_RESOURCES": str(user)}, timeout=600)


def test_every_range_is_tested_with_the_numpy_and_python_of_its_blender():
    build = bv.build_module()
    for blender in bv.BLENDERS:
        wset = bv.wheel_set_for(blender, build)
        assert wset is not None, f"Blender {blender.bpy} is tested but no archive claims it"
        assert (wset.numpy, wset.python) == (blender.numpy, blender.python), (wset, blender)
    for wset in build.WHEEL_SETS:
        assert [b for b in bv.BLENDERS if bv.wheel_set_for(b, build) is wset], f"range {wset.name} is not tested"
    # the ranges tile the manifest's claim without gaps or overlaps
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    bounds = [(w.blender_min, w.blender_max) for w in build.WHEEL_SETS]
    assert bounds[0][0] == manifest["blender_version_min"] and bounds[-1][1] == manifest["blender_version_max"]
    assert all(a[1] == b[0] for a, b in zip(bounds, bounds[1:])), bounds
    assert "wheels" not in manifest  # each archive's manifest gets its own list


def test_archives_carry_their_range_and_python(archives):
    build = bv.build_module()
    for wset in build.WHEEL_SETS:
        with zipfile.ZipFile(archives[wset.name]) as zf:
            manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
        assert (manifest["blender_version_min"], manifest["blender_version_max"]) == (wset.blender_min, wset.blender_max)
        wheels = [Path(w).name for w in manifest["wheels"]]
        py = "py" + wset.cp[2:]  # IfcOpenShell's wheels are tagged py311 / py313
        assert all(wset.cp in w or f"-{py}-none-" in w or "py3-none-any" in w for w in wheels), wheels
        got = {w.split("-")[0].lower().replace("_", "-"): w.split("-")[1] for w in wheels}
        assert got["scipy"] == wset.pins["scipy"] and got["scikit-image"] == wset.pins["scikit-image"], got
        assert "numpy" not in got


def test_every_run_tests_every_range_and_the_rotation_reaches_every_version():
    build = bv.build_module()
    days = range(10)
    for day in days:
        picked = bv.selected_blenders("rotate", day=day, build=build)
        assert {bv.wheel_set_for(b, build).name for b in picked} == {w.name for w in build.WHEEL_SETS}, day
    assert {b for day in days for b in bv.selected_blenders("rotate", day=day, build=build)} == set(bv.BLENDERS)
    assert bv.selected_blenders("all") == bv.BLENDERS
    assert [b.bpy for b in bv.selected_blenders("4.2.23, 5.3.1")] == ["4.2.23", "5.3.1"]
    with pytest.raises(ValueError, match="unknown Blender version"):
        bv.selected_blenders("9.9.9")


@pytest.mark.parametrize("blender", bv.selected_blenders(), ids=lambda b: b.bpy)
def test_round_trip_in_blender(blender, archives, cloud, tmp_path):
    python = _env(blender)
    wset = bv.wheel_set_for(blender)
    user = tmp_path / "user"
    res = _install(python, archives[wset.name], user)
    out = res.stdout + res.stderr
    assert res.returncode == 0 and 'Installed "towerskel"' in res.stdout, out[-3000:]
    site = user / "extensions" / ".local" / "lib" / f"python{blender.python}" / "site-packages"
    assert (site / "scipy").is_dir() and (site / "skimage").is_dir() and not (site / "numpy").exists()
    info = run_scenario("round_trip", tmp_path, cloud["path"], blender.numpy, script=VERSION_SCENARIOS,
                        python=python, env={"BLENDER_USER_RESOURCES": str(user)}, timeout=600)
    assert info["blender"].startswith(blender.bpy) and info["python"] == blender.python, info
    assert (info["numpy"], info["scipy"], info["skimage"]) == (
        blender.numpy, wset.pins["scipy"], wset.pins["scikit-image"]), info
    # the same parameters and lattices as the core in this checkout's environment
    assert info["params"]["resolution"] == cloud["resolution"], (info["params"], cloud)
    assert info["params"]["threshold"] == cloud["threshold"] and info["params"]["clean"] is True
    assert info["raw"] == cloud["raw"] and info["clean"] == cloud["clean"], (info, cloud)
    assert info["dxf_lines"] == cloud["clean"][1]
    assert "done in" in info["status"]
    assert {"TowerSkel leg", "TowerSkel diagonal", "TowerSkel horizontal"} <= set(info["drawn"]), info["drawn"]
    # IFC in the stock Blender of this version: IfcOpenShell and shapely from the archive's wheels
    assert info["ifc_members"] == cloud["clean"][1] and info["ifc_outside"] == {}, info


def test_newer_wheels_under_an_older_numpy_say_which_library_needs_which_numpy(archives, cloud, tmp_path):
    """Blender 4.2 or 4.3 (numpy 1.24.3; the one this run tests) with the 4.4-5.0 range's scipy 1.17.1 /
    scikit-image 0.26.0 first on its path."""
    build = bv.build_module()
    blender = next(b for b in bv.selected_blenders(build=build) if bv.wheel_set_for(b, build) is build.WHEEL_SETS[0])
    python = _env(blender)
    old, new = bv.wheel_set_for(blender, build), build.WHEEL_SETS[1]
    assert new.pins["scipy"] != old.pins["scipy"]
    user = tmp_path / "user"
    # Blender's installer refuses the archive of another range
    res = _install(python, archives[new.name], user)
    out = res.stdout + res.stderr
    assert "doesn't meet the minimum supported version (4.4.0)" in out and 'Installed "towerskel"' not in out, out[-2000:]
    assert not (user / "extensions" / "user_default" / "towerskel").exists()
    res = _install(python, archives[old.name], user)
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    wheels = tmp_path / "newer"
    with zipfile.ZipFile(archives[new.name]) as zf:
        for name in zf.namelist():
            if name.startswith(("wheels/scipy-", "wheels/scikit_image-")):
                zf.extract(name, tmp_path)
    for whl in (tmp_path / "wheels").glob("*.whl"):
        with zipfile.ZipFile(whl) as zf:
            zf.extractall(wheels)
    info = run_scenario("wrong_numpy", tmp_path, cloud["path"], wheels, script=VERSION_SCENARIOS, python=python,
                        env={"BLENDER_USER_RESOURCES": str(user)}, timeout=600)
    for msg in (info["auto"], info["run"]):
        assert f"scipy {new.pins['scipy']}" in msg and "needs numpy >=" in msg, msg
        assert f"ships numpy {blender.numpy}" in msg and f"Blender {blender.bpy}" in msg, msg
        assert "this copy is for Blender 4.2.0 to before 4.4.0" in msg and "\n" not in msg, msg
        assert "not available in this build" not in msg and "Traceback" not in msg
    assert info["status"].startswith("TowerSkel run: not run: scipy") and "done" not in info["status"], info
