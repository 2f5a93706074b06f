"""``proprio-safe reproduce``: one report of every experiment of the paper's Sec. V.

The end-to-end tests run ``reproduce --quick --jobs 2`` once (short walks, 2 state seeds, the
full cliff route: about 2.5 min on a loaded 2-core machine) as a subprocess with its output
redirected, and check the report it writes: a table per experiment with the paper's value,
ours, the bound and pass/fail; the exit code agreeing with the rows; the bounds being the
experiments' own; the figures on disk, linked from the Markdown and embedded in the HTML; a
progress log without carriage returns. The other tests check the pieces without simulating.
"""

from __future__ import annotations

import base64
import io
import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from proprio_safe.cli import main
from proprio_safe.experiments import contact_estimation, state_estimation, terrain_estimation
from proprio_safe.experiments import safety as safety_exp
from proprio_safe.reproduce.assemble import EXPERIMENTS, assemble
from proprio_safe.reproduce.execute import Progress
from proprio_safe.reproduce.paper import SECTIONS
from proprio_safe.reproduce.plan import FULL, QUICK, Task, TaskResult, build_plan, run_task
from proprio_safe.reproduce.render import ReportInfo, all_passed, render_html, render_markdown
from proprio_safe.reproduce.tables import experiment_table

HEADER = "| quantity | paper | ours | bound | pass |"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The outcome of ``proprio-safe reproduce --quick --jobs 2`` with stdout and stderr
    redirected to pipes (not a terminal)."""
    out = tmp_path_factory.mktemp("reproduce")
    proc = subprocess.run(
        [sys.executable, "-m", "proprio_safe.cli", "reproduce", "--quick", "--jobs", "2",
         "--out", str(out)],
        capture_output=True, text=True, timeout=1800,
    )
    return {"rc": proc.returncode, "stdout": proc.stdout, "stderr": proc.stderr, "out": out,
            **{kind: (out / f"report.{kind}").read_text(encoding="utf-8")
               for kind in ("md", "html")},
            "json": json.loads((out / "report.json").read_text(encoding="utf-8"))}


def _sections(md: str) -> dict[str, str]:
    """The Markdown report's experiment sections by heading (``Sec. X: title``)."""
    parts = re.split(r"^## ", md, flags=re.M)[1:]
    return {p.split("\n", 1)[0]: p for p in parts}


def _check_rows(section: str) -> list[list[str]]:
    """The cells of the rows of the section's main table (the one after ``HEADER``)."""
    lines = section.split("\n")
    start = lines.index(HEADER) + 2
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]])
    return rows


# ---- the quick run's report ------------------------------------------------------------------
def test_quick_report_has_a_table_per_experiment_with_paper_ours_bound_pass_columns(quick):
    sections = _sections(quick["md"])
    for name in EXPERIMENTS:
        section, title = SECTIONS[name]
        text = sections[f"{section}: {title}"]
        assert HEADER in text, name
        rows = _check_rows(text)
        checks = [r for r in rows if r[4] in ("PASS", "FAIL")]
        assert checks, f"{name}: no bounded row"
        for r in rows:
            assert len(r) == 5 and all(r), (name, r)
        assert quick["html"].count(f"<h2>{section}: {title}</h2>") == 1


def test_exit_code_is_zero_exactly_when_every_bounded_row_of_every_experiment_passed(quick):
    verdicts = [r[4] for text in _sections(quick["md"]).values() if HEADER in text
                for r in _check_rows(text)]
    assert set(verdicts) <= {"PASS", "FAIL", "—"}
    every_passed = "FAIL" not in verdicts and "did not complete" not in quick["md"]
    assert (quick["rc"] == 0) == every_passed, (quick["rc"], quick["stdout"], quick["stderr"])
    assert quick["rc"] in (0, 1)
    assert quick["json"]["passed"] == every_passed
    assert quick["stdout"].strip().splitlines()[-1].startswith("PASS" if every_passed else "FAIL")
    n_checks = sum(v in ("PASS", "FAIL") for v in verdicts)
    assert f"of {n_checks} checks passed" in quick["md"]


