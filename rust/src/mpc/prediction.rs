//! Condensing: the predicted states as an affine function of the forces,
//! x_k = xbar_k + sum_{j<k} Gamma_{k,j} u_j (k = 1..N), and the cost in the forces alone.
//!
//! With the transitions x_{k+1} = A_k x_k + B_k u_k + C_k (paper eq. MPC, `srb::discretise`):
//! - free response xbar_1 = A_0 x_0 + C_0, xbar_{k+1} = A_k xbar_k + C_k;
//! - Gamma_{k+1,k} = B_k, Gamma_{k+1,j} = A_k Gamma_{k,j} (j < k);
//! - cost sum_k (x_k - r_k)' Q (x_k - r_k) + R |u|^2 = u' (H + R) u + 2 g' u + const with
//!   H_{ij} = sum_k Gamma_{k,i}' Q Gamma_{k,j} and g_j = sum_k Gamma_{k,j}' Q (xbar_k - r_k).
//!
//! H and g come from backward recursions (V_k = Q Gamma_{k,j} + A_k' V_{k+1}, H_{ij} = B_i' V_{i+1}
//! for i >= j; lambda_k = Q e_k + A_k' lambda_{k+1}, g_j = B_j' lambda_{j+1}), and every product
//! with A_k uses its structure A_k = I + E (E: rpy <- omega and p <- v blocks only, A^2 = 0 in
//! `srb`). Blocks span all twelve force components of a step; the condensed QP picks the stance
//! columns. All buffers are allocated once for the horizon.

use nalgebra::{Matrix3, SMatrix};

use super::assemble;
use super::config::MpcConfig;
use super::input::MpcInput;
use super::layout::NX;
use super::srb::{Discrete, Mat12, Vec12, OMEGA, POS, RPY, VEL};

/// Prediction matrices of one instance, in the shifted coordinates of `assemble::origin_shift`.
#[derive(Debug, Clone)]
pub struct Prediction {
    pub n: usize,
    /// Transition models k -> k+1, k = 0..N-1.
    pub model: Vec<Discrete>,
    /// Free response xbar_k at `xbar[k - 1]`, k = 1..N.
    pub xbar: Vec<Vec12>,
    /// Gamma_{k,j} at `gamma[(k - 1) * n + j]`, k = 1..N, j < k.
    gamma: Vec<Mat12>,
    /// H_{ij} at `hess[i * n + j]`, i >= j.
    hess: Vec<Mat12>,
    /// g_j, j = 0..N-1.
    pub grad: Vec<Vec12>,
    /// The origin shift of the instance.
    pub shift: Vec12,
}

/// A X for X with 12 rows, using A = I + E.
fn a_mul<const C: usize>(a: &Mat12, x: &SMatrix<f64, 12, C>) -> SMatrix<f64, 12, C> {
    let mut y = *x;
    let rpy = a.fixed_view::<3, 3>(RPY, OMEGA) * x.fixed_rows::<3>(OMEGA);
    let pos = a.fixed_view::<3, 3>(POS, VEL) * x.fixed_rows::<3>(VEL);
    let mut top = y.fixed_rows_mut::<3>(RPY);
    top += rpy;
    let mut mid = y.fixed_rows_mut::<3>(POS);
    mid += pos;
    y
}

/// A' X for X with 12 rows, using A = I + E.
fn a_tr_mul<const C: usize>(a: &Mat12, x: &SMatrix<f64, 12, C>) -> SMatrix<f64, 12, C> {
    let mut y = *x;
    let omega = a.fixed_view::<3, 3>(RPY, OMEGA).transpose() * x.fixed_rows::<3>(RPY);
    let vel = a.fixed_view::<3, 3>(POS, VEL).transpose() * x.fixed_rows::<3>(POS);
    let mut w = y.fixed_rows_mut::<3>(OMEGA);
    w += omega;
    let mut v = y.fixed_rows_mut::<3>(VEL);
    v += vel;
    y
}

impl Prediction {
    pub fn new(n: usize) -> Self {
        let zero = Discrete {
            a: Mat12::identity(),
            b: Mat12::zeros(),
            c: Vec12::zeros(),
        };
        Self {
            n,
            model: vec![zero; n],
            xbar: vec![Vec12::zeros(); n],
            gamma: vec![Mat12::zeros(); n * n],
            hess: vec![Mat12::zeros(); n * n],
            grad: vec![Vec12::zeros(); n],
            shift: Vec12::zeros(),
        }
    }

    /// Gamma_{k,j}: response of x_k (k = 1..N) to u_j (j < k).
    pub fn gamma(&self, k: usize, j: usize) -> &Mat12 {
        &self.gamma[(k - 1) * self.n + j]
    }

    /// Block (i, j) of H (any order; H_{ji} = H_{ij}').
    pub fn hess_block(&self, i: usize, j: usize) -> &Mat12 {
        debug_assert!(i >= j);
        &self.hess[i * self.n + j]
    }

    /// Computes only the shift and the transition models (all the sparse QP needs).
    pub fn compute_models(
        &mut self,
        cfg: &MpcConfig,
        inv_inertia_body: &Matrix3<f64>,
        input: &MpcInput,
    ) {
        self.shift = assemble::origin_shift(input);
        for k in 0..self.n {
            self.model[k] = assemble::discrete_model(cfg, inv_inertia_body, input, k);
        }
    }

