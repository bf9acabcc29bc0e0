"""Build the extension with Blender's builder, validate it, install it with Blender's installer
into an isolated user folder, enable it and run its operators from the installed copy.

This environment's Blender is the bpy 5.0.1 module, so the archive here is the one for Blender
4.4-5.0; every range in its own Blender version: test_blender_versions.py."""

import os
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

import blender_versions as bv
from blender_helpers import ROOT, run_py, run_scenario

INSTALL = """
import sys, bpy
from bl_pkg import bl_extension_cli
sys.exit(bl_extension_cli.cli_extension_handler(sys.argv[1:]))
"""


@pytest.fixture(scope="module")
def archive() -> Path:
    """The linux-x64 archive for this environment's Blender (built once for all Blender tests)."""
    import bpy

    here = bv.Blender(".".join(map(str, bpy.app.version)), "%d.%d" % sys.version_info[:2], "")
    found = bv.built_archives()[bv.wheel_set_for(here).name]
    assert found.name.endswith("-linux_x64.zip") and "-blender4.4-5.0-" in found.name, found
    return found


def test_archive_contents_and_validator(archive):
    with zipfile.ZipFile(archive) as zf:
        names = zf.namelist()
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
    assert manifest["id"] == "towerskel" and manifest["platforms"] == ["linux-x64"]
    wheels = [Path(w).name for w in manifest["wheels"]]
    dists = {w.split("-")[0].lower() for w in wheels}
    assert len(dists) == len(wheels), "two wheels of one distribution in one archive"
    assert {"scipy", "scikit_image", "networkx", "ezdxf", "laspy", "lazrs", "ifcopenshell", "shapely", "lark"} <= dists
    assert "numpy" not in dists and "pycolmap" not in dists
    assert all(w.endswith(("-any.whl", "x86_64.whl")) and ("cp311" in w or "py3" in w) for w in wheels), wheels
    assert all(f"wheels/{w}" in names for w in wheels)
    # exactly what ships, nothing for development (tests/, scripts/, README, setup.py, ...)
    assert {n.split("/")[0] for n in names} == {"__init__.py", "blender_manifest.toml", "LICENSE", "core",
                                                 "towerskel_addon", "wheels"}, sorted(names)
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
    for package in ("core", "towerskel_addon"):  # every module of the checkout's packages
        want = {p.relative_to(ROOT).as_posix() for p in (ROOT / package).rglob("*.py") if "__pycache__" not in p.parts}
        assert want and want <= set(names), sorted(want - set(names))
    with zipfile.ZipFile(archive) as zf:
        assert zf.read("LICENSE") == (ROOT / "LICENSE").read_bytes()
        assert b"GNU GENERAL PUBLIC LICENSE" in zf.read("LICENSE")[:200]
    assert manifest["version"] == tomllib.loads((ROOT / "blender_manifest.toml").read_text())["version"]
    res = run_py(["-c", INSTALL, "validate", archive])
    assert res.returncode == 0 and "Success" in res.stdout, res.stdout + res.stderr


