//! Convex single-rigid-body MPC over ground reaction forces with global and local CBF rows
//! (paper Sec. IV, eq. MPC), solved by clarabel. Every [`Mpc::solve`] only rewrites values of a
//! QP whose solver was set up before; nothing is allocated in steady state.
//!
//! Three formulations of the same problem ([`MpcFormulation`]):
//! - full (default): the sparse (x, u) QP with one fixed pattern, set up once in [`Mpc::new`]
//!   ([`layout`], [`assemble`]);
//! - sparse: the same without swing-leg forces and rows and without inactive CBF rows
//!   ([`sparse`]);
//! - condensed: states eliminated ([`prediction`]), variables only for stance forces and active
//!   CBF rows ([`condensed`]).
//!
//! The patterns of the last two follow the horizon's contact pattern, so one solver per pattern
//! is built on first use and kept in a bounded cache ([`pattern`]). A reduced solve that fails
//! (clarabel ends short of the tolerance or without a solution, rare: its equilibration comes
//! from the first instance of the pattern) is solved again by the full formulation ([`full`]), which the
//! reduced backends keep for that purpose; the retries are counted in [`CacheStats::rescues`].
//!
//! Modules: [`config`] parameters, [`input`] per-solve inputs, [`srb`] model and discretisation,
//! [`cbf`] barrier rows, [`friction`] pyramid rows, [`qp`] clarabel, [`output`] results.

pub mod active_set;
pub mod assemble;
pub mod cbf;
pub mod condensed;
pub mod config;
pub mod friction;
pub mod full;
pub mod input;
pub mod layout;
pub mod output;
pub mod pattern;
pub mod prediction;
pub mod qp;
pub mod sparse;
pub mod srb;

use std::time::Instant;

use clarabel::solver::SolverStatus;
use nalgebra::{Matrix3, SVector, Vector2, Vector3};

pub use config::{CbfConfig, MpcConfig, MpcFormulation, GRAVITY};
pub use input::{GlobalCbfInput, LocalCbfInput, MpcInput};
pub use output::{CscParts, Fallback, MpcOutput, MpcStatus, QpData};
pub use pattern::CacheStats;

use crate::error::{Error, Result};
use condensed::CondensedQp;
use full::FullQp;
use layout::NX;
use pattern::PatternCache;
use prediction::Prediction;
use qp::Qp;
use sparse::SparseQp;
use srb::Vec12;

/// Slack above which a CBF row counts as relaxed.
pub const RELAXED_THRESHOLD: f64 = 1e-6;

/// Solvers kept by the condensed formulation (one per contact/CBF pattern). A trot, walk, pace or
/// bound visits about ten patterns per CBF combination; 64 leaves room for gait transitions and
/// early or late touchdowns before the least recently used solver is dropped.
pub const PATTERN_CACHE_CAPACITY: usize = 64;

/// The MPC: configuration, the preallocated input and output, and the solver(s).
pub struct Mpc {
    cfg: MpcConfig,
    inv_inertia_body: Matrix3<f64>,
    backend: Backend,
    input: MpcInput,
    output: MpcOutput,
    last_good: Option<[Vector3<f64>; 4]>,
}

enum Backend {
    Full(Box<FullQp>),
    /// Sparse or condensed: one solver per pattern.
    Pattern(Box<PatternBackend>),
}

/// The solver of one pattern, in the sparse or the condensed formulation.
enum PatternQp {
    Sparse(SparseQp),
    Condensed(CondensedQp),
}

impl PatternQp {
    fn update(&mut self, cfg: &MpcConfig, pred: &Prediction, input: &MpcInput) -> Result<()> {
        match self {
            PatternQp::Sparse(q) => q.update(cfg, pred, input),
            PatternQp::Condensed(q) => q.update(cfg, pred, input),
        }
    }
    fn solve(&mut self) -> (SolverStatus, u32) {
        match self {
            PatternQp::Sparse(q) => q.solve(),
            PatternQp::Condensed(q) => q.solve(),
        }
    }
    fn last_max_slack(&self) -> f64 {
        match self {
            PatternQp::Sparse(q) => q.last_max_slack(),
            PatternQp::Condensed(q) => q.last_max_slack(),
        }
    }
    fn qp(&self) -> Option<&Qp> {
        match self {
            PatternQp::Sparse(q) => Some(q.qp()),
            PatternQp::Condensed(q) => q.qp(),
        }
    }
    fn qp_mut(&mut self) -> Option<&mut Qp> {
        match self {
            PatternQp::Sparse(q) => Some(q.qp_mut()),
            PatternQp::Condensed(q) => q.qp_mut(),
        }
    }
}

