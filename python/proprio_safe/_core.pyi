"""Type stubs of the Rust extension module ``proprio_safe._core``."""

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

def foot_position(leg: int, q: ArrayLike) -> NDArray[np.float64]:
    """Foot-centre position of one leg in the trunk frame, m, shape (3,).

    ``leg`` is the SDK leg index (0 FR, 1 FL, 2 RR, 3 RL); ``q`` the joint angles (hip, thigh,
    calf) in rad, 3 finite values. The position is relative to the trunk origin, x forward, y left.
    Raises ValueError naming ``leg`` or ``q`` on bad input.
    """

def foot_jacobian(leg: int, q: ArrayLike) -> NDArray[np.float64]:
    """Jacobian d(foot position)/dq of one leg in the trunk frame, m/rad, shape (3, 3).

    Column j belongs to joint j (hip, thigh, calf). Same inputs as :func:`foot_position`.
    """

def inverse_kinematics(leg: int, p: ArrayLike) -> NDArray[np.float64]:
    """Joint angles (hip, thigh, calf) in rad that put the foot centre of ``leg`` at ``p``.

    ``p`` is in the trunk frame, m. Branch: foot below the hip, knee bent backwards (calf < 0).
    Raises ValueError naming the leg's target if it is out of reach (closer to the hip axis than
    0.08 m, or a thigh-joint-to-foot distance outside the URDF knee range, about 0.069-0.385 m).
    Hip and thigh joint limits are not checked.
    """

def composite_inertia(
    q: ArrayLike,
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Whole-robot mass properties from the URDF link data at one joint configuration.

    ``q``: 12 joint angles in SDK order (FR, FL, RR, RL; hip, thigh, calf each), rad.
    Returns ``(mass, com, inertia)``: total mass in kg (13.100), the centre of mass in the trunk
    frame relative to the trunk origin in m, shape (3,), and the inertia about that centre of mass
    in trunk axes in kg m^2, shape (3, 3). Includes trunk, IMU link, hips, thighs, calves, feet and
    the 12 rotors.
    """
