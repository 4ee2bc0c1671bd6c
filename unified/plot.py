"""Tiny log-log line plots as PNG images with numpy only (no plotting package): axes with
decade ticks, axis titles and a legend in a 3x5 pixel font (letters drawn as capitals), one
coloured polyline with markers per series."""
import numpy as np

COLORS = [(230, 120, 30), (40, 110, 200), (60, 160, 80), (200, 50, 60), (140, 80, 180),
          (120, 120, 120), (20, 170, 170), (200, 170, 30)]
COLOR_NAMES = ["orange", "blue", "green", "red", "purple", "grey", "teal", "gold"]

# 3x5 glyphs, rows top to bottom, 3 bits each (4 = left pixel)
_FONT = {"0": (7, 5, 5, 5, 7), "1": (2, 6, 2, 2, 7), "2": (7, 1, 7, 4, 7),
         "3": (7, 1, 7, 1, 7), "4": (5, 5, 7, 1, 1), "5": (7, 4, 7, 1, 7),
         "6": (7, 4, 7, 5, 7), "7": (7, 1, 1, 1, 1), "8": (7, 5, 7, 5, 7),
         "9": (7, 5, 7, 1, 7), "-": (0, 0, 7, 0, 0), "e": (0, 7, 7, 4, 7),
         ".": (0, 0, 0, 0, 2), "+": (0, 2, 7, 2, 0),
         "A": (2, 5, 7, 5, 5), "B": (6, 5, 6, 5, 6), "C": (3, 4, 4, 4, 3), "D": (6, 5, 5, 5, 6),
         "E": (7, 4, 6, 4, 7), "F": (7, 4, 6, 4, 4), "G": (3, 4, 5, 5, 3), "H": (5, 5, 7, 5, 5),
         "I": (7, 2, 2, 2, 7), "J": (1, 1, 1, 5, 2), "K": (5, 5, 6, 5, 5), "L": (4, 4, 4, 4, 7),
         "M": (5, 7, 7, 5, 5), "N": (6, 5, 5, 5, 5), "O": (2, 5, 5, 5, 2), "P": (6, 5, 6, 4, 4),
         "Q": (2, 5, 5, 6, 3), "R": (6, 5, 6, 5, 5), "S": (3, 4, 2, 1, 6), "T": (7, 2, 2, 2, 2),
         "U": (5, 5, 5, 5, 7), "V": (5, 5, 5, 5, 2), "W": (5, 5, 7, 7, 5), "X": (5, 5, 2, 5, 5),
         "Y": (5, 5, 2, 2, 2), "Z": (7, 1, 2, 4, 7), "_": (0, 0, 0, 0, 7), " ": (0, 0, 0, 0, 0),
         "(": (1, 2, 2, 2, 1), ")": (4, 2, 2, 2, 4), "/": (1, 1, 2, 4, 4), "=": (0, 7, 0, 7, 0),
         ",": (0, 0, 0, 2, 4), ":": (0, 2, 0, 2, 0), "?": (7, 1, 2, 0, 2)}


def colour_names(labels):
    """The legend as text, "orange: a, blue: b, ...", for a figure's caption."""
    return ", ".join(f"{COLOR_NAMES[k % len(COLOR_NAMES)]}: {n}" for k, n in enumerate(labels))


def _text(img, x, y, text, scale=2, color=(40, 40, 40), caps=True):
    """Draw `text` with its top left corner at (x, y), in capitals (caps=False keeps the
    small "e" of tick labels like 1e-3); characters without a glyph are drawn as "?"."""
    for k, ch in enumerate(text.upper() if caps else text):
        rows = _FONT.get(ch) or _FONT.get(ch.upper()) or _FONT["?"]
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


def loglog(series, path, size=(640, 420), labels=None, xlabel=None, ylabel=None):
    """series: list of (xs, ys) (positive values); labels: one name per series for the
    legend (drawn right of the plot, which widens the image); xlabel, ylabel: axis titles.
    Writes a PNG to `path`."""
    import imageio.v3 as iio
    if labels is not None and len(labels) != len(series):
        raise ValueError(f"labels={labels!r}: expected one per series ({len(series)})")
    w, h = size
    legend_width = 0 if not labels else 8 * max(len(str(n)) for n in labels) + 48
    img = np.full((h, w + legend_width, 3), 255, np.uint8)
    left, right, top, bottom = 70, w - 20, 30, h - 50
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
        _text(img, int(px) - 10, bottom + 8, f"1e{e}", caps=False)
    for e in range(int(ly0), int(ly1) + 1):
        _, py = to_px(10.0 ** lx0, 10.0 ** e)
        _line(img, (left, py), (right, py), grey, 1)
        _text(img, 8, int(py) - 5, f"1e{e}", caps=False)
    for a, b in (((left, top), (left, bottom)), ((left, bottom), (right, bottom))):
        _line(img, a, b, (60, 60, 60), 1)
    if xlabel:
        _text(img, (left + right) // 2 - 4 * len(xlabel), bottom + 30, xlabel)
    if ylabel:
        _text(img, 8, 8, ylabel)
    for k, (sx, sy) in enumerate(series):
        color = COLORS[k % len(COLORS)]
        pts = [to_px(x, y) for x, y in zip(sx, sy) if x > 0 and y > 0 and np.isfinite(y)]
        for p, q in zip(pts, pts[1:]):
            _line(img, p, q, color, 2)
        for p in pts:
            img[int(p[1]) - 3:int(p[1]) + 4, int(p[0]) - 3:int(p[0]) + 4] = color
        if labels:
            y = top + 18 * k
            img[y + 1:y + 9, w:w + 20] = color
            _text(img, w + 28, y, str(labels[k]))
    iio.imwrite(path, img)