struct PatternBackend {
    condense: bool,
    pred: Prediction,
    cache: PatternCache<PatternQp>,
    /// Cache index of the pattern of the last update.
    current: usize,
    /// Scratch: the 12 force components of every step of the last solution.
    u: Vec<Vec12>,
    /// The full formulation, solved when the pattern's solve fails.
    rescue: FullQp,
    /// The last solution is the rescue's.
    rescued: bool,
    /// Solves handed to the rescue.
    rescues: u64,
}

impl PatternBackend {
    fn update(
        &mut self,
        cfg: &MpcConfig,
        inv_inertia: &Matrix3<f64>,
        input: &MpcInput,
    ) -> Result<()> {
        if self.condense {
            self.pred.compute(cfg, inv_inertia, input);
        } else {
            self.pred.compute_models(cfg, inv_inertia, input);
        }
        let global = input.hazard.is_some() && cfg.cbf.global_enabled;
        let local = input.slope.is_some() && cfg.cbf.local_enabled;
        self.rescued = false;
        let (pred, condense) = (&self.pred, self.condense);
        self.current = self
            .cache
            .get_or_build(&input.contact, global, local, |key| {
                Ok::<_, Error>(if condense {
                    PatternQp::Condensed(CondensedQp::build(key, cfg, pred, input)?)
                } else {
                    // Equilibrated on the nominal instance with this pattern's contact flags
                    // and CBF rows, as the full formulation's solver is.
                    let n = key.contact.len();
                    let mut nominal = nominal_input(n);
                    nominal.contact.clone_from(&key.contact);
                    if !key.global {
                        nominal.hazard = None;
                    }
                    if !key.local {
                        nominal.slope = None;
                    }
                    let mut nominal_pred = Prediction::new(n);
                    nominal_pred.compute_models(cfg, inv_inertia, &nominal);
                    PatternQp::Sparse(SparseQp::build(key, cfg, &nominal_pred, &nominal)?)
                })
            })?;
        self.cache.get_mut(self.current).update(cfg, pred, input)
    }
}

impl Mpc {
    /// Validates `cfg` and sets clarabel up on a nominal instance (the full formulation's only
    /// solver; for the reduced ones, the solver of the all-stance pattern with both CBF rows).
    pub fn new(cfg: MpcConfig) -> Result<Self> {
        cfg.validate()?;
        let inv_inertia_body = cfg.inertia.try_inverse().ok_or(Error::InvalidConfig {
            field: "mpc.inertia",
            reason: "inertia must be invertible",
        })?;
        let n = cfg.horizon;
        let input = MpcInput::new(n);
        let mut nominal = nominal_input(n);
        let full = FullQp::new(&cfg, &inv_inertia_body, &nominal)?;
        let backend = match cfg.formulation {
            MpcFormulation::Full => Backend::Full(Box::new(full)),
            MpcFormulation::Sparse | MpcFormulation::Condensed => {
                let mut c = PatternBackend {
                    condense: cfg.formulation == MpcFormulation::Condensed,
                    pred: Prediction::new(n),
                    cache: PatternCache::new(PATTERN_CACHE_CAPACITY),
                    current: 0,
                    u: vec![Vec12::zeros(); n],
                    rescue: full,
                    rescued: false,
                    rescues: 0,
                };
                nominal.contact.fill([true; 4]);
                c.update(&cfg, &inv_inertia_body, &nominal)?;
                Backend::Pattern(Box::new(c))
            }
        };
        let mut output = MpcOutput::new(n);
        output.predicted.fill(input.x0);
        Ok(Self {
            cfg,
            inv_inertia_body,
            backend,
            input,
            output,
            last_good: None,
        })
    }

    /// The preallocated input (per-step vectors of length N); overwrite it before `solve()`.
    pub fn input_mut(&mut self) -> &mut MpcInput {
        &mut self.input
    }

    /// The current input.
    pub fn input(&self) -> &MpcInput {
        &self.input
    }

    pub fn config(&self) -> &MpcConfig {
        &self.cfg
    }

    /// The last output.
    pub fn output(&self) -> &MpcOutput {
        &self.output
    }

    /// Counters of a reduced formulation's solver cache and rescues (`None` for the full
    /// formulation).
    pub fn cache_stats(&self) -> Option<CacheStats> {
        match &self.backend {
            Backend::Full(_) => None,
            Backend::Pattern(c) => Some(CacheStats {
                rescues: c.rescues,
                ..c.cache.stats()
            }),
        }
    }

    /// Forgets the predicted active sets of every solver (after a reset: the next solves are
    /// clarabel's, as in a new `Mpc`).
    pub fn forget_active_sets(&mut self) {
        match &mut self.backend {
            Backend::Full(f) => f.qp.forget_active_set(),
            Backend::Pattern(c) => {
                c.rescue.qp.forget_active_set();
                for q in c.cache.values_mut() {
                    if let Some(qp) = q.qp_mut() {
                        qp.forget_active_set();
                    }
                }
            }
        }
    }

