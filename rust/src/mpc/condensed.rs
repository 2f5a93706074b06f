//! The condensed QP of one pattern (see [`super::pattern`]): the states are eliminated through
//! [`Prediction`], so the variables are only the forces of stance legs and the slacks of the
//! active CBF rows.
//!
//! Variables (n_u + n_s): `[u (3 per stance leg per step, in step order, legs FR, FL, RR, RL,
//! each x y z), slacks (one per CBF row, in row order)]`.
//!
//! Rows, all in the non-negative cone (A z <= b):
//! - friction pyramid and normal bounds of every stance leg (6 each, in variable order);
//! - the global CBF row of x_k for k = 1..N when the hazard row is in use;
//! - the local CBF rows of x_k, k = 1..N, in the order pitch lower, pitch upper, roll lower,
//!   roll upper, only for the axes the support of step k - 1 holds
//!   ([`cbf::supported_axes`], the "line support" release rule) when the slope rows are in use;
//! - `-s <= 0` for every slack, in slack order.
//!
//! A CBF row `c . x_k - s <= b` becomes `c . (Gamma_k u) - s <= b - c . xbar_k`. A row that the
//! full formulation would carry as inactive (zero coefficients, bound 1) has slack 0 at its
//! optimum and no other effect, so leaving it out does not change the solution. The cost is
//! 1/2 z'Pz + q'z with P = 2 (H + R I) on the forces (dense, upper triangle stored) and
//! 2 slack_quadratic on the slacks, q = 2 g on the forces and slack_linear on the slacks.

use clarabel::algebra::CscMatrix;
use clarabel::solver::SolverStatus;
use nalgebra::Vector3;

use super::cbf;
use super::config::MpcConfig;
use super::friction;
use super::input::MpcInput;
use super::layout::{local_state, Triplets, FRICTION_ROWS, GLOBAL_STATE, LEGS, LOCAL_ROWS};
use super::pattern::PatternKey;
use super::prediction::Prediction;
use super::qp::Qp;
use super::srb::{Vec12, POS};
use crate::error::Result;

/// One CBF row of a reduced QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CbfRow {
    /// Global row of x_k.
    Global { k: usize },
    /// Local row `r` (see [`cbf::local_rows`]) of x_k.
    Local { k: usize, r: usize },
}

impl CbfRow {
    pub(crate) fn step(self) -> usize {
        match self {
            CbfRow::Global { k } | CbfRow::Local { k, .. } => k,
        }
    }
}

/// The stance blocks (step, leg) in variable order and the CBF rows in row order of `key`.
pub(crate) fn cbf_rows_of(key: &PatternKey) -> (Vec<(usize, usize)>, Vec<CbfRow>) {
    let mut blocks = Vec::new();
    for (k, c) in key.contact.iter().enumerate() {
        for (leg, &stance) in c.iter().enumerate() {
            if stance {
                blocks.push((k, leg));
            }
        }
    }
    let mut rows = Vec::new();
    if key.global {
        rows.extend((1..=key.contact.len()).map(|k| CbfRow::Global { k }));
    }
    if key.local {
        for k in 1..=key.contact.len() {
            let (pitch, roll) = cbf::supported_axes(&key.contact[k - 1]);
            for r in 0..LOCAL_ROWS {
                if (r < 2 && pitch) || (r >= 2 && roll) {
                    rows.push(CbfRow::Local { k, r });
                }
            }
        }
    }
    (blocks, rows)
}

/// Force components a CBF row touches: the global row sees positions and velocities in x and y,
/// which only the x and y force components drive (`srb::b_d_structural`); the local rows see
/// rates and angles, which every component drives through the torque.
fn row_components(row: CbfRow) -> std::ops::Range<usize> {
    match row {
        CbfRow::Global { .. } => 0..2,
        CbfRow::Local { .. } => 0..3,
    }
}

