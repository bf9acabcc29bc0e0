"""scripts/batch.py in both forms on a small cloud (plus a bad file in a folder)."""

import shutil
import subprocess
from pathlib import Path

import pytest

from blender_helpers import ROOT, SCENARIOS, run_py

BATCH = ROOT / "scripts" / "batch.py"

CHECK_BLEND = """
import sys, bpy
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
kinds = sorted(o.get('towerskel_kind', '') for o in bpy.data.objects)
assert kinds.count('cloud') == 1 and kinds.count('lattice') >= 1, kinds
lat = [o for o in bpy.data.objects if o.get('towerskel_kind') == 'lattice'][0]
assert len(lat.data.edges) > 10 and len(lat['towerskel_offset']) == 3
# the render's fatter tubes and points are put back: the .blend holds the sizes as built, chosen from the
# tower (Sizes from the tower), and the camera the picture was framed with
from towerskel.towerskel_addon.display import lattice_scale, modifier_value as socket_value
from towerskel.towerskel_addon.display_sizes import display_sizes
cloud = [o for o in bpy.data.objects if o.get('towerskel_kind') == 'cloud'][0]
want = display_sizes(cloud['towerskel_height'], cloud.get('towerskel_spacing'))
assert abs(socket_value(lat, 'TowerSkel Tubes', 'Tube Radius') - lattice_scale(lat) * want['tube_radius']) < 1e-6
assert abs(socket_value(cloud, 'TowerSkel Points', 'Radius') - want['point_radius']) < 1e-6
if sys.argv[2:] == ['png']:  # rendered: the scene keeps the camera (F12 renders the picture's view)
    assert bpy.context.scene.camera is not None and bpy.context.scene.camera.name == 'TowerSkel camera'
print('blend ok')
"""


def _cloud(folder: Path) -> Path:
    res = run_py(["-c", "import sys; sys.path.insert(0, sys.argv[1]); import scenarios as s; "
                        "from pathlib import Path; print(s.small_cloud(Path(sys.argv[2]), name='good'))",
                  SCENARIOS.parent, folder])
    assert res.returncode == 0, res.stderr
    return folder / "good.ply"


def _check_outputs(out: Path, stem: str, png: bool):
    for suffix in (".blend", "_lattice.dxf", "_lattice.txt", "_report.json"):
        assert (out / f"{stem}{suffix}").stat().st_size > 500, suffix
    assert (out / f"{stem}.png").exists() == png
    res = run_py(["-c", CHECK_BLEND, out / f"{stem}.blend"] + (["png"] if png else []))
    assert res.returncode == 0 and "blend ok" in res.stdout, res.stdout + res.stderr


def test_batch_python_form_folder_with_bad_file_and_render(tmp_path):
    clouds = tmp_path / "clouds"
    clouds.mkdir()
    _cloud(clouds)
    (clouds / "bad.ply").write_bytes(b"ply\nthis is not a ply file\n")
    out = tmp_path / "out"
    res = run_py([BATCH, clouds, "-o", out, "-r", "0.08", "--render"])
    text = res.stdout + res.stderr
    assert res.returncode == 1, text[-4000:]  # one file failed
    assert "failed:" in text and "bad.ply" in text and "1 of 2 clouds processed" in text, text[-4000:]
    _check_outputs(out, "good", png=True)
    # the picture shows both the lattice (the raw graph's tubes in the palette's neutral charcoal) and the cloud
    # (its blue-grey points) on white
    from PIL import Image
    import numpy as np

    img = np.asarray(Image.open(out / "good.png").convert("RGB")).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    charcoal = (np.abs(r - g) < 6) & (np.abs(g - b) < 6) & (r < 60)
    cloud = (b - r > 8) & (b < 200)
    white = (r > 240) & (g > 240) & (b > 240)
    n = img.shape[0] * img.shape[1]
    assert charcoal.sum() > 0.01 * n and cloud.sum() > 0.001 * n and white.sum() > 0.5 * n, (
        charcoal.sum() / n, cloud.sum() / n, white.sum() / n)


