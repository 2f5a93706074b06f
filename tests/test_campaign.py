"""Campaigns: spec expansion and its errors, local and Ray backends giving identical rows,
resuming after a killed driver or worker, timeouts as rows, the summary.

Runs are 1 s walks (about 1 s of wall time each on a slow core), so the whole file stays short.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from proprio_safe.campaign.backends import LocalBackend, RayBackend
from proprio_safe.campaign.driver import run_campaign
from proprio_safe.campaign.runs import TIMING_COLUMNS, run_row
from proprio_safe.campaign.spec import SpecError, expand, load_spec, parse_spec
from proprio_safe.campaign.summary import load_results, plot_summary, summary_text
from proprio_safe.campaign.table import FolderError, ResultStore
from proprio_safe.cli import main

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "python" / "proprio_safe" / "campaign" / "specs"

#: 2 ledge heights x 2 speeds x 2 seeds = 8 walks of 1 s.
SMALL_SPEC = """
[campaign]
name = "small"
seconds = 1.0
timeout_s = 120.0

[scene]
template = "ledge"

[axes]
"scene.height" = [0.05, 0.10]
"command.vx" = [0.0, 0.3]
seed = { range = [0, 1] }
"""


def _write_spec(folder: Path, text: str, name: str = "spec.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def _deterministic(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


# ---- spec parsing and expansion ---------------------------------------------------------------
def test_expansion_is_the_product_in_written_order_last_axis_fastest():
    spec = parse_spec({
        "campaign": {"seconds": 1.0},
        "axes": {"command.vx": {"range": [0.1, 0.3], "step": 0.1}, "seed": {"range": [0, 1]}},
        "fixed": {"command.gait": "trot"},
    })
    rows = expand(spec)
    assert [(r.params["command.vx"], r.params["seed"]) for r in rows] == [
        (0.1, 0), (0.1, 1), (0.2, 0), (0.2, 1), (0.3, 0), (0.3, 1)]
    assert all(r.params["command.gait"] == "trot" for r in rows)
    assert [r.index for r in rows] == list(range(6))
    assert len({r.run_id for r in rows}) == 6
    # the same spec expands to the same ids; another duration changes every id
    assert [r.run_id for r in expand(spec)] == [r.run_id for r in rows]
    longer = parse_spec({"campaign": {"seconds": 2.0},
                         "axes": {"command.vx": [0.1], "seed": [0]}})
    assert expand(longer)[0].run_id != rows[0].run_id


def test_sampled_axes_are_drawn_from_the_sample_seed_and_stay_in_range():
    def spec(seed):
        return parse_spec({
            "campaign": {"seconds": 1.0, "samples": 5, "sample_seed": seed},
            "axes": {"command.vx": [0.2, 0.4], "command.yaw_rate": {"uniform": [-0.5, 0.5]},
                     "seed": {"randint": [0, 99]}},
        })

    a, b, c = expand(spec(3)), expand(spec(3)), expand(spec(4))
    assert len(a) == 10
    assert [r.params for r in a] == [r.params for r in b]
    assert [r.params for r in a] != [r.params for r in c]
    assert all(-0.5 <= r.params["command.yaw_rate"] <= 0.5 for r in a)
    assert all(isinstance(r.params["seed"], int) and 0 <= r.params["seed"] <= 99 for r in a)


def test_subsample_picks_a_seeded_subset_of_the_product():
    def rows(seed):
        return expand(parse_spec({
            "campaign": {"seconds": 1.0, "subsample": 4, "sample_seed": seed},
            "axes": {"command.vx": {"linspace": [0.0, 0.9], "num": 10}},
        }))

    a = rows(0)
    assert [r.params for r in a] == [r.params for r in rows(0)]
    assert [r.params for r in a] != [r.params for r in rows(1)]
    vx = [r.params["command.vx"] for r in a]
    assert len(vx) == 4 and vx == sorted(vx)
    assert set(vx) <= {round(0.1 * i, 10) for i in range(10)}


def test_route_axis_reads_routes_relative_to_the_spec(tmp_path):
    from proprio_safe.campaign.inputs import route_of

    (tmp_path / "r.toml").write_text(
        "[[segment]]\nduration = 1.5\nvx = 0.2\n[[segment]]\nduration = 0.5\nyaw_rate = 0.3\n")
    spec = load_spec(_write_spec(tmp_path, '[axes]\nroute = ["r.toml"]\nseed = [0]\n'))
    row = expand(spec)[0]
    route, seconds = route_of(row.params, row.context)
    assert seconds == 2.0
    assert route.command_at(1.6).yaw_rate == 0.3
    bad = _write_spec(tmp_path, '[axes]\nroute = ["r.toml"]\n"command.vx" = [0.1]\n', "b.toml")
    with pytest.raises(SpecError, match="axes.command.vx"):
        expand(load_spec(bad))


def test_template_parameters_fill_the_scene_family():
    from proprio_safe.campaign.inputs import scene_of

    spec = parse_spec({"campaign": {"seconds": 1.0}, "scene": {"template": "slope"},
                       "axes": {"scene.angle_deg": [5.0, 12.0]}})
    rows = expand(spec)
    scenes = [scene_of(r.params, r.context) for r in rows]
    # 2 m into the 4 m incline (starts at x = 1): height = 2 tan(angle)
    assert [round(float(s.height_at(3.0, 0.0)), 4) for s in scenes] == [0.175, 0.4251]


@pytest.mark.parametrize("data, key", [
    ({"axes": {"comand.vx": [0.1]}}, "axes.comand.vx"),
    ({"axes": {"config.safety.gama": [0.1]}}, "safety.gama"),
    ({"axes": {"config.safety.gamma": [-1.0]}}, "safety.gamma"),
    ({"axes": {"command.vx": {"range": [0.0, 1.0], "step": 0}}}, "axes.command.vx.step"),
    ({"axes": {"command.vx": {"uniform": [0.0, 1.0]}}}, "campaign.samples"),
    ({"axes": {"seed": [0.5]}}, "axes.seed"),
    ({"axes": {"cliff.speed": [0.3]}}, "axes.cliff.speed"),
    ({"campaign": {"secs": 1.0}}, "campaign.secs"),
    ({"scene": {"template": "ledge"}, "axes": {"seed": [0]}}, "${height}"),
    ({"scene": {"template": "ledge"}, "axes": {"scene.hieght": [0.1]}}, "axes.scene.hieght"),
    ({"scene": {"template": "nosuch"}}, "scene.template"),
    ({"campaign": {"experiment": "cliff"}, "axes": {"command.vx": [0.1]}}, "axes.command.vx"),
    ({"axes": {"command.vx": [3.0]}}, "vx"),
    ({"axis": {}}, "axis"),
    ({"campaign": {"experiment": "stairs"}, "axes": {"stairs.rise": [0.1]}}, "axes.stairs.rise"),
    ({"campaign": {"experiment": "stairs"}, "axes": {"stairs.steps": [2.5]}}, "axes.stairs.steps"),
    ({"campaign": {"experiment": "stairs"}, "axes": {"stairs.direction": ["sideways"]}},
     "direction"),
    ({"campaign": {"experiment": "stairs"}, "axes": {"stairs.rise_m": [0.5]}}, "rise_m"),
    ({"campaign": {"experiment": "stairs", "seconds": 5.0}}, "campaign.seconds"),
    ({"campaign": {"experiment": "stairs"}, "axes": {"command.vx": [0.1]}}, "axes.command.vx"),
])
def test_spec_errors_name_the_bad_key(data, key):
    with pytest.raises(SpecError) as e:
        expand(parse_spec(data, source="bad.toml"))
    assert key in str(e.value)
    assert "bad.toml" in str(e.value)


def test_a_shipped_example_is_found_by_its_name():
    from proprio_safe.cli.campaign import EXAMPLES_DIR, spec_path

    # the installed package's specs (site-packages in CI) are the repository's
    assert sorted(p.name for p in EXAMPLES_DIR.glob("*.toml")) == sorted(
        p.name for p in EXAMPLES.glob("*.toml"))
    found = spec_path("stairs_rates")
    assert found.is_file() and found.read_text() == (EXAMPLES / "stairs_rates.toml").read_text()
    assert spec_path("no_such_spec") == Path("no_such_spec")  # load_spec names the missing file


def test_shipped_example_specs_expand_and_validate():
    sizes = {p.stem: len(expand(load_spec(p))) for p in sorted(EXAMPLES.glob("*.toml"))}
    assert sizes == {"ledge_cliff": 150, "ledge_speed": 32, "stairs_rates": 200,
                     "table1_cliff": 36}


# ---- backends, table, resume ------------------------------------------------------------------
@pytest.fixture(scope="module")
def local_campaign(tmp_path_factory):
    """The small spec run once on the local pool (2 workers): (spec path, folder, report)."""
    tmp = tmp_path_factory.mktemp("local")
    spec_path = _write_spec(tmp, SMALL_SPEC)
    folder = tmp / "out"
    report = run_campaign(load_spec(spec_path), folder, LocalBackend(2), quiet=True)
    return spec_path, folder, report


def test_local_campaign_writes_one_ok_row_per_run(local_campaign):
    _, folder, report = local_campaign
    assert (report.total, report.skipped, report.statuses) == (8, 0, {"ok": 8})
    rows = ResultStore.open(folder).read().to_pylist()
    assert [r["index"] for r in rows] == list(range(8))
    assert all(r["status"] == "ok" and r["fell"] is False for r in rows)
    assert all(r["sim_time_s"] == pytest.approx(1.0, abs=0.003) for r in rows)
    # the walk moved: commanded 0.3 m/s goes further along +x than trotting in place
    by_vx = {v: [r["final_x"] for r in rows if r["command.vx"] == v] for v in (0.0, 0.3)}
    assert min(by_vx[0.3]) > max(by_vx[0.0]) + 0.05


def test_same_spec_gives_identical_rows_on_local_and_ray_even_after_a_killed_ray_worker(
        local_campaign, tmp_path, monkeypatch):
    spec_path, folder, _ = local_campaign
    # Ray's workers inherit the environment of ray.init (not the driver's sys.path, which
    # finds this module): row 1 kills its worker once
    monkeypatch.setenv("CAMPAIGN_TEST_MARKER", str(tmp_path / "marker"))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(sys.path))
    report = run_campaign(load_spec(spec_path), tmp_path / "ray",
                          RayBackend(jobs=2, run_fn=die_once_then_run), quiet=True)
    assert report.statuses == {"ok": 8}, ResultStore.open(tmp_path / "ray").read().to_pylist()
    assert (tmp_path / "marker").exists()
    local = ResultStore.open(folder).read().to_pylist()
    ray_rows = ResultStore.open(tmp_path / "ray").read().to_pylist()
    assert _deterministic(local) == _deterministic(ray_rows)
    assert [r["attempts"] for r in ray_rows] == [1, 2, 1, 1, 1, 1, 1, 1]
    assert {r["worker"] for r in local}.isdisjoint({r["worker"] for r in ray_rows})


def test_cli_joins_a_running_ray_cluster_by_address(tmp_path, capsys):
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 2})  # on this machine
    try:
        spec = _write_spec(tmp_path, TWO_RUNS.replace("TIMEOUT", "120"))
        rc = main(["campaign", str(spec), "--backend", "ray", "--address", cluster.address,
                   "--out", str(tmp_path / "out"), "--quiet"])
    finally:
        cluster.shutdown()
    assert rc == 0
    assert "2 run now (2 ok)" in capsys.readouterr().out
    rows = ResultStore.open(tmp_path / "out").read().to_pylist()
    assert [(r["seed"], r["status"]) for r in rows] == [(0, "ok"), (1, "ok")]


def test_rerun_into_the_same_folder_skips_every_finished_row(local_campaign):
    spec_path, folder, _ = local_campaign
    before = ResultStore.open(folder).read().to_pylist()
    report = run_campaign(load_spec(spec_path), folder, LocalBackend(2), quiet=True)
    assert (report.skipped, report.ran) == (8, 0)
    assert ResultStore.open(folder).read().to_pylist() == before


def test_folder_of_another_spec_is_refused(local_campaign, tmp_path):
    _, folder, _ = local_campaign
    other = _write_spec(tmp_path, SMALL_SPEC.replace("seconds = 1.0", "seconds = 2.0"))
    with pytest.raises(FolderError, match="another spec"):
        run_campaign(load_spec(other), folder, LocalBackend(1), quiet=True)


def test_killed_driver_then_rerun_loses_no_row_and_repeats_no_finished_row(tmp_path):
    spec_path = _write_spec(tmp_path, SMALL_SPEC.replace('"scene.height" = [0.05, 0.10]',
                                                         '"scene.height" = [0.05]'))
    folder = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "proprio_safe.cli", "campaign", str(spec_path), "--out",
         str(folder), "--jobs", "1", "--quiet"],
        env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    parts: list[Path] = []
    deadline = time.monotonic() + 120
    while len(parts) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
        parts = sorted((folder / "rows").glob("part-*.parquet")) if folder.exists() else []
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its worker, mid-campaign
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()[-2000:]
    before = ResultStore.open(folder).read().to_pylist()
    assert 2 <= len(before) < 4
    report = run_campaign(load_spec(spec_path), folder, LocalBackend(2), quiet=True)
    assert report.skipped == len(before)
    assert report.ran == 4 - len(before)
    after = ResultStore.open(folder).read().to_pylist()
    assert sorted(r["index"] for r in after) == [0, 1, 2, 3]
    assert len({r["run_id"] for r in after}) == 4
    # the rows finished before the kill are the same rows (same finish time: not run again)
    old = {r["run_id"]: r["finished_at"] for r in before}
    assert all(r["finished_at"] == old[r["run_id"]] for r in after if r["run_id"] in old)
    assert not list((folder / "rows").glob(".*"))  # no half-written file left


def die_once_then_run(row):
    """Kills its own worker the first time it sees row 1 (marker file), else runs the row."""
    marker = Path(os.environ["CAMPAIGN_TEST_MARKER"])
    if row.index == 1 and not marker.exists():
        marker.write_text("killed")
        os.kill(os.getpid(), signal.SIGKILL)
    return run_row(row)


def always_die_on_row_0(row):
    """Kills its worker on row 0 every time."""
    if row.index == 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return run_row(row)


def sleep_on_row_0(row):
    """Row 0 hangs past any timeout."""
    if row.index == 0:
        time.sleep(600)
    return run_row(row)


TWO_RUNS = """
[campaign]
name = "two"
seconds = 1.0
timeout_s = TIMEOUT
[axes]
seed = [0, 1]
"""


def test_killed_worker_is_retried_on_a_fresh_worker_and_no_row_is_lost(tmp_path, monkeypatch):
    monkeypatch.setenv("CAMPAIGN_TEST_MARKER", str(tmp_path / "marker"))
    spec = load_spec(_write_spec(tmp_path, TWO_RUNS.replace("TIMEOUT", "120")))
    report = run_campaign(spec, tmp_path / "out", LocalBackend(2, die_once_then_run),
                          quiet=True)
    assert (tmp_path / "marker").exists()
    assert report.statuses == {"ok": 2}
    rows = ResultStore.open(tmp_path / "out").read().to_pylist()
    assert [(r["index"], r["status"], r["attempts"]) for r in rows] == [(0, "ok", 1),
                                                                        (1, "ok", 2)]


def test_worker_dying_every_time_becomes_an_error_row_after_the_retries(tmp_path):
    spec = load_spec(_write_spec(tmp_path, TWO_RUNS.replace("TIMEOUT", "120")))
    report = run_campaign(spec, tmp_path / "out", LocalBackend(1, always_die_on_row_0),
                          retries=1, quiet=True)
    assert report.statuses == {"error": 1, "ok": 1}
    row0 = ResultStore.open(tmp_path / "out").read().to_pylist()[0]
    assert (row0["status"], row0["attempts"]) == ("error", 2)
    assert "worker died" in row0["error"] and "-9" in row0["error"]
    assert row0["fell"] is None  # no metrics for a run that did not finish


def test_run_past_the_timeout_is_a_timeout_row_and_the_others_finish(tmp_path):
    spec = load_spec(_write_spec(tmp_path, TWO_RUNS.replace("TIMEOUT", "8")))
    t0 = time.monotonic()
    report = run_campaign(spec, tmp_path / "out", LocalBackend(2, sleep_on_row_0), quiet=True)
    assert time.monotonic() - t0 < 60
    assert report.statuses == {"timeout": 1, "ok": 1}
    rows = ResultStore.open(tmp_path / "out").read().to_pylist()
    assert rows[0]["status"] == "timeout" and "8 s" in rows[0]["error"]
    assert rows[1]["status"] == "ok"


def test_failing_run_is_an_error_row_with_the_exception():
    from proprio_safe.campaign.spec import RunRow

    row = RunRow(0, "r0", {"scene": "nosuch_scene"},
                 {"experiment": "walk", "seconds": 1.0, "config": {}, "templates": {}})
    result = run_row(row)
    assert result["status"] == "error" and "nosuch_scene" in result["error"]


def test_a_stairs_row_is_the_stairs_walk_with_its_configuration_and_counters():
    from proprio_safe.experiments.stairs import run_stairs

    spec = parse_spec({"campaign": {"experiment": "stairs"},
                       "fixed": {"stairs.steps": 2, "stairs.direction": "up"},
                       "axes": {"seed": [3]}}, source="stairs.toml")
    (row,) = expand(spec)
    result = run_row(row)
    assert result["status"] == "ok", result["error"]
    # the same walk as run_stairs with the stairs' own configuration (its swing clearance)
    direct = run_stairs("up", 0.10, 3, steps=2, cbf=True)
    assert (result["fell"], result["reached"], result["scuffs"]) == (
        direct["fell"], direct["reached"], direct["scuffs"])
    assert result["final_x"] == direct["final_position"][0]
    assert result["reached"] and result["step_touchdowns"] >= 2, result
    assert "mean_vx" not in result  # walk metrics do not apply: null in the table


def test_a_stairs_campaign_counts_success_as_reaching_the_far_level(tmp_path):
    spec = parse_spec({"campaign": {"experiment": "stairs", "name": "stairs_small"},
                       "fixed": {"stairs.steps": 2, "seed": 3},
                       "axes": {"stairs.direction": ["up", "down"]}}, source="stairs.toml")
    report = run_campaign(spec, tmp_path / "out", LocalBackend(2), quiet=True)
    assert report.statuses == {"ok": 2}
    res = load_results(tmp_path / "out")
    assert list(res.success()) == [r is True for r in res.columns["reached"]]
    text = summary_text(res)
    assert "by stairs.direction" in text and "success (finished on the far level)" in text


# ---- summary and CLI --------------------------------------------------------------------------
def test_summary_prints_success_rates_per_axis_and_plots(local_campaign, tmp_path, capsys):
    _, folder, _ = local_campaign
    res = load_results(folder)
    text = summary_text(res)
    assert "8 runs, 8 finished, 0 errors, 0 timeouts; success (finished, no fall) 100.0%" in text
    for axis in ("by scene.height", "by command.vx", "by seed"):
        assert axis in text
    assert "mean_vx" not in text  # a 1 s walk ends inside the 2 s settle: no velocity scored
    png = plot_summary(res, tmp_path / "s.png")
    assert png.stat().st_size > 10_000
    assert main(["campaign", "summary", str(folder), "--plot", str(tmp_path / "c.png"),
                 "--metric", "final_x"]) == 0
    out = capsys.readouterr().out
    assert "final_x" in out and (tmp_path / "c.png").is_file()


def test_cli_errors_name_the_argument_or_the_missing_extra(tmp_path, capsys, monkeypatch):
    assert main(["campaign", "summary"]) == 2
    assert "expected the campaign folder" in capsys.readouterr().err
    assert main(["campaign", "summary", str(tmp_path)]) == 2
    assert "not a campaign folder" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow -> ImportError
    assert main(["campaign", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err
    assert "'pyarrow'" in err and "proprio_safe[campaign]" in err
