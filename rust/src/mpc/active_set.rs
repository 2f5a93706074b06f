//! A solve from a predicted active set: before clarabel's interior-point method runs, the QP's
//! KKT conditions are solved once for a guess of which inequality rows are active, and the
//! answer is taken only when it satisfies every KKT condition, so it is the QP's optimum.
//!
//! Why: the MPC re-solves a slowly changing problem, and a pattern's solver (one per contact
//! pattern, [`super::pattern`]) meets nearly the same instance again one gait cycle later. Its
//! active set (the friction faces at their limit, the CBF rows that bind, the slacks at zero)
//! then rarely changes. For a known active set S the QP
//! `min 1/2 x'Px + q'x  s.t.  A_eq x = b_eq, A_in x <= b_in` is a linear system:
//!
//! ```text
//! [ P    A_E' ] [x]   [-q ]      E = the equality rows and the rows of S
//! [ A_E  0    ] [z] = [b_E]      z_i = 0 for the inequality rows outside S
//! ```
//!
//! which costs one LDL factorisation and a few triangular solves, against about 14 of each in an
//! interior-point solve. The solution is the optimum of the convex QP exactly when (KKT)
//! - every inequality row outside S holds: `b_i - A_i x >= -tol` (primal feasibility), and
//! - every row of S has a non-negative multiplier: `z_i >= -tol` (dual feasibility);
//!
//! stationarity and complementarity hold by construction. Otherwise clarabel solves the
//! instance as before and its solution gives the next guess (rows whose dual exceeds their
//! slack). Accepting only verified solutions is what keeps "the same answer": the difference to
//! clarabel's own solution is within its tolerance (`tol`, the same bound used here).
//!
//! The system is solved in clarabel's equilibrated space (its `data.P`, `q`, `A`, `b`, updated
//! in place by every `update_*`, and its scaling `d`), where the rows and columns are of unit
//! size, with clarabel's own QDLDL. The KKT matrix has one fixed pattern per QP: the rows
//! outside S keep their structural entries with value zero and a unit diagonal, so S changes
//! only values. A small static regularisation (sigma = 1e-10 on P, -delta = -1e-8 on the rows of E) makes the
//! matrix quasi-definite for the LDL (rows of S that are linearly dependent, as the faces of a
//! friction pyramid at zero force are, need it); iterative refinement against the unregularised
//! matrix removes its effect, and a solve whose residual does not get within
//! [`RESIDUAL_FRACTION`] of `tol` is not accepted: the nearly free internal-force directions
//! (R = 1e-5) turn a residual straight into a force error. A guess that fails a sign condition
//! is corrected (the violating rows change side) and solved again, at most [`CORRECTIONS`]
//! times. Nothing is allocated after [`ActiveSet::new`].

// The CSC loops index the column pointer, row indices, values and the maps by the same
// position; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};
use clarabel::solver::{DefaultProblemData, DefaultVariables};

use crate::error::{Error, Result};

/// Static regularisation of the rows of the guess (equilibrated units, -delta on their
/// diagonal), removed by the refinement: dependent rows (the four pyramid faces of a foot planned
/// at zero force) need it to make the matrix quasi-definite.
const ROW_REGULARIZATION: f64 = 1e-8;

/// Static regularisation of P's diagonal. P is positive definite (Q, R and the slack weights are
/// positive), so it needs far less than the rows; 1e-10 instead of the rows' 1e-8 cut the
/// refinement steps: 16 % fewer instructions per solve on the receding sequence (callgrind, 200
/// solves, 198 of them from the active set either way).
const P_REGULARIZATION: f64 = 1e-10;

/// Most iterative-refinement steps against the unregularised matrix; the refinement stops as soon
/// as the residual is within the acceptance tolerance, and a solve that does not get there is
/// not accepted.
const REFINEMENT_STEPS: usize = 8;

/// Corrections of a guess that fails the KKT conditions (rows that change side, then one more
/// factorisation) before the interior-point method takes over: a few rows that started or
/// stopped binding since the guess was taken are fixed at a tenth of a clarabel solve each.
const CORRECTIONS: usize = 5;

