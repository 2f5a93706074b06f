//! Variable and row index maps of the sparse (x, u) QP and its fixed CSC sparsity pattern.
//!
//! Variables (n = 29 N): `[x_1 .. x_N (12 each, yaw and position relative to those of x_0, see
//! `assemble::origin_shift`), u_0 .. u_{N-1} (12 each, leg-major: FR, FL,
//! RR, RL, each x y z), slacks]`, where the slacks are one per CBF row per step:
//! for step k = 1..N, `[global, pitch_lower, pitch_upper, roll_lower, roll_upper]`.
//!
//! Rows (m = 58 N), in cone order:
//! - zero cone (24 N): dynamics x_{k+1} - A_d x_k - B_d u_k = C_d for k = 0..N-1 (12 each),
//!   then the swing rows delta_i[k] u_i[k] = 0 (12 per step, paper eq. MPC);
//! - non-negative cone (34 N): friction pyramid and normal-force bounds (6 per leg per step),
//!   global CBF (1 per step k = 1..N), local CBF (4 per step), slack >= 0 (5 per step).
//!
//! Every entry that any input can make non-zero is structural, so contacts, hazards and slopes
//! only change values: the pattern is built once and the solver is set up once.

use clarabel::algebra::CscMatrix;

use super::srb::{a_d_structural, b_d_structural, OMEGA, POS, VEL};

/// State components of x.
pub const NX: usize = 12;
/// Input components of u (4 legs x 3).
pub const NU: usize = 12;
/// Number of legs.
pub const LEGS: usize = 4;
/// Friction-pyramid and normal-bound rows per leg.
pub const FRICTION_ROWS: usize = 6;
/// Local CBF rows per step (pitch lower/upper, roll lower/upper).
pub const LOCAL_ROWS: usize = 4;
/// CBF slacks per step (1 global + 4 local).
pub const SLACKS_PER_STEP: usize = 1 + LOCAL_ROWS;
/// State components the global CBF row touches: (vx, vy, px, py).
pub const GLOBAL_STATE: [usize; 4] = [VEL, VEL + 1, POS, POS + 1];
/// State components a local CBF row touches: (wx, wy, the angle: pitch or roll).
pub const fn local_state(row: usize) -> [usize; 3] {
    let angle = if row < 2 { 1 } else { 0 };
    [OMEGA, OMEGA + 1, angle]
}

/// Index maps and the sparsity pattern for horizon `n`.
#[derive(Debug, Clone)]
pub struct Layout {
    pub n: usize,
    /// (row, col) entries of the 12 x 12 A_d that are structural, in map order.
    pub a_entries: Vec<(usize, usize)>,
    /// (row, col) entries of the 12 x 12 B_d that are structural, in map order.
    pub b_entries: Vec<(usize, usize)>,
    /// Constraint matrix pattern with the fixed values set and updatable values zero.
    pub a_pattern: CscMatrix<f64>,
    /// nzval index of -A_d[a_entries[e]] in the block of step k (1..N-1): `dyn_a[(k-1)*len+e]`.
    dyn_a: Vec<usize>,
    /// nzval index of -B_d[b_entries[e]] for step k (0..N-1): `dyn_b[k*len+e]`.
    dyn_b: Vec<usize>,
    /// nzval index of the swing coefficient of u_(k, leg, j).
    swing: Vec<usize>,
    /// nzval index of coefficient j of friction row r of (k, leg).
    friction: Vec<usize>,
    /// nzval index of the global-row coefficient i (see GLOBAL_STATE) at step k (1..N).
    global: Vec<usize>,
    /// nzval index of the local-row coefficient i (see `local_state`) of row r at step k (1..N).
    local: Vec<usize>,
}

impl Layout {
    pub fn n_var(&self) -> usize {
        (NX + NU + SLACKS_PER_STEP) * self.n
    }
    pub fn n_eq(&self) -> usize {
        (NX + NU) * self.n
    }
    pub fn n_ineq(&self) -> usize {
        (LEGS * FRICTION_ROWS + 1 + LOCAL_ROWS + SLACKS_PER_STEP) * self.n
    }
    pub fn n_rows(&self) -> usize {
        self.n_eq() + self.n_ineq()
    }

    // ---- variables ----
    /// State component j of x_k, k = 1..N.
    pub fn var_x(&self, k: usize, j: usize) -> usize {
        NX * (k - 1) + j
    }
    /// Force component j of leg `leg` in u_k, k = 0..N-1.
    pub fn var_u(&self, k: usize, leg: usize, j: usize) -> usize {
        NX * self.n + NU * k + 3 * leg + j
    }
    /// Slack s of step k = 1..N (0 = global, 1 + r = local row r).
    pub fn var_slack(&self, k: usize, s: usize) -> usize {
        (NX + NU) * self.n + SLACKS_PER_STEP * (k - 1) + s
    }
    /// First slack variable.
    pub fn first_slack(&self) -> usize {
        (NX + NU) * self.n
    }

