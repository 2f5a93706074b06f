"""The viewer's follow camera: MuJoCo's tracking camera on the Go1 trunk.

A tracking camera keeps its distance, azimuth and elevation and moves its look-at point with
the tracked body, so it follows the walking robot while the user can still orbit and zoom with
the mouse.
"""

from __future__ import annotations

import mujoco

#: Distance (m), azimuth (deg, 0 = looking along +x) and elevation (deg, negative = from above):
#: from behind-left and above, so the map tiles ahead of the robot are visible.
FOLLOW_DISTANCE_M = 2.6
FOLLOW_AZIMUTH_DEG = 25.0
FOLLOW_ELEVATION_DEG = -30.0


def follow(camera: mujoco.MjvCamera, trunk_body: int, *, yaw_deg: float = 0.0) -> None:
    """Makes ``camera`` a tracking camera on body ``trunk_body``, behind a robot heading
    ``yaw_deg`` (deg, world frame)."""
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = int(trunk_body)
    camera.fixedcamid = -1
    camera.distance = FOLLOW_DISTANCE_M
    camera.azimuth = yaw_deg + FOLLOW_AZIMUTH_DEG
    camera.elevation = FOLLOW_ELEVATION_DEG
