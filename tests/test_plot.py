"""The figures (matplotlib): points land where log scales put them, every series has its
legend entry, a sweep's Pareto-best settings are the ones marked, bad labels are an error."""
import importlib.util

import imageio.v3 as iio
import numpy as np
import pytest

from unified import plot, sweep

pytestmark = pytest.mark.skipif(importlib.util.find_spec("matplotlib") is None,
                                reason="matplotlib (the plot extra) is not installed")


def _pixel(fig, ax, x, y):
    """Where data point (x, y) lands in the saved PNG: (row, column)."""
    px, py = ax.transData.transform((x, y))
    return int(round(fig.bbox.height - py)), int(round(px))


def test_points_land_on_the_log_scales_and_the_legend_names_each_series(tmp_path):
    series = [([1.0, 10.0, 100.0], [1.0, 100.0, 1e4]), ([1.0, 100.0], [1e3, 1e3])]
    fig, ax = plot.figure(series, size=(640, 420), labels=["rising", "flat"],
                          xlabel="x (s)", ylabel="y (m)")
    assert ax.get_xscale() == ax.get_yscale() == "log"
    # on log axes (10, 100) lies halfway between (1, 1) and (100, 1e4)
    a, b, c = (np.array(_pixel(fig, ax, *p)) for p in [(1, 1), (10, 100), (100, 1e4)])
    assert np.abs(b - (a + c) / 2).max() <= 1
    fig.canvas.draw()
    path = tmp_path / "p.png"
    fig.savefig(path, dpi=100)
    image = iio.imread(path)[:, :, :3].astype(int)
    assert image.shape[:2] == (420, 640)
    orange = np.array([0xe6, 0x78, 0x1e])
    r, col = b
    patch = image[r - 2:r + 3, col - 2:col + 3]
    assert (np.abs(patch - orange).max(axis=-1) < 40).sum() >= 5       # its marker is there
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["rising", "flat"]
    assert ax.get_xlabel() == "x (s)" and ax.get_ylabel() == "y (m)"
    plot.save(fig, tmp_path / "q.png")
    assert (tmp_path / "q.png").stat().st_size > 5000


def test_a_sweep_figure_rings_exactly_the_pareto_best_settings(tmp_path):
    rows = sweep.pareto([dict(integrator="-", substeps=s, iterations=i, ms=ms, error=e)
                         for s, i, ms, e in [(2, 1, 1.0, 0.1), (4, 1, 2.0, 0.01),
                                             (8, 1, 4.0, 0.02), (2, 2, 1.5, 0.2),
                                             (4, 2, 3.0, 0.001), (8, 2, 6.0, 0.0)]])
    fig, ax = plot.sweep_figure(rows, "test")
    rings = np.asarray(ax.collections[-1].get_offsets())
    best = sorted((r["ms"], r["error"]) for r in rows if r["pareto"] and r["error"] > 0)
    assert sorted(map(tuple, rings)) == best == [(1.0, 0.1), (2.0, 0.01), (3.0, 0.001)]
    names = [t.get_text() for t in ax.get_legend().get_texts()]
    assert names == ["1 iteration", "2 iterations", "Pareto front"]
    plot.save(fig, tmp_path / "s.png")


def test_labels_must_match_the_series(tmp_path):
    with pytest.raises(ValueError, match="labels"):
        plot.loglog([([1, 2], [1, 2])], tmp_path / "p.png", labels=["a", "b"])
