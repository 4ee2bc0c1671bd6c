"""Figures with matplotlib (the `plot` extra): the report's log-log plots, and `unified sweep
--plot`'s error against ms per frame with the Pareto front marked. PNG through the Agg
backend, so no display is needed."""
import numpy as np

COLORS = ["#e6781e", "#286ec8", "#3ca050", "#c8323c", "#8c50b4", "#787878", "#14aaaa",
          "#c8aa1e"]
COLOR_NAMES = ["orange", "blue", "green", "red", "purple", "grey", "teal", "gold"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*"]


class PlotUnavailable(ValueError):
    """matplotlib is not installed (one line says how to get it)."""


def pyplot():
    """matplotlib.pyplot on the Agg backend, or PlotUnavailable."""
    try:
        import matplotlib
    except ImportError:
        raise PlotUnavailable("plots need matplotlib: pip install 'unified[plot]' "
                              "(make setup installs it)") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def colour_names(labels):
    """The legend as text, "orange: a, blue: b, ...", for a figure's caption."""
    return ", ".join(f"{COLOR_NAMES[k % len(COLOR_NAMES)]}: {n}" for k, n in enumerate(labels))


def figure(series, size=(640, 420), labels=None, xlabel=None, ylabel=None, title=None):
    """A log-log figure of `series` [(xs, ys), ...], one coloured line with markers each
    (non-positive or non-finite points left out); returns (figure, axes)."""
    if labels is not None and len(labels) != len(series):
        raise ValueError(f"labels: {len(labels)} given for {len(series)} series")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(size[0] / 100, size[1] / 100), dpi=100)
    for k, (xs, ys) in enumerate(series):
        x, y = np.asarray(xs, float), np.asarray(ys, float)
        ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
        ax.plot(x[ok], y[ok], color=COLORS[k % len(COLORS)], marker=MARKERS[k % len(MARKERS)],
                markersize=5, linewidth=1.8, label=labels[k] if labels else None)
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_ticks(ax)
    ax.grid(True, which="major", alpha=0.35)
    ax.grid(True, which="minor", alpha=0.12)
    if xlabel:
        ax.set_xlabel(xlabel)
    if ylabel:
        ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    if labels:
        ax.legend(fontsize=8, loc="best", framealpha=0.9)
    fig.tight_layout()
    return fig, ax


def _plain_ticks(ax):
    """Tick labels as plain numbers (0.002, 3, 50; not 2 x 10^-3) where an axis spans less
    than two decades: every tick under one decade, else only 1, 2 and 5 of each decade
    (every one of them would run into the next)."""
    from matplotlib.ticker import FuncFormatter, NullFormatter
    ax.figure.canvas.draw_idle()
    for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        if not (lo > 0 and hi / lo < 100):
            continue
        plain = FuncFormatter(lambda v, _: f"{v:g}")
        axis.set_major_formatter(plain)
        if hi / lo < 10:
            axis.set_minor_formatter(plain)
        else:
            def some(v, _):
                lead = round(v / 10 ** np.floor(np.log10(v)), 6)
                return f"{v:g}" if lead in (2.0, 5.0) else ""
            axis.set_minor_formatter(FuncFormatter(some) if hi / lo < 100 else NullFormatter())


def save(fig, path):
    fig.savefig(path, dpi=100)
    pyplot().close(fig)


def loglog(series, path, size=(640, 420), labels=None, xlabel=None, ylabel=None, title=None):
    """figure() written to `path` as PNG."""
    fig, _ = figure(series, size, labels, xlabel, ylabel, title)
    save(fig, path)


def sweep_figure(rows, name, size=(720, 480)):
    """Error against ms per frame of a sweep's rows (sweep.py), one series per iteration
    count, each point labelled with its substeps; the Pareto-best settings joined by a
    dashed line and ringed. Rows whose error is 0 or not finite are left off the log axes."""
    its = sorted({r["iterations"] for r in rows})
    ints = sorted({r["integrator"] for r in rows})
    groups = [(i, n) for i in ints for n in its]
    series, labels, members = [], [], []
    for integrator, n in groups:
        mine = sorted((r for r in rows if r["integrator"] == integrator and
                       r["iterations"] == n), key=lambda r: r["substeps"])
        if mine:
            series.append(([r["ms"] for r in mine], [r["error"] for r in mine]))
            labels.append(f"{n} iteration{'s' if n > 1 else ''}" +
                          (f", {integrator}" if integrator != "-" else ""))
            members.append(mine)
    fig, ax = figure(series, size, labels, "ms per frame (simulation only)",
                     "error (the scene's measure; lower is better)",
                     f"{name}: error against cost")
    for mine in members:
        for r in mine:
            if r["ms"] > 0 and r["error"] > 0 and np.isfinite(r["error"]):
                ax.annotate(f"{r['substeps']}", (r["ms"], r["error"]), fontsize=7,
                            xytext=(4, 4), textcoords="offset points")
    front = sorted((r for r in rows if r.get("pareto") and r["error"] > 0 and
                    np.isfinite(r["error"])), key=lambda r: r["ms"])
    if front:
        ax.plot([r["ms"] for r in front], [r["error"] for r in front], "k--", linewidth=1,
                label="Pareto front")
        ax.scatter([r["ms"] for r in front], [r["error"] for r in front], s=110,
                   facecolors="none", edgecolors="k", linewidths=1.2)
        ax.legend(fontsize=8, loc="best", framealpha=0.9, title="numbers: substeps",
                  title_fontsize=7)
    return fig, ax
