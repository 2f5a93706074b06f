"""The viewer's session without a window: keys drive the simulated robot."""

from __future__ import annotations

import numpy as np

from proprio_safe.config import ControllerConfig
from proprio_safe.sim.scene import load_scene
from proprio_safe.viewer import keys as kb
from proprio_safe.viewer.session import Session


def test_keys_walk_the_robot_forward_toggle_the_cbfs_and_reset_it():
    s = Session(load_scene("flat"), ControllerConfig())
    s.press(kb.KEY_1 + 1)  # trot
    for _ in range(3):
        s.press(kb.KEY_UP)  # 0.3 m/s
    for _ in range(1500):  # 3 s
        s.step()
    assert not s.fell
    assert s.true_position()[0] > 0.4
    assert s.controller.config.safety.global_cbf
    s.press(kb.KEY_B)
    assert not s.teleop.cbf and not s.teleop.cbf_changed
    assert not s.controller.config.safety.global_cbf and not s.controller.config.safety.local_cbf
    for _ in range(250):  # the rebuilt controller keeps it walking
        s.step()
    assert not s.fell
    s.press(kb.KEY_BACKSPACE)
    assert np.allclose(s.true_position()[:2], load_scene("flat").spawn[:2], atol=1e-6)
    assert s.teleop.command.vx == 0.0 and not s.teleop.cbf  # the CBF switch is kept


def test_space_freezes_the_session():
    s = Session(load_scene("flat"), ControllerConfig())
    s.press(kb.KEY_SPACE)
    assert not s.running
