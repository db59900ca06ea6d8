"""The report page: one self-contained HTML file (inline CSS and JS, figures as data URIs).

Nothing is fetched from a network: thumbnails are relative paths under the report folder. Gallery
filters (type, scene, answer, and result when predictions are given) run in vanilla JS; a URL query
such as `index.html?type=grasp&scene=...` sets them when the page opens.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from html import escape

MAX_TEXT_CHARS = 400
RESULTS = ("pass", "fail", "invalid", "missing")  # the result filter's values, whether present or not


@dataclass(frozen=True)
class Card:
    """One sample of the gallery (or of the worst cases): an overlay thumbnail and its texts."""

    id: str
    type: str
    scene: str
    answer_class: str  # yes / no / points
    image_rel: str  # relative to the report folder: the truth (and, in the gallery, the prediction)
    question: str
    answer: str
    prediction: str | None = None
    metrics: Mapping[str, object] = field(default_factory=dict)
    result: str | None = None  # pass / fail / invalid, when predictions are given
    pred_image_rel: str | None = None  # a second image, truth and prediction, shown beside the first
    executed: str | None = None  # the answer executed in simulation: "success", "failed: <reason>", ...


@dataclass(frozen=True)
class ReportPage:
    """Everything the report's HTML page shows."""

    title: str
    summary: Mapping[str, object]
    manifest: Mapping[str, object]
    plots: Mapping[str, str]  # title → data URI
    gallery: Sequence[Card]
    scores: Mapping[str, object] | None = None  # bopask.score output
    worst: Mapping[str, Sequence[Card]] | None = None  # type → worst cards, worst first
    sample: str = ""  # what the gallery is a sample of, e.g. "a seeded sample of up to 12 per type, of 270 records"
    executed: Mapping[str, tuple[int, int]] | None = None  # {type: (answers executed, succeeded)} in simulation


CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0;background:#f4f5f7;color:#1d1f23}
header{background:#1d2733;color:#fff;padding:14px 24px}header h1{margin:0;font-size:22px}
header p{margin:4px 0 0;color:#b9c3cf;font-size:13px}
main{padding:12px 24px 40px}section{margin-top:22px}h2{font-size:18px;border-bottom:1px solid #ccd;padding-bottom:4px}
table{border-collapse:collapse;font-size:13px;background:#fff}td,th{border:1px solid #d5d8de;padding:3px 8px;text-align:right}
th{background:#e9ecf1}td:first-child,th:first-child{text-align:left}
.plots{display:flex;flex-wrap:wrap;gap:10px}.plots figure{margin:0;background:#fff;border:1px solid #d5d8de;padding:4px}
.plots img{width:360px;height:auto;display:block}.plots figcaption{font-size:12px;color:#555;text-align:center}
.filters{display:flex;flex-wrap:wrap;gap:14px;align-items:center;background:#fff;border:1px solid #d5d8de;padding:8px 12px;
position:sticky;top:0;z-index:2}.filters label{font-size:13px}.filters select{margin-left:4px}
.grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(min(300px,100%),1fr));gap:12px;margin-top:10px}
.card{background:#fff;border:1px solid #d5d8de;border-radius:6px;padding:8px;display:flex;flex-direction:column;gap:4px;
font-size:12px}.card[hidden]{display:none}.card img{width:100%;height:auto;border-radius:3px;background:#222}
.card .id{font-family:ui-monospace,monospace;color:#555;word-break:break-all}.card .q{font-weight:600}
.card pre{white-space:pre-wrap;word-break:break-all;margin:0;background:#f0f2f5;padding:4px;border-radius:3px;
font-size:11px}.tag{display:inline-block;border-radius:3px;padding:0 5px;color:#fff;font-size:11px;margin-right:4px}
.t-type{background:#4c72b0}.t-pass{background:#2e8b57}.t-fail{background:#c44e52}.t-invalid{background:#777}
.legend span{display:inline-block;width:12px;height:12px;vertical-align:middle;margin:0 4px 0 10px}
.worst{grid-template-columns:repeat(auto-fill,minmax(min(440px,100%),1fr))}
.scroll{max-width:100%;overflow-x:auto}#scores-table td,#scores-table th{padding:2px 5px}
#scores-table th{overflow-wrap:anywhere}.plots img{max-width:100%}.no-answer{color:#c44e52;font-weight:600}
main{max-width:100%;box-sizing:border-box}header{overflow-wrap:anywhere}
.pair{display:grid;grid-template-columns:1fr 1fr;gap:4px}.pair figure{margin:0}
.pair figcaption{text-align:center;color:#555}#no-match{color:#c44e52}
.executed{font-weight:600}.executed.ok{color:#2e8b57}.executed.bad{color:#c44e52}
details pre{max-height:320px;overflow:auto;max-width:100%;box-sizing:border-box;background:#fff;border:1px solid #d5d8de;padding:6px;font-size:11px}
"""

JS = """
(function () {
  var selects = Array.prototype.slice.call(document.querySelectorAll('select[data-filter]'));
  var cards = Array.prototype.slice.call(document.querySelectorAll('#gallery .card'));
  var count = document.getElementById('shown-count');
  var none = document.getElementById('no-match');
  function apply() {
    var shown = 0;
    cards.forEach(function (c) {
      var ok = selects.every(function (s) {
        var have = c.getAttribute('data-' + s.getAttribute('data-filter'));
        // an answer that could not be read is a failure too: "fail" shows both
        return s.value === 'all' || have === s.value || (s.value === 'fail' && have === 'invalid');
      });
      c.hidden = !ok;
      if (ok) { shown += 1; }
    });
    count.textContent = String(shown);
    none.hidden = shown > 0;
  }
  var params = new URLSearchParams(window.location.search);
  selects.forEach(function (s) {
    var v = params.get(s.getAttribute('data-filter'));
    if (v !== null && Array.prototype.some.call(s.options, function (o) { return o.value === v; })) { s.value = v; }
    s.addEventListener('change', apply);
  });
  document.getElementById('reset-filters').addEventListener('click', function () {
    selects.forEach(function (s) { s.value = 'all'; });
    apply();
  });
  apply();
})();
"""


def _text(s: str) -> str:
    s = str(s)
    return escape(s if len(s) <= MAX_TEXT_CHARS else s[:MAX_TEXT_CHARS] + " …")


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, list | tuple) and len(v) > 6:
        return f"[{len(v)} values]"
    return escape(json.dumps(v) if isinstance(v, list | tuple | dict) else str(v))


def _img(src: str, alt: str) -> str:
    return f'<a href="{escape(src)}" target="_blank"><img src="{escape(src)}" alt="{escape(alt)}"></a>'


def _card(c: Card, pred_in_image: bool = False) -> str:
    tags = f'<span class="tag t-type">{escape(c.type)}</span>'
    if c.result:
        tags += f'<span class="tag t-{escape(c.result)}">{escape(c.result)}</span>'
    metrics = "".join(f"<b>{escape(k)}</b>={_fmt(v)} " for k, v in c.metrics.items() if v is not None)
    pred = "" if c.prediction is None else f"<div>model:</div><pre>{_text(c.prediction)}</pre>"
    if c.result == "invalid":
        pred += '<div class="no-answer">model: no valid answer (could not be read), scored as a failure</div>'
        metrics = ""
    if c.pred_image_rel is not None:
        images = (f'<div class="pair"><figure>{_img(c.image_rel, "ground truth")}<figcaption>truth</figcaption></figure>'
                  f'<figure>{_img(c.pred_image_rel, "truth and prediction")}<figcaption>model</figcaption></figure></div>')
    else:
        images = _img(c.image_rel, "truth and prediction" if pred_in_image else "ground truth overlay")
    executed = "" if c.executed is None else (
        f'<div class="executed {"ok" if c.executed == "success" else "bad"}" data-executed="{escape(c.executed)}">'
        f"executed in simulation: {escape(c.executed)}</div>")
    return (f'<article class="card" data-type="{escape(c.type)}" data-scene="{escape(c.scene)}" '
            f'data-answer="{escape(c.answer_class)}" data-result="{escape(c.result or "none")}" data-id="{escape(c.id)}">'
            f'{images}<div>{tags}</div><div class="id">{escape(c.id)}</div><div class="q">{_text(c.question)}</div>'
            f"<div>truth:</div><pre>{_text(c.answer)}</pre>{pred}"
            + (f"<div>{metrics}</div>" if metrics else "") + executed + "</article>")


def _select(name: str, label: str, values: Sequence[str], names: Mapping[str, str] | None = None) -> str:
    """A filter: `all`, then each value (shown as names[value] when given)."""
    opts = '<option value="all">all</option>' + "".join(
        f'<option value="{escape(v)}">{escape((names or {}).get(v, v))}</option>' for v in values)
    return f'<label>{escape(label)}<select id="filter-{name}" data-filter="{name}">{opts}</select></label>'


def _summary_table(summary: Mapping[str, object]) -> str:
    per_type = summary.get("per_type", {})
    rows = "".join(f"<tr><td>{escape(t)}</td><td>{n}</td></tr>" for t, n in per_type.items())
    head = "".join(f"<tr><td>{escape(k)}</td><td>{summary[k]}</td></tr>" for k in ("records", "frames", "scenes")
                   if k in summary)
    return f"<table><tr><th>what</th><th>count</th></tr>{head}{rows}</table>"


EXECUTED_COLUMNS = ("executed", "executed_success")  # answers run in simulation, and the share that succeeded [%]


def _executed_columns(executed: Mapping[str, tuple[int, int]] | None) -> dict[str, dict[str, object]]:
    """{type: {"executed": n, "executed_success": rate [%]}} of the types executed in simulation."""
    return {t: {"executed": n, "executed_success": 100.0 * ok / n if n else None}
            for t, (n, ok) in (executed or {}).items()}


def _executed_table(executed: Mapping[str, tuple[int, int]]) -> str:
    """Execution rates alone (a report with executed outcomes but no scored predictions)."""
    cols = _executed_columns(executed)
    head = "<tr><th>type</th>" + "".join(f"<th>{k.replace('_', '_<wbr>')}</th>" for k in EXECUTED_COLUMNS) + "</tr>"
    rows = "".join(f'<tr data-type="{escape(t)}"><td>{escape(t)}</td>'
                   + "".join(f"<td>{'–' if v[k] is None else _fmt(v[k])}</td>" for k in EXECUTED_COLUMNS) + "</tr>"
                   for t, v in cols.items())
    return f'<table id="executed-table">{head}{rows}</table><p>{EXECUTED_NOTE}</p>'


EXECUTED_NOTE = ("executed: answers run in MuJoCo by `bopask simulate predictions`; executed_success in % of them "
                 "(an answer that could not be lifted to 3D counts as failed; docs/execution.md).")


def _scores_table(scores: Mapping[str, object], executed: Mapping[str, tuple[int, int]] | None = None) -> str:
    """`bopask score` output: one row per type (n, invalid, missing, its metrics, and, when answers were
    executed in simulation, how many and the share that succeeded), then the overall counts."""
    per_type = {k: dict(v) for k, v in scores.get("types", {}).items() if isinstance(v, Mapping)}
    for t, cols in _executed_columns(executed).items():
        if t in per_type:
            per_type[t].update(cols)
    counts = ("n", "invalid", "missing")
    keys = list(dict.fromkeys(k for v in per_type.values() for k in v if k not in counts and k not in EXECUTED_COLUMNS))
    keys += [k for k in EXECUTED_COLUMNS if executed]
    # a break after "_" lets a narrow screen wrap long metric names (nce_sym) rather than cut the table
    head = "<tr><th>type</th>" + "".join(f"<th>{escape(k).replace('_', '_<wbr>')}</th>" for k in (*counts, *keys)) + "</tr>"
    rows = "".join(f'<tr data-type="{escape(t)}"><td>{escape(t)}</td>' + "".join(
        f"<td>{'' if k not in v else '–' if v[k] is None else _fmt(v[k])}</td>" for k in (*counts, *keys)) + "</tr>"
        for t, v in per_type.items())
    overall = scores.get("overall", {})
    extra = ", ".join(f"{escape(k)} {_fmt(v)}" for k, v in overall.items()) if isinstance(overall, Mapping) else ""
    version = escape(str(scores.get("metric_version", "?")))
    notes = "".join(f'<p class="no-answer">{escape(str(n))}</p>' for n in scores.get("notes", []))
    return (f'<table id="scores-table">{head}{rows}</table><p>overall: {extra}; metric_version {version}; '
            f"coords {escape(str(scores.get('coords', '')))}. Metrics: % for iou, sr, recall, precision, accuracy; "
            "nce in units of the finger-base distance; dist_px in pixels (docs/metrics.md)."
            + (f" {EXECUTED_NOTE}" if executed else "") + "</p>" + notes)


def _manifest_line(manifest: Mapping[str, object]) -> str:
    """What wrote the dataset, from its manifest (keys that are absent are left out)."""
    src = manifest.get("source")
    bits = [f"{manifest['tool']} {manifest.get('version', '')}".strip() if "tool" in manifest else "",
            f"from {src.get('dataset', '?')}/{src.get('split', '?')}" if isinstance(src, Mapping) else "",
            f"config {manifest['config_hash']}" if "config_hash" in manifest else ""]
    skipped = manifest.get("skipped")
    if isinstance(skipped, Mapping):
        bits.append(f"skipped: {len(skipped.get('frames', []))} frames, "
                    f"{sum(q.get('count', 0) for q in skipped.get('questions', []))} questions")
    text = "; ".join(escape(str(b)) for b in bits if b)
    return f" — {text}" if text else ""


def render_page(page: ReportPage) -> str:
    """The whole HTML document."""
    cards = page.gallery
    types = sorted({c.type for c in cards}, key=lambda t: [c.type for c in cards].index(t))
    filters = [_select("type", "type", types), _select("scene", "scene", sorted({c.scene for c in cards})),
               _select("answer", "answer", sorted({c.answer_class for c in cards}))]
    if page.scores is not None:
        filters.append(_select("result", "result", RESULTS, {"fail": "fail (incl. invalid)"}))
    legend = ('<span class="legend">truth<span style="background:#00ff00"></span>'
              + ('prediction<span style="background:#ff00ff"></span>' if page.scores is not None else "") + "</span>")
    plots = "".join(f'<figure><img src="{uri}" alt="{escape(t)}"><figcaption>{escape(t)}</figcaption></figure>'
                    for t, uri in page.plots.items())
    parts = [
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">",
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(page.title)}</title><style>{CSS}</style></head><body>",
        f"<header><h1>{escape(page.title)}</h1><p>{page.summary.get('records', 0)} records, "
        f"{page.summary.get('frames', 0)} frames, {page.summary.get('scenes', 0)} scenes"
        f"{_manifest_line(page.manifest)}</p></header><main>",
        '<section id="stats"><h2>Dataset statistics</h2><div class="scroll">', _summary_table(page.summary), "</div>",
        f'<div class="plots">{plots}</div>',
        "<details><summary>manifest.json</summary><pre>"
        + escape(json.dumps(page.manifest, indent=1)) + "</pre></details></section>",
    ]
    if page.scores is not None:
        parts += ['<section id="scores"><h2>Scores per type</h2><div class="scroll">',
                  _scores_table(page.scores, page.executed), "</div></section>"]
        parts.append('<section id="worst"><h2>Worst cases</h2>')
        for t, wc in (page.worst or {}).items():
            parts.append(f'<h3>{escape(t)}</h3><div class="grid worst" data-type="{escape(t)}">'
                         + "".join(_card(c, pred_in_image=True) for c in wc) + "</div>")
        parts.append("</section>")
    elif page.executed is not None:
        parts += ['<section id="executed"><h2>Executed in simulation</h2><div class="scroll">',
                  _executed_table(page.executed), "</div></section>"]
    parts += [
        '<section id="gallery-section"><h2>Samples</h2>',
        f'<p id="sample-size">{len(cards)} cards: {escape(page.sample or "every record")}.</p>',
        f'<div class="filters">{"".join(filters)}<button id="reset-filters" type="button">reset</button>'
        f'<span>shown: <b id="shown-count">{len(cards)}</b> of these {len(cards)}</span>{legend}</div>',
        '<p id="no-match" hidden>no sample matches these filters</p>',
        '<div class="grid" id="gallery">' + "".join(_card(c, page.scores is not None) for c in cards) + "</div></section>",
        f"</main><script>{JS}</script></body></html>\n",
    ]
    return "".join(parts)