def test_quick_run_covers_two_state_seeds_the_three_resolutions_and_both_cliff_runs(quick):
    results = quick["json"]["results"]
    assert [r["seed"] for r in results["state"]["runs"]] == [0, 1]
    terrain = results["terrain"]["methods"]
    assert set(terrain) == {"fusion", "point"}
    assert all(set(by_res) == {"0.2", "0.1", "0.05"} for by_res in terrain.values())
    assert "local-slope" in results["terrain"]["plane_baseline"]
    assert results["cliff"]["with_cbf"]["cliff"]["cbf"] is True
    assert results["cliff"]["without_cbf"]["cliff"]["cbf"] is False
    assert set(results["local"]["runs"]) == {f"{a}_{w}_cbf" for a in ("pitch", "roll")
                                             for w in ("with", "without")}


def test_bounds_are_the_experiments_own_acceptance_targets(quick):
    acc = {name: e["acceptance"] for name, e in quick["json"]["experiments"].items()}
    assert {k: a["target"] for k, a in acc["terrain"].items()} == terrain_estimation.TARGETS
    assert acc["contact"]["terrain_informed_stance_recall"]["target"] == (
        contact_estimation.TARGET_STANCE_RECALL)
    assert acc["state"]["mae_reduction_pct"]["target"] == state_estimation.TARGET_MAE_REDUCTION_PCT
    assert acc["state"]["variance_reduction_pct"]["target"] == (
        state_estimation.TARGET_VARIANCE_REDUCTION_PCT)
    assert acc["cliff"]["approach_min_margin_m"]["target"] == safety_exp.MIN_MARGIN_M
    assert acc["cliff"]["left_final_speed_mps"]["target"] == safety_exp.STOPPED_MPS
    delta = quick["json"]["results"]["local"]["runs"]["pitch_with_cbf"]["delta_deg"]
    assert acc["local"]["pitch_with_cbf_max_error_deg"]["target"] == pytest.approx(
        delta + safety_exp.LOCAL_TOLERANCE_DEG)
    # The Markdown shows each of them as the row's bound.
    terrain = _check_rows(_sections(quick["md"])["{}: {}".format(*SECTIONS["terrain"])])
    assert ["≤ 0.500 deg", "≤ 0.500 deg", "≤ 1.000 cm"] == [r[3] for r in terrain[:3]]


def test_paper_column_gives_the_papers_number_or_n_a_with_a_reason(quick):
    sections = _sections(quick["md"])
    state = _check_rows(sections["{}: {}".format(*SECTIONS["state"])])
    assert state[0][1].startswith("64.8 %") and state[1][1].startswith("47.2 %")
    terrain = _check_rows(sections["{}: {}".format(*SECTIONS["terrain"])])
    assert terrain[0][1].startswith("0.1399 deg") and terrain[1][1].startswith("0.3320 deg")
    for text in sections.values():
        if HEADER not in text:
            continue
        for r in _check_rows(text):
            if r[1].startswith("n/a"):
                assert re.match(r"n/a: \S", r[1]), r  # a reason follows


