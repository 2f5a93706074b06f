//! The sparse reduced QP of one pattern (see [`super::pattern`]): the full formulation's (x, u)
//! QP without the variables, equality rows and friction rows of swing legs and without the
//! inactive CBF rows and their slacks.
//!
//! Variables (12 N + n_u + n_s): `[x_1 .. x_N (12 each, shifted as in `assemble::origin_shift`),
//! u (3 per stance leg per step, in step order, legs FR, FL, RR, RL, each x y z), slacks (see
//! [`slack_of_rows`])]`.
//!
//! Rows: zero cone (12 N): the dynamics of every transition k -> k+1 (k = 0..N-1, the x_0 term
//! moved to the right-hand side) in the trapezoidal form of [`Maps::write_values`], where the
//! forces enter only the rate and velocity rows; non-negative cone: the friction rows of the stance legs
//! (see [`friction_rows`]), the active CBF rows and `-s <= 0` (one per slack), in the order and
//! with the selection of [`super::condensed`] (the CBF rows act on x_k directly). The cost is
//! diagonal: 2 Q on the states, 2 R on the forces, 2 slack_quadratic on the slacks;
//! q = -2 Q (x_ref - shift) on the states, 0 on the forces, slack_linear on the slacks.
//!
//! Three reductions against the full formulation keep the same solution (docs/mpc_qp.md, "Steps
//! tried, measured"): the dynamics rows are combined so that the attitude and position rows carry no
//! force (half the force coefficients); the normal-force lower bound is left out when f_min = 0, where the pyramid rows
//! imply it; and the lower and upper local row of one axis share one slack. Both lowered the
//! iteration count as well as the size: the redundant bound made the pyramid apex (a foot
//! whose planned force reaches zero) a degenerate vertex of five active rows.

use clarabel::algebra::CscMatrix;
use clarabel::solver::SolverStatus;
use nalgebra::Vector3;

use super::condensed::{cbf_rows_of, row_on_state, CbfRow, RowOnState};
use super::config::MpcConfig;
use super::input::MpcInput;
use super::layout::{Triplets, FRICTION_ROWS, LEGS, NX};
use super::pattern::PatternKey;
use super::prediction::Prediction;
use super::qp::Qp;
use super::srb::{a_d_structural, b_d_structural, Mat12, Vec12, OMEGA, POS};
use super::{cbf, friction};
use crate::error::Result;

/// Index maps of the sparse reduced QP of one pattern.
struct Maps {
    n: usize,
    blocks: Vec<(usize, usize)>,
    rows: Vec<CbfRow>,
    /// Friction rows per stance block ([`friction_rows`]).
    n_fr: usize,
    /// The off-diagonal structural entries of A_k (rpy <- omega, p <- v).
    e_entries: Vec<(usize, usize)>,
    /// nzval of the x_{k+1} coefficient -E_k[e_entries[e]] / 2 in row block k (k = 0..N-1):
    /// `dyn_next[k * len + e]`.
    dyn_next: Vec<usize>,
    /// nzval of the x_k coefficient -E_k[e_entries[e]] / 2 in row block k (k = 1..N-1):
    /// `dyn_prev[(k - 1) * len + e]`.
    dyn_prev: Vec<usize>,
    /// (nzval, B_k row, B_k column) of every force coefficient of the dynamics, block by block.
    dyn_b: Vec<(usize, usize, usize)>,
    friction_nz: Vec<usize>,
    /// nzval of the state coefficients of each CBF row, row by row.
    cbf_nz: Vec<usize>,
}

/// Force coefficients of one leg's three columns in the trapezoidal dynamics: the omega rows
/// dense, the v rows the same component (9 + 3); the rpy and p rows have none.
const B_PER_BLOCK: usize = 12;

/// The rows of the trapezoidal dynamics that carry force coefficients (omega and v).
fn force_row(r: usize) -> bool {
    r >= OMEGA
}

fn var_x(k: usize, j: usize) -> usize {
    NX * (k - 1) + j
}

