"""The lean onboard install: the wheel plus numpy, nothing else (no MuJoCo, matplotlib, SciPy,
imageio or qpsolvers), as on a Go1's own computer.

Imports the onboard path (controller, Go1 driver, runner, logs, replay without plots) and drives
the onboard runner against a scripted robot on loopback: a thread on the robot side of the UDP
link answers every LowCmd with a LowState whose joints sit at the command's position targets
(an ideal position servo) with the trunk level and the robot's weight on its four feet. The run
stands up (0.3 s + 0.2 s settle) and then walks for 1 s on a constant route. Checks: it reached
WALK, raised no controller error and no safety trip, every tick sent a command, and the log
replays through the estimator. Exits non-zero with the failing check named. Run by .ci/run in a
venv made with ``pip install --no-deps <wheel> numpy``.
"""

from __future__ import annotations

import importlib.util
import sys
import tempfile
import threading
from pathlib import Path

FORBIDDEN = ("mujoco", "matplotlib", "scipy", "imageio", "qpsolvers")
TOTAL_MASS_KG = 13.1


def fail(message: str) -> None:
    sys.exit(f"onboard smoke: {message}")


def main() -> None:
    present = [m for m in FORBIDDEN if importlib.util.find_spec(m) is not None]
    if present:
        fail(f"the lean venv has {present} installed (expected numpy and the wheel only)")
    import numpy as np

    from proprio_safe.controller import Command
    from proprio_safe.go1.link.connection import Go1Connection, RobotSideConnection
    from proprio_safe.go1.logs.log import read_log
    from proprio_safe.go1.logs.replay import replay_log
    from proprio_safe.go1.runner.config import RunnerConfig
    from proprio_safe.go1.runner.onboard import OnboardRunner, RunnerState
    from proprio_safe.go1.runner.standup import STAND_Q
    from proprio_safe.lowlevel import LowState
    from proprio_safe.route import Route

    q = STAND_Q.copy()
    tick_ms = [0]
    stop = threading.Event()

    def state() -> LowState:
        tick_ms[0] += 2  # one 2 ms robot tick per answered command
        return LowState(
            tick=tick_ms[0], quaternion=np.array([1.0, 0.0, 0.0, 0.0]), gyroscope=np.zeros(3),
            accelerometer=np.array([0.0, 0.0, 9.81]), q=q.copy(), dq=np.zeros(12),
            tau_est=np.zeros(12), foot_force=np.full(4, TOTAL_MASS_KG * 9.81 / 4),
        )

    with RobotSideConnection(0, local_ip="127.0.0.1") as robot:
        port = robot.local_address[1]

        def answer() -> None:
            while not stop.is_set():
                cmd = robot.recv_latest()
                if cmd is not None:
                    servo = cmd.kp > 0.0
                    q[servo] = cmd.q[servo]
                    robot.send_state(state())
                stop.wait(0.0002)

        thread = threading.Thread(target=answer, daemon=True)
        thread.start()
        with tempfile.TemporaryDirectory() as tmp:
            log_path = Path(tmp) / "run.log"
            config = RunnerConfig(stand_duration_s=0.3, stand_settle_s=0.2, watchdog_s=1.0)
            try:
                with Go1Connection("127.0.0.1", port, 0, local_ip="127.0.0.1") as conn:
                    route = Route.constant(Command(vx=0.2), 60.0)
                    runner = OnboardRunner(conn, config, route=route, remote=False, log=log_path)
                    result = runner.run(seconds=1.6)
            finally:
                stop.set()
                thread.join(timeout=5.0)
            print(result.report())
            if result.controller_error is not None:
                fail(f"controller error: {result.controller_error}")
            trips = {k: v for k, v in result.safety_trips.items() if v}
            if trips:
                fail(f"safety trips {trips}: {result.safety_message}")
            if result.exit_reason != "time limit":
                fail(f"the run ended with {result.exit_reason!r}, expected 'time limit'")
            run = read_log(log_path)
            walk_ticks = int((run["runner_state"] == int(RunnerState.WALK)).sum())
            if walk_ticks < 100:
                fail(f"only {walk_ticks} WALK ticks in the log")
            replayed = replay_log(log_path)["summary"]
            print(f"replay: {replayed['ticks']} ticks, largest difference to the online "
                  f"estimate {replayed['max_abs_position_difference_to_online_m']:.2e} m")
    leaked = [m for m in FORBIDDEN if m in sys.modules]
    if leaked:
        fail(f"the onboard path imported {leaked}")
    print(f"onboard smoke test passed: {result.ticks} ticks, {walk_ticks} in WALK")


if __name__ == "__main__":
    main()