/// The residual of the linear system (stationarity, the rows of the guess) is accepted at this
/// fraction of clarabel's `tol`: the equations themselves are solved far tighter than
/// clarabel's stopping rule asks of its own iterate.
const RESIDUAL_FRACTION: f64 = 0.001;

/// The sign conditions (slacks of the rows outside the guess, multipliers of the rows in it)
/// are accepted at clarabel's own `tol`: a degenerate row (multiplier and slack both near zero)
/// may sit on either side within it, as it may in clarabel's answer.
const SIGN_FRACTION: f64 = 0.01;

/// The guess, the KKT matrix of the QP's pattern and its factorisation.
pub(crate) struct ActiveSet {
    n: usize,
    m_eq: usize,
    m: usize,
    /// K nzval index of each nz of P (upper triangle), in P's order.
    p_to_k: Vec<usize>,
    /// K nzval index of the diagonal (j, j), j < n.
    x_diag: Vec<usize>,
    /// K nzval index and row of each nz of A, in A's order.
    a_to_k: Vec<usize>,
    a_row: Vec<usize>,
    /// K nzval index of the diagonal (n + i, n + i).
    z_diag: Vec<usize>,
    k_vals: Vec<f64>,
    k_index: Vec<usize>,
    fact: QDLDLFactorisation<f64>,
    /// Predicted active inequality rows (index i - m_eq).
    guess: Vec<bool>,
    has_guess: bool,
    rhs: Vec<f64>,
    sol: Vec<f64>,
    res: Vec<f64>,
    /// Unscaled primal solution of the last accepted solve.
    x: Vec<f64>,
    tol: f64,
    hits: u64,
    misses: u64,
}

impl ActiveSet {
    /// Builds the KKT pattern of `data` (clarabel's equilibrated problem: P upper triangular,
    /// `m_eq` equality rows first) and its symbolic factorisation. Allocates.
    pub(crate) fn new(data: &DefaultProblemData<f64>, m_eq: usize, tol: f64) -> Result<Self> {
        let (n, m) = (data.n, data.m);
        let (p, a) = (&data.P, &data.A);
        // Rows of A as lists of (column, nz index), columns ascending: A' in K's upper block.
        let mut rows: Vec<Vec<(usize, usize)>> = vec![Vec::new(); m];
        for c in 0..n {
            for nz in a.colptr[c]..a.colptr[c + 1] {
                rows[a.rowval[nz]].push((c, nz));
            }
        }
        let mut colptr = Vec::with_capacity(n + m + 1);
        let mut rowval = Vec::new();
        let mut p_to_k = vec![0; p.nzval.len()];
        let mut x_diag = vec![0; n];
        let mut a_to_k = vec![0; a.nzval.len()];
        let mut a_row = vec![0; a.nzval.len()];
        let mut z_diag = vec![0; m];
        colptr.push(0);
        for j in 0..n {
            let mut diag = None;
            for nz in p.colptr[j]..p.colptr[j + 1] {
                let r = p.rowval[nz];
                if r > j {
                    return Err(Error::Solver {
                        stage: "active set",
                        detail: "P is not upper triangular".into(),
                    });
                }
                if r == j {
                    diag = Some(rowval.len());
                }
                p_to_k[nz] = rowval.len();
                rowval.push(r);
            }
            x_diag[j] = match diag {
                Some(k) => k,
                None => {
                    rowval.push(j);
                    rowval.len() - 1
                }
            };
            colptr.push(rowval.len());
        }
        for (i, row) in rows.iter().enumerate() {
            for &(c, nz) in row {
                a_to_k[nz] = rowval.len();
                a_row[nz] = i;
                rowval.push(c);
            }
            z_diag[i] = rowval.len();
            rowval.push(n + i);
            colptr.push(rowval.len());
        }
        let nnz = rowval.len();
        let mut k_vals = vec![0.0; nnz];
        for &k in &x_diag {
            k_vals[k] = 1.0;
        }
        for &k in &z_diag {
            k_vals[k] = -1.0;
        }
        let kkt = CscMatrix::new(n + m, n + m, colptr, rowval, k_vals.clone());
        let mut signs = vec![1i8; n + m];
        signs[n..].fill(-1);
        let opts = QDLDLSettingsBuilder::default()
            .Dsigns(signs)
            .build()
            .map_err(|e| Error::Solver {
                stage: "active set",
                detail: e.to_string(),
            })?;
        let fact = QDLDLFactorisation::new(&kkt, Some(opts)).map_err(|e| Error::Solver {
            stage: "active set",
            detail: format!("{e:?}"),
        })?;
        Ok(Self {
            n,
            m_eq,
            m,
            p_to_k,
            x_diag,
            a_to_k,
            a_row,
            z_diag,
            k_vals,
            k_index: (0..nnz).collect(),
            fact,
            guess: vec![false; m - m_eq],
            has_guess: false,
            rhs: vec![0.0; n + m],
            sol: vec![0.0; n + m],
            res: vec![0.0; n + m],
            x: vec![0.0; n],
            tol,
            hits: 0,
            misses: 0,
        })
    }