    // ---- rows ----
    /// Dynamics row j of the transition k -> k+1, k = 0..N-1.
    pub fn row_dyn(&self, k: usize, j: usize) -> usize {
        NX * k + j
    }
    /// Swing row of u_(k, leg, j).
    pub fn row_swing(&self, k: usize, leg: usize, j: usize) -> usize {
        NX * self.n + NU * k + 3 * leg + j
    }
    /// Friction row r of (k, leg), k = 0..N-1.
    pub fn row_friction(&self, k: usize, leg: usize, r: usize) -> usize {
        self.n_eq() + LEGS * FRICTION_ROWS * k + FRICTION_ROWS * leg + r
    }
    /// Global CBF row of step k = 1..N.
    pub fn row_global(&self, k: usize) -> usize {
        self.n_eq() + LEGS * FRICTION_ROWS * self.n + (k - 1)
    }
    /// Local CBF row r of step k = 1..N.
    pub fn row_local(&self, k: usize, r: usize) -> usize {
        self.n_eq() + (LEGS * FRICTION_ROWS + 1) * self.n + LOCAL_ROWS * (k - 1) + r
    }
    /// Row -s <= 0 of slack s of step k = 1..N.
    pub fn row_slack(&self, k: usize, s: usize) -> usize {
        self.n_eq()
            + (LEGS * FRICTION_ROWS + 1 + LOCAL_ROWS) * self.n
            + SLACKS_PER_STEP * (k - 1)
            + s
    }

    // ---- nzval index maps ----
    pub fn nz_dyn_a(&self, k: usize, e: usize) -> usize {
        self.dyn_a[(k - 1) * self.a_entries.len() + e]
    }
    pub fn nz_dyn_b(&self, k: usize, e: usize) -> usize {
        self.dyn_b[k * self.b_entries.len() + e]
    }
    pub fn nz_swing(&self, k: usize, leg: usize, j: usize) -> usize {
        self.swing[NU * k + 3 * leg + j]
    }
    pub fn nz_friction(&self, k: usize, leg: usize, r: usize, j: usize) -> usize {
        self.friction[((k * LEGS + leg) * FRICTION_ROWS + r) * 3 + j]
    }
    pub fn nz_global(&self, k: usize, i: usize) -> usize {
        self.global[4 * (k - 1) + i]
    }
    pub fn nz_local(&self, k: usize, r: usize, i: usize) -> usize {
        self.local[(LOCAL_ROWS * (k - 1) + r) * 3 + i]
    }

    /// Builds the maps and the pattern for horizon `n` (n >= 1).
    pub fn new(n: usize) -> Self {
        let mut l = Layout {
            n,
            a_entries: mask_entries(a_d_structural),
            b_entries: mask_entries(b_d_structural),
            a_pattern: CscMatrix::zeros((0, 0)),
            dyn_a: Vec::new(),
            dyn_b: Vec::new(),
            swing: Vec::new(),
            friction: Vec::new(),
            global: Vec::new(),
            local: Vec::new(),
        };
        let mut t = Triplets::default();
        // Dynamics: +I on x_{k+1}, -A_d on x_k (k >= 1), -B_d on u_k.
        for k in 0..n {
            for j in 0..NX {
                t.fixed(l.row_dyn(k, j), l.var_x(k + 1, j), 1.0);
            }
            if k >= 1 {
                for &(r, c) in &l.a_entries {
                    l.dyn_a.push(t.slot(l.row_dyn(k, r), l.var_x(k, c)));
                }
            }
            for &(r, c) in &l.b_entries {
                l.dyn_b
                    .push(t.slot(l.row_dyn(k, r), l.var_u(k, c / 3, c % 3)));
            }
        }
        for k in 0..n {
            for leg in 0..LEGS {
                for j in 0..3 {
                    l.swing
                        .push(t.slot(l.row_swing(k, leg, j), l.var_u(k, leg, j)));
                }
            }
        }
        for k in 0..n {
            for leg in 0..LEGS {
                for r in 0..FRICTION_ROWS {
                    for j in 0..3 {
                        l.friction
                            .push(t.slot(l.row_friction(k, leg, r), l.var_u(k, leg, j)));
                    }
                }
            }
        }
        for k in 1..=n {
            for &j in &GLOBAL_STATE {
                l.global.push(t.slot(l.row_global(k), l.var_x(k, j)));
            }
            t.fixed(l.row_global(k), l.var_slack(k, 0), -1.0);
        }
        for k in 1..=n {
            for r in 0..LOCAL_ROWS {
                for j in local_state(r) {
                    l.local.push(t.slot(l.row_local(k, r), l.var_x(k, j)));
                }
                t.fixed(l.row_local(k, r), l.var_slack(k, 1 + r), -1.0);
            }
        }
        for k in 1..=n {
            for s in 0..SLACKS_PER_STEP {
                t.fixed(l.row_slack(k, s), l.var_slack(k, s), -1.0);
            }
        }
        let (pattern, nz_of_slot) = t.into_csc(l.n_rows(), l.n_var());
        for map in [
            &mut l.dyn_a,
            &mut l.dyn_b,
            &mut l.swing,
            &mut l.friction,
            &mut l.global,
            &mut l.local,
        ] {
            for v in map.iter_mut() {
                *v = nz_of_slot[*v];
            }
        }
        l.a_pattern = pattern;
        l
    }

