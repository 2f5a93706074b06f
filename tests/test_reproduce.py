"""`proprio-safe reproduce`: the report's tables (pure) and a --quick run end to end."""

from __future__ import annotations

import json
import re

import pytest

from proprio_safe.reproduce.report import Section, html_report, markdown
from proprio_safe.reproduce.tables import Row, safety_rows, state_rows, terrain_rows


def _acc(value, target, passed):
    return {"value": value, "target": target, "passed": passed}


def test_terrain_and_state_rows_carry_the_paper_values_bounds_and_verdicts():
    terrain = terrain_rows({"acceptance": {
        "plane_error_slope1_deg": _acc(0.2, 0.5, True),
        "plane_error_slope2_deg": _acc(0.7, 0.5, False),
        "platform_height_error_cm": _acc(0.3, 1.0, True),
        "between_tracks_mae_cm": _acc(0.5, 1.0, True),
        "map_rmse_m": _acc(None, 0.02, False),
    }})
    assert [(r.paper, r.ours, r.bound, r.passed) for r in terrain[:2]] == [
        ("0.1399", 0.2, "<= 0.5", True), ("0.3320", 0.7, "<= 0.5", False)]
    assert terrain[-1].ours is None and not terrain[-1].passed
    state = state_rows({"acceptance": {"mae_reduction_pct": _acc(70.0, 50.0, True),
                                       "variance_reduction_pct": _acc(45.0, 40.0, True)}})
    assert [(r.paper, r.bound) for r in state] == [("64.8", ">= 50"), ("47.2", ">= 40")]
    assert not terrain_rows({})[0].passed  # an experiment without acceptance fails


def test_safety_rows_pass_only_when_the_cbf_run_stops_and_the_other_falls():
    def cliff(fell, margin, speed):
        phase = {"min_margin_to_edge_m": margin, "final_speed_mps": speed}
        return {"fell": fell, "cliff": {"approach": phase, "left": phase}}

    assert all(r.passed for r in safety_rows(cliff(False, 0.2, 0.05), cliff(True, -0.3, 0.4)))
    bad = safety_rows(cliff(False, 0.01, 0.3), cliff(False, 0.2, 0.0))
    assert [r.passed for r in bad] == [False, True, False, False, False, False]


def test_markdown_and_html_have_a_table_per_section_and_embed_figures(tmp_path):
    png = tmp_path / "f.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\nfake")
    sections = [Section("A", [Row("m", "1", 1.0, "<= 2", True)], [str(png)]),
                Section("B", [Row("n", "q", None, ">= 1", False)])]
    md = markdown(sections, "hdr", tmp_path)
    assert "## A: PASS" in md and "## B: FAIL" in md and "![f.png](f.png)" in md
    assert "| n | q | n/a | >= 1 | FAIL |" in md
    page = html_report(sections, "hdr")
    assert page.count("<table>") == 2 and "data:image/png;base64," in page


def test_reproduce_quick_writes_report_with_four_tables_and_figures(tmp_path):
    from proprio_safe.cli import main

    code = main(["reproduce", "--quick", "--jobs", "2", "--out", str(tmp_path)])
    summary = json.loads((tmp_path / "report.json").read_text())
    assert code == (0 if summary["passed"] else 1)
    md = (tmp_path / "report.md").read_text()
    titles = re.findall(r"^## (.+): (PASS|FAIL)$", md, flags=re.M)
    assert [t.split(" (")[0] for t, _ in titles] == [
        "Terrain estimation", "Contact estimation", "State estimation",
        "Safety: the cliff with and without CBFs"]
    assert md.count("| metric | paper | ours | acceptance | result |") == 4
    figures = re.findall(r"!\[[^]]*\]\(([^)]+)\)", md)
    assert len(figures) >= 5  # terrain maps and planes, contact, state, cliff top view
    for rel in figures:
        assert (tmp_path / rel).stat().st_size > 10_000
    page = (tmp_path / "report.html").read_text()
    assert page.count("<table>") == 4
    assert page.count("data:image/png;base64,") == len(figures)
    # the safety rows are measured even in quick mode (the cliff keeps its route)
    assert "| without CBFs: fell | tipped over |" in md


@pytest.mark.parametrize("argv", [["reproduce", "--jobs", "0"]])
def test_reproduce_rejects_a_bad_job_count(argv, capsys):
    from proprio_safe.cli import main

    assert main(argv) == 2
    assert "--jobs" in capsys.readouterr().err


def test_a_pipe_in_a_metric_does_not_split_the_markdown_cell(tmp_path):
    md = markdown([Section("A", [Row("|x|", "1", 1.0, "<= 2", True)])], "hdr", tmp_path)
    row = next(line for line in md.splitlines() if "x" in line and "<= 2" in line)
    assert row.replace("\\|", "").count("|") == 6