    /// Solves the KKT system of the current guess on `data`, corrects the guess up to
    /// [`CORRECTIONS`] times, and keeps the solution if it is the QP's optimum (see the module
    /// doc). `false`: no guess yet, a failed factorisation, an inaccurate linear solve, or no
    /// verified optimum within the corrections; the caller solves with clarabel. No allocation.
    pub(crate) fn try_solve(&mut self, data: &DefaultProblemData<f64>, d: &[f64]) -> bool {
        if !self.has_guess {
            return false;
        }
        for _ in 0..=CORRECTIONS {
            if !(self.factor(data) && self.solve_refined(data)) {
                break;
            }
            if self.correct_guess(data) == 0 {
                for ((x, &xs), &dj) in self.x.iter_mut().zip(&self.sol[..self.n]).zip(d) {
                    *x = xs * dj;
                }
                self.hits += 1;
                return true;
            }
        }
        self.misses += 1;
        false
    }

    /// Writes the values of K for the current guess and refactors it.
    fn factor(&mut self, data: &DefaultProblemData<f64>) -> bool {
        self.k_vals.fill(0.0);
        for (&k, &v) in self.p_to_k.iter().zip(&data.P.nzval) {
            self.k_vals[k] = v;
        }
        for &k in &self.x_diag {
            self.k_vals[k] += P_REGULARIZATION;
        }
        let (guess, m_eq) = (&self.guess, self.m_eq);
        for ((&k, &v), &i) in self.a_to_k.iter().zip(&data.A.nzval).zip(&self.a_row) {
            self.k_vals[k] = if is_active(guess, m_eq, i) { v } else { 0.0 };
        }
        for i in 0..self.m {
            self.k_vals[self.z_diag[i]] = if is_active(guess, m_eq, i) {
                -ROW_REGULARIZATION
            } else {
                -1.0
            };
        }
        self.fact.update_values(&self.k_index, &self.k_vals);
        self.fact.refactor().is_ok()
    }

    /// Solves K sol = rhs with rhs = [-q; b_E; 0] and refines against the unregularised K.
    fn solve_refined(&mut self, data: &DefaultProblemData<f64>) -> bool {
        let n = self.n;
        for (r, &q) in self.rhs[..n].iter_mut().zip(&data.q) {
            *r = -q;
        }
        for i in 0..self.m {
            self.rhs[n + i] = if is_active(&self.guess, self.m_eq, i) {
                data.b[i]
            } else {
                0.0
            };
        }
        self.sol.copy_from_slice(&self.rhs);
        self.fact.solve(&mut self.sol);
        let (tol_d, tol_p) = self.tolerances(data, RESIDUAL_FRACTION);
        for _ in 0..REFINEMENT_STEPS {
            self.residual(data);
            if norm_inf(&self.res[..n]) <= tol_d && norm_inf(&self.res[n..]) <= tol_p {
                return self.sol.iter().all(|v| v.is_finite());
            }
            self.fact.solve(&mut self.res);
            for (s, r) in self.sol.iter_mut().zip(&self.res) {
                *s += r;
            }
        }
        false
    }