    /// Diagonal P (upper triangular by construction) of the cost: 2 Q on every x_k, 2 R on every
    /// force component, 2 slack_quadratic on every slack (cost = 1/2 z'Pz + q'z).
    pub fn cost_matrix(
        &self,
        q_weights: &[f64; 12],
        r: f64,
        slack_quadratic: f64,
    ) -> CscMatrix<f64> {
        let nv = self.n_var();
        let diag: Vec<f64> = (0..nv)
            .map(|i| {
                if i < NX * self.n {
                    2.0 * q_weights[i % NX]
                } else if i < self.first_slack() {
                    2.0 * r
                } else {
                    2.0 * slack_quadratic
                }
            })
            .collect();
        CscMatrix::new(nv, nv, (0..=nv).collect(), (0..nv).collect(), diag)
    }
}

fn mask_entries(mask: fn(usize, usize) -> bool) -> Vec<(usize, usize)> {
    (0..12)
        .flat_map(|r| (0..12).map(move |c| (r, c)))
        .filter(|&(r, c)| mask(r, c))
        .collect()
}

/// Triplet collector: every entry is a slot; `into_csc` sorts them into CSC order and returns the
/// nzval index of each slot.
#[derive(Default)]
pub(crate) struct Triplets {
    entries: Vec<(usize, usize, f64)>, // (row, col, initial value)
}

impl Triplets {
    pub(crate) fn slot(&mut self, row: usize, col: usize) -> usize {
        self.entries.push((row, col, 0.0));
        self.entries.len() - 1
    }
    pub(crate) fn fixed(&mut self, row: usize, col: usize, value: f64) {
        self.entries.push((row, col, value));
    }
    pub(crate) fn into_csc(self, m: usize, n: usize) -> (CscMatrix<f64>, Vec<usize>) {
        let mut order: Vec<usize> = (0..self.entries.len()).collect();
        order.sort_by_key(|&i| (self.entries[i].1, self.entries[i].0));
        let mut colptr = vec![0usize; n + 1];
        let mut rowval = Vec::with_capacity(order.len());
        let mut nzval = Vec::with_capacity(order.len());
        let mut nz_of_slot = vec![0usize; order.len()];
        for (nz, &i) in order.iter().enumerate() {
            let (row, col, v) = self.entries[i];
            colptr[col + 1] += 1;
            rowval.push(row);
            nzval.push(v);
            nz_of_slot[i] = nz;
        }
        for c in 0..n {
            colptr[c + 1] += colptr[c];
        }
        (CscMatrix::new(m, n, colptr, rowval, nzval), nz_of_slot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_has_no_duplicate_entries_and_sorted_rows() {
        let l = Layout::new(4);
        let a = &l.a_pattern;
        assert_eq!((a.m, a.n), (l.n_rows(), l.n_var()));
        for c in 0..a.n {
            let rows = &a.rowval[a.colptr[c]..a.colptr[c + 1]];
            assert!(rows.windows(2).all(|w| w[0] < w[1]), "column {c}");
        }
        a.check_format().unwrap();
    }

    #[test]
    fn maps_point_at_their_row_and_column() {
        let l = Layout::new(3);
        let a = &l.a_pattern;
        let col_of = |nz: usize| (0..a.n).find(|&c| a.colptr[c] <= nz && nz < a.colptr[c + 1]);
        let nz = l.nz_friction(2, 3, 4, 1);
        assert_eq!(a.rowval[nz], l.row_friction(2, 3, 4));
        assert_eq!(col_of(nz), Some(l.var_u(2, 3, 1)));
        let nz = l.nz_local(3, 2, 2);
        assert_eq!(a.rowval[nz], l.row_local(3, 2));
        assert_eq!(col_of(nz), Some(l.var_x(3, 0)));
        let nz = l.nz_dyn_a(1, 0);
        assert_eq!(col_of(nz), Some(l.var_x(1, 0)));
        assert_eq!(a.rowval[nz], l.row_dyn(1, 0));
    }

    #[test]
    fn row_and_variable_blocks_tile_the_dimensions() {
        let l = Layout::new(10);
        assert_eq!(l.n_var(), 290);
        assert_eq!(l.n_rows(), 580);
        assert_eq!(l.row_slack(10, 4), l.n_rows() - 1);
        assert_eq!(l.var_slack(10, 4), l.n_var() - 1);
        assert_eq!(l.row_friction(0, 0, 0), l.n_eq());
    }
}