/// Friction rows of a stance block: the first `n` of [`friction::rows`]. The last one,
/// -n_plane . f <= -f_min, is dropped when f_min = 0: the rows t1 - mu n <= 0 and -t1 - mu n <= 0
/// add up to -2 mu n <= 0 (mu > 0 is validated), so it only duplicated the pyramid's apex and
/// made a foot with zero planned force a degenerate point of five active rows.
pub(crate) fn friction_rows(cfg: &MpcConfig) -> usize {
    if cfg.f_min == 0.0 {
        FRICTION_ROWS - 1
    } else {
        FRICTION_ROWS
    }
}

/// Slack index of every CBF row and the number of slacks: one per global row, one per attitude
/// axis for the local rows. The lower and upper row of one axis bound the same expression e
/// (pitch or roll rate plus alpha times the angle) from either side of a band of width
/// 2 alpha delta > 0, so at most one of them is violated: with a shared slack s >= 0,
/// s = max(violation_lower, violation_upper) is the one violation, and the penalty
/// lin s + quad s^2 equals that of two slacks. Same optimum, one variable and one row fewer.
pub(crate) fn slack_of_rows(rows: &[CbfRow]) -> (Vec<usize>, usize) {
    let mut slack_of = Vec::with_capacity(rows.len());
    let mut n_s = 0;
    for (i, row) in rows.iter().enumerate() {
        let pairs_previous = matches!(row, CbfRow::Local { r, .. } if r % 2 == 1)
            && i > 0
            && matches!(
                (rows[i - 1], *row),
                (CbfRow::Local { k: ka, r: ra }, CbfRow::Local { k, r }) if ka == k && ra + 1 == r
            );
        if pairs_previous {
            slack_of.push(n_s - 1);
        } else {
            slack_of.push(n_s);
            n_s += 1;
        }
    }
    (slack_of, n_s)
}

/// The sparse reduced QP of one pattern with its solver.
pub struct SparseQp {
    maps: Maps,
    qp: Qp,
}

