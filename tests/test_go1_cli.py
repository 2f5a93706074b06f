"""`proprio-safe go1 emulate` and `proprio-safe go1 run` wired together on loopback: a dry run
against the emulator process writes a log and a JSON result, and exits 0 at the time limit."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np

from proprio_safe.cli import build_parser, main
from proprio_safe.cli.go1 import runner_overrides
from proprio_safe.go1.logs.log import read_log
from proprio_safe.go1.runner.onboard import SENT_DAMPING


def served_port(banner: str) -> int:
    """The port in the emulator's first line, "Go1 emulator on udp://HOST:PORT ..."."""
    return int(banner.split("udp://", 1)[1].split()[0].rsplit(":", 1)[1])


def log_sent(tmp_path) -> int:
    return int(read_log(tmp_path / "run.log")["meta"]["records"])


def test_go1_commands_parse_with_the_documented_defaults():
    args = build_parser().parse_args(["go1", "run", "--robot-ip", "192.168.123.10"])
    assert (args.robot_port, args.local_port, args.dry_run, args.seconds) == (8007, 8080, False,
                                                                            None)
    assert runner_overrides(args) == {}  # the configuration (default async MPC) decides
    args = build_parser().parse_args(["go1", "run", "--robot-ip", "127.0.0.1", "--mpc", "sync",
                                      "--rt-priority", "10", "--cpu", "1"])
    assert runner_overrides(args) == {"mpc_execution": "sync", "rt_priority": 10, "cpu": 1}
    args = build_parser().parse_args(["go1", "emulate", "--scene", "ramp10", "--seconds", "2"])
    assert (args.scene, args.port, args.seconds, args.host) == ("ramp10", 8007, 2.0, "127.0.0.1")


def test_dry_run_against_the_emulator_process_writes_log_and_json(tmp_path):
    emulator = subprocess.Popen(
        [sys.executable, "-m", "proprio_safe.cli", "go1", "emulate", "--port", "0",
         "--seconds", "20", "--log", str(tmp_path / "emu.log")],
        stdout=subprocess.PIPE, text=True,
    )
    try:
        assert emulator.stdout is not None
        banner = emulator.stdout.readline()  # printed once the socket is bound
        assert banner.startswith("Go1 emulator on udp://127.0.0.1:")
        port = served_port(banner)
        code = main(["go1", "run", "--robot-ip", "127.0.0.1", "--robot-port", str(port),
                     "--local-port", "0", "--dry-run", "--seconds", "0.5", "--no-remote",
                     "--log", str(tmp_path / "run.log"), "--json", str(tmp_path / "run.json")])
        time.sleep(0.2)  # lets the emulator (real time, 2 ms ticks) take the last commands
    finally:
        emulator.terminate()  # SIGTERM: the emulator stops like on Ctrl-C
        out, _ = emulator.communicate(timeout=20)
    assert code == 0 and emulator.returncode == 0
    assert json.loads(out[out.index("{"):])["commands_received"] == log_sent(tmp_path)
    assert read_log(tmp_path / "emu.log")["meta"]["complete"]
    result = json.loads((tmp_path / "run.json").read_text())
    assert result["exit_reason"] == "time limit" and result["dry_run"]
    assert result["counters"]["accepted"] > 100
    log = read_log(tmp_path / "run.log")
    assert log["meta"]["metadata"]["robot_ip"] == "127.0.0.1"
    np.testing.assert_array_equal(log["sent"], SENT_DAMPING)