def test_figures_exist_are_linked_from_the_markdown_and_embedded_in_the_html(quick):
    out = quick["out"]
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", quick["md"])
    names = {Path(link).name for link in links}
    assert {"terrain_maps.png", "terrain_planes.png", "contact.png", "state_heights.png",
            "safety_cliff.png"} <= names
    files = []
    for link in links:
        assert not Path(link).is_absolute(), link
        path = out / link
        assert path.is_file(), link
        files.append(path.read_bytes())
        assert files[-1].startswith(PNG_SIGNATURE) and len(files[-1]) > 10_000, link
    embedded = [base64.b64decode(b) for b in
                re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', quick["html"])]
    assert embedded == files  # every figure, in the same order, byte for byte
    assert "<img" in quick["html"] and 'src="figures/' not in quick["html"]


def test_redirected_progress_is_one_line_per_run_without_carriage_returns(quick):
    err = quick["stderr"]
    assert "\r" not in err
    n = len(build_plan(QUICK, "unused"))
    done = re.findall(r"^reproduce: \[(\d+)/(\d+)\] \S+ (ok|FAILED) \(\d+\.\d s\)$", err, re.M)
    assert [int(i) for i, _, _ in done] == list(range(1, n + 1))
    assert all(int(total) == n for _, total, _ in done)


# ---- pieces, without simulating ----------------------------------------------------------------
def test_plans_cover_every_experiment_quick_with_two_state_seeds_full_with_ten():
    for settings, seeds in ((QUICK, 2), (FULL, 10)):
        tasks = build_plan(settings, "figs")
        assert {t.experiment for t in tasks} == set(EXPERIMENTS)
        assert sum(t.experiment == "state" for t in tasks) == seeds
        assert len({t.name for t in tasks}) == len(tasks)
        assert [t.cost_s for t in tasks] == sorted((t.cost_s for t in tasks), reverse=True)
    full = {t.name: t for t in build_plan(FULL, "figs")}
    assert full["terrain"].kwargs["seconds"] is None  # the experiment's own duration
    assert full["state_seed_3"].kwargs == {"seed": 3, "seconds": None}


def test_a_run_that_raises_becomes_an_error_of_its_experiment_not_a_crash(tmp_path):
    task = Task("local_yaw_with_cbf", "local", "local",
                {"axis": "yaw", "cbf": True, "seconds": None})
    result = run_task(task)
    assert result.output is None and "axis: 'yaw'" in result.error
    tasks = [task, Task("contact", "contact", "contact")]
    results = {task.name: result, "contact": TaskResult("contact", None, "Traceback: boom", 1.0)}
    experiments = assemble(tasks, results, tmp_path)
    assert "axis: 'yaw'" in experiments["local"]["error"]
    assert "boom" in experiments["contact"]["error"]
    assert all(experiments[name].get("error") for name in EXPERIMENTS)  # the others: not run
    tables = [experiment_table(name, experiments[name]) for name in EXPERIMENTS]
    assert not any(t.passed for t in tables) and not all_passed(tables)
    info = ReportInfo("test", 1, 1.0, "0", "today", {})
    assert render_markdown(tables, info, tmp_path).count("did not complete") == 5
    assert "Traceback: boom" in render_html(tables, info)


def _local_run(max_error: float, mean_error: float, fell: bool = False) -> dict[str, Any]:
    return {"scene": "slope15", "axis": "pitch", "offset_deg": 20.0, "local_cbf": True,
            "delta_deg": 10.0, "max_error_deg": max_error, "mean_error_deg": mean_error,
            "fell": fell, "qp_relaxed_count": 0}


def test_one_failed_check_fails_its_table_and_the_report():
    good = {"pitch_with_cbf": _local_run(9.0, 8.0), "pitch_without_cbf": _local_run(20.0, 20.0)}
    bad = dict(good, pitch_with_cbf=_local_run(12.5, 9.0))
    tables = {}
    for name, runs in (("good", good), ("bad", bad)):
        acc = safety_exp.local_acceptance(runs)
        tables[name] = experiment_table("local", {"runs": runs, "acceptance": acc})
    assert tables["good"].passed and all_passed([tables["good"]])
    assert not tables["bad"].passed and not all_passed([tables["good"], tables["bad"]])
    verdicts = [r.passed for r in tables["bad"].checks]
    assert verdicts == [True, False, True]
    assert tables["bad"].checks[1].ours == "12.500 deg"
    assert tables["bad"].checks[1].bound == "≤ 11.000 deg"


def test_cliff_acceptance_fails_the_left_checks_of_a_run_that_fell_before_the_turn():
    fell_early = {"fell": True, "cliff": {"fell_phase": "approach",
                                          "approach": {"samples": 0}, "left": {"samples": 0}}}
    checks = safety_exp.cliff_acceptance(fell_early, fell_early)
    assert checks["without_cbf_fell_over_front_edge"]["passed"]
    assert not checks["with_cbf_fell"]["passed"]
    left = {k: c for k, c in checks.items() if k.startswith("left_")}
    assert left and not any(c["passed"] for c in left.values())
    assert all(math.isnan(c["value"]) for c in left.values())


def test_jobs_must_be_a_positive_integer(capsys):
    assert main(["reproduce", "--jobs", "0"]) == 2
    assert "--jobs" in capsys.readouterr().err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_draws_a_bar_on_a_terminal_and_nothing_when_quiet():
    results = [TaskResult(f"run_{i}", None, None, 1.0) for i in range(3)]
    for quiet in (False, True):
        stream = _Terminal()
        progress = Progress(3, quiet=quiet, stream=stream)
        for r in results:
            progress.finished(r)
        progress.close()
        text = stream.getvalue()
        if quiet:
            assert text == ""
        else:
            assert "3/3 runs" in text and "\r" in text  # tqdm redraws in place
            assert "[1/3]" not in text  # the plain per-run lines are for logs only