impl SparseQp {
    /// Builds the pattern of `key` and sets the solver up on the given instance (its values
    /// fix the equilibration). Allocates.
    pub fn build(
        key: &PatternKey,
        cfg: &MpcConfig,
        pred: &Prediction,
        input: &MpcInput,
    ) -> Result<Self> {
        let n = key.contact.len();
        let (blocks, rows) = cbf_rows_of(key);
        let (slack_of, n_s) = slack_of_rows(&rows);
        let n_fr = friction_rows(cfg);
        let (n_u, n_cbf) = (3 * blocks.len(), rows.len());
        let n_x = NX * n;
        let n_eq = NX * n;
        let n_fric = n_fr * blocks.len();
        let n_ineq = n_fric + n_cbf + n_s;
        let e_entries: Vec<(usize, usize)> = (0..NX)
            .flat_map(|r| (0..NX).map(move |c| (r, c)))
            .filter(|&(r, c)| r != c && a_d_structural(r, c))
            .collect();
        let mut t = Triplets::default();
        let mut dyn_next = Vec::new();
        let mut dyn_prev = Vec::new();
        let mut dyn_b = Vec::new();
        for k in 0..n {
            for j in 0..NX {
                t.fixed(NX * k + j, var_x(k + 1, j), 1.0);
            }
            for &(r, c) in &e_entries {
                dyn_next.push(t.slot(NX * k + r, var_x(k + 1, c)));
            }
            if k >= 1 {
                for j in 0..NX {
                    t.fixed(NX * k + j, var_x(k, j), -1.0);
                }
                for &(r, c) in &e_entries {
                    dyn_prev.push(t.slot(NX * k + r, var_x(k, c)));
                }
            }
        }
        for (i, &(k, leg)) in blocks.iter().enumerate() {
            for r in 0..NX {
                for j in 0..3 {
                    let c = 3 * leg + j;
                    if force_row(r) && b_d_structural(r, c) {
                        dyn_b.push((t.slot(NX * k + r, n_x + 3 * i + j), r, c));
                    }
                }
            }
        }
        let mut friction_nz = Vec::new();
        for i in 0..blocks.len() {
            for r in 0..n_fr {
                for j in 0..3 {
                    friction_nz.push(t.slot(n_eq + n_fr * i + r, n_x + 3 * i + j));
                }
            }
        }
        let mut cbf_nz = Vec::new();
        for (ri, &row) in rows.iter().enumerate() {
            let states = RowOnState::states_of(row);
            for s in 0..states.len() {
                cbf_nz.push(t.slot(n_eq + n_fric + ri, var_x(row.step(), states[s])));
            }
            t.fixed(n_eq + n_fric + ri, n_x + n_u + slack_of[ri], -1.0);
        }
        for si in 0..n_s {
            t.fixed(n_eq + n_fric + n_cbf + si, n_x + n_u + si, -1.0);
        }
        let n_var = n_x + n_u + n_s;
        let (a, nz_of_slot) = t.into_csc(n_eq + n_ineq, n_var);
        for v in dyn_next
            .iter_mut()
            .chain(dyn_prev.iter_mut())
            .chain(friction_nz.iter_mut())
            .chain(cbf_nz.iter_mut())
        {
            *v = nz_of_slot[*v];
        }
        for v in &mut dyn_b {
            v.0 = nz_of_slot[v.0];
        }
        let diag: Vec<f64> = (0..n_var)
            .map(|i| {
                if i < n_x {
                    2.0 * cfg.q_weights[i % NX]
                } else if i < n_x + n_u {
                    2.0 * cfg.r_weight
                } else {
                    2.0 * cfg.slack_quadratic
                }
            })
            .collect();
        let p = CscMatrix::new(
            n_var,
            n_var,
            (0..=n_var).collect(),
            (0..n_var).collect(),
            diag,
        );
        debug_assert_eq!(dyn_b.len(), B_PER_BLOCK * blocks.len());
        let maps = Maps {
            n,
            blocks,
            rows,
            n_fr,
            e_entries,
            dyn_next,
            dyn_prev,
            dyn_b,
            friction_nz,
            cbf_nz,
        };
        let mut a = a;
        let mut q = vec![0.0; n_var];
        let mut b = vec![0.0; n_eq + n_ineq];
        maps.write_values(cfg, pred, input, &mut q, &mut a.nzval, &mut b);
        let qp = Qp::new(cfg, p, a, q, b, n_eq, n_ineq)?;
        Ok(Self { maps, qp })
    }

    /// Writes this instance's values and pushes them (P is constant). No allocation.
    pub fn update(&mut self, cfg: &MpcConfig, pred: &Prediction, input: &MpcInput) -> Result<()> {
        let qp = &mut self.qp;
        self.maps
            .write_values(cfg, pred, input, &mut qp.q, &mut qp.a.nzval, &mut qp.b);
        qp.push_update(false)
    }

    pub fn solve(&mut self) -> (SolverStatus, u32) {
        self.qp.solve()
    }

    /// Writes the forces (zero for swing legs) and the shifted predicted states of the last
    /// solve and returns the largest slack; `None` if the solution is not finite.
    pub fn read_solution(
        &self,
        plan: &mut [[Vector3<f64>; 4]],
        predicted: &mut [Vec12],
    ) -> Option<f64> {
        let x = self.qp.x();
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        let n_x = NX * self.maps.n;
        for p in plan.iter_mut() {
            *p = [Vector3::zeros(); LEGS];
        }
        for (i, &(k, leg)) in self.maps.blocks.iter().enumerate() {
            let o = n_x + 3 * i;
            plan[k][leg] = Vector3::new(x[o], x[o + 1], x[o + 2]);
        }
        for (k, p) in predicted.iter_mut().enumerate() {
            *p = Vec12::from_column_slice(&x[NX * k..NX * (k + 1)]);
        }
        Some(self.last_max_slack())
    }

