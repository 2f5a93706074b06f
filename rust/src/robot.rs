//! Unitree Go1 constants and leg kinematics.
//!
//! Frames: the trunk frame has its origin at the trunk link origin (the menagerie `imu` site),
//! x forward, y left, z up. Every position returned here is in the trunk frame and relative to
//! the trunk origin. Joint order within a leg is hip (abduction, axis +x), thigh (axis +y),
//! calf (knee, axis +y); all angles are 0 with the leg straight down.
//!
//! Sources of the numbers: docs/go1_facts.md (URDF `unitree_ros go1_description`
//! const.xacro / leg.xacro, and the Unitree SDK `go1_const.h`).

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};

/// Number of legs.
pub const NUM_LEGS: usize = 4;
/// Number of motors per leg (hip, thigh, calf).
pub const JOINTS_PER_LEG: usize = 3;
/// Number of motors of the robot.
pub const NUM_JOINTS: usize = NUM_LEGS * JOINTS_PER_LEG;

/// A leg, in the Go1 SDK order (FR, FL, RR, RL = 0..3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Leg {
    /// Front right.
    FR = 0,
    /// Front left.
    FL = 1,
    /// Rear right.
    RR = 2,
    /// Rear left.
    RL = 3,
}

impl Leg {
    /// All legs in SDK order.
    pub const ALL: [Leg; NUM_LEGS] = [Leg::FR, Leg::FL, Leg::RR, Leg::RL];

    /// Index 0..3 in SDK order (motor `3 * index + j`).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// +1 for left legs, -1 for right legs.
    pub const fn side_sign(self) -> f64 {
        match self {
            Leg::FL | Leg::RL => 1.0,
            Leg::FR | Leg::RR => -1.0,
        }
    }

    /// +1 for front legs, -1 for hind legs.
    pub const fn front_sign(self) -> f64 {
        match self {
            Leg::FR | Leg::FL => 1.0,
            Leg::RR | Leg::RL => -1.0,
        }
    }

    /// Short name ("FR", "FL", "RR", "RL").
    pub const fn name(self) -> &'static str {
        match self {
            Leg::FR => "FR",
            Leg::FL => "FL",
            Leg::RR => "RR",
            Leg::RL => "RL",
        }
    }

    /// Leg from its SDK index; fails for `index > 3`.
    pub fn from_index(index: usize) -> Result<Leg> {
        Leg::ALL.get(index).copied().ok_or(Error::OutOfRange {
            field: "leg",
            value: index as f64,
            min: 0.0,
            max: (NUM_LEGS - 1) as f64,
        })
    }
}

/// Motor names in SDK order, as the menagerie actuators are named (leg, then hip/thigh/calf).
pub const JOINT_NAMES: [[&str; JOINTS_PER_LEG]; NUM_LEGS] = [
    ["FR_hip", "FR_thigh", "FR_calf"],
    ["FL_hip", "FL_thigh", "FL_calf"],
    ["RR_hip", "RR_thigh", "RR_calf"],
    ["RL_hip", "RL_thigh", "RL_calf"],
];

// ---------------------------------------------------------------------------------------------
// Geometry (docs/go1_facts.md, "Kinematics")
// ---------------------------------------------------------------------------------------------

/// |x| of the hip (abduction) joint in the trunk frame, m.
pub const HIP_OFFSET_X: f64 = 0.1881;
/// |y| of the hip (abduction) joint in the trunk frame, m.
pub const HIP_OFFSET_Y: f64 = 0.04675;
/// Length of the abduction link: |y| of the thigh joint in the hip frame, m (signed per side).
pub const ABDUCTION_LENGTH: f64 = 0.08;
/// Thigh length: calf joint at (0, 0, -THIGH_LENGTH) in the thigh frame, m.
pub const THIGH_LENGTH: f64 = 0.213;
/// Calf length: foot centre at (0, 0, -CALF_LENGTH) in the calf frame, m.
pub const CALF_LENGTH: f64 = 0.213;
/// Foot sphere radius of the URDF collision model, m (menagerie uses 0.023).
pub const FOOT_RADIUS: f64 = 0.02;

/// Hip (abduction) joint position of `leg` in the trunk frame, m.
pub fn hip_offset(leg: Leg) -> Vector3<f64> {
    Vector3::new(
        leg.front_sign() * HIP_OFFSET_X,
        leg.side_sign() * HIP_OFFSET_Y,
        0.0,
    )
}

/// Signed abduction length of `leg`: +0.08 m for left legs, -0.08 m for right legs.
pub fn abduction_offset(leg: Leg) -> f64 {
    leg.side_sign() * ABDUCTION_LENGTH
}

/// The thigh-joint position at zero hip angle: hip offset plus the abduction link,
/// (+-0.1881, +-0.12675, 0) m. The foot of a vertical leg lies directly below it.
pub fn nominal_foot_anchor(leg: Leg) -> Vector3<f64> {
    hip_offset(leg) + Vector3::new(0.0, abduction_offset(leg), 0.0)
}

// ---------------------------------------------------------------------------------------------
// Limits (docs/go1_facts.md, "Joint limits, torques and velocities")
// ---------------------------------------------------------------------------------------------

/// Per-joint position limits (hip, thigh, calf), rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower bounds (hip, thigh, calf), rad, as written for the left legs.
    pub min: [f64; JOINTS_PER_LEG],
    /// Upper bounds (hip, thigh, calf), rad, as written for the left legs.
    pub max: [f64; JOINTS_PER_LEG],
}

/// URDF (= menagerie) joint ranges.
pub const URDF_JOINT_LIMITS: JointLimits = JointLimits {
    min: [-0.863, -0.686, -2.818],
    max: [0.863, 4.501, -0.888],
};

