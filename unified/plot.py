"""Tiny log-log line plots as PNG images with numpy only (no plotting package): axes with
decade ticks labelled in a 3x5 pixel font, one coloured polyline with markers per series.
The legend is the caller's (REPORT.md names each colour next to its figure)."""
import numpy as np

COLORS = [(230, 120, 30), (40, 110, 200), (60, 160, 80), (200, 50, 60), (140, 80, 180),
          (120, 120, 120), (20, 170, 170), (200, 170, 30)]
COLOR_NAMES = ["orange", "blue", "green", "red", "purple", "grey", "teal", "gold"]

# 3x5 glyphs, rows top to bottom, 3 bits each (4 = left pixel)
_FONT = {"0": (7, 5, 5, 5, 7), "1": (2, 6, 2, 2, 7), "2": (7, 1, 7, 4, 7),
         "3": (7, 1, 7, 1, 7), "4": (5, 5, 7, 1, 1), "5": (7, 4, 7, 1, 7),
         "6": (7, 4, 7, 5, 7), "7": (7, 1, 1, 1, 1), "8": (7, 5, 7, 5, 7),
         "9": (7, 5, 7, 1, 7), "-": (0, 0, 7, 0, 0), "e": (0, 7, 7, 4, 7),
         ".": (0, 0, 0, 0, 2), "+": (0, 2, 7, 2, 0)}


def _text(img, x, y, text, scale=2, color=(40, 40, 40)):
    for k, ch in enumerate(text):
        rows = _FONT.get(ch)
        if rows is None:
            continue
        for r, bits in enumerate(rows):
            for c in range(3):
                if bits & (4 >> c):
                    y0, x0 = y + r * scale, x + (4 * k + c) * scale
                    img[y0:y0 + scale, x0:x0 + scale] = color


def _line(img, p, q, color, width=2):
    n = int(max(abs(q[0] - p[0]), abs(q[1] - p[1]))) + 1
    for t in np.linspace(0, 1, n):
        x, y = int(round(p[0] + t * (q[0] - p[0]))), int(round(p[1] + t * (q[1] - p[1])))
        img[max(y - width // 2, 0):y + width // 2 + 1, max(x - width // 2, 0):x + width // 2 + 1] \
            = color


def loglog(series, path, size=(640, 420)):
    """series: list of (xs, ys) (positive values); writes a PNG to `path`."""
    import imageio.v3 as iio
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    left, right, top, bottom = 70, w - 20, 20, h - 50
    xs = np.concatenate([np.asarray(s[0], float) for s in series])
    ys = np.concatenate([np.asarray(s[1], float) for s in series])
    good = (xs > 0) & (ys > 0) & np.isfinite(xs) & np.isfinite(ys)
    lx0, lx1 = np.floor(np.log10(xs[good].min())), np.ceil(np.log10(xs[good].max()))
    ly0, ly1 = np.floor(np.log10(ys[good].min())), np.ceil(np.log10(ys[good].max()))
    lx1, ly1 = max(lx1, lx0 + 1), max(ly1, ly0 + 1)

    def to_px(x, y):
        u = (np.log10(x) - lx0) / (lx1 - lx0)
        v = (np.log10(y) - ly0) / (ly1 - ly0)
        return left + u * (right - left), bottom - v * (bottom - top)

    grey = (215, 215, 215)
    for e in range(int(lx0), int(lx1) + 1):
        px, _ = to_px(10.0 ** e, 10.0 ** ly0)
        _line(img, (px, top), (px, bottom), grey, 1)
        _text(img, int(px) - 10, bottom + 8, f"1e{e}")
    for e in range(int(ly0), int(ly1) + 1):
        _, py = to_px(10.0 ** lx0, 10.0 ** e)
        _line(img, (left, py), (right, py), grey, 1)
        _text(img, 8, int(py) - 5, f"1e{e}")
    for a, b in (((left, top), (left, bottom)), ((left, bottom), (right, bottom))):
        _line(img, a, b, (60, 60, 60), 1)
    for k, (sx, sy) in enumerate(series):
        color = COLORS[k % len(COLORS)]
        pts = [to_px(x, y) for x, y in zip(sx, sy) if x > 0 and y > 0 and np.isfinite(y)]
        for p, q in zip(pts, pts[1:]):
            _line(img, p, q, color, 2)
        for p in pts:
            img[int(p[1]) - 3:int(p[1]) + 4, int(p[0]) - 3:int(p[0]) + 4] = color
    iio.imwrite(path, img)
