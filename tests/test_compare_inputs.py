"""A comparison refuses a bad survey file before either survey's job runs (its header read, not its points):
a mistyped or damaged later survey is said at once, in one line naming it, not after the earlier survey's job."""
from __future__ import annotations

import pytest

from towerskel.core.cli import main
from towerskel.core.compare import compare_surveys
from towerskel.core.errors import InputFileError
from towerskel.core.io import probe_cloud, write_ply
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("inputs") / "earlier.ply"
    write_ply(path, sample_cloud(build_tower(get_preset("default")), 20_000, seed=1))
    return path


def _bad_files(folder):
    (folder / "text.ply").write_text("garbage\n")
    (folder / "nohead.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n")
    (folder / "short.las").write_bytes(b"LASFjunk")
    (folder / "cloud.e57").write_bytes(b"x")
    return {"text.ply": "not a PLY file", "nohead.ply": "end_header", "short.las": "LAS",
            "cloud.e57": "unknown file type", "missing.ply": "not found"}


def test_probe_reads_headers_only(good, tmp_path):
    probe_cloud(good)  # a good file passes
    for name, words in _bad_files(tmp_path).items():
        with pytest.raises(InputFileError, match=words) as err:
            probe_cloud(tmp_path / name)
        assert name in str(err.value)


def test_bad_later_survey_refused_before_any_job(good, tmp_path):
    stages = []
    for name, words in _bad_files(tmp_path).items():
        with pytest.raises(InputFileError, match=words) as err:
            compare_surveys(good, tmp_path / name, progress=lambda stage, frac: stages.append(stage))
        assert name in str(err.value)
    assert stages == []  # neither survey's job was started


def test_cli_bad_earlier_survey_one_line(good, tmp_path, capsys):
    _bad_files(tmp_path)
    rc = main(["compare", str(tmp_path / "text.ply"), str(good), "-o", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert err == [f"error: {tmp_path / 'text.ply'}: not a PLY file (it does not start with 'ply')"]
    assert not (tmp_path / "out").exists()