/// Unitree SDK `Safety::PositionLimit` / `go1_const.h` ranges (what the SDK clamps commands to).
pub const SDK_JOINT_LIMITS: JointLimits = JointLimits {
    min: [-1.047, -0.663, -2.721],
    max: [1.047, 2.966, -0.837],
};

/// Motor torque limits (hip, thigh, calf), N m (URDF effort = menagerie forcerange).
pub const TORQUE_LIMITS: [f64; JOINTS_PER_LEG] = [23.7, 23.7, 35.55];

/// Joint velocity limits (hip, thigh, calf), rad/s (URDF).
pub const VELOCITY_LIMITS: [f64; JOINTS_PER_LEG] = [30.1, 30.1, 20.06];

impl JointLimits {
    /// Bounds of `leg`: right legs use the mirrored hip range [-max, -min] (as the URDF and the
    /// SDK write it; both hip ranges are symmetric, so the numbers are the same).
    pub fn for_leg(&self, leg: Leg) -> ([f64; JOINTS_PER_LEG], [f64; JOINTS_PER_LEG]) {
        let mut lo = self.min;
        let mut hi = self.max;
        if leg.side_sign() < 0.0 {
            lo[0] = -self.max[0];
            hi[0] = -self.min[0];
        }
        (lo, hi)
    }

    /// True if every angle of `q` lies in the range shrunk by `margin` rad on both sides.
    pub fn contains(&self, leg: Leg, q: &Vector3<f64>, margin: f64) -> bool {
        let (lo, hi) = self.for_leg(leg);
        (0..JOINTS_PER_LEG).all(|j| q[j] >= lo[j] + margin && q[j] <= hi[j] - margin)
    }