    /// Computes everything for `input` (validated for N steps). No allocation.
    pub fn compute(&mut self, cfg: &MpcConfig, inv_inertia_body: &Matrix3<f64>, input: &MpcInput) {
        let n = self.n;
        self.compute_models(cfg, inv_inertia_body, input);
        let mut x = input.x0 - self.shift;
        for k in 0..n {
            x = a_mul(&self.model[k].a, &x) + self.model[k].c;
            self.xbar[k] = x;
        }
        // Gamma, forward.
        for k in 1..=n {
            for j in 0..k {
                let g = if j == k - 1 {
                    self.model[k - 1].b
                } else {
                    a_mul(&self.model[k - 1].a, self.gamma(k - 1, j))
                };
                self.gamma[(k - 1) * n + j] = g;
            }
        }
        let q = Vec12::from_column_slice(&cfg.q_weights);
        // H, one backward pass per column block j.
        for j in 0..n {
            let mut v = Mat12::zeros();
            for k in (j + 1..=n).rev() {
                let qg = Mat12::from_fn(|r, c| q[r] * self.gamma(k, j)[(r, c)]);
                v = if k == n {
                    qg
                } else {
                    qg + a_tr_mul(&self.model[k].a, &v)
                };
                // H_{k-1, j} = B_{k-1}' V_k.
                self.hess[(k - 1) * n + j] = self.model[k - 1].b.tr_mul(&v);
            }
        }
        // g, one backward pass.
        let mut lambda = Vec12::zeros();
        for k in (1..=n).rev() {
            let e = self.xbar[k - 1] - (input.x_ref[k - 1] - self.shift);
            let qe = q.component_mul(&e);
            lambda = if k == n {
                qe
            } else {
                qe + a_tr_mul(&self.model[k].a, &lambda)
            };
            self.grad[k - 1] = self.model[k - 1].b.tr_mul(&lambda);
        }
    }

    /// x_k (k = 1..N, shifted coordinates) for the forces `u` (u[j] = the 12 components of step
    /// j, zero for swing legs).
    pub fn state(&self, k: usize, u: &[Vec12]) -> Vec12 {
        let mut x = self.xbar[k - 1];
        for (j, uj) in u.iter().enumerate().take(k) {
            x += self.gamma(k, j) * uj;
        }
        x
    }
}

const _: () = assert!(NX == 12);

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::mpc::config::go1_composite_inertia;

    fn instance(n: usize) -> (MpcConfig, Matrix3<f64>, MpcInput) {
        let cfg = MpcConfig {
            horizon: n,
            ..MpcConfig::default()
        };
        let inv = go1_composite_inertia().try_inverse().unwrap();
        let mut input = MpcInput::new(n);
        input.x0 = Vec12::from_fn(|i, _| 0.1 * (i as f64 + 1.0).sin());
        input.x0[2] = 0.8;
        input.x0[5] = 0.3;
        for k in 0..n {
            input.x_ref[k] = Vec12::from_fn(|i, _| 0.05 * (i as f64 + k as f64).cos());
            input.x_ref[k][2] = 0.8 + 0.03 * k as f64;
            for leg in 0..4 {
                input.foot_lever[k][leg] = Vector3::new(
                    0.19 * if leg < 2 { 1.0 } else { -1.0 } + 0.01 * k as f64,
                    0.13 * if leg % 2 == 0 { -1.0 } else { 1.0 },
                    -0.28,
                );
            }
        }
        (cfg, inv, input)
    }

    #[test]
    fn structured_products_equal_dense_ones() {
        let (cfg, inv, input) = instance(3);
        let m = assemble::discrete_model(&cfg, &inv, &input, 1);
        let x = Mat12::from_fn(|r, c| (r as f64 * 0.7 + c as f64).sin());
        assert!((a_mul(&m.a, &x) - m.a * x).amax() < 1e-14);
        assert!((a_tr_mul(&m.a, &x) - m.a.transpose() * x).amax() < 1e-14);
    }

    #[test]
    fn condensed_states_and_cost_match_the_simulated_trajectory() {
        let n = 5;
        let (cfg, inv, input) = instance(n);
        let mut p = Prediction::new(n);
        p.compute(&cfg, &inv, &input);
        let u: Vec<Vec12> = (0..n)
            .map(|k| Vec12::from_fn(|i, _| 10.0 * ((i + 3 * k) as f64).sin() + 20.0))
            .collect();
        // Simulate the shifted dynamics step by step.
        let mut x = input.x0 - p.shift;
        let mut cost = 0.0;
        let q = Vec12::from_column_slice(&cfg.q_weights);
        let mut cost_u = 0.0;
        for k in 0..n {
            x = p.model[k].a * x + p.model[k].b * u[k] + p.model[k].c;
            assert!((p.state(k + 1, &u) - x).amax() < 1e-12, "step {k}");
            let e = x - (input.x_ref[k] - p.shift);
            cost += e.dot(&q.component_mul(&e));
        }
        // u'Hu + 2 g'u + const, with the constant from u = 0.
        let mut quad = 0.0;
        for i in 0..n {
            for j in 0..n {
                let h = if i >= j {
                    *p.hess_block(i, j)
                } else {
                    p.hess_block(j, i).transpose()
                };
                quad += u[i].dot(&(h * u[j]));
            }
            cost_u += 2.0 * p.grad[i].dot(&u[i]);
        }
        let zero: Vec<Vec12> = vec![Vec12::zeros(); n];
        let c0: f64 = (1..=n)
            .map(|k| {
                let e = p.state(k, &zero) - (input.x_ref[k - 1] - p.shift);
                e.dot(&q.component_mul(&e))
            })
            .sum();
        let condensed = quad + cost_u + c0;
        assert!(
            (condensed - cost).abs() < 1e-9 * cost.abs().max(1.0),
            "{condensed} vs {cost}"
        );
    }
}
