"""Writes the report into its folder ``<out>``: ``<out>/report.md`` (figures linked relative to
it), ``<out>/report.html`` (figures embedded as base64 PNG, one self-contained file) and
``<out>/report.json`` (checks and results)."""

from __future__ import annotations

import base64
import html
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from ..jsonio import write_json
from .tables import Detail, Row, Table

_HEADER = ["quantity", "paper", "ours", "bound", "pass"]


@dataclass(frozen=True)
class ReportInfo:
    """How the report was made: the mode line, worker processes, wall time (s), software
    version, UTC date, and each run's wall time (s)."""

    mode: str
    jobs: int
    wall_s: float
    version: str
    date: str
    run_wall_s: dict[str, float]


def all_passed(tables: Sequence[Table]) -> bool:
    """Every experiment present passed all its checks (the exit code's criterion)."""
    return bool(tables) and all(t.passed for t in tables)


def _verdict(passed: Any) -> str:
    return "—" if passed is None else ("PASS" if passed else "FAIL")


def _paper_cell(row: Row) -> str:
    if not row.paper.available:
        return f"n/a: {row.paper.note}"
    return f"{row.paper.text} ({row.paper.note})" if row.paper.note else row.paper.text


def _row_cells(row: Row) -> list[str]:
    return [row.quantity, _paper_cell(row), row.ours, row.bound, _verdict(row.passed)]


def _summary_rows(tables: Sequence[Table]) -> list[list[str]]:
    return [[f"{t.section} {t.title}", f"{sum(bool(r.passed) for r in t.checks)}/"
             f"{len(t.checks)}", _verdict(t.passed)] for t in tables]


def _intro(info: ReportInfo, tables: Sequence[Table]) -> list[str]:
    n_pass = sum(bool(r.passed) for t in tables for r in t.checks)
    n_all = sum(len(t.checks) for t in tables)
    return [
        f"Every experiment of the paper's Sec. V (and the local CBF of Sec. IV-B) run in MuJoCo "
        f"by proprio_safe {info.version} on {info.date}.",
        f"Mode: {info.mode}. {info.jobs} worker process(es), wall time {info.wall_s:.0f} s.",
        f"Result: {'PASS' if all_passed(tables) else 'FAIL'}: {n_pass} of {n_all} checks "
        "passed. Each bound is the experiment's own acceptance check; the paper's value is "
        "given where Sec. V reports one (the paper's runs are in Gazebo, ours in MuJoCo).",
    ]


# ---- markdown -----------------------------------------------------------------------------
def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(_md_cell(h) for h in header) + " |",
             "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
    return lines


def _md_detail(d: Detail) -> list[str]:
    return ["", f"{d.title}:", "", *_md_table(d.header, d.rows)]


def render_markdown(tables: Sequence[Table], info: ReportInfo, out_dir: Path) -> str:
    """The Markdown report; figure links are relative to ``out_dir``."""
    lines = ["# proprio_safe: the paper's experiments reproduced", "", *_intro(info, tables), "",
             *_md_table(["experiment", "checks passed", "result"], _summary_rows(tables))]
    for t in tables:
        lines += ["", f"## {t.section}: {t.title}", ""]
        if t.error is not None:
            lines += ["**FAIL: the experiment did not complete.**", "", "```", t.error.rstrip(),
                      "```"]
            continue
        lines += [t.setup, "", *_md_table(_HEADER, [_row_cells(r) for r in t.rows])]
        for d in t.details:
            lines += _md_detail(d)
        for fig in t.figures:
            rel = Path(os.path.relpath(fig, out_dir)).as_posix()
            lines += ["", f"![{fig.stem}]({rel})"]
    lines += ["", "## Runs", "", *_md_table(
        ["run", "wall time (s)"], [[k, f"{v:.1f}"] for k, v in sorted(info.run_wall_s.items())])]
    return "\n".join(lines) + "\n"


# ---- HTML ---------------------------------------------------------------------------------
_CSS = """body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #bbb;padding:.25em .5em;
vertical-align:top}th{background:#eee}.PASS{color:#080;font-weight:bold}
.FAIL{color:#b00;font-weight:bold}img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
pre{background:#f6f6f6;padding:.5em;overflow-x:auto}"""


def _html_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = []
    for r in rows:
        cells = []
        for c in r:
            cls = f' class="{c}"' if c in ("PASS", "FAIL") else ""
            cells.append(f"<td{cls}>{html.escape(c)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def _html_image(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    alt = html.escape(path.stem)
    return f'<figure><img alt="{alt}" src="data:image/png;base64,{data}"></figure>'


def render_html(tables: Sequence[Table], info: ReportInfo) -> str:
    """The HTML report, one file: figures embedded as base64 PNG."""
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             "<title>proprio_safe: the paper's experiments reproduced</title>",
             f"<style>{_CSS}</style></head><body>",
             "<h1>proprio_safe: the paper's experiments reproduced</h1>",
             *[f"<p>{html.escape(p)}</p>" for p in _intro(info, tables)],
             _html_table(["experiment", "checks passed", "result"], _summary_rows(tables))]
    for t in tables:
        parts.append(f"<h2>{html.escape(t.section)}: {html.escape(t.title)}</h2>")
        if t.error is not None:
            parts += ['<p class="FAIL">FAIL: the experiment did not complete.</p>',
                      f"<pre>{html.escape(t.error)}</pre>"]
            continue
        parts += [f"<p>{html.escape(t.setup)}</p>",
                  _html_table(_HEADER, [_row_cells(r) for r in t.rows])]
        for d in t.details:
            parts += [f"<p>{html.escape(d.title)}:</p>", _html_table(d.header, d.rows)]
        parts += [_html_image(f) for f in t.figures if f.is_file()]
    parts += ["<h2>Runs</h2>", _html_table(
        ["run", "wall time (s)"], [[k, f"{v:.1f}"] for k, v in sorted(info.run_wall_s.items())]),
        "</body></html>"]
    return "\n".join(parts) + "\n"


# ---- JSON ---------------------------------------------------------------------------------


def write_report(tables: Sequence[Table], info: ReportInfo, results: dict[str, Any],
                 out_dir: Path) -> dict[str, Path]:
    """Writes ``<out_dir>/report.md``, ``<out_dir>/report.html`` and ``<out_dir>/report.json``;
    returns their paths by kind (``md``, ``html``, ``json``)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {kind: out_dir / f"report.{kind}" for kind in ("md", "html", "json")}
    files["md"].write_text(render_markdown(tables, info, out_dir), encoding="utf-8")
    files["html"].write_text(render_html(tables, info), encoding="utf-8")
    data = {
        "passed": all_passed(tables),
        "info": info.__dict__,
        "experiments": {t.experiment: {"passed": t.passed, "error": t.error,
                                       "acceptance": results[t.experiment].get("acceptance", {}),
                                       "figures": [str(f) for f in t.figures]}
                        for t in tables},
        "results": results,
    }
    write_json(files["json"], data, non_finite="null")
    return files
