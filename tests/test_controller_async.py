"""The MPC off the tick: configuration keys, the deterministic latency mode, and a closed-loop
walk with the MPC solved on the controller's solver thread and applied 3 ticks late."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from proprio_safe.config import ConfigError, ControllerConfig, config_from_dict, load_config
from proprio_safe.controller import Command, Controller, latency_ticks_for
from proprio_safe.experiments.walk import run_walk
from proprio_safe.sim import Go1Sim


def _mode(execution: str, latency_ticks: int | None) -> ControllerConfig:
    cfg = ControllerConfig()
    return dataclasses.replace(
        cfg, mpc=dataclasses.replace(cfg.mpc, execution=execution, latency_ticks=latency_ticks)
    )


def test_defaults_are_sync_without_latency():
    cfg = ControllerConfig()
    assert (cfg.mpc.execution, cfg.mpc.latency_ticks) == ("sync", None)
    status = Controller(cfg).status()
    assert (status.mpc_execution, status.mpc_latency_ticks) == ("sync", None)


def test_execution_keys_round_trip_from_toml(tmp_path):
    p = tmp_path / "async.toml"
    p.write_text('[mpc]\nexecution = "async"\nlatency_ticks = 3\n')
    cfg = load_config(p)
    assert (cfg.mpc.execution, cfg.mpc.latency_ticks) == ("async", 3)
    assert config_from_dict(cfg.to_dict()) == cfg
    status = Controller(cfg).status()
    assert (status.mpc_execution, status.mpc_latency_ticks) == ("async", 3)
    # Leaving latency_ticks out keeps None (real time).
    p.write_text('[mpc]\nexecution = "async"\n')
    assert load_config(p).mpc.latency_ticks is None


@pytest.mark.parametrize(
    "mpc, needle",
    [
        ({"execution": "fast"}, r'mpc\.execution: "fast" is not one of sync, async'),
        ({"latency_ticks": -1}, r"mpc\.latency_ticks: value -1 is outside \[0, inf\]"),
        ({"latency_ticks": 171}, r"mpc\.latency_ticks: value 171 is outside .* \[0, 170\]"),
        ({"latency_ticks": 2.5}, r"mpc\.latency_ticks: expected an integer"),
    ],
)
def test_bad_execution_values_raise_config_error_naming_the_key(mpc, needle):
    with pytest.raises(ConfigError, match=needle):
        config_from_dict({"mpc": mpc})


def test_the_core_rejects_bad_execution_values_naming_the_key():
    from proprio_safe import _core

    with pytest.raises(ValueError, match=r"mpc\.execution: \"fast\""):
        _core.Controller({"mpc": {"execution": "fast"}})
    with pytest.raises(ValueError, match=r"mpc\.latency_ticks"):
        _core.Controller({"mpc": {"latency_ticks": 500}})


def test_latency_ticks_for_rounds_a_solve_time_up_to_whole_ticks():
    assert latency_ticks_for(0.0065) == 4
    assert latency_ticks_for(0.006) == 3
    assert latency_ticks_for(0.0) == 0
    assert latency_ticks_for(0.0101, dt=0.005) == 3
    for bad in (-0.001, math.nan):
        with pytest.raises(ValueError, match="solve_time_s"):
            latency_ticks_for(bad)


def _motor_commands(cfg: ControllerConfig, ticks: int) -> np.ndarray:
    sim = Go1Sim("flat", seed=3)
    state = sim.reset()
    controller = Controller(cfg)
    controller.reset(state, position=sim.truth().base_pos)
    out = []
    for _ in range(ticks):
        m = controller.step(state, Command(vx=0.3))
        out.append(np.concatenate([m.tau, m.q, m.dq, m.kp, m.kd]))
        state = sim.step(m)
    return np.array(out)


def test_async_with_latency_gives_identical_motor_commands_for_identical_inputs():
    # Closed loop in the seeded simulator: identical runs unless thread timing leaks in.
    cfg = _mode("async", 3)
    a = _motor_commands(cfg, 400)
    b = _motor_commands(cfg, 400)
    assert np.array_equal(a, b)
    assert np.array_equal(a, _motor_commands(_mode("sync", 3), 400))


def test_async_status_reports_the_execution_counters():
    cfg = _mode("async", 3)
    sim = Go1Sim("flat", seed=3)
    state = sim.reset()
    controller = Controller(cfg)
    controller.reset(state, position=sim.truth().base_pos)
    for _ in range(100):
        state = sim.step(controller.step(state, Command(vx=0.3)))
    st = controller.status()
    assert st.mpc_problems == st.mpc_solves >= 12
    assert st.mpc_dropped_problems == 0
    # The first 3 ticks have no solution yet (equal load); later ticks apply a solution at
    # least 3 ticks old, never one past its horizon.
    assert st.mpc_fallback_count >= 3
    assert st.mpc_stale_count == 0
    assert 3 * 0.002 - 1e-12 <= st.mpc_solution_age_s < 0.034


def test_trots_on_estimates_with_the_mpc_on_its_thread_three_ticks_late():
    result = run_walk(
        "flat", command=Command(vx=0.4), seconds=6.0, config=_mode("async", 3), seed=0
    )
    assert not result["fell"]
    assert abs(result["mean_velocity"]["vx"] - 0.4) <= 0.05, result["mean_velocity"]
