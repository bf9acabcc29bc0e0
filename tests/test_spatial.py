"""towerskel.core.spatial: scipy.spatial's KD-tree and Qhull without the package's __init__, the same classes."""

import subprocess
import sys
import textwrap

import numpy as np


def _fresh(code: str) -> str:
    """Run ``code`` in a new interpreter (nothing of scipy imported yet); its stdout."""
    p = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_loads_without_the_package_and_a_later_import_reuses_the_classes():
    out = _fresh("""
        import sys
        import numpy as np
        from towerskel.core.spatial import ConvexHull, QhullError, cKDTree
        print("package run:", "scipy.spatial" in sys.modules)
        pts = np.random.default_rng(0).random((500, 3))
        d, i = cKDTree(pts).query(pts[:5] + 0.01)
        hull = ConvexHull(pts[:, :2])
        import scipy.spatial
        print("same:", scipy.spatial.cKDTree is cKDTree, scipy.spatial.ConvexHull is ConvexHull,
              scipy.spatial.QhullError is QhullError)
        d2, i2 = scipy.spatial.cKDTree(pts).query(pts[:5] + 0.01)
        print("answers:", bool((d == d2).all() and (i == i2).all()),
              sorted(hull.vertices) == sorted(scipy.spatial.ConvexHull(pts[:, :2]).vertices))
    """)
    assert "package run: False" in out
    assert "same: True True True" in out
    assert "answers: True True" in out


def test_after_scipy_spatial_the_package_classes():
    import scipy.spatial

    from towerskel.core import spatial

    assert spatial.cKDTree is scipy.spatial.cKDTree
    assert spatial.ConvexHull is scipy.spatial.ConvexHull
    pts = np.random.default_rng(1).random((200, 3))
    assert spatial.cKDTree(pts).query(pts[0])[0] == 0.0


def test_threads_loading_it_while_another_imports_scipy_spatial():
    """The job's preload thread loads the KD-tree while the main thread may need it (or import scipy.spatial):
    one module, every tree built whole (a Cython module is in sys.modules before it has run)."""
    for _ in range(3):
        out = _fresh("""
            import threading
            import numpy as np
            errors, done = [], []

            def ours():
                try:
                    from towerskel.core import spatial
                    t = spatial.cKDTree(np.random.default_rng(2).random((2000, 3)), balanced_tree=False)
                    done.append(t.query(np.zeros(3))[1] >= 0)
                except Exception as e:
                    errors.append(repr(e))

            def package():
                try:
                    import scipy.spatial
                    done.append(scipy.spatial.cKDTree(np.ones((3, 3))).n == 3)
                except Exception as e:
                    errors.append(repr(e))

            threads = [threading.Thread(target=f) for f in (ours, package, ours, ours)]
            [t.start() for t in threads]
            [t.join() for t in threads]
            import scipy.spatial
            from towerskel.core import spatial
            print(errors, all(done), len(done), spatial.cKDTree is scipy.spatial.cKDTree)
        """)
        assert out.strip() == "[] True 4 True"


def test_an_unknown_name():
    import pytest

    from towerskel.core import spatial

    with pytest.raises(AttributeError):
        spatial.Delaunay  # noqa: B018 - not one of the classes it loads