    pub fn last_max_slack(&self) -> f64 {
        let first = NX * self.maps.n + 3 * self.maps.blocks.len();
        self.qp.x()[first..].iter().copied().fold(0.0, f64::max)
    }

    pub fn qp(&self) -> &Qp {
        &self.qp
    }

    pub fn qp_mut(&mut self) -> &mut Qp {
        &mut self.qp
    }
}

impl Maps {
    fn n_u(&self) -> usize {
        3 * self.blocks.len()
    }

    fn write_values(
        &self,
        cfg: &MpcConfig,
        pred: &Prediction,
        input: &MpcInput,
        q: &mut [f64],
        a_nz: &mut [f64],
        b: &mut [f64],
    ) {
        let n = self.n;
        let (n_x, n_u, n_cbf) = (NX * n, self.n_u(), self.rows.len());
        let shift = &pred.shift;
        for k in 1..=n {
            for j in 0..NX {
                q[var_x(k, j)] = -2.0 * cfg.q_weights[j] * (input.x_ref[k - 1][j] - shift[j]);
            }
        }
        q[n_x..n_x + n_u].fill(0.0);
        q[n_x + n_u..].fill(cfg.slack_linear);
        // x_{k+1} = A_k x_k + B_k u_k + C_k with A_k = I + E_k, E_k = A_c dt nilpotent
        // (`srb::discretise`), times the invertible T_k = I - E_k / 2:
        //   (I - E_k / 2) x_{k+1} - (I + E_k / 2) x_k - T_k B_k u_k = T_k C_k,
        // the trapezoidal rule, exact for this model. T_k B_k = dt B_c is zero on the rpy and p
        // rows and equals B_k on the omega and v rows (T_k's rows there are those of I), so the
        // forces enter only the omega and v rows. Same solution, half the force coefficients.
        let len = self.e_entries.len();
        for k in 0..n {
            let model = &pred.model[k];
            for (e, &(r, c)) in self.e_entries.iter().enumerate() {
                let half = -0.5 * model.a[(r, c)];
                a_nz[self.dyn_next[k * len + e]] = half;
                if k >= 1 {
                    a_nz[self.dyn_prev[(k - 1) * len + e]] = half;
                }
            }
            let rhs = if k == 0 {
                model.a * (input.x0 - shift) + model.c
            } else {
                model.c
            };
            let e_rhs = (model.a - Mat12::identity()) * rhs;
            let t_rhs = rhs - e_rhs * 0.5;
            b[NX * k..NX * (k + 1)].copy_from_slice(t_rhs.as_slice());
        }
        for (&(k, _), entries) in self.blocks.iter().zip(self.dyn_b.chunks(B_PER_BLOCK)) {
            let model = &pred.model[k];
            for &(nz, r, c) in entries {
                a_nz[nz] = -model.b[(r, c)];
            }
        }
        let n_eq = NX * n;
        let plane_rows = friction::rows(&input.plane.rotation(), cfg.mu);
        let bounds = friction::bounds(true, cfg.f_min, cfg.f_max);
        let n_fr = self.n_fr;
        for i in 0..self.blocks.len() {
            for (r, row) in plane_rows.iter().enumerate().take(n_fr) {
                for j in 0..3 {
                    a_nz[self.friction_nz[(i * n_fr + r) * 3 + j]] = row[j];
                }
                b[n_eq + n_fr * i + r] = bounds[r];
            }
        }
        let n_fric = n_fr * self.blocks.len();
        let global = cbf::global_row(
            input.hazard.as_ref(),
            &shift.fixed_rows::<2>(POS).into(),
            &cfg.cbf,
        );
        let mut e = 0;
        for (ri, &row) in self.rows.iter().enumerate() {
            let d = row_on_state(cfg, input, &global, row);
            for s in 0..d.states.len() {
                a_nz[self.cbf_nz[e]] = d.coeffs[s];
                e += 1;
            }
            b[n_eq + n_fric + ri] = d.b;
        }
        b[n_eq + n_fric + n_cbf..].fill(0.0);
    }
}
