//! Writes the values of q, A and b of one instance into preallocated buffers through the index
//! maps of [`Layout`]. No allocation.

use nalgebra::Matrix3;

use super::cbf;
use super::config::MpcConfig;
use super::friction;
use super::input::MpcInput;
use super::layout::{local_state, Layout, GLOBAL_STATE, LEGS, LOCAL_ROWS, NX, SLACKS_PER_STEP};
use super::srb::{self, Vec12, POS, RPY};

/// Heading used by the model at step k (the transition k -> k+1 and the CBF rows on x_k):
/// the measured yaw for k = 0, the reference yaw of x_k for k >= 1.
pub fn model_yaw(input: &MpcInput, k: usize) -> f64 {
    if k == 0 {
        input.x0[RPY + 2]
    } else {
        input.x_ref[k - 1][RPY + 2]
    }
}

/// Origin of the QP's state variables: the QP's x_k is the state minus this shift, i.e. yaw and
/// position are relative to x0's yaw and position. The model is invariant to that shift ((A_d - I)
/// is zero on the yaw and position columns), so the solution is unchanged, but the cost vector no
/// longer grows with the distance walked from the world origin, which keeps the solver's
/// relative tolerances meaningful.
pub fn origin_shift(input: &MpcInput) -> Vec12 {
    let mut s = Vec12::zeros();
    s[RPY + 2] = input.x0[RPY + 2];
    for j in POS..POS + 3 {
        s[j] = input.x0[j];
    }
    s
}

/// Discrete model of the transition k -> k+1 (heading [`model_yaw`], the step's lever arms, the
/// input's disturbance added to the continuous affine term).
pub fn discrete_model(
    cfg: &MpcConfig,
    inv_inertia_body: &Matrix3<f64>,
    input: &MpcInput,
    k: usize,
) -> srb::Discrete {
    let mut continuous = srb::continuous(
        model_yaw(input, k),
        &input.foot_lever[k],
        inv_inertia_body,
        cfg.mass,
    );
    continuous.c += input.disturbance;
    srb::discretise(&continuous, cfg.dt)
}

/// Writes q (cost), the updatable nzval entries of A and all of b for `input`, in the shifted
/// coordinates of [`origin_shift`]. `input` must have been validated for `layout.n` steps.
pub fn write(
    layout: &Layout,
    cfg: &MpcConfig,
    inv_inertia_body: &Matrix3<f64>,
    input: &MpcInput,
    q: &mut [f64],
    a_nz: &mut [f64],
    b: &mut [f64],
) {
    let n = layout.n;
    let shift = origin_shift(input);
    write_cost(layout, cfg, input, &shift, q);
    let plane_rows = friction::rows(&input.plane.rotation(), cfg.mu);
    for k in 0..n {
        let model = discrete_model(cfg, inv_inertia_body, input, k);
        if k >= 1 {
            for (e, &(r, c)) in layout.a_entries.iter().enumerate() {
                a_nz[layout.nz_dyn_a(k, e)] = -model.a[(r, c)];
            }
        }
        for (e, &(r, c)) in layout.b_entries.iter().enumerate() {
            a_nz[layout.nz_dyn_b(k, e)] = -model.b[(r, c)];
        }
        // x_1 - B_d u_0 = A_d x_0 + C_d; x_{k+1} - A_d x_k - B_d u_k = C_d.
        let rhs = if k == 0 {
            model.a * (input.x0 - shift) + model.c
        } else {
            model.c
        };
        for j in 0..NX {
            b[layout.row_dyn(k, j)] = rhs[j];
        }
        for leg in 0..LEGS {
            let stance = input.contact[k][leg];
            // Paper: delta_i[k] u_i[k] = 0 with delta = 1 in swing, 0 in stance.
            let delta = if stance { 0.0 } else { 1.0 };
            for j in 0..3 {
                a_nz[layout.nz_swing(k, leg, j)] = delta;
                b[layout.row_swing(k, leg, j)] = 0.0;
            }
            let bounds = friction::bounds(stance, cfg.f_min, cfg.f_max);
            for (r, row) in plane_rows.iter().enumerate() {
                for j in 0..3 {
                    a_nz[layout.nz_friction(k, leg, r, j)] = row[j];
                }
                b[layout.row_friction(k, leg, r)] = bounds[r];
            }
        }
    }
    let global = cbf::global_row(
        input.hazard.as_ref(),
        &shift.fixed_rows::<2>(POS).into(),
        &cfg.cbf,
    );
    for k in 1..=n {
        for i in 0..GLOBAL_STATE.len() {
            a_nz[layout.nz_global(k, i)] = global.coeffs[i];
        }
        b[layout.row_global(k)] = global.b;
        // x_k results from the support of step k - 1.
        let local = cbf::local_rows_for_support(
            cbf::local_rows(input.slope.as_ref(), model_yaw(input, k), &cfg.cbf),
            &input.contact[k - 1],
        );
        for (r, row) in local.iter().enumerate().take(LOCAL_ROWS) {
            for i in 0..local_state(r).len() {
                a_nz[layout.nz_local(k, r, i)] = row.coeffs[i];
            }
            b[layout.row_local(k, r)] = row.b;
        }
        for s in 0..SLACKS_PER_STEP {
            b[layout.row_slack(k, s)] = 0.0;
        }
    }
}

/// q = -2 Q (x_ref - shift) on the states, 0 on the forces, slack_linear on the slacks.
fn write_cost(layout: &Layout, cfg: &MpcConfig, input: &MpcInput, shift: &Vec12, q: &mut [f64]) {
    for k in 1..=layout.n {
        for j in 0..NX {
            q[layout.var_x(k, j)] = -2.0 * cfg.q_weights[j] * (input.x_ref[k - 1][j] - shift[j]);
        }
    }
    for k in 0..layout.n {
        for leg in 0..LEGS {
            for j in 0..3 {
                q[layout.var_u(k, leg, j)] = 0.0;
            }
        }
    }
    for k in 1..=layout.n {
        for s in 0..SLACKS_PER_STEP {
            q[layout.var_slack(k, s)] = cfg.slack_linear;
        }
    }
}