/// The condensed QP of one pattern with its solver.
pub struct CondensedQp {
    n: usize,
    /// (step, leg) of each stance block, in variable order.
    blocks: Vec<(usize, usize)>,
    rows: Vec<CbfRow>,
    /// This instance's CBF rows on the state (scratch, one per row).
    row_data: Vec<RowOnState>,
    /// nzval index of coefficient j of friction row r of block i: `friction_nz[(i * 6 + r) * 3 + j]`.
    friction_nz: Vec<usize>,
    /// nzval indices of the CBF rows' force coefficients, row by row in the order of
    /// [`Self::for_each_cbf_entry`].
    cbf_nz: Vec<usize>,
    /// `None` when the pattern has no variable at all (nothing to solve).
    qp: Option<Qp>,
    /// Status and iterations of the last solve.
    last: (SolverStatus, u32),
}

impl CondensedQp {
    /// Builds the pattern of `key` and sets the solver up on the instance in `pred`/`input`
    /// (used for the one-time equilibration). Allocates.
    pub fn build(
        key: &PatternKey,
        cfg: &MpcConfig,
        pred: &Prediction,
        input: &MpcInput,
    ) -> Result<Self> {
        let n = key.contact.len();
        let (blocks, rows) = cbf_rows_of(key);
        let mut me = Self {
            n,
            blocks,
            row_data: vec![RowOnState::default(); rows.len()],
            rows,
            friction_nz: Vec::new(),
            cbf_nz: Vec::new(),
            qp: None,
            last: (SolverStatus::Solved, 0),
        };
        let (n_u, n_s) = (me.n_u(), me.n_s());
        if n_u + n_s == 0 {
            return Ok(me);
        }
        let n_fric = FRICTION_ROWS * me.blocks.len();
        let n_rows = n_fric + 2 * n_s;
        let mut t = Triplets::default();
        for i in 0..me.blocks.len() {
            for r in 0..FRICTION_ROWS {
                for j in 0..3 {
                    me.friction_nz
                        .push(t.slot(FRICTION_ROWS * i + r, 3 * i + j));
                }
            }
        }
        let mut slots = Vec::new();
        me.for_each_cbf_entry(|ri, _, i, j| {
            slots.push(t.slot(n_fric + ri, 3 * i + j));
        });
        for s in 0..n_s {
            t.fixed(n_fric + s, n_u + s, -1.0);
            t.fixed(n_fric + n_s + s, n_u + s, -1.0);
        }
        let (a, nz_of_slot) = t.into_csc(n_rows, n_u + n_s);
        me.friction_nz.iter_mut().for_each(|v| *v = nz_of_slot[*v]);
        me.cbf_nz = slots.into_iter().map(|v| nz_of_slot[v]).collect();
        let p = upper_pattern(n_u, n_s);
        let mut q = vec![0.0; n_u + n_s];
        let mut b = vec![0.0; n_rows];
        let (mut p, mut a) = (p, a);
        me.write_values(cfg, pred, input, &mut p.nzval, &mut q, &mut a.nzval, &mut b);
        me.qp = Some(Qp::new(cfg, p, a, q, b, 0, n_rows)?);
        Ok(me)
    }

    /// Number of force variables.
    pub fn n_u(&self) -> usize {
        3 * self.blocks.len()
    }

    /// Number of slacks (= active CBF rows).
    pub fn n_s(&self) -> usize {
        self.rows.len()
    }

    /// Calls `f(cbf_row_index, row, block_index, component)` for every force coefficient of the
    /// CBF rows, in pattern order (blocks of steps before the row's step).
    fn for_each_cbf_entry(&self, mut f: impl FnMut(usize, CbfRow, usize, usize)) {
        for (ri, &row) in self.rows.iter().enumerate() {
            for (i, &(k, _)) in self.blocks.iter().enumerate() {
                if k < row.step() {
                    for j in row_components(row) {
                        f(ri, row, i, j);
                    }
                }
            }
        }
    }

    /// Writes this instance's values into the solver's buffers and pushes them. No allocation.
    pub fn update(&mut self, cfg: &MpcConfig, pred: &Prediction, input: &MpcInput) -> Result<()> {
        let Some(mut qp) = self.qp.take() else {
            return Ok(());
        };
        self.write_values(
            cfg,
            pred,
            input,
            &mut qp.p.nzval,
            &mut qp.q,
            &mut qp.a.nzval,
            &mut qp.b,
        );
        let pushed = qp.push_update(true);
        self.qp = Some(qp);
        pushed
    }