    /// Fails with `OutOfRange` naming the first joint of `leg` outside its range.
    pub fn check(&self, leg: Leg, q: &Vector3<f64>) -> Result<()> {
        let (lo, hi) = self.for_leg(leg);
        for j in 0..JOINTS_PER_LEG {
            if !(q[j] >= lo[j] && q[j] <= hi[j]) {
                return Err(Error::OutOfRange {
                    field: JOINT_NAMES[leg.index()][j],
                    value: q[j],
                    min: lo[j],
                    max: hi[j],
                });
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Forward kinematics
// ---------------------------------------------------------------------------------------------

/// Foot position in the abducted leg plane before the hip rotation: (x, z) with the thigh and
/// calf contributions. y is the signed abduction length.
fn sagittal_foot(q1: f64, q2: f64) -> (f64, f64) {
    let (s1, c1) = q1.sin_cos();
    let (s12, c12) = (q1 + q2).sin_cos();
    (
        -THIGH_LENGTH * s1 - CALF_LENGTH * s12,
        -THIGH_LENGTH * c1 - CALF_LENGTH * c12,
    )
}

/// Foot centre of `leg` in the trunk frame for joint angles `q` = (hip, thigh, calf), m.
///
/// Pure math on the hot path: non-finite angles give a non-finite result (check inputs at the
/// boundary).
pub fn foot_position(leg: Leg, q: &Vector3<f64>) -> Vector3<f64> {
    let (x, z) = sagittal_foot(q[1], q[2]);
    let y = abduction_offset(leg);
    let (s0, c0) = q[0].sin_cos();
    hip_offset(leg) + Vector3::new(x, c0 * y - s0 * z, s0 * y + c0 * z)
}

/// Jacobian d(foot_position)/dq of `leg` at `q`, trunk frame, m/rad. Column j belongs to joint j.
pub fn foot_jacobian(leg: Leg, q: &Vector3<f64>) -> Matrix3<f64> {
    let (x, z) = sagittal_foot(q[1], q[2]);
    let y = abduction_offset(leg);
    let (s0, c0) = q[0].sin_cos();
    let (s12, c12) = (q[1] + q[2]).sin_cos();
    // Calf-only part of the sagittal derivative.
    let dx2 = -CALF_LENGTH * c12;
    let dz2 = CALF_LENGTH * s12;
    // d(x, z)/dq1 = (z, -x): the whole sagittal chain rotates about the thigh axis.
    Matrix3::new(
        0.0,
        z,
        dx2,
        -s0 * y - c0 * z,
        s0 * x,
        -s0 * dz2,
        c0 * y - s0 * z,
        -c0 * x,
        c0 * dz2,
    )
}

/// Angular velocity of the calf (and the foot sphere fixed to it) relative to the trunk, in the
/// trunk frame, rad/s: the hip turns about x, thigh and knee about the hip-rotated y axis.
pub fn calf_angular_velocity(q: &Vector3<f64>, dq: &Vector3<f64>) -> Vector3<f64> {
    let (s0, c0) = q[0].sin_cos();
    Vector3::x() * dq[0] + Vector3::new(0.0, c0, s0) * (dq[1] + dq[2])
}

/// Foot velocity of `leg` relative to the trunk, in the trunk frame: J(q) dq, m/s.
pub fn foot_velocity(leg: Leg, q: &Vector3<f64>, dq: &Vector3<f64>) -> Vector3<f64> {
    foot_jacobian(leg, q) * dq
}

// ---------------------------------------------------------------------------------------------
// Inverse kinematics
// ---------------------------------------------------------------------------------------------

/// Distance from the thigh joint to the foot centre for a knee angle `q2`, m.
fn thigh_to_foot_distance(q2: f64) -> f64 {
    (THIGH_LENGTH * THIGH_LENGTH
        + CALF_LENGTH * CALF_LENGTH
        + 2.0 * THIGH_LENGTH * CALF_LENGTH * q2.cos())
    .sqrt()
}

/// Reachable thigh-joint-to-foot distances (min, max), m, given by the URDF knee range
/// (calf -2.818 ... -0.888 rad): about (0.0687, 0.3847).
pub fn reach_range() -> (f64, f64) {
    (
        thigh_to_foot_distance(URDF_JOINT_LIMITS.min[2]),
        thigh_to_foot_distance(URDF_JOINT_LIMITS.max[2]),
    )
}

/// Field names of IK errors, per leg (errors must carry `&'static str`).
const IK_TARGET_FIELD: [&str; NUM_LEGS] = [
    "inverse_kinematics FR target",
    "inverse_kinematics FL target",
    "inverse_kinematics RR target",
    "inverse_kinematics RL target",
];
const IK_REACH_FIELD: [&str; NUM_LEGS] = [
    "inverse_kinematics FR target: thigh-joint-to-foot distance (m)",
    "inverse_kinematics FL target: thigh-joint-to-foot distance (m)",
    "inverse_kinematics RR target: thigh-joint-to-foot distance (m)",
    "inverse_kinematics RL target: thigh-joint-to-foot distance (m)",
];
const IK_LATERAL_FIELD: [&str; NUM_LEGS] = [
    "inverse_kinematics FR target: distance from the hip axis (m)",
    "inverse_kinematics FL target: distance from the hip axis (m)",
    "inverse_kinematics RR target: distance from the hip axis (m)",
    "inverse_kinematics RL target: distance from the hip axis (m)",
];

/// Wraps an angle into (-pi, pi].
fn wrap_pi(a: f64) -> f64 {
    let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI {
        w + std::f64::consts::TAU
    } else {
        w
    }
}

/// Hip angle that rotates the abducted leg-plane point (abduction, -l) onto the target's
/// (r_y, r_z) in the hip's yz plane.
fn hip_angle(leg: Leg, r_y: f64, r_z: f64, l: f64) -> f64 {
    wrap_pi(r_z.atan2(r_y) - (-l).atan2(abduction_offset(leg)))
}

/// Joint angles for hip angle `q0` and a reachable foot at (x forward, depth `l` >= 0) in the
/// abducted leg plane, relative to the thigh joint.
fn solve_angles(q0: f64, x: f64, l: f64) -> Vector3<f64> {
    // Knee (backward branch, q2 < 0): law of cosines on the thigh-calf triangle.
    let d2 = x * x + l * l;
    let c2 = ((d2 - THIGH_LENGTH * THIGH_LENGTH - CALF_LENGTH * CALF_LENGTH)
        / (2.0 * THIGH_LENGTH * CALF_LENGTH))
        .clamp(-1.0, 1.0);
    let q2 = -c2.acos();
    // Thigh: (-x, l) = R(q1 + phi) with tan(phi) = b / a.
    let a = THIGH_LENGTH + CALF_LENGTH * q2.cos();
    let b = CALF_LENGTH * q2.sin();
    let mut q1 = wrap_pi((-x).atan2(l) - b.atan2(a));
    // Pick the representative inside the URDF thigh range when one exists (range > pi).
    if q1 < URDF_JOINT_LIMITS.min[1] {
        q1 += std::f64::consts::TAU;
    }
    Vector3::new(q0, q1, q2)
}

/// Checks `p` is finite and returns it relative to the hip joint.
fn relative_to_hip(leg: Leg, p: &Vector3<f64>) -> Result<Vector3<f64>> {
    if let Some(&value) = p.iter().find(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            field: IK_TARGET_FIELD[leg.index()],
            value,
        });
    }
    Ok(p - hip_offset(leg))
}

/// Analytic inverse kinematics: joint angles (hip, thigh, calf) that put the foot centre of
/// `leg` at `p` (trunk frame, m).
///
/// Branch: the foot below the hip in the abducted leg plane and the knee bent backwards
/// (calf < 0), as the Go1 stands. The hip angle is returned in (-pi, pi]; the thigh angle in the
/// URDF range when the 2 pi representative allows it.
///
/// Errors: `NonFinite` for a non-finite target; `OutOfRange` if the target is closer to the hip
/// axis than the abduction length, or if its distance from the thigh joint lies outside
/// [`reach_range`] (the knee would leave its URDF range). Hip and thigh limits are not checked
/// here: use [`JointLimits::check`].
pub fn inverse_kinematics(leg: Leg, p: &Vector3<f64>) -> Result<Vector3<f64>> {
    let r = relative_to_hip(leg, p)?;
    let rho2 = r.y * r.y + r.z * r.z;
    let l1 = ABDUCTION_LENGTH;
    if rho2 < l1 * l1 {
        return Err(Error::OutOfRange {
            field: IK_LATERAL_FIELD[leg.index()],
            value: rho2.sqrt(),
            min: l1,
            max: f64::INFINITY,
        });
    }
    let l = (rho2 - l1 * l1).sqrt();
    let d = (r.x * r.x + l * l).sqrt();
    let (d_min, d_max) = reach_range();
    if !(d_min..=d_max).contains(&d) {
        return Err(Error::OutOfRange {
            field: IK_REACH_FIELD[leg.index()],
            value: d,
            min: d_min,
            max: d_max,
        });
    }
    Ok(solve_angles(hip_angle(leg, r.y, r.z, l), r.x, l))
}

/// Like [`inverse_kinematics`], but an unreachable target is first projected onto the reachable
/// workspace instead of failing, so that the result is always finite for a finite target.
///
/// Projection: a target closer to the hip axis than the abduction length is pushed radially out
/// to it in the hip's yz plane; then, in the abducted leg plane, the thigh-joint-to-foot vector
/// is scaled radially to the nearest end of [`reach_range`]. Returns the angles and `true` if
/// the target was projected. Errors only for a non-finite target.
pub fn inverse_kinematics_clamped(leg: Leg, p: &Vector3<f64>) -> Result<(Vector3<f64>, bool)> {
    let r = relative_to_hip(leg, p)?;
    let l1 = ABDUCTION_LENGTH;
    let mut clamped = false;
    let (mut r_y, mut r_z) = (r.y, r.z);
    let rho = r_y.hypot(r_z);
    if rho < l1 {
        clamped = true;
        if rho > 1e-12 {
            r_y *= l1 / rho;
            r_z *= l1 / rho;
        } else {
            // On the hip axis: take the direction of the vertical leg's abduction link.
            r_y = abduction_offset(leg);
            r_z = 0.0;
        }
    }
    let l = (r_y * r_y + r_z * r_z - l1 * l1).max(0.0).sqrt();
    // The hip angle depends only on the direction in the yz plane; the radial projection below
    // stays in the abducted leg plane, so it keeps this hip angle.
    let q0 = hip_angle(leg, r_y, r_z, l);
    let (mut x, mut l_plane) = (r.x, l);
    let d = x.hypot(l_plane);
    let (d_min, d_max) = reach_range();
    if d < d_min || d > d_max {
        clamped = true;
        let d_new = d.clamp(d_min, d_max);
        if d > 1e-12 {
            x *= d_new / d;
            l_plane *= d_new / d;
        } else {
            // At the thigh joint itself: project straight down the leg plane.
            x = 0.0;
            l_plane = d_new;
        }
    }
    Ok((solve_angles(q0, x, l_plane), clamped))
}

/// True if the foot of `leg` can be placed at `p` (trunk frame) with every joint at least
/// `margin` rad inside its URDF range (the knee range is the leg-length limit).
pub fn is_reachable(leg: Leg, p: &Vector3<f64>, margin: f64) -> bool {
    match inverse_kinematics(leg, p) {
        Ok(q) => URDF_JOINT_LIMITS.contains(leg, &q, margin),
        Err(_) => false,
    }
}

// ---------------------------------------------------------------------------------------------
// Mass properties (URDF values; docs/go1_facts.md, "Masses and inertias")
// ---------------------------------------------------------------------------------------------

/// Mass, centre of mass and inertia (about the CoM, link axes) of one rigid link.
#[derive(Debug, Clone, Copy)]
struct LinkInertial {
    mass: f64,
    com: [f64; 3],
    /// (ixx, iyy, izz, ixy, ixz, iyz).
    inertia: [f64; 6],
}

impl LinkInertial {
    fn tensor(&self) -> Matrix3<f64> {
        let [xx, yy, zz, xy, xz, yz] = self.inertia;
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
    }
}

const TRUNK: LinkInertial = LinkInertial {
    mass: 5.204,
    com: [0.0223, 0.002, -0.0005],
    inertia: [
        0.0168128557,
        0.063009565,
        0.0716547275,
        -0.0002296769,
        -0.0002945293,
        -4.18731e-05,
    ],
};
/// IMU link: a point mass at (-0.01592, -0.06659, -0.00617) in the trunk. The URDF's
/// 1e-4 kg m^2 inertia for a 1 g part is a placeholder and is left out.
const IMU_MASS: f64 = 0.001;
const IMU_POSITION: [f64; 3] = [-0.01592, -0.06659, -0.00617];
/// FL values; mirrored per leg in [`leg_link`].
const HIP: LinkInertial = LinkInertial {
    mass: 0.591,
    com: [-0.005657, -0.008752, -0.000102],
    inertia: [
        0.000334008405,
        0.000619101213,
        0.00040057614,
        -1.0826066e-05,
        1.290732e-06,
        1.643194e-06,
    ],
};
const THIGH: LinkInertial = LinkInertial {
    mass: 0.92,
    com: [-0.003342, -0.018054, -0.033451],
    inertia: [
        0.004431760472,
        0.004485671726,
        0.000740309489,
        5.7496807e-05,
        -0.000218457134,
        0.000572001265,
    ],
};
const CALF: LinkInertial = LinkInertial {
    mass: 0.135862,
    com: [0.006197, 0.001408, -0.116695],
    inertia: [
        0.001088793059,
        0.001100428748,
        2.4787446e-05,
        -2.55679e-07,
        7.117814e-06,
        2.077264e-06,
    ],
};
const FOOT: LinkInertial = LinkInertial {
    mass: 0.06,
    com: [0.0, 0.0, 0.0],
    inertia: [9.6e-06, 9.6e-06, 9.6e-06, 0.0, 0.0, 0.0],
};
const ROTOR_MASS: f64 = 0.089;
/// Hip rotor (axis x) and thigh/calf rotor (axis y) inertias, at the rotor frame origin.
const HIP_ROTOR: LinkInertial = LinkInertial {
    mass: ROTOR_MASS,
    com: [0.0, 0.0, 0.0],
    inertia: [0.000111842, 5.9647e-05, 5.9647e-05, 0.0, 0.0, 0.0],
};
const KNEE_ROTOR: LinkInertial = LinkInertial {
    mass: ROTOR_MASS,
    com: [0.0, 0.0, 0.0],
    inertia: [5.9647e-05, 0.000111842, 5.9647e-05, 0.0, 0.0, 0.0],
};
/// |x|, |y| of the hip rotor in the trunk frame; y of the thigh rotor in the hip frame and of the
/// calf rotor in the thigh frame (FL values, times the side sign for other legs).
const HIP_ROTOR_OFFSET: [f64; 2] = [0.11215, 0.04675];
const THIGH_ROTOR_Y_FL: f64 = -0.00015;
const CALF_ROTOR_Y_FL: f64 = -0.03235;

/// Mass of one leg including its three rotors and the foot, kg (URDF).
pub const LEG_MASS: f64 = HIP.mass + THIGH.mass + CALF.mass + FOOT.mass + 3.0 * ROTOR_MASS;
/// Whole-robot mass (URDF, including rotors, feet and the IMU link), kg: 13.100.
pub const TOTAL_MASS: f64 = TRUNK.mass + IMU_MASS + NUM_LEGS as f64 * LEG_MASS;

/// Which link of a leg, for the mirroring rules.
#[derive(Clone, Copy)]
enum LegLink {
    Hip,
    Thigh,
}

/// URDF mirroring (leg.xacro): right legs negate hip and thigh CoM y; hind legs negate hip CoM x;
/// hip ixy * side * front, hip ixz * front, hip iyz * side; thigh ixy and iyz * side.
fn leg_link(link: LegLink, leg: Leg) -> LinkInertial {
    let side = leg.side_sign();
    let front = leg.front_sign();
    let (base, sx, sxy, sxz, syz) = match link {
        LegLink::Hip => (HIP, front, side * front, front, side),
        LegLink::Thigh => (THIGH, 1.0, side, 1.0, side),
    };
    let [xx, yy, zz, xy, xz, yz] = base.inertia;
    LinkInertial {
        mass: base.mass,
        com: [base.com[0] * sx, base.com[1] * side, base.com[2]],
        inertia: [xx, yy, zz, xy * sxy, xz * sxz, yz * syz],
    }
}

/// Whole-robot mass properties at one joint configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompositeInertia {
    /// Total mass, kg.
    pub mass: f64,
    /// Whole-robot centre of mass in the trunk frame, relative to the trunk origin, m.
    pub com: Vector3<f64>,
    /// Rotational inertia about `com`, trunk axes, kg m^2.
    pub inertia: Matrix3<f64>,
}

/// Accumulates mass, first moment and inertia about the trunk origin.
struct Accumulator {
    mass: f64,
    moment: Vector3<f64>,
    inertia_origin: Matrix3<f64>,
}

impl Accumulator {
    /// Adds `link` whose frame sits at `origin` with orientation `rot` (trunk frame).
    fn add(&mut self, link: &LinkInertial, origin: &Vector3<f64>, rot: &Matrix3<f64>) {
        let c = origin + rot * Vector3::from(link.com);
        let m = link.mass;
        self.mass += m;
        self.moment += m * c;
        self.inertia_origin += rot * link.tensor() * rot.transpose()
            + m * (Matrix3::identity() * c.norm_squared() - c * c.transpose());
    }
}

/// Joint origins and link orientations of one leg in the trunk frame.
struct LegChain {
    p_hip: Vector3<f64>,
    r_hip: Matrix3<f64>,
    p_thigh: Vector3<f64>,
    r_thigh: Matrix3<f64>,
    p_calf: Vector3<f64>,
    r_calf: Matrix3<f64>,
    p_foot: Vector3<f64>,
}

impl LegChain {
    fn new(leg: Leg, q: &Vector3<f64>) -> Self {
        let p_hip = hip_offset(leg);
        let r_hip = *nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), q[0]).matrix();
        let p_thigh = p_hip + r_hip * Vector3::new(0.0, abduction_offset(leg), 0.0);
        let r_thigh =
            r_hip * nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), q[1]).matrix();
        let p_calf = p_thigh + r_thigh * Vector3::new(0.0, 0.0, -THIGH_LENGTH);
        let r_calf =
            r_thigh * nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), q[2]).matrix();
        let p_foot = p_calf + r_calf * Vector3::new(0.0, 0.0, -CALF_LENGTH);
        Self {
            p_hip,
            r_hip,
            p_thigh,
            r_thigh,
            p_calf,
            r_calf,
            p_foot,
        }
    }

    /// Thigh rotor position (fixed to the hip link).
    fn thigh_rotor(&self, leg: Leg) -> Vector3<f64> {
        self.p_hip + self.r_hip * Vector3::new(0.0, leg.side_sign() * THIGH_ROTOR_Y_FL, 0.0)
    }

    /// Calf rotor position (fixed to the thigh link).
    fn calf_rotor(&self, leg: Leg) -> Vector3<f64> {
        self.p_thigh + self.r_thigh * Vector3::new(0.0, leg.side_sign() * CALF_ROTOR_Y_FL, 0.0)
    }
}

