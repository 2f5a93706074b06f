"""The viewer's text HUD: what the controller does and believes, as two text columns.

Pure functions of the command, the controller's status and a few loop figures, so the text is
testable without a window (the viewer shows it with ``Handle.set_texts``, the recorder draws it
into the frames).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional

from .keys import KEY_HELP


@dataclass(frozen=True)
class LoopFigures:
    """Figures of the viewer loop shown on the HUD.

    Attributes:
        sim_time_s: simulated time, s.
        realtime_factor: simulated over wall time of the last second (1 = real time).
        speed: the asked speed (simulated s per wall s).
        paused: the simulation is frozen.
        cbf: the CBF rows are on.
        fell: the robot has fallen (the loop pauses; Backspace resets).
        state_source: ``estimate`` or ``truth``.
    """

    sim_time_s: float
    realtime_factor: float
    speed: float
    paused: bool
    cbf: bool
    fell: bool
    state_source: str


def _num(v: Optional[float], fmt: str, unit: str = "") -> str:
    if v is None or not math.isfinite(v):
        return "-"
    return f"{v:{fmt}}{unit}"


def hud_lines(
    command: Any,
    status: Mapping[str, Any],
    loop: LoopFigures,
    true_velocity_body: Optional[tuple[float, float, float]] = None,
) -> list[tuple[str, str]]:
    """(label, value) rows: command, estimated (and true) velocity, gait, MPC solve time,
    relaxed solves, hazard distance, loop state.

    Args:
        command: the :class:`~proprio_safe.controller.Command` sent.
        status: :meth:`Controller.status` of the last tick.
        loop: the loop's figures.
        true_velocity_body: the simulator's body-frame (vx, vy, wz), m/s, m/s, rad/s.
    """
    v = status["estimate_velocity"]
    yaw = float(status["rpy"][2])
    c, s = math.cos(yaw), math.sin(yaw)
    vx_b, vy_b = c * v[0] + s * v[1], -s * v[0] + c * v[1]
    hz = status.get("hazard")
    state = "FELL (Backspace resets)" if loop.fell else ("paused" if loop.paused else "running")
    rows = [
        ("command", f"vx {command.vx:+.2f}  vy {command.vy:+.2f} m/s  wz {command.yaw_rate:+.2f}"
                    " rad/s"),
        ("velocity (est.)", f"vx {vx_b:+.2f}  vy {vy_b:+.2f} m/s (body)"),
    ]
    if true_velocity_body is not None:
        tv = true_velocity_body
        rows.append(("velocity (true)", f"vx {tv[0]:+.2f}  vy {tv[1]:+.2f} m/s  wz {tv[2]:+.2f}"))
    rows += [
        ("gait", f"{command.gait}  body height {command.body_height:.2f} m"),
        ("MPC solve", _num(1e3 * float(status["last_solve_time_s"]), ".2f", " ms")
         + f"  ({status['last_mpc_status']})"),
        ("relaxed solves", f"{int(status['qp_relaxed_count'])}"),
        ("hazard", "none" if hz is None else f"{float(hz['distance']):.2f} m ahead"),
        ("CBFs", "on" if loop.cbf else "OFF"),
        ("state source", loop.state_source),
        ("time", f"{loop.sim_time_s:.1f} s  x{_num(loop.realtime_factor, '.2f')} "
                 f"(asked x{loop.speed:g})  {state}"),
    ]
    return rows


def hud_text(rows: list[tuple[str, str]]) -> tuple[str, str]:
    """The two text columns (labels, values) of ``rows``."""
    return "\n".join(r[0] for r in rows), "\n".join(r[1] for r in rows)


def help_text() -> tuple[str, str]:
    """The two text columns of the key help (keys, actions)."""
    return "\n".join(k for k, _ in KEY_HELP), "\n".join(a for _, a in KEY_HELP)