    /// res = rhs - K0 sol, K0 the KKT matrix without regularisation (rows outside the guess:
    /// -z_i = 0).
    fn residual(&mut self, data: &DefaultProblemData<f64>) {
        let (n, guess, m_eq) = (self.n, &self.guess, self.m_eq);
        let (x, z) = self.sol.split_at(n);
        self.res.copy_from_slice(&self.rhs);
        let (rx, rz) = self.res.split_at_mut(n);
        let p = &data.P;
        for j in 0..n {
            for nz in p.colptr[j]..p.colptr[j + 1] {
                let (i, v) = (p.rowval[nz], p.nzval[nz]);
                rx[i] -= v * x[j];
                if i != j {
                    rx[j] -= v * x[i];
                }
            }
        }
        let a = &data.A;
        for c in 0..n {
            for nz in a.colptr[c]..a.colptr[c + 1] {
                let i = a.rowval[nz];
                if is_active(guess, m_eq, i) {
                    let v = a.nzval[nz];
                    rx[c] -= v * z[i];
                    rz[i] -= v * x[c];
                }
            }
        }
        for (i, (r, &zi)) in rz.iter_mut().zip(z).enumerate() {
            if !is_active(guess, m_eq, i) {
                *r += zi;
            }
        }
    }

    /// Tolerances of the dual and the primal conditions: `fraction` of clarabel's `tol`,
    /// relative to the size of q and b as clarabel measures its own.
    fn tolerances(&self, data: &DefaultProblemData<f64>, fraction: f64) -> (f64, f64) {
        let t = fraction * self.tol;
        (t * (1.0 + norm_inf(&data.q)), t * (1.0 + norm_inf(&data.b)))
    }

    /// The KKT conditions that the construction does not ensure: primal feasibility of the rows
    /// outside the guess (`b_i - A_i x >= -tol_p`) and non-negative multipliers of the
    /// inequality rows in it (`z_i >= -tol_d`). Each violated row changes side (a primal-dual
    /// active-set step); returns how many did (0: the solution is optimal).
    fn correct_guess(&mut self, data: &DefaultProblemData<f64>) -> usize {
        let n = self.n;
        let (tol_d, tol_p) = self.tolerances(data, SIGN_FRACTION);
        // Slacks s = b - A x of all rows, in res (free after the refinement).
        let (x, z) = self.sol.split_at(n);
        let s = &mut self.res[n..];
        s.copy_from_slice(&data.b);
        let a = &data.A;
        for c in 0..n {
            for nz in a.colptr[c]..a.colptr[c + 1] {
                s[a.rowval[nz]] -= a.nzval[nz] * x[c];
            }
        }
        let m_eq = self.m_eq;
        let mut changed = 0;
        for (i, g) in self.guess.iter_mut().enumerate() {
            let violated = if *g {
                z[m_eq + i] < -tol_d
            } else {
                s[m_eq + i] < -tol_p
            };
            if violated {
                *g = !*g;
                changed += 1;
            }
        }
        changed
    }

    /// Takes the active set of clarabel's last iterate as the next guess: the inequality rows
    /// whose (equilibrated) multiplier exceeds their slack.
    pub(crate) fn learn(&mut self, variables: &DefaultVariables<f64>) {
        let (s, z) = (&variables.s[self.m_eq..], &variables.z[self.m_eq..]);
        for ((g, &si), &zi) in self.guess.iter_mut().zip(s).zip(z) {
            *g = zi > si;
        }
        self.has_guess = true;
    }

    /// Forgets the guess (the next solve is clarabel's).
    pub(crate) fn forget(&mut self) {
        self.has_guess = false;
    }

    /// Primal solution of the last accepted solve.
    pub(crate) fn x(&self) -> &[f64] {
        &self.x
    }

    /// (accepted, rejected) solves; solves without a guess are neither.
    pub(crate) fn counts(&self) -> (u64, u64) {
        (self.hits, self.misses)
    }
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Equality rows are always in the system; inequality row i when the guess holds it.
fn is_active(guess: &[bool], m_eq: usize, row: usize) -> bool {
    row < m_eq || guess[row - m_eq]
}
