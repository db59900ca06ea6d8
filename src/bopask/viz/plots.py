"""Report figures with matplotlib (Agg), returned as `data:image/svg+xml;base64,...` URIs for <img>.

SVG as data URIs (not inline <svg>) so that the ids matplotlib writes cannot clash between figures;
a fixed hash salt and no date make the same statistics give the same bytes.
"""

from __future__ import annotations

import base64
import io
from collections.abc import Mapping, Sequence

from bopask.viz.stats import DatasetStats

FIG_SIZE_IN = (4.8, 3.0)
COLOURS = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860")
MAX_SCENE_BARS = 30


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIG_SIZE_IN, dpi=100)
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.24, top=0.9)  # fixed margins: a layout engine draws twice
    return fig, fig.add_subplot()


def _to_uri(fig) -> str:
    import matplotlib

    buf = io.BytesIO()
    with matplotlib.rc_context({"svg.hashsalt": "bopask", "svg.fonttype": "none"}):
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return "data:image/svg+xml;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _no_data(ax, title: str) -> None:
    ax.set_title(title)
    ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes, color="gray")
    ax.set_axis_off()


def bar_chart(counts: Mapping[str, float], title: str, ylabel: str) -> str:
    """Vertical bars, one per key, with its count written above it."""
    fig, ax = _figure()
    if not counts:
        _no_data(ax, title)
        return _to_uri(fig)
    labels = list(counts)
    bars = ax.bar(range(len(labels)), list(counts.values()), color=[COLOURS[i % len(COLOURS)] for i in range(len(labels))])
    ax.bar_label(bars, fontsize=7)
    ax.set_xticks(range(len(labels)), labels, rotation=30 if len(labels) > 4 else 0, ha="right" if len(labels) > 4 else "center",
                  fontsize=7)
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    return _to_uri(fig)


def grouped_bars(groups: Mapping[str, Mapping[str, int]], title: str, ylabel: str) -> str:
    """Bars grouped by outer key (e.g. type), one bar per inner key (e.g. yes / no)."""
    fig, ax = _figure()
    inner = sorted({k for g in groups.values() for k in g}, reverse=True)
    if not inner or not any(sum(g.values()) for g in groups.values()):
        _no_data(ax, title)
        return _to_uri(fig)
    width = 0.8 / len(inner)
    for j, key in enumerate(inner):
        xs = [i + (j - (len(inner) - 1) / 2) * width for i in range(len(groups))]
        bars = ax.bar(xs, [g.get(key, 0) for g in groups.values()], width, label=key, color=COLOURS[j % len(COLOURS)])
        ax.bar_label(bars, fontsize=7)
    ax.set_xticks(range(len(groups)), list(groups))
    ax.legend(fontsize=7)
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    return _to_uri(fig)


def histogram(series: Mapping[str, Sequence[float]], title: str, xlabel: str, integer: bool = False) -> str:
    """Step histograms of one or more series on shared bins (integer bins when `integer`)."""
    import numpy as np

    fig, ax = _figure()
    data = {k: np.asarray(v, float) for k, v in series.items() if len(v)}
    if not data:
        _no_data(ax, title)
        return _to_uri(fig)
    allv = np.concatenate(list(data.values()))
    lo, hi = float(allv.min()), float(allv.max())
    bins = np.arange(np.floor(lo), np.ceil(hi) + 2) - 0.5 if integer else np.linspace(lo, hi if hi > lo else lo + 1, 21)
    for i, (k, v) in enumerate(data.items()):
        ax.hist(v, bins=bins, histtype="step", linewidth=1.5, label=k, color=COLOURS[i % len(COLOURS)])
    if len(data) > 1:
        ax.legend(fontsize=7)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("count")
    return _to_uri(fig)


def _scene_labels(per_scene: Mapping[str, int]) -> dict[str, int]:
    """Scene keys `dataset/split/scene` shortened to the scene number when all share dataset and split."""
    if len({k.rsplit("/", 1)[0] for k in per_scene}) > 1:
        return dict(per_scene)
    return {str(int(k.rsplit("/", 1)[1])): v for k, v in per_scene.items()}


def dataset_plots(stats: DatasetStats) -> dict[str, str]:
    """The report's statistics figures: {title: data URI}."""
    top = dict(sorted(stats.per_scene.items(), key=lambda kv: -kv[1])[:MAX_SCENE_BARS])
    scene_title = "records per scene" + (f" (top {MAX_SCENE_BARS})" if len(stats.per_scene) > MAX_SCENE_BARS else "")
    return {
        "records per type": bar_chart(stats.per_type, "records per type", "records"),
        scene_title: bar_chart(_scene_labels(dict(sorted(top.items()))), scene_title, "records"),
        "yes/no balance": grouped_bars(stats.yes_no, "yes/no balance", "records"),
        "answer length": histogram({t: v for t, v in stats.answer_chars.items() if v}, "answer length", "characters"),
        "trajectory length": histogram({"path_world": stats.path_length_m}, "trajectory length", "metres"),
        "points per answer": histogram({"waypoints per path": stats.path_waypoints,
                                        "blockers per record": stats.blockers_per_record},
                                       "points per answer", "points", integer=True),
        "objects per frame": histogram({"objects": stats.objects_per_frame}, "objects referenced per frame",
                                       "objects", integer=True),
    }