/// Joint torques that hold the links of `leg` against gravity at joint angles `q`, N m, given
/// gravity in the trunk frame (`R^T (0, 0, -GRAVITY)`). Adding them to a stance leg's
/// `-J^T R^T f` makes the ground force equal `f` (the MPC's model carries the legs' mass in
/// the whole-body mass); without them each stance foot also pushes the leg's own weight.
pub fn leg_gravity_compensation(
    leg: Leg,
    q: &Vector3<f64>,
    gravity_body: &Vector3<f64>,
) -> Vector3<f64> {
    let ch = LegChain::new(leg, q);
    // Point masses (world position of the CoM, mass) and the last joint each hangs from.
    let link_com =
        |link: &LinkInertial, p: &Vector3<f64>, r: &Matrix3<f64>| p + r * Vector3::from(link.com);
    let hip = leg_link(LegLink::Hip, leg);
    let thigh = leg_link(LegLink::Thigh, leg);
    let masses: [(Vector3<f64>, f64, usize); 6] = [
        (link_com(&hip, &ch.p_hip, &ch.r_hip), hip.mass, 0),
        (ch.thigh_rotor(leg), ROTOR_MASS, 0),
        (link_com(&thigh, &ch.p_thigh, &ch.r_thigh), thigh.mass, 1),
        (ch.calf_rotor(leg), ROTOR_MASS, 1),
        (link_com(&CALF, &ch.p_calf, &ch.r_calf), CALF.mass, 2),
        (ch.p_foot, FOOT.mass, 2),
    ];
    let axes = [
        Vector3::x(),
        ch.r_hip * Vector3::y(),
        ch.r_hip * Vector3::y(),
    ];
    let origins = [ch.p_hip, ch.p_thigh, ch.p_calf];
    let mut tau = Vector3::zeros();
    for j in 0..JOINTS_PER_LEG {
        // Generalised gravity force on joint j: sum over the links it carries of a_j . (c - o_j) x m g.
        let moment: Vector3<f64> = masses
            .iter()
            .filter(|(_, _, last)| *last >= j)
            .map(|(c, m, _)| (c - origins[j]).cross(&(gravity_body * *m)))
            .sum();
        tau[j] = -axes[j].dot(&moment);
    }
    tau
}

