"""A tower's height implausible for the unit it was read in: one rule (core/units.py size_warning),
said by the command line (every command that reports the cloud) and by Blender's import."""

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.io import read_cloud, write_ply
from towerskel.core.units import TOWER_HEIGHT_MAX, cloud_size_warning, size_warning


def test_metre_towers_pass_and_giants_name_the_unit_that_fits():
    for h in (5.0, 20.0, 35.0, 60.0, TOWER_HEIGHT_MAX):
        assert size_warning(h) is None, h
    feet = size_warning(35.0 / 0.3048)  # the 35 m tower in feet, read as metres
    assert "114.8 m tall" in feet and "feet (ft: 35.0 m)" in feet
    assert "millimetres (mm: 35.0 m)" in size_warning(35_000.0)
    assert "inches (in: 35.0 m)" in size_warning(35.0 / 0.0254)
    assert "centimetres (cm: 44.0 m)" in size_warning(4400.0)
    # read in a unit already and still a giant: that unit is never suggested again
    w = size_warning(128.0, "ft")
    assert w and "read as feet" in w and "(ft:" not in w
    for bad in (float("nan"), float("inf"), None, "x"):
        assert size_warning(bad) is None


@pytest.fixture
def feet_cloud(tmp_path):
    rng = np.random.default_rng(0)
    xyz = rng.uniform([0, 0, 0], [4.0, 4.0, 39.0], (3000, 3)) / 0.3048  # a 39 m tower's box, in feet
    path = tmp_path / "tower_ft.ply"
    write_ply(path, xyz)
    return path


def test_the_command_line_warns_for_a_cloud_in_feet_read_as_metres(feet_cloud, capsys):
    assert "feet (ft: 39.0 m)" in cloud_size_warning(read_cloud(feet_cloud))
    assert main(["stats", str(feet_cloud), "-r", "0.5"]) == 0
    err = capsys.readouterr().err
    assert "warning: " in err and "m tall (read as metres)" in err and "(ft: 39.0 m)" in err, err
    # with the unit given: in metres, 39 m tall, nothing to say about the size
    assert cloud_size_warning(read_cloud(feet_cloud, units="ft")) is None
    assert main(["stats", str(feet_cloud), "-r", "0.5", "--units", "ft"]) == 0
    assert "m tall" not in capsys.readouterr().err
