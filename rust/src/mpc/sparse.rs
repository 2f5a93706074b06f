//! The sparse reduced QP of one pattern (see [`super::pattern`]): the full formulation's (x, u)
//! QP without the variables, equality rows and friction rows of swing legs and without the
//! inactive CBF rows and their slacks.
//!
//! Variables (12 N + n_u + n_s): `[x_1 .. x_N (12 each, shifted as in `assemble::origin_shift`),
//! u (3 per stance leg per step, in step order, legs FR, FL, RR, RL, each x y z), slacks (one
//! per CBF row, in row order)]`.
//!
//! Rows: zero cone (12 N): the dynamics x_{k+1} - A_k x_k - B_k u_k = C_k (k = 0..N-1, the x_0
//! term moved to the right-hand side); non-negative cone: the friction rows of the stance legs,
//! the active CBF rows and `-s <= 0`, in the order and with the selection of
//! [`super::condensed`] (the CBF rows act on x_k directly). The cost is diagonal: 2 Q on the
//! states, 2 R on the forces, 2 slack_quadratic on the slacks; q = -2 Q (x_ref - shift) on the
//! states, 0 on the forces, slack_linear on the slacks.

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
use super::srb::{a_d_structural, b_d_structural, Vec12, POS};
use super::{cbf, friction};
use crate::error::Result;

/// Index maps of the sparse reduced QP of one pattern.
struct Maps {
    n: usize,
    blocks: Vec<(usize, usize)>,
    rows: Vec<CbfRow>,
    a_entries: Vec<(usize, usize)>,
    /// nzval of -A_k[a_entries[e]] for k = 1..N-1: `dyn_a[(k - 1) * len + e]`.
    dyn_a: Vec<usize>,
    /// (nzval, B_k row, B_k column) of every force coefficient of the dynamics, block by block.
    dyn_b: Vec<(usize, usize, usize)>,
    friction_nz: Vec<usize>,
    /// nzval of the state coefficients of each CBF row, row by row.
    cbf_nz: Vec<usize>,
}

/// Structural B_k entries of one leg's three columns (rpy and omega rows dense, p and v rows
/// the same component): 9 + 9 + 3 + 3.
const B_PER_BLOCK: usize = 24;

fn var_x(k: usize, j: usize) -> usize {
    NX * (k - 1) + j
}

/// The sparse reduced QP of one pattern with its solver.
pub struct SparseQp {
    maps: Maps,
    qp: Qp,
}

impl SparseQp {
    /// Builds the pattern of `key` and sets the solver up on this instance. Allocates.
    pub fn build(
        key: &PatternKey,
        cfg: &MpcConfig,
        pred: &Prediction,
        input: &MpcInput,
    ) -> Result<Self> {
        let n = key.contact.len();
        let (blocks, rows) = cbf_rows_of(key);
        let (n_u, n_s) = (3 * blocks.len(), rows.len());
        let n_x = NX * n;
        let n_eq = NX * n;
        let n_fric = FRICTION_ROWS * blocks.len();
        let n_ineq = n_fric + 2 * n_s;
        let a_entries: Vec<(usize, usize)> = (0..NX)
            .flat_map(|r| (0..NX).map(move |c| (r, c)))
            .filter(|&(r, c)| a_d_structural(r, c))
            .collect();
        let mut t = Triplets::default();
        let mut dyn_a = Vec::new();
        let mut dyn_b = Vec::new();
        for k in 0..n {
            for j in 0..NX {
                t.fixed(NX * k + j, var_x(k + 1, j), 1.0);
            }
            if k >= 1 {
                for &(r, c) in &a_entries {
                    dyn_a.push(t.slot(NX * k + r, var_x(k, c)));
                }
            }
        }
        for (i, &(k, leg)) in blocks.iter().enumerate() {
            for r in 0..NX {
                for j in 0..3 {
                    let c = 3 * leg + j;
                    if b_d_structural(r, c) {
                        dyn_b.push((t.slot(NX * k + r, n_x + 3 * i + j), r, c));
                    }
                }
            }
        }
        let mut friction_nz = Vec::new();
        for i in 0..blocks.len() {
            for r in 0..FRICTION_ROWS {
                for j in 0..3 {
                    friction_nz.push(t.slot(n_eq + FRICTION_ROWS * i + r, n_x + 3 * i + j));
                }
            }
        }
        let mut cbf_nz = Vec::new();
        for (ri, &row) in rows.iter().enumerate() {
            let states = RowOnState::states_of(row);
            for s in 0..states.len() {
                cbf_nz.push(t.slot(n_eq + n_fric + ri, var_x(row.step(), states[s])));
            }
            t.fixed(n_eq + n_fric + ri, n_x + n_u + ri, -1.0);
            t.fixed(n_eq + n_fric + n_s + ri, n_x + n_u + ri, -1.0);
        }
        let n_var = n_x + n_u + n_s;
        let (a, nz_of_slot) = t.into_csc(n_eq + n_ineq, n_var);
        for v in dyn_a
            .iter_mut()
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
            a_entries,
            dyn_a,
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
        let (n_x, n_u, n_s) = (NX * n, self.n_u(), self.rows.len());
        let shift = &pred.shift;
        for k in 1..=n {
            for j in 0..NX {
                q[var_x(k, j)] = -2.0 * cfg.q_weights[j] * (input.x_ref[k - 1][j] - shift[j]);
            }
        }
        q[n_x..n_x + n_u].fill(0.0);
        q[n_x + n_u..].fill(cfg.slack_linear);
        let len = self.a_entries.len();
        for k in 0..n {
            let model = &pred.model[k];
            if k >= 1 {
                for (e, &(r, c)) in self.a_entries.iter().enumerate() {
                    a_nz[self.dyn_a[(k - 1) * len + e]] = -model.a[(r, c)];
                }
            }
            let rhs = if k == 0 {
                model.a * (input.x0 - shift) + model.c
            } else {
                model.c
            };
            b[NX * k..NX * (k + 1)].copy_from_slice(rhs.as_slice());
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
        for i in 0..self.blocks.len() {
            for (r, row) in plane_rows.iter().enumerate() {
                for j in 0..3 {
                    a_nz[self.friction_nz[(i * FRICTION_ROWS + r) * 3 + j]] = row[j];
                }
                b[n_eq + FRICTION_ROWS * i + r] = bounds[r];
            }
        }
        let n_fric = FRICTION_ROWS * self.blocks.len();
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
            b[n_eq + n_fric + n_s + ri] = 0.0;
        }
    }
}