/// Whole-robot mass, CoM and composite inertia about the CoM (trunk frame) for joint angles `q`
/// (one (hip, thigh, calf) vector per leg, SDK order), from the URDF link data: trunk, IMU link,
/// and per leg hip, thigh, calf, foot and the hip/thigh/calf rotors (fixed to trunk, hip and
/// thigh links respectively). Non-finite angles give a non-finite result.
pub fn composite_inertia(q: &[Vector3<f64>; NUM_LEGS]) -> CompositeInertia {
    let mut acc = Accumulator {
        mass: 0.0,
        moment: Vector3::zeros(),
        inertia_origin: Matrix3::zeros(),
    };
    let eye = Matrix3::identity();
    acc.add(&TRUNK, &Vector3::zeros(), &eye);
    let imu = LinkInertial {
        mass: IMU_MASS,
        com: IMU_POSITION,
        inertia: [0.0; 6],
    };
    acc.add(&imu, &Vector3::zeros(), &eye);
    for leg in Leg::ALL {
        let qi = &q[leg.index()];
        let side = leg.side_sign();
        let hip_rotor_at = Vector3::new(
            leg.front_sign() * HIP_ROTOR_OFFSET[0],
            side * HIP_ROTOR_OFFSET[1],
            0.0,
        );
        acc.add(&HIP_ROTOR, &hip_rotor_at, &eye);

        let ch = LegChain::new(leg, qi);
        acc.add(&leg_link(LegLink::Hip, leg), &ch.p_hip, &ch.r_hip);
        acc.add(&KNEE_ROTOR, &ch.thigh_rotor(leg), &ch.r_hip);
        acc.add(&leg_link(LegLink::Thigh, leg), &ch.p_thigh, &ch.r_thigh);
        acc.add(&KNEE_ROTOR, &ch.calf_rotor(leg), &ch.r_thigh);
        acc.add(&CALF, &ch.p_calf, &ch.r_calf);
        acc.add(&FOOT, &ch.p_foot, &ch.r_calf);
    }
    let com = acc.moment / acc.mass;
    let inertia = acc.inertia_origin
        - acc.mass * (Matrix3::identity() * com.norm_squared() - com * com.transpose());
    CompositeInertia {
        mass: acc.mass,
        com,
        inertia,
    }
}

