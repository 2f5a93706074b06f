"""report.md and report.html of ``reproduce``: one section per experiment with its table and
figures (linked from the Markdown, embedded as base64 PNG in the HTML)."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .tables import Row


@dataclass
class Section:
    """One experiment of the report."""

    title: str
    rows: list[Row]
    figures: list[str] = field(default_factory=list)
    note: str = ""

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.rows)


def _cell(text: str) -> str:
    """A Markdown table cell: a pipe would end the cell."""
    return text.replace("|", "\\|")


def _ours(r: Row) -> str:
    if r.ours is None:
        return "n/a"
    return f"{r.ours:.4g}" + (f" {r.unit}" if r.unit else "")


def markdown(sections: Sequence[Section], header: str, out_dir: Path) -> str:
    """The Markdown report; figure paths relative to ``out_dir``."""
    lines = ["# Reproduction of the paper's Sec. V", "", header, ""]
    for s in sections:
        lines += [f"## {s.title}: {'PASS' if s.passed else 'FAIL'}", ""]
        if s.note:
            lines += [s.note, ""]
        lines += ["| metric | paper | ours | acceptance | result |", "|---|---|---|---|---|"]
        for r in s.rows:
            lines.append(f"| {_cell(r.metric)} | {_cell(r.paper)} | {_ours(r)} | {r.bound} | "
                         f"{'pass' if r.passed else 'FAIL'} |")
        lines.append("")
        for fig in s.figures:
            rel = Path(fig).resolve().relative_to(out_dir.resolve())
            lines += [f"![{rel.name}]({rel.as_posix()})", ""]
    return "\n".join(lines)


def html_report(sections: Sequence[Section], header: str) -> str:
    """The HTML report, figures embedded (one self-contained file)."""
    parts = ["<!DOCTYPE html><html><head><meta charset='utf-8'>",
             "<title>proprio_safe: reproduction of Sec. V</title>",
             "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
             "table{border-collapse:collapse}td,th{border:1px solid #999;padding:4px 8px}"
             ".pass{color:#070}.fail{color:#b00;font-weight:bold}img{max-width:100%}</style>",
             "</head><body>", "<h1>Reproduction of the paper's Sec. V</h1>",
             f"<p>{html.escape(header)}</p>"]
    for s in sections:
        cls = "pass" if s.passed else "fail"
        parts.append(f"<h2>{html.escape(s.title)}: <span class='{cls}'>"
                     f"{'PASS' if s.passed else 'FAIL'}</span></h2>")
        if s.note:
            parts.append(f"<p>{html.escape(s.note)}</p>")
        parts.append("<table><tr><th>metric</th><th>paper</th><th>ours</th><th>acceptance</th>"
                     "<th>result</th></tr>")
        for r in s.rows:
            c = "pass" if r.passed else "fail"
            parts.append(
                f"<tr><td>{html.escape(r.metric)}</td><td>{html.escape(r.paper)}</td>"
                f"<td>{html.escape(_ours(r))}</td><td>{html.escape(r.bound)}</td>"
                f"<td class='{c}'>{'pass' if r.passed else 'FAIL'}</td></tr>")
        parts.append("</table>")
        for fig in s.figures:
            data = base64.b64encode(Path(fig).read_bytes()).decode("ascii")
            parts.append(f"<p><img alt='{html.escape(Path(fig).name)}' "
                         f"src='data:image/png;base64,{data}'></p>")
    parts.append("</body></html>")
    return "\n".join(parts)
