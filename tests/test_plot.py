"""The numpy log-log plot: points land where log scales put them, the legend names every
series in its colour, and bad labels are a clear error."""
import imageio.v3 as iio
import numpy as np
import pytest

from unified import plot


def colour_pixels(img, colour):
    return np.all(img == np.array(colour, np.uint8), axis=-1)


def test_points_land_on_the_log_scales_and_the_legend_names_each_series(tmp_path):
    path = tmp_path / "p.png"
    series = [([1.0, 10.0, 100.0], [1.0, 100.0, 1e4]), ([1.0, 100.0], [1e3, 1e3])]
    plot.loglog(series, path, size=(640, 420), labels=["rising", "flat"],
                xlabel="x (s)", ylabel="y (m)")
    img = iio.imread(path)
    assert img.shape == (420, 640 + 8 * len("rising") + 48, 3)     # widened by the legend
    # Axes span 1e0..1e2 and 1e0..1e4: the middle point (10, 100) sits at the plot's centre.
    left, right, top, bottom = 70, 620, 30, 370
    cx, cy = (left + right) // 2, (top + bottom) // 2
    first = colour_pixels(img, plot.COLORS[0])
    assert first[cy - 2:cy + 3, cx - 2:cx + 3].all()
    for k in range(2):
        legend = colour_pixels(img[:, 640:], plot.COLORS[k])
        rows = np.nonzero(legend.any(axis=1))[0]
        assert len(rows) >= 6, k                                     # a swatch per series
        text = img[rows.min():rows.max() + 1, 640 + 24:].max(axis=-1) < 100
        assert text.sum() > 20, k                                    # and its name beside it
    assert (img[:30, :70].max(axis=-1) < 100).sum() > 20              # the y axis title


def test_labels_must_match_the_series(tmp_path):
    with pytest.raises(ValueError, match="labels"):
        plot.loglog([([1, 2], [1, 2])], tmp_path / "p.png", labels=["a", "b"])