/// The menagerie / SDK home pose (hip, thigh, calf) = (0, 0.9, -1.8) rad.
pub const HOME_POSE: [f64; JOINTS_PER_LEG] = [0.0, 0.9, -1.8];

/// Gravitational acceleration, m/s^2 (world -z): the one value every model of the crate uses.
pub const GRAVITY: f64 = 9.81;

/// Mass, CoM and composite inertia of the robot at [`HOME_POSE`]: the defaults of the MPC's
/// rigid-body model and of the controller's CoM offset.
pub fn home_composite() -> CompositeInertia {
    composite_inertia(&[Vector3::from(HOME_POSE); NUM_LEGS])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Small deterministic generator (xorshift64*) for reproducible random joint angles.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
            lo + (hi - lo) * u
        }
        fn joint_angles(&mut self, leg: Leg) -> Vector3<f64> {
            let (lo, hi) = URDF_JOINT_LIMITS.for_leg(leg);
            Vector3::new(
                self.uniform(lo[0], hi[0]),
                self.uniform(lo[1], hi[1]),
                self.uniform(lo[2], hi[2]),
            )
        }
    }

    fn home() -> Vector3<f64> {
        Vector3::from(HOME_POSE)
    }

    #[test]
    fn leg_signs_and_indices_follow_sdk_order() {
        let idx: Vec<usize> = Leg::ALL.iter().map(|l| l.index()).collect();
        assert_eq!(idx, vec![0, 1, 2, 3]);
        assert_eq!(
            Leg::ALL.map(|l| l.side_sign()),
            [-1.0, 1.0, -1.0, 1.0],
            "left legs +1"
        );
        assert_eq!(Leg::ALL.map(|l| l.front_sign()), [1.0, 1.0, -1.0, -1.0]);
        assert_eq!(Leg::from_index(2).unwrap(), Leg::RR);
        assert!(Leg::from_index(4).unwrap_err().to_string().contains("leg"));
    }

    #[test]
    fn home_pose_foot_is_0_2648_below_the_thigh_joint() {
        for leg in Leg::ALL {
            let p = foot_position(leg, &home());
            let thigh_joint = nominal_foot_anchor(leg);
            let d = p - thigh_joint;
            assert!(d.x.abs() < 1e-12 && d.y.abs() < 1e-12, "{leg:?}: {d:?}");
            assert!((d.z + 0.2648).abs() < 5e-5, "{leg:?}: {}", d.z);
        }
    }

    #[test]
    fn straight_leg_points_down_and_thigh_positive_swings_foot_backward() {
        let p = foot_position(Leg::FL, &Vector3::zeros());
        assert!((p - Vector3::new(0.1881, 0.12675, -0.426)).norm() < 1e-12);
        let a = foot_position(Leg::FL, &Vector3::new(0.0, 0.3, -1.0));
        let b = foot_position(Leg::FL, &Vector3::new(0.0, 0.5, -1.0));
        assert!(b.x < a.x);
        // Positive hip rotation moves the foot towards +y for every leg.
        for leg in Leg::ALL {
            let a = foot_position(leg, &home());
            let b = foot_position(leg, &Vector3::new(0.1, 0.9, -1.8));
            assert!(b.y > a.y, "{leg:?}");
        }
    }

    #[test]
    fn jacobian_matches_central_finite_differences() {
        let mut rng = Rng(7);
        let h = 1e-6;
        for _ in 0..200 {
            for leg in Leg::ALL {
                let q = rng.joint_angles(leg);
                let j = foot_jacobian(leg, &q);
                for c in 0..3 {
                    let mut qp = q;
                    let mut qm = q;
                    qp[c] += h;
                    qm[c] -= h;
                    let fd = (foot_position(leg, &qp) - foot_position(leg, &qm)) / (2.0 * h);
                    assert!((fd - j.column(c)).norm() < 1e-8, "{leg:?} col {c}");
                }
                let dq = Vector3::new(0.3, -1.2, 2.0);
                assert!((foot_velocity(leg, &q, &dq) - j * dq).norm() < 1e-15);
            }
        }
    }

    #[test]
    fn ik_inverts_fk_over_random_in_range_angles() {
        let mut rng = Rng(42);
        let mut checked = 0;
        while checked < 2000 {
            let leg = Leg::ALL[checked % 4];
            let q = rng.joint_angles(leg);
            // The IK branch is "foot below the hip in the abducted leg plane"; poses with the foot
            // above it (thigh folded far back) belong to the other hip branch and are skipped.
            let (_, z) = sagittal_foot(q[1], q[2]);
            if z > -1e-3 {
                continue;
            }
            let p = foot_position(leg, &q);
            let q_ik = inverse_kinematics(leg, &p).unwrap();
            assert!((q_ik - q).norm() < 1e-9, "{leg:?} q {q:?} ik {q_ik:?}");
            let (q_c, clamped) = inverse_kinematics_clamped(leg, &p).unwrap();
            assert!(!clamped && (q_c - q).norm() < 1e-9);
            checked += 1;
        }
    }

    #[test]
    fn ik_rejects_out_of_reach_targets_naming_the_leg() {
        let far = nominal_foot_anchor(Leg::RL) + Vector3::new(0.0, 0.0, -0.5);
        let e = inverse_kinematics(Leg::RL, &far).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("RL target") && msg.contains("0.5"), "{msg}");
        let near = nominal_foot_anchor(Leg::FR) + Vector3::new(0.0, 0.0, -0.03);
        assert!(matches!(
            inverse_kinematics(Leg::FR, &near),
            Err(Error::OutOfRange { .. })
        ));
        let inside_hip = hip_offset(Leg::FL);
        assert!(inverse_kinematics(Leg::FL, &inside_hip)
            .unwrap_err()
            .to_string()
            .contains("hip axis"));
        let nan = Vector3::new(f64::NAN, 0.0, -0.3);
        assert!(matches!(
            inverse_kinematics(Leg::FL, &nan),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn clamped_ik_projects_unreachable_targets_onto_the_workspace_boundary() {
        let (d_min, d_max) = reach_range();
        let mut rng = Rng(3);
        for _ in 0..2000 {
            let leg = Leg::ALL[(rng.uniform(0.0, 4.0) as usize).min(3)];
            let p = hip_offset(leg)
                + Vector3::new(
                    rng.uniform(-0.8, 0.8),
                    rng.uniform(-0.8, 0.8),
                    rng.uniform(-0.8, 0.3),
                );
            let (q, clamped) = inverse_kinematics_clamped(leg, &p).unwrap();
            assert!(q.iter().all(|v| v.is_finite()));
            let reached = foot_position(leg, &q);
            match inverse_kinematics(leg, &p) {
                Ok(_) => assert!(!clamped && (reached - p).norm() < 1e-9),
                Err(_) => {
                    assert!(clamped);
                    let thigh_joint = hip_offset(leg)
                        + nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), q[0])
                            * Vector3::new(0.0, abduction_offset(leg), 0.0);
                    let d = (reached - thigh_joint).norm();
                    let r = p - hip_offset(leg);
                    if r.y.hypot(r.z) >= ABDUCTION_LENGTH {
                        // Only the radial projection applied: the foot lands on a reach
                        // boundary, in the same abducted leg plane and direction as the target.
                        let at_min = (d - d_min).abs() < 1e-9;
                        assert!(at_min || (d - d_max).abs() < 1e-9, "d {d}");
                        let to_target = (p - thigh_joint).normalize();
                        assert!(((reached - thigh_joint) / d - to_target).norm() < 1e-9);
                    } else {
                        // Lateral projection: the distance is within reach.
                        assert!((d_min - 1e-9..=d_max + 1e-9).contains(&d), "d {d}");
                    }
                    assert!(q[2] >= URDF_JOINT_LIMITS.min[2] - 1e-9);
                    assert!(q[2] <= URDF_JOINT_LIMITS.max[2] + 1e-9);
                }
            }
        }
        // Straight-down overreach lands exactly on the max-extension boundary below the hip.
        let leg = Leg::FL;
        let p = nominal_foot_anchor(leg) + Vector3::new(0.0, 0.0, -0.6);
        let (q, clamped) = inverse_kinematics_clamped(leg, &p).unwrap();
        assert!(clamped);
        let reached = foot_position(leg, &q);
        assert!(
            (reached - (nominal_foot_anchor(leg) + Vector3::new(0.0, 0.0, -d_max))).norm() < 1e-9
        );
        assert!((q[2] - URDF_JOINT_LIMITS.max[2]).abs() < 1e-9);
    }

    #[test]
    fn left_and_right_legs_are_mirror_images() {
        let mut rng = Rng(11);
        for _ in 0..200 {
            let q = rng.joint_angles(Leg::FL);
            let q_mirror = Vector3::new(-q[0], q[1], q[2]);
            for (left, right) in [(Leg::FL, Leg::FR), (Leg::RL, Leg::RR)] {
                let pl = foot_position(left, &q);
                let pr = foot_position(right, &q_mirror);
                assert!((pl - Vector3::new(pr.x, -pr.y, pr.z)).norm() < 1e-12);
                let jl = foot_jacobian(left, &q);
                let jr = foot_jacobian(right, &q_mirror);
                // Mirror: y row negated, hip column negated.
                let m = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
                let c = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 1.0));
                assert!((jl - m * jr * c).norm() < 1e-12);
            }
            // Front/hind: same angles give feet shifted by the hip spacing only.
            let pf = foot_position(Leg::FL, &q);
            let ph = foot_position(Leg::RL, &q);
            assert!((pf - ph - Vector3::new(2.0 * HIP_OFFSET_X, 0.0, 0.0)).norm() < 1e-12);
        }
    }

    #[test]
    fn joint_limit_check_names_the_joint() {
        let q = Vector3::new(0.0, 0.9, -0.5);
        let e = URDF_JOINT_LIMITS.check(Leg::RR, &q).unwrap_err();
        assert!(e.to_string().starts_with("RR_calf: value -0.5"), "{e}");
        assert!(SDK_JOINT_LIMITS.check(Leg::FL, &home()).is_ok());
        assert!(!URDF_JOINT_LIMITS.contains(Leg::FL, &Vector3::new(0.86, 0.9, -1.8), 0.01));
    }

    #[test]
    fn composite_mass_is_13_100_kg() {
        let c = composite_inertia(&[home(); 4]);
        assert!((c.mass - 13.100).abs() < 5e-4, "{}", c.mass);
        assert!((TOTAL_MASS - c.mass).abs() < 1e-12);
    }

    #[test]
    fn composite_inertia_at_home_is_symmetric_positive_and_mirror_consistent() {
        let c = composite_inertia(&[home(); 4]);
        assert!((c.inertia - c.inertia.transpose()).norm() < 1e-15);
        let eig = c.inertia.symmetric_eigenvalues();
        assert!(eig.iter().all(|&e| e > 0.0));
        // Triangle inequalities of a physical inertia tensor.
        let (a, b, d) = (eig[0], eig[1], eig[2]);
        assert!(a + b >= d && a + d >= b && b + d >= a);
        // Legs are left/right mirrored, so only the trunk and IMU break y-symmetry: tiny Ixy, Iyz.
        assert!(c.inertia[(0, 1)].abs() < 1e-3 && c.inertia[(1, 2)].abs() < 1e-3);
        // Legs dominate: composite far larger than the trunk alone (0.0168 / 0.0630 / 0.0717).
        assert!(c.inertia[(0, 0)] > 0.1 && c.inertia[(1, 1)] > 0.3 && c.inertia[(2, 2)] > 0.3);
        // CoM below the trunk origin with the legs hanging.
        assert!(c.com.z < -0.01 && c.com.z > -0.04);
    }

    #[test]
    fn composite_com_moves_with_the_legs() {
        let base = composite_inertia(&[home(); 4]);
        // Thighs forward (smaller angle) move the feet forward: CoM x increases.
        let fwd = composite_inertia(&[Vector3::new(0.0, 0.5, -1.8); 4]);
        assert!(fwd.com.x > base.com.x + 1e-3);
        // Abducting the left legs outwards (positive hip) moves the CoM to +y.
        let mut q = [home(); 4];
        q[Leg::FL.index()][0] = 0.4;
        q[Leg::RL.index()][0] = 0.4;
        let out = composite_inertia(&q);
        assert!(out.com.y > base.com.y + 1e-3);
        assert!((out.mass - base.mass).abs() < 1e-12);
    }
    #[test]
    fn gravity_compensation_is_the_gradient_of_the_potential_energy() {
        let g = Vector3::new(0.3, -0.5, -9.7);
        let mut rng = Rng(7);
        for leg in Leg::ALL {
            let mut q = [Vector3::from(HOME_POSE); NUM_LEGS];
            q[leg.index()] = rng.joint_angles(leg);
            let hold = leg_gravity_compensation(leg, &q[leg.index()], &g);
            // V(q) = -g . (m c(q)) of the whole robot; holding torque = dV/dq.
            let potential = |q: &[Vector3<f64>; NUM_LEGS]| {
                let c = composite_inertia(q);
                -g.dot(&(c.com * c.mass))
            };
            for j in 0..JOINTS_PER_LEG {
                let (mut qp, mut qm) = (q, q);
                qp[leg.index()][j] += 1e-6;
                qm[leg.index()][j] -= 1e-6;
                let fd = (potential(&qp) - potential(&qm)) / 2e-6;
                assert!(
                    (hold[j] - fd).abs() < 1e-6,
                    "{leg:?} joint {j}: {} vs {fd}",
                    hold[j]
                );
            }
        }
    }
    #[test]
    fn calf_angular_velocity_matches_the_rotation_rate_of_the_calf_frame() {
        let mut rng = Rng(11);
        for leg in Leg::ALL {
            let q = rng.joint_angles(leg);
            let dq = Vector3::new(0.7, -1.3, 2.1);
            let h = 1e-7;
            let r0 = LegChain::new(leg, &q).r_calf;
            let r1 = LegChain::new(leg, &(q + dq * h)).r_calf;
            // (R1 - R0) R0^T / h ~ skew(omega)
            let w = (r1 - r0) * r0.transpose() / h;
            let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
            assert!(
                (omega - calf_angular_velocity(&q, &dq)).norm() < 1e-5,
                "{leg:?}"
            );
        }
    }
}
