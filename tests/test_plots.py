"""The pictures: run's preview, sweep's chart, score --plot (size, not blank, the legend's colours), and the
command-line switches (--no-plots, --plot, the overwrite policy, matplotlib missing)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from towerskel.core.cli import main
from towerskel.core.cloud import PointCloud
from towerskel.core.export.outputs import written_by_towerskel
from towerskel.core.export.text_format import write_lattice_text
from towerskel.core.lattice import Lattice
from towerskel.core.plots import preview, score_plot, sweep_chart, write_preview, write_score_plot, write_sweep_chart
from towerskel.core.plots.canvas import CLASS_COLOURS, DPI

OFFSET = np.array([155000.0, 463000.0, 10.0])


def _rgb(hex_colour: str) -> np.ndarray:
    return np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])


def _image(path) -> np.ndarray:
    img = Image.open(path)
    assert img.format == "PNG"
    return np.asarray(img.convert("RGB")).astype(int)


def _pixels_of(img: np.ndarray, colour, tol: int = 30) -> int:
    return int((np.abs(img - _rgb(colour) if isinstance(colour, str) else img - colour).max(axis=2) <= tol).sum())


def _not_blank(img: np.ndarray) -> None:
    ink = (img < 235).any(axis=2).mean()  # share of pixels that are not (nearly) white
    assert 0.02 < ink < 0.9, ink
    assert img.std() > 20


def _tower(classes=True) -> Lattice:
    """A 3-level square frame: legs, horizontals, one diagonal per face and level."""
    z = np.array([0.0, 4.0, 8.0, 12.0])
    corners = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], dtype=float)
    nodes = np.array([[x, y, h] for h in z for x, y in corners])
    edges, cls = [], []
    for lev in range(4):
        for c in range(4):
            i = lev * 4 + c
            if lev < 3:
                edges += [(i, i + 4), (i, lev * 4 + (c + 1) % 4 + 4)]
                cls += ["leg", "diagonal"]
            edges.append((i, lev * 4 + (c + 1) % 4))
            cls.append("horizontal")
    edges.append((0, 2))
    cls.append("plan")
    return Lattice(nodes, edges, offset=OFFSET, edge_class=cls if classes else None)


def _cloud(lat: Lattice, n: int = 20000) -> PointCloud:
    rng = np.random.default_rng(0)
    k = rng.integers(0, lat.n_edges, n)
    t = rng.random(n)[:, None]
    a, b = lat.nodes[lat.edges[k, 0]], lat.nodes[lat.edges[k, 1]]
    return PointCloud(a + t * (b - a) + rng.normal(0, 0.02, (n, 3)), offset=OFFSET)


def test_preview_of_a_clean_lattice(tmp_path):
    lat = _tower()
    f = write_preview(tmp_path / "p.png", lat, _cloud(lat), title="tower.ply")
    img = _image(f)
    assert img.shape == (int(preview.SIZE[1] * DPI), int(preview.SIZE[0] * DPI), 3)
    _not_blank(img)
    for c in ("leg", "diagonal", "horizontal", "plan"):  # drawn, and in the legend
        assert _pixels_of(img, CLASS_COLOURS[c]) > 200, c
    # no unclassified beams: none in the legend, and the unclassified charcoal (the text's ink too, on its
    # anti-aliased edges) nowhere but there (a raw graph's preview of this tower has 4,600 such pixels)
    assert CLASS_COLOURS[""] not in [e[1] for e in preview.legend_entries(lat, _cloud(lat))]
    assert _pixels_of(img, CLASS_COLOURS[""], tol=2) < 300
    assert not (tmp_path / "p.png.part").exists()


def test_preview_of_a_raw_graph_and_of_nothing(tmp_path):
    lat = _tower(classes=False)
    img = _image(write_preview(tmp_path / "r.png", lat, _cloud(lat)))
    _not_blank(img)
    assert _pixels_of(img, CLASS_COLOURS[""]) > 200
    assert _pixels_of(img, CLASS_COLOURS["leg"]) < 20
    # an empty lattice frames the cloud instead
    img = _image(write_preview(tmp_path / "e.png", Lattice.empty(offset=OFFSET), _cloud(lat)))
    assert img.shape[:2] == (900, 1400)
    assert (img < 235).any(axis=2).mean() > 0.01


def _sweep_rows():
    res = [{"resolution": r, "active_voxels": a} for r, a in ((0.05, 9000), (0.1, 3000))]
    rows = []
    for r in (0.05, 0.1):
        for t in (1, 5, 10):
            rows.append({"resolution": r, "threshold": t, "accepted_points": 10000 - 300 * t / r / 20,
                         "rejected_points": 300 * t / r / 20, "nodes": int(400 / t / r / 10), "beams": int(500 / t)})
    return res, rows


def test_sweep_chart(tmp_path):
    res, rows = _sweep_rows()
    img = _image(write_sweep_chart(tmp_path / "s.png", res, rows, title="tower.ply"))
    assert img.shape == (int(sweep_chart.SIZE[1] * DPI), int(sweep_chart.SIZE[0] * DPI), 3)
    _not_blank(img)
    tab10 = [np.array([31, 119, 180]), np.array([255, 127, 14])]  # one colour per resolution
    assert all(_pixels_of(img, c) > 100 for c in tab10)


def test_score_plot_marks_misses_and_extras(tmp_path):
    truth = _tower()
    keep = [k for k in range(truth.n_edges) if k != 3]  # one member missed
    found = Lattice(truth.nodes, np.vstack([truth.edges[keep], [[5, 15]]]), offset=truth.offset)  # and an extra
    missed, extra = score_plot.score_marks(truth, found, 0.05)
    assert np.flatnonzero(missed).tolist() == [3]
    assert np.flatnonzero(extra).tolist() == [len(keep)]
    img = _image(write_score_plot(tmp_path / "sc.png", truth, found, 0.05, title="lattice.txt"))
    assert img.shape == (int(score_plot.SIZE[1] * DPI), int(score_plot.SIZE[0] * DPI), 3)
    _not_blank(img)
    for colour in (score_plot.MISSED, score_plot.EXTRA, score_plot.MATCHED):
        assert _pixels_of(img, colour) > 100, colour
    perfect = _image(write_score_plot(tmp_path / "ok.png", truth, truth, 0.05))
    assert _pixels_of(perfect, score_plot.MISSED) < _pixels_of(img, score_plot.MISSED)


@pytest.fixture(scope="module")
def cloud_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("cloud")
    f = d / "frame.xyz"
    c = _cloud(_tower(), 30000)
    np.savetxt(f, c.xyz + c.offset, fmt="%.5f")
    return f


def test_run_writes_a_preview_under_the_overwrite_policy(tmp_path, cloud_file, capsys):
    out = tmp_path / "o"
    args = ["run", str(cloud_file), "-r", "0.1", "-t", "2", "-o", str(out), "-q", "--formats", "txt"]
    assert main(args) == 0
    png = out / "frame_preview.png"
    assert f"wrote {png}" in capsys.readouterr().out
    _not_blank(_image(png))
    assert written_by_towerskel(png)
    assert main(args) == 0  # an untouched preview is replaced
    png.write_bytes(png.read_bytes() + b"edited")
    assert main(args) == 2  # an edited one is not
    assert "refusing to overwrite" in capsys.readouterr().err
    assert main(args + ["--force"]) == 0
    other = tmp_path / "n"
    assert main(args[:6] + ["-o", str(other), "-q", "--formats", "txt", "--no-plots"]) == 0
    assert not list(other.glob("*.png"))


def test_sweep_chart_and_score_plot_from_the_command_line(tmp_path, cloud_file, capsys):
    assert main(["sweep", str(cloud_file), "-r", "0.1", "0.2", "-t", "1", "3", "-o", str(tmp_path), "-q"]) == 0
    assert f"wrote {tmp_path / 'frame_sweep.png'}" in capsys.readouterr().out
    _not_blank(_image(tmp_path / "frame_sweep.png"))
    assert main(["sweep", str(cloud_file), "-r", "0.1", "-t", "1", "-o", str(tmp_path / "n"), "-q",
                 "--no-plots"]) == 0
    assert not list((tmp_path / "n").glob("*.png"))
    truth = write_lattice_text(_tower(), tmp_path / "truth.txt")
    assert main(["score", str(truth), str(truth), "--plot", str(tmp_path / "score.png")]) == 0
    assert f"wrote {tmp_path / 'score.png'}" in capsys.readouterr().out
    _not_blank(_image(tmp_path / "score.png"))


def test_without_matplotlib_the_pictures_are_skipped_or_refused(tmp_path, cloud_file):
    """matplotlib made unimportable (and unfindable) in a child process: run still draws its preview (Pillow),
    sweep warns and writes the rest, score --plot refuses in one line before any work."""
    code = ("import sys, importlib.util; sys.modules['matplotlib'] = None\n"
            "find = importlib.util.find_spec\n"
            "importlib.util.find_spec = lambda name, *a: None if name.split('.')[0] == 'matplotlib' else find(name, *a)\n"
            "from towerskel.core.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")

    def cli(*argv):
        return subprocess.run([sys.executable, "-c", code, *map(str, argv)], capture_output=True, text=True)

    r = cli("run", cloud_file, "-r", "0.1", "-t", "2", "-o", tmp_path / "o", "-q", "--formats", "txt")
    assert r.returncode == 0, r.stderr
    assert "warning" not in r.stderr and "matplotlib" not in r.stderr
    assert (tmp_path / "o" / "frame_lattice.txt").is_file()
    _not_blank(_image(tmp_path / "o" / "frame_preview.png"))  # drawn with Pillow's own font
    r = cli("sweep", cloud_file, "-r", "0.1", "-t", "1", "-o", tmp_path / "s", "-q")
    assert r.returncode == 0, r.stderr
    assert "warning: no picture: pictures need matplotlib, which is not installed: pip install " \
           "'towerskel[plots]'" in r.stderr
    assert not list((tmp_path / "s").glob("*.png"))
    truth = write_lattice_text(_tower(), tmp_path / "truth.txt")
    r = cli("score", truth, truth, "--plot", tmp_path / "s.png")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "pictures need matplotlib" in r.stderr
    assert not (tmp_path / "s.png").exists()


def test_preview_ticks_where_matplotlib_puts_them():
    """The preview's ticks (Pillow raster) are matplotlib's MaxNLocator's with its default steps, on random
    limits and tick budgets; the labels carry the fewest decimals that tell them apart."""
    from matplotlib.ticker import MaxNLocator

    from towerskel.core.plots.raster import nice_ticks, tick_labels

    rng = np.random.default_rng(0)
    for _ in range(500):
        lo = rng.uniform(-100, 100) * 10.0 ** rng.integers(-2, 3)
        hi = lo + rng.uniform(0.01, 100) * 10.0 ** rng.integers(-2, 3)
        n = int(rng.integers(1, 10))
        want = MaxNLocator(nbins=n, steps=[1, 2, 2.5, 5, 10], min_n_ticks=2).tick_values(lo, hi)
        eps = 1e-9 * (hi - lo)
        want = want[(want >= lo - eps) & (want <= hi + eps)]
        got = nice_ticks(lo, hi, n)
        assert len(got) == len(want) and np.allclose(got, want, rtol=0, atol=1e-6 * (hi - lo)), (lo, hi, n)
    assert [t.replace("\u2212", "-") for t in tick_labels(np.array([-0.5, 0.0, 0.5, 1.0]))] == \
        ["-0.5", "0.0", "0.5", "1.0"]
    assert tick_labels(np.array([0.0, 2.5, 5.0]))[1] == "2.5"


def test_an_error_drawing_the_preview_surfaces_from_the_job_and_nothing_is_moved_in(tmp_path, monkeypatch):
    """The preview is drawn in a thread while the lattice files are written: its error is raised by run_job
    as it would be without the thread, and the output folder keeps no file of the stopped run."""
    from towerskel.core import plots
    from towerskel.core.errors import TowerSkelError
    from towerskel.core.job import JobSpec, output_paths, run_job
    from towerskel.core.pipeline import PipelineParams

    lat = _tower()
    cloud = _cloud(lat, 30000)
    outs = output_paths(tmp_path / "o", "frame", ["dxf", "txt", "json", "png"])

    def broken(*args, **kwargs):
        raise TowerSkelError("the picture could not be drawn")

    monkeypatch.setattr(plots, "write_preview", broken)
    spec = JobSpec(cloud=cloud, params=PipelineParams(resolution=0.1, threshold=2), outputs=outs)
    with pytest.raises(TowerSkelError, match="the picture could not be drawn"):
        run_job(spec)
    assert not [p for p in (tmp_path / "o").iterdir() if not p.name.startswith(".")]
    monkeypatch.undo()
    job = run_job(JobSpec(cloud=cloud, params=PipelineParams(resolution=0.1, threshold=2), outputs=outs))
    assert job.written["png"] == outs["png"] and outs["png"].is_file() and outs["dxf"].is_file()
    assert job.report["outputs"]["png"] == str(outs["png"])


def test_preview_with_pillows_bitmap_font(tmp_path, monkeypatch):
    """Without FreeType Pillow has only its bitmap font (no anchors, one size): the preview is still drawn."""
    from PIL import ImageFont

    from towerskel.core.plots import raster

    bitmap = ImageFont.load_default_imagefont()  # what ImageFont.load_default gives without FreeType
    monkeypatch.setattr(raster, "font", lambda points: bitmap)
    lat = _tower()
    img = _image(write_preview(tmp_path / "b.png", lat, _cloud(lat), title="tower.ply"))
    _not_blank(img)
    assert _pixels_of(img, CLASS_COLOURS["leg"]) > 200


def test_the_preview_s_panels_end_above_a_three_row_legend():
    """With the missed candidates and the unbacked members the legend has three rows: the panels' bottom (and
    the two text lines of tick labels and axis label under it) stays above the legend's top row -- the plan
    view's 'x (m)' lay under 'missed candidates' before."""
    from towerskel.core.plots.canvas import DPI
    from towerskel.core.plots.preview import LEGEND_COLUMNS, LEGEND_POINTS, SIZE, panel_margins
    from towerskel.core.plots.raster import px
    from towerskel.core.plots.views import cells

    H = SIZE[1] * DPI
    row = 1.5 * px(LEGEND_POINTS)
    for n in (4, 8, 12, 16):
        rows = -(-n // LEGEND_COLUMNS)
        legend_top = H - px(LEGEND_POINTS) * 0.9 - rows * row
        bottom = cells(SIZE[0] * DPI, H, [1, 2, 1], panel_margins(n, H))[0][3]
        assert bottom + 2 * row <= legend_top + 1e-6, (n, bottom, legend_top)


def test_a_narrow_panel_s_tick_labels_stand_apart():
    """A real tower's front view is about 80 pixels wide for 6.5 m: its ticks -2.5, 0.0 and 2.5 ran into one
    another ("-2.50.0 2.5"); every second one is left out until the labels stand apart, and the labels keep
    the decimals their own values need."""
    from towerskel.core.plots.raster import Panel, Raster, px, tick_labels

    pic = Raster(400, 400)
    for width in (60, 80, 120, 300):
        panel = Panel(pic, (10, 10, 10 + width, 390), (-3.2, 3.3), (0.0, 20.0))
        l, _, r, _ = panel.box
        labels = tick_labels(panel.xticks)
        x = (panel.xticks - panel.xlim[0]) * (r - l) / (panel.xlim[1] - panel.xlim[0])
        w = np.array([pic.text_width(t, 8) for t in labels])
        assert len(panel.xticks) >= 2, (width, panel.xticks)
        assert np.all(np.diff(x) >= (w[:-1] + w[1:]) / 2 + px(4) - 1e-9) or len(panel.xticks) == 2, (width, labels)
        assert all(float(t.replace("\u2212", "-")) == v for t, v in zip(labels, panel.xticks)), labels
