"""The scores as a person reads them: rich tables per type and group, beside BOP-Ask's published figures."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bopask.config import option


@dataclass(frozen=True)
class ScoreDisplay:
    """How `bopask score` prints (not what it scores: no part of `ScoreConfig`)."""

    published: bool = option(False, "also print BOP-Ask's published figures (only those checked against the "
                             "paper) beside yours")


def _fmt(v: Any) -> str:
    return "-" if v is None else f"{v:.2f}" if isinstance(v, float) else str(v)


def print_table(res: dict[str, Any], published: bool = False, yours: str | None = None) -> None:
    """The scores as rich tables, per type (and per group with `--by`); with `published`, beside BOP-Ask's
    published figures that have been checked against the paper. yours: what the scored answers are (default:
    the predictions file's name)."""
    from rich.console import Console
    from rich.table import Table

    from bopask.score.scorer import METRICS

    con = Console()
    o = res["overall"]
    con.print(f"[bold]bopask score[/bold] of {Path(res['predictions']).name}: {o['n']} answers, {o['invalid']} "
              f"invalid, {o['missing']} missing, {o['unknown_ids']} unknown ids (coords {res['coords']}, "
              f"metric_version {res['metric_version']})")
    t = Table()
    for c in ("type", "n", "invalid", "missing", "metrics"):
        t.add_column(c, justify="left" if c in ("type", "metrics") else "right")
    for qt, row in res["types"].items():
        t.add_row(qt, str(row["n"]), str(row["invalid"]), str(row["missing"]),
                  "  ".join(f"{m} {_fmt(row[m])}" for m in METRICS[qt]))
    con.print(t)
    for group_by, groups in res.get("by", {}).items():
        g = Table(title=f"by {group_by}")
        for c in (group_by, "type", "n", "invalid", "metrics"):
            g.add_column(c)
        for key, per_type in groups.items():
            for qt, row in per_type.items():
                g.add_row(key, qt, str(row["n"]), str(row["invalid"]),
                          "  ".join(f"{m} {_fmt(row[m])}" for m in METRICS[qt]))
        con.print(g)
    if published:
        print_published(con, res, yours or f"yours: {Path(res['predictions']).name}")
    con.print("[dim]Metrics are defined in docs/metrics.md.[/dim]")


def print_published(con: Any, res: dict[str, Any], yours: str, ref: dict[str, Any] | None = None) -> None:
    """BOP-Ask's published BOP-Ask-core figures (`ref`, default `published_results()`) that have been checked
    against the paper, beside `res` (a row labelled `yours`); when none is checked, one line saying so."""
    from rich.table import Table

    from bopask.score.reference import published_results

    ref = ref if ref is not None else published_results()
    checked = {m: [k for k in keys if k in ref["models"].get(m, {})] for m, keys in ref["checked"].items()}
    cols = [k for k in ref["metrics"] if any(k in keys for keys in checked.values())]
    if not cols:
        con.print("Published BOP-Ask figures: none shown, as none has been checked against the paper's own "
                  "results table yet (see docs/metrics.md).")
        return
    r = Table(title=f"Beside {ref['label']}")
    r.add_column("answers")
    for k in cols:
        r.add_column(ref["metrics"][k], justify="right")
    r.add_row(yours, *[_fmt(res["types"].get(k.split(".")[0], {}).get(k.split(".")[1])) for k in cols],
              style="bold")
    for name, keys in checked.items():
        r.add_row(name, *[_fmt(ref["models"][name].get(k)) if k in keys else "-" for k in cols], style="dim")
    con.print(r)
    con.print(f"[dim]{ref['source']}[/dim]")