    #[allow(clippy::too_many_arguments)]
    fn write_values(
        &mut self,
        cfg: &MpcConfig,
        pred: &Prediction,
        input: &MpcInput,
        p_nz: &mut [f64],
        q: &mut [f64],
        a_nz: &mut [f64],
        b: &mut [f64],
    ) {
        let (n_u, n_s) = (self.n_u(), self.n_s());
        // P: dense upper triangle over the forces, column by column, then the slack diagonal.
        let mut nz = 0;
        for c in 0..n_u {
            let (kc, lc) = self.blocks[c / 3];
            let col = 3 * lc + c % 3;
            for r in 0..=c {
                let (kr, lr) = self.blocks[r / 3];
                let row = 3 * lr + r % 3;
                // kr <= kc (variables are in step order): H_{kc,kr}[col, row].
                let h = pred.hess_block(kc, kr)[(col, row)];
                p_nz[nz] = 2.0 * h + if r == c { 2.0 * cfg.r_weight } else { 0.0 };
                nz += 1;
            }
        }
        for v in &mut p_nz[nz..nz + n_s] {
            *v = 2.0 * cfg.slack_quadratic;
        }
        for (i, &(k, leg)) in self.blocks.iter().enumerate() {
            for j in 0..3 {
                q[3 * i + j] = 2.0 * pred.grad[k][3 * leg + j];
            }
        }
        q[n_u..].fill(cfg.slack_linear);
        // Friction rows.
        let plane_rows = friction::rows(&input.plane.rotation(), cfg.mu);
        let bounds = friction::bounds(true, cfg.f_min, cfg.f_max);
        for i in 0..self.blocks.len() {
            for (r, row) in plane_rows.iter().enumerate() {
                for j in 0..3 {
                    a_nz[self.friction_nz[(i * FRICTION_ROWS + r) * 3 + j]] = row[j];
                }
                b[FRICTION_ROWS * i + r] = bounds[r];
            }
        }
        // CBF rows: coefficients on x_k, moved onto the forces through Gamma_k.
        let n_fric = FRICTION_ROWS * self.blocks.len();
        let global = cbf::global_row(
            input.hazard.as_ref(),
            &pred.shift.fixed_rows::<2>(POS).into(),
            &cfg.cbf,
        );
        for (ri, &row) in self.rows.iter().enumerate() {
            let d = row_on_state(cfg, input, &global, row);
            let x = &pred.xbar[row.step() - 1];
            let free: f64 = (0..d.states.len())
                .map(|i| d.coeffs[i] * x[d.states[i]])
                .sum();
            b[n_fric + ri] = d.b - free;
            b[n_fric + n_s + ri] = 0.0;
            self.row_data[ri] = d;
        }
        let mut e = 0;
        self.for_each_cbf_entry(|ri, row, i, j| {
            let d = &self.row_data[ri];
            let (k_u, leg) = self.blocks[i];
            let g = pred.gamma(row.step(), k_u);
            let col = 3 * leg + j;
            a_nz[self.cbf_nz[e]] = (0..d.states.len())
                .map(|s| d.coeffs[s] * g[(d.states[s], col)])
                .sum();
            e += 1;
        });
    }

    /// Runs the solver on the pushed data.
    pub fn solve(&mut self) -> (SolverStatus, u32) {
        self.last = match self.qp.as_mut() {
            Some(qp) => qp.solve(),
            None => (SolverStatus::Solved, 0),
        };
        self.last
    }