def test_install_enable_and_run_from_isolated_user_folder(archive, tmp_path):
    user = tmp_path / "user"
    user.mkdir()
    env = {"BLENDER_USER_RESOURCES": str(user)}
    res = run_py(["-c", INSTALL, "install-file", archive, "--repo", "user_default", "--enable"], env=env)
    assert res.returncode == 0 and 'Installed "towerskel"' in res.stdout, (res.stdout + res.stderr)[-3000:]
    assert "Exception" not in res.stdout + res.stderr, (res.stdout + res.stderr)[-3000:]
    site = user / "extensions" / ".local" / "lib" / "python3.11" / "site-packages"
    for mod in ("scipy", "skimage", "ezdxf", "networkx", "laspy", "lazrs", "ifcopenshell", "shapely"):
        assert (site / mod).is_dir(), f"wheel for {mod} not installed into {site}"
    assert not (site / "numpy").exists()
    # a new Blender session (preferences from the user folder) runs the installed copy
    cloud = tmp_path / "cloud"
    cloud.mkdir()
    gen = run_py(["-c", "import sys; sys.path.insert(0, sys.argv[1]); import scenarios as s; "
                        "from pathlib import Path; print(s.small_cloud(Path(sys.argv[2])))",
                  Path(__file__).parent, cloud])
    assert gen.returncode == 0, gen.stderr
    info = run_scenario("installed_extension", tmp_path, cloud / "tower.ply", env=env)
    assert info["module"] == "bl_ext.user_default.towerskel" and info["beams"] > 10
    # IFC from the stock Blender: IfcOpenShell comes from the archive's wheels
    assert info["ifc_members"] == info["beams"] and info["ifcopenshell_from_user_folder"]
    # the batch script on the installed extension (the real-Blender route): the rule takes it first
    out = tmp_path / "batch"
    res = run_py([ROOT / "scripts" / "batch.py", cloud / "tower.ply", "-o", out, "-r", "0.08", "--no-blend"],
                 env=env)
    assert res.returncode == 0 and "TowerSkel from Blender extension bl_ext.user_default.towerskel (" in res.stdout, (
        res.stdout + res.stderr)[-3000:]
    assert (out / "tower_lattice.dxf").is_file()


def test_bundled_wheels_and_numpy_alone_run_the_core(archive, tmp_path):
    """Outside the venv: stdlib + numpy + the archive's wheels must be enough for the core."""
    site = tmp_path / "site"
    with zipfile.ZipFile(archive) as zf:
        for name in zf.namelist():
            if name.startswith("wheels/"):
                zf.extract(name, tmp_path)
            elif not name.startswith("wheels"):
                zf.extract(name, tmp_path / "towerskel")
    for whl in (tmp_path / "wheels").glob("*.whl"):
        with zipfile.ZipFile(whl) as zf:
            zf.extractall(site)
    import numpy

    npdir = tmp_path / "np"
    npdir.mkdir()
    src = Path(numpy.__file__).parent
    os.symlink(src, npdir / "numpy")
    if (src.parent / "numpy.libs").is_dir():
        os.symlink(src.parent / "numpy.libs", npdir / "numpy.libs")
    code = f"""
import sys, importlib.util
sys.path[:] = [p for p in sys.path if 'site-packages' not in p] + [{str(npdir)!r}, {str(site)!r}]
spec = importlib.util.spec_from_file_location('towerskel', {str(tmp_path / 'towerskel' / '__init__.py')!r},
                                              submodule_search_locations=[{str(tmp_path / 'towerskel')!r}])
pkg = importlib.util.module_from_spec(spec); sys.modules['towerskel'] = pkg; spec.loader.exec_module(pkg)
import numpy as np
from towerskel.core.synthetic import default_tower
from towerskel.core.pipeline import PipelineParams, run_pipeline
from towerskel.core.export.dxf import write_dxf, read_dxf
from towerskel.core.io import write_ply, read_cloud
import laspy, lazrs, skimage, scipy
cloud, truth = default_tower(n_points=40000, seed=1)
write_ply({str(tmp_path / 'c.ply')!r}, cloud)
res = run_pipeline(read_cloud({str(tmp_path / 'c.ply')!r}), PipelineParams(resolution=0.1))
write_dxf(res.lattice, {str(tmp_path / 'o.dxf')!r})
assert read_dxf({str(tmp_path / 'o.dxf')!r}).n_edges == res.lattice.n_edges > 0
bad = [m.__file__ for m in list(sys.modules.values()) if getattr(m, '__file__', None) and '.venv' in m.__file__
       and '/numpy/' not in m.__file__ and 'lib/python3.11/site-packages' in m.__file__]
assert not bad, bad
print('core ok', res.lattice.n_nodes)
"""
    res = run_py(["-S", "-c", code], cwd=tmp_path)
    assert res.returncode == 0 and "core ok" in res.stdout, (res.stdout + res.stderr)[-4000:]