    /// Validates the input and writes it into the solver without solving. No heap allocation,
    /// except that the condensed formulation builds the solver of a pattern on its first use.
    pub fn update(&mut self) -> Result<()> {
        self.input.validate(self.cfg.horizon)?;
        match &mut self.backend {
            Backend::Full(f) => f.update(&self.cfg, &self.inv_inertia_body, &self.input),
            Backend::Pattern(c) => c.update(&self.cfg, &self.inv_inertia_body, &self.input),
        }
    }

    /// Validates the input, updates the QP in place and solves it. A solver failure is not an
    /// error: the output is flagged in `status` and carries finite fallback forces.
    pub fn solve(&mut self) -> Result<&MpcOutput> {
        let start = Instant::now();
        self.update()?;
        let usable = |s| matches!(s, SolverStatus::Solved | SolverStatus::AlmostSolved);
        let (mut status, mut iterations) = match &mut self.backend {
            Backend::Full(f) => f.solve(),
            Backend::Pattern(c) => c.cache.get_mut(c.current).solve(),
        };
        // A reduced solve that stopped short of the tolerance (AlmostSolved) or failed is solved
        // again by the full formulation, so that the answer stays the full formulation's.
        if let (true, Backend::Pattern(c)) = (status != SolverStatus::Solved, &mut self.backend) {
            c.rescue
                .update(&self.cfg, &self.inv_inertia_body, &self.input)?;
            let (s, it) = c.rescue.solve();
            (status, iterations) = (s, iterations + it);
            c.rescued = true;
            c.rescues += 1;
        }
        let usable = usable(status);
        let read = if usable { self.read_solution() } else { None };
        let from_active_set = usable
            && match &self.backend {
                Backend::Full(f) => f.qp.accepted(),
                Backend::Pattern(c) if c.rescued => c.rescue.qp.accepted(),
                Backend::Pattern(c) => c.cache.get(c.current).qp().is_some_and(Qp::accepted),
            };
        let out = &mut self.output;
        out.iterations = iterations;
        out.from_active_set = from_active_set;
        if let Some(max_slack) = read {
            out.max_slack = max_slack;
            out.relaxed = max_slack > RELAXED_THRESHOLD;
            out.forces = out.force_plan[0];
            out.status = if status == SolverStatus::Solved {
                MpcStatus::Solved
            } else {
                MpcStatus::AlmostSolved
            };
            self.last_good = Some(out.forces);
        } else {
            let max_slack = self.last_iterate_max_slack();
            self.output.max_slack = max_slack;
            self.output.relaxed = self.output.max_slack > RELAXED_THRESHOLD;
            let solver = if usable {
                "NonFiniteSolution"
            } else {
                qp::status_name(status)
            };
            let fallback = self.apply_fallback();
            self.output.status = MpcStatus::Failed { solver, fallback };
        }
        self.output.solve_time_s = start.elapsed().as_secs_f64();
        Ok(&self.output)
    }

    /// Writes force_plan and predicted from a finite solution and returns its largest slack;
    /// `None` (output untouched) if the solution is not finite.
    fn read_solution(&mut self) -> Option<f64> {
        let out = &mut self.output;
        let input = &self.input;
        match &mut self.backend {
            Backend::Full(f) => f.read_solution(input, &mut out.force_plan, &mut out.predicted),
            Backend::Pattern(c) if c.rescued => {
                c.rescue
                    .read_solution(input, &mut out.force_plan, &mut out.predicted)
            }
            Backend::Pattern(c) => match c.cache.get(c.current) {
                PatternQp::Condensed(qp) => {
                    let max_slack = qp.read_solution(&mut out.force_plan, &mut c.u)?;
                    for (k, pred) in out.predicted.iter_mut().enumerate() {
                        *pred = c.pred.state(k + 1, &c.u) + c.pred.shift;
                    }
                    Some(max_slack)
                }
                PatternQp::Sparse(qp) => {
                    let max_slack = qp.read_solution(&mut out.force_plan, &mut out.predicted)?;
                    out.predicted.iter_mut().for_each(|x| *x += c.pred.shift);
                    Some(max_slack)
                }
            },
        }
    }

    /// Largest slack of the solver's last iterate (for diagnosis after a failure).
    fn last_iterate_max_slack(&self) -> f64 {
        match &self.backend {
            Backend::Full(f) => f.last_max_slack(),
            Backend::Pattern(c) if c.rescued => c.rescue.last_max_slack(),
            Backend::Pattern(c) => c.cache.get(c.current).last_max_slack(),
        }
    }