    /// Writes the forces of the last solve into `plan` (N steps, zero for swing legs) and `u`
    /// (the 12 components per step) and returns the largest slack; `None` if the solution is not
    /// finite.
    pub fn read_solution(&self, plan: &mut [[Vector3<f64>; 4]], u: &mut [Vec12]) -> Option<f64> {
        let x: &[f64] = self.qp.as_ref().map_or(&[], |qp| qp.x());
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        for (p, uk) in plan.iter_mut().zip(u.iter_mut()) {
            *p = [Vector3::zeros(); LEGS];
            *uk = Vec12::zeros();
        }
        for (i, &(k, leg)) in self.blocks.iter().enumerate() {
            let f = Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
            plan[k][leg] = f;
            u[k].fixed_rows_mut::<3>(3 * leg).copy_from(&f);
        }
        Some(x[self.n_u()..].iter().copied().fold(0.0, f64::max))
    }

    /// Largest slack of the solver's last iterate (finite or not), for diagnosis.
    pub fn last_max_slack(&self) -> f64 {
        self.qp.as_ref().map_or(0.0, |qp| {
            qp.x()[self.n_u()..].iter().copied().fold(0.0, f64::max)
        })
    }

    /// The solver's data buffers (None for an empty pattern).
    pub fn qp(&self) -> Option<&Qp> {
        self.qp.as_ref()
    }

    pub fn qp_mut(&mut self) -> Option<&mut Qp> {
        self.qp.as_mut()
    }

    /// Horizon of the pattern.
    pub fn horizon(&self) -> usize {
        self.n
    }
}

/// A CBF row on x_k: coefficients on the components `states`, and its bound.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct RowOnState {
    pub(crate) coeffs: [f64; 4],
    pub(crate) states: StateSel,
    pub(crate) b: f64,
}

impl RowOnState {
    /// The state components `row` reads.
    pub(crate) fn states_of(row: CbfRow) -> StateSel {
        match row {
            CbfRow::Global { .. } => StateSel::Global,
            CbfRow::Local { r, .. } => StateSel::Local(r),
        }
    }
}

/// The row `row` of this instance (global row given, local rows with the release rule).
pub(crate) fn row_on_state(
    cfg: &MpcConfig,
    input: &MpcInput,
    global: &cbf::Row<4>,
    row: CbfRow,
) -> RowOnState {
    match row {
        CbfRow::Global { .. } => RowOnState {
            coeffs: global.coeffs,
            states: StateSel::Global,
            b: global.b,
        },
        CbfRow::Local { k, r } => {
            let yaw = super::assemble::model_yaw(input, k);
            let local = cbf::local_rows_for_support(
                cbf::local_rows(input.slope.as_ref(), yaw, &cfg.cbf),
                &input.contact[k - 1],
            )[r];
            let c = local.coeffs;
            RowOnState {
                coeffs: [c[0], c[1], c[2], 0.0],
                states: StateSel::Local(r),
                b: local.b,
            }
        }
    }
}

/// Which state components a CBF row reads.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) enum StateSel {
    #[default]
    Global,
    Local(usize),
}

impl StateSel {
    pub(crate) fn len(self) -> usize {
        match self {
            StateSel::Global => GLOBAL_STATE.len(),
            StateSel::Local(_) => 3,
        }
    }
}

impl std::ops::Index<usize> for StateSel {
    type Output = usize;
    fn index(&self, i: usize) -> &usize {
        match self {
            StateSel::Global => &GLOBAL_STATE[i],
            StateSel::Local(r) => &LOCAL_STATE[*r][i],
        }
    }
}

/// `local_state(r)` for r = 0..4, as constants.
const LOCAL_STATE: [[usize; 3]; LOCAL_ROWS] = {
    let mut t = [[0; 3]; LOCAL_ROWS];
    let mut r = 0;
    while r < LOCAL_ROWS {
        t[r] = local_state(r);
        r += 1;
    }
    t
};

/// Upper-triangular pattern: dense over the first `n_u` columns, diagonal over the next `n_s`.
fn upper_pattern(n_u: usize, n_s: usize) -> CscMatrix<f64> {
    let n = n_u + n_s;
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    colptr.push(0);
    for c in 0..n {
        if c < n_u {
            rowval.extend(0..=c);
        } else {
            rowval.push(c);
        }
        colptr.push(rowval.len());
    }
    let nnz = rowval.len();
    CscMatrix::new(n, n, colptr, rowval, vec![0.0; nnz])
}
