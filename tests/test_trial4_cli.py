"""Trial as a user with real scans (the fourth round): defects of the command line (each test fails without its
fix)."""

import numpy as np

from towerskel.core.cli import main
from towerskel.core.export.text_format import write_lattice_text
from towerskel.core.lattice import Lattice


def test_a_run_folder_compared_with_its_own_cloud_is_refused_before_the_job(tmp_path, capsys, monkeypatch):
    """'compare RUN CLOUD' with the cloud RUN ran on was refused only once both surveys were loaded: after the
    cloud's whole job (144 s on a real 12,227-point UAV tower, 600 s on a loaded machine)."""
    import towerskel.core.compare as compare_package

    cloud = tmp_path / "tower.xyz"
    cloud.write_text("".join(f"{0.1 * i:.2f} 0.0 {0.2 * i:.2f}\n" for i in range(200)))
    run = tmp_path / "run"
    run.mkdir()
    lat = Lattice(nodes=np.array([(0, 0, 0), (0, 0, 10), (2, 0, 0)], dtype=float), edges=np.array([(0, 1), (1, 2)]),
                  edge_class=["leg", "diagonal"],
                  meta={"stage": "clean lattice", "source": str(cloud), "source_path": str(cloud)})
    write_lattice_text(lat, run / "tower_clean.txt")

    def no_job(*args, **kwargs):
        raise AssertionError("the surveys were loaded (the later one's job run) before the refusal")

    monkeypatch.setattr(compare_package, "compare_surveys", no_job)
    for earlier in (run, run / "tower_clean.txt"):
        assert main(["compare", str(earlier), str(cloud), "-o", str(tmp_path / "c"), "-q", "--no-html"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ") and "tower.xyz" in err[0], err
        assert "both surveys are of this one cloud" in err[0], err
    # the lattice with --cloud-a naming another cloud is no survey of this one: not refused here
    other = tmp_path / "other.xyz"
    other.write_text(cloud.read_text())
    capsys.readouterr()
    try:
        main(["compare", str(run / "tower_clean.txt"), str(cloud), "--cloud-a", str(other), "-o",
              str(tmp_path / "d"), "-q", "--no-html"])
    except AssertionError as ex:
        assert "before the refusal" in str(ex)  # it went on to load the surveys
    else:
        raise AssertionError("compare with --cloud-a naming another cloud did not load the surveys")