def test_batch_blender_form(tmp_path):
    """``blender --background --python scripts/batch.py -- CLOUD ...``: the argv Blender gives the script.

    With no ``blender`` binary on this machine the same script runs under the bpy module with
    Blender's argv emulated (sys.argv = blender ... --python batch.py -- args); with one, for real too.
    """
    cloud = _cloud(tmp_path)
    out = tmp_path / "out"
    code = ("import runpy, sys; sys.argv = ['blender', '--background', '--python', sys.argv[1], '--'] + sys.argv[2:]; "
            "runpy.run_path(sys.argv[3], run_name='__main__')")
    res = run_py(["-c", code, BATCH, cloud, "-o", out, "-r", "0.08"])
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    # no extension installed (an empty Blender user folder): the rule falls to this checkout's package
    assert "1 of 1 clouds processed" in res.stdout and f"TowerSkel from package towerskel ({ROOT})" in res.stdout
    _check_outputs(out, "good", png=False)
    blender = shutil.which("blender")
    if blender:
        out2 = tmp_path / "out_blender"
        res = subprocess.run([blender, "--background", "--factory-startup", "--python", str(BATCH), "--",
                              str(cloud), "-o", str(out2), "-r", "0.08"], capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
        assert (out2 / "good_lattice.dxf").is_file()


def test_batch_usage_error(tmp_path):
    res = run_py([BATCH])
    assert res.returncode == 2 and "give at least one cloud" in res.stderr


def test_batch_render_of_a_sparse_airborne_scan_shows_the_points(tmp_path):
    """1,229 ALS points of a 40 m pylon: the render draws them a few pixels wide, not lost in the white."""
    laz = ROOT.parent / "shared" / "data" / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz"
    if not laz.parent.is_dir():
        pytest.skip(f"shared data folder {laz.parent} is absent")
    out = tmp_path / "out"
    res = run_py([BATCH, laz, "-o", out, "--auto", "--render", "--no-blend"])
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    from PIL import Image
    import numpy as np

    img = np.asarray(Image.open(out / "pylon_07CZ2_14.png").convert("RGB")).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    dark = (r < 90) & (g < 90) & (b < 110)  # the dark cloud points (and node spheres)
    assert dark.mean() > 0.0015, dark.mean()  # was 0.0004 with sub-pixel points


def test_batch_rerun_over_a_folder_holding_its_own_outputs(tmp_path):
    """Outputs written into the clouds' folder: a second run does not take its lattice text files for clouds."""
    folder = tmp_path / "clouds"
    folder.mkdir()
    _cloud(folder)
    for _ in range(2):
        res = run_py([BATCH, folder, "-o", folder, "-r", "0.1", "--no-blend"])
        text = res.stdout + res.stderr
        assert res.returncode == 0 and "1 of 1 clouds processed" in text, text[-3000:]
    assert (folder / "good_lattice.txt").is_file()


def test_batch_units_in_feet(tmp_path):
    """A cloud in feet with --units ft: the lattice in metres (the 35 m tower), its report says so."""
    import json

    import numpy as np

    clouds = tmp_path / "clouds"
    clouds.mkdir()
    good = _cloud(clouds)
    res = run_py(["-c", "import sys, numpy as np; from towerskel.core.io import read_cloud, write_ply; "
                        "write_ply(sys.argv[2], read_cloud(sys.argv[1]).global_xyz() / 0.3048)",
                  good, clouds / "feet.ply"])
    assert res.returncode == 0, res.stderr
    good.unlink()
    out = tmp_path / "out"
    res = run_py([BATCH, clouds, "-o", out, "-r", "0.08", "--units", "ft", "--no-blend"])
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    lines = [ln.split() for ln in (out / "feet_lattice.txt").read_text().splitlines()
             if ln.strip() and not ln.startswith("#")]
    z = np.array([float(t[4]) for t in lines if t[0] == "node"])  # node ID X Y Z ...
    report = json.loads((out / "feet_report.json").read_text())
    assert report["cloud"]["source_unit"] == "ft", report["cloud"]
    assert z.size > 20 and 30 < np.ptp(z) < 40, np.ptp(z)  # metres: a 35 m tower, not 115 "m"


def test_batch_units_choices_are_the_cores():
    from towerskel.core.units import UNITS

    text = BATCH.read_text()
    assert f'choices=["FILE", {", ".join(repr(k).replace(chr(39), chr(34)) for k in UNITS)}]' in text