    /// Writes fallback forces into the output (see [`Fallback`]).
    fn apply_fallback(&mut self) -> Fallback {
        let stance = self.input.contact[0];
        let out = &mut self.output;
        if let Some(last) = self.last_good {
            for ((f, last), &on) in out.forces.iter_mut().zip(last).zip(&stance) {
                *f = if on { last } else { Vector3::zeros() };
            }
            return Fallback::LastGood;
        }
        let n_stance = stance.iter().filter(|&&s| s).count();
        let r = self.input.plane.rotation();
        for (f, &on) in out.forces.iter_mut().zip(&stance) {
            *f = if on {
                let weight = Vector3::new(0.0, 0.0, self.cfg.mass * GRAVITY / n_stance as f64);
                let fp = r.transpose() * weight;
                let fn_ = fp.z.clamp(self.cfg.f_min, self.cfg.f_max);
                let lim = self.cfg.mu * fn_;
                r * Vector3::new(fp.x.clamp(-lim, lim), fp.y.clamp(-lim, lim), fn_)
            } else {
                Vector3::zeros()
            };
        }
        Fallback::EqualLoad
    }

    /// The QP of the last solve or update (P upper-triangular CSC, q, A, b and the cone sizes):
    /// for the condensed formulation the reduced QP of the current pattern. For comparison with
    /// a reference implementation. Allocates.
    pub fn qp_data(&self) -> QpData {
        let parts = |m: &clarabel::algebra::CscMatrix<f64>| CscParts {
            nrows: m.m,
            ncols: m.n,
            colptr: m.colptr.clone(),
            rowval: m.rowval.clone(),
            nzval: m.nzval.clone(),
        };
        match &self.backend {
            Backend::Full(f) => QpData {
                p: parts(&f.qp.p),
                q: f.qp.q.clone(),
                a: parts(&f.qp.a),
                b: f.qp.b.clone(),
                zero_cone: f.layout.n_eq(),
                nonneg_cone: f.layout.n_ineq(),
            },
            Backend::Pattern(c) => match c.cache.get(c.current).qp() {
                Some(qp) => {
                    let zero_cone = match c.cache.get(c.current) {
                        PatternQp::Sparse(_) => NX * self.cfg.horizon,
                        PatternQp::Condensed(_) => 0,
                    };
                    QpData {
                        p: parts(&qp.p),
                        q: qp.q.clone(),
                        a: parts(&qp.a),
                        b: qp.b.clone(),
                        zero_cone,
                        nonneg_cone: qp.b.len() - zero_cone,
                    }
                }
                None => {
                    let empty = clarabel::algebra::CscMatrix::zeros((0, 0));
                    QpData {
                        p: parts(&empty),
                        q: Vec::new(),
                        a: parts(&empty),
                        b: Vec::new(),
                        zero_cone: 0,
                        nonneg_cone: 0,
                    }
                }
            },
        }
    }
}

#[cfg(test)]
impl Mpc {
    /// Sets the iteration limit of every built solver and of later builds (to provoke failures).
    fn set_max_iter_for_test(&mut self, max_iter: u32) {
        self.cfg.max_iter = max_iter;
        match &mut self.backend {
            Backend::Full(f) => f.qp.set_settings_for_test(&self.cfg),
            Backend::Pattern(c) => {
                c.rescue.qp.set_settings_for_test(&self.cfg);
                for q in c.cache.values_mut() {
                    if let Some(qp) = q.qp_mut() {
                        qp.set_settings_for_test(&self.cfg);
                    }
                }
            }
        }
    }
}

/// Instance with every updatable entry at a typical non-zero magnitude (all legs in swing so the
/// swing coefficients are 1, nominal Go1 lever arms, hazard and slope active, yaw 45 deg so both
/// omega components appear in the local rows). Used only for clarabel's one-time equilibration.
fn nominal_input(n: usize) -> MpcInput {
    let mut input = MpcInput::new(n);
    let yaw = std::f64::consts::FRAC_PI_4;
    let mut x = SVector::<f64, NX>::zeros();
    x[2] = yaw;
    x[5] = 0.3;
    input.x0 = x;
    input.x_ref.fill(x);
    let levers = [(1.0, -1.0), (1.0, 1.0), (-1.0, -1.0), (-1.0, 1.0)]
        .map(|(sx, sy)| Vector3::new(0.19 * sx, 0.13 * sy, -0.28));
    input.foot_lever.fill(levers);
    input.contact.fill([false; 4]);
    let d = Vector2::new(1.0, 1.0).normalize();
    input.hazard = Some(GlobalCbfInput {
        direction_xy: d,
        boundary_point_xy: d,
    });
    input.slope = Some(LocalCbfInput {
        pitch: 0.1,
        roll: 0.1,
    });
    input
}

#[cfg(test)]
mod tests;
