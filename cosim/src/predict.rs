//! The linear-theory answer beside the simulations: the closed loop linearised at its operating
//! point, and the measurement noise's share of σ_z, σ_θ and σ_Δu from a discrete Lyapunov
//! equation, with the loop's spectral radius per command delay.
//!
//! While no thrust limit is active every part of the loop is linear: the plant linearised at
//! z = z_ref, θ = 0 with the thrust that holds it, the unconstrained MPC's first move (a gain on
//! the augmented state), the feedback mode's filter, the observer, the delay line and the delay
//! compensation. [`LinearLoop::new`] writes one sample of that loop as code on deviations from
//! the operating point, and reads its matrices off by feeding it unit vectors. The loop is
//! `s(k+1) = A·s(k) + B·n(k)`, `y(k) = C·s(k) + D·n(k)`, with `n` the two unit-variance
//! measurement noises and `y = (z, θ, Δu_front, Δu_rear)`.
//!
//! Every figure scales with σ_n: the noise part of σ at σ_n is σ_n times the figure per unit
//! noise. The Kalman modes are the exception in principle, as their gain is tuned to σ_n; the
//! loop is built for each σ_n, so that is covered.

use delphin2_mpc::model::{self, Mat6, Mat6x2};
use delphin2_mpc::polynomial::PolyWeights;
use delphin2_mpc::{Controller, ControllerParams, Feedback};
use delphin2_plant::PlantParams;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::scenario::{Scenario, ScenarioError};
use crate::stats::Summary;
use crate::Error;

/// The outputs the loop's statistics are taken of.
const N_OUT: usize = 4;
/// Draws of the plan's distribution behind [`LinearLoop::constrained_fraction`].
const PLAN_DRAWS: usize = 20_000;
/// The longest delay a linear loop is built for, in samples: each sample adds two states (four
/// with compensation), and the eigenvalues cost the cube of the states.
pub const MAX_LINEAR_DELAY: usize = 200;
/// The largest share of constrained samples at which the prediction still counts as holding.
pub const LINEAR_REGIME: f64 = 0.01;
/// Iterations the eigenvalue search may take before the loop is called unstable.
const EIGEN_ITERATIONS: usize = 100_000;

/// The plant linearised at hover: z = z_ref, w = θ = q = 0, holding thrust. The quadratic drag
/// has no slope at w = q = 0, so the linear plant is the controller's model without its linear
/// damping, with the plant's own mass, inertia and geometry.
pub fn linear_plant(plant: &PlantParams, dt: f64) -> (model::Mat4, model::Mat4x2) {
    let hover = ControllerParams {
        m_z: plant.m_z,
        I_y: plant.I_y,
        W: plant.W,
        x_Tvf: plant.x_Tvf,
        x_Tvr: plant.x_Tvr,
        z_g: plant.z_g,
        k_z: 0.0,
        k_q: 0.0,
        ..ControllerParams::default()
    };
    let (a, b) = model::continuous(&hover);
    model::zoh(&a, &b, dt)
}

/// One closed loop, linear, in deviations from the operating point.
#[derive(Debug, Clone)]
pub struct LinearLoop {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    /// The unconstrained plan ΔU(k) (every move, thrusters inside) and the previous command
    /// u(k−1), as `plan_c·s(k) + plan_d·n(k)`.
    pub plan_c: DMatrix<f64>,
    pub plan_d: DMatrix<f64>,
    /// The limits the plan is held to, and the thrust that holds the vehicle.
    limits: Limits,
}

/// The controller's limits on its first moves, and the operating point's thrust.
#[derive(Debug, Clone, Copy)]
struct Limits {
    moves: usize,
    du: (f64, f64),
    u: (f64, f64),
    hold: [f64; 2],
}

/// Where each part of the loop's state sits in the state vector.
#[derive(Debug, Clone, Copy)]
struct Layout {
    /// The command's delay d, in samples.
    delay: usize,
    /// The commands u(k−1) … u(k−max(d, 1)), newest first.
    commands: usize,
    /// Raw measurements of depth y_z(k−1) …, newest first; then of pitch.
    history_z: usize,
    history_theta: usize,
    /// The observer's prior (Kalman modes).
    observer: bool,
    /// Δu(k−1) … Δu(k−d_c), newest first (delay compensation).
    moves: usize,
}

impl Layout {
    fn len(&self) -> usize {
        8 + 2 * self.commands + self.history_z + self.history_theta + if self.observer { 6 } else { 0 } + 2 * self.moves
    }
}

/// The pieces of the controller and the plant a linear loop is made of, built once for every
/// delay: the controller's gains do not depend on the delay it is told.
pub struct Linearised {
    feedback: Feedback,
    dt: f64,
    gain: DMatrix<f64>,
    observer: Option<Mat6x2>,
    aug_a: Mat6,
    aug_b: Mat6x2,
    weights_z: Option<PolyWeights>,
    weights_theta: Option<PolyWeights>,
    plant_a: model::Mat4,
    plant_b: model::Mat4x2,
    /// The states kept of past measurements, per channel.
    history_z: usize,
    history_theta: usize,
    limits: Limits,
}

impl Linearised {
    /// The pieces of `scenario`'s loop, with the plant linearised at hover ([`linear_plant`]).
    pub fn new(scenario: &Scenario) -> Result<Self, Error> {
        Self::with_plant(scenario, linear_plant(&scenario.plant, scenario.controller.dt))
    }

    /// [`new`](Self::new) with another linear plant (x(k+1) = A·x(k) + B·u(k), x = (z, w, θ, q)):
    /// the controller's own prediction model, say, to see what its mismatch costs.
    pub fn with_plant(scenario: &Scenario, (plant_a, plant_b): (model::Mat4, model::Mat4x2)) -> Result<Self, Error> {
        let params = &scenario.controller;
        let controller = Controller::new(params.clone()).map_err(ScenarioError::from)?;
        let aug = controller.augmented_model();
        let poly = |len: usize| PolyWeights::new(len, params.poly_order, params.dt);
        let filtered = matches!(params.feedback, Feedback::Polynomial | Feedback::PolyKalman);
        let history = |len: usize| match params.feedback {
            Feedback::Difference => 2,
            Feedback::Polynomial | Feedback::PolyKalman => len - 1,
            _ => 0,
        };
        Ok(Self {
            feedback: params.feedback,
            dt: params.dt,
            gain: controller.unconstrained_gain().clone(),
            observer: controller.observer_gain().copied(),
            aug_a: aug.a,
            aug_b: aug.b,
            weights_z: filtered.then(|| poly(params.poly_len_z)),
            weights_theta: filtered.then(|| poly(params.poly_len_theta)),
            plant_a,
            plant_b,
            history_z: history(params.poly_len_z),
            history_theta: history(params.poly_len_theta),
            limits: Limits {
                moves: params.constrained_moves.min(params.Nc),
                du: (params.du_min, params.du_max),
                u: (params.u_min, params.u_max),
                hold: scenario.plant.equilibrium_thrust(0.0),
            },
        })
    }

    /// The loop with the command `delay` samples late and the controller told `compensation`
    /// samples.
    pub fn with_delay(&self, delay: usize, compensation: usize) -> LinearLoop {
        let layout = Layout {
            delay,
            commands: delay.max(1),
            history_z: self.history_z,
            history_theta: self.history_theta,
            observer: self.observer.is_some(),
            moves: compensation,
        };
        let n = layout.len();
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, 2);
        let plan = self.gain.nrows() + 2;
        let mut c = DMatrix::zeros(N_OUT, n);
        let mut d = DMatrix::zeros(N_OUT, 2);
        let mut plan_c = DMatrix::zeros(plan, n);
        let mut plan_d = DMatrix::zeros(plan, 2);
        let mut unit = vec![0.0; n];
        for j in 0..n {
            unit[j] = 1.0;
            let (next, out) = self.sample(&layout, &unit, [0.0; 2]);
            a.set_column(j, &DVector::from_vec(next));
            c.set_column(j, &DVector::from_row_slice(&out[..N_OUT]));
            plan_c.set_column(j, &DVector::from_row_slice(&out[N_OUT..]));
            unit[j] = 0.0;
        }
        for (j, noise) in [[1.0, 0.0], [0.0, 1.0]].into_iter().enumerate() {
            let (next, out) = self.sample(&layout, &unit, noise);
            b.set_column(j, &DVector::from_vec(next));
            d.set_column(j, &DVector::from_row_slice(&out[..N_OUT]));
            plan_d.set_column(j, &DVector::from_row_slice(&out[N_OUT..]));
        }
        LinearLoop { a, b, c, d, plan_c, plan_d, limits: self.limits }
    }
}

impl LinearLoop {
    /// The loop of `scenario` with the command `delay` samples late and the controller told
    /// `compensation` samples. The scenario's own delay settings are replaced by these.
    pub fn new(scenario: &Scenario, delay: usize, compensation: usize) -> Result<Self, Error> {
        Ok(Linearised::new(scenario)?.with_delay(delay, compensation))
    }

    /// The largest modulus of the loop's eigenvalues: below 1 the loop is stable. Infinite when
    /// the eigenvalue search does not converge (the loop is not shown stable).
    pub fn spectral_radius(&self) -> f64 {
        match nalgebra::linalg::Schur::try_new(self.a.clone(), f64::EPSILON, EIGEN_ITERATIONS) {
            Some(schur) => schur.complex_eigenvalues().iter().map(|e| libm::hypot(e.re, e.im)).fold(0.0, f64::max),
            None => f64::INFINITY,
        }
    }

    /// The stationary state covariance P = A·P·Aᵀ + B·Bᵀ (by doubling: P = Σ Aᵏ·B·Bᵀ·Aᵏᵀ, the
    /// sum to 2^j terms after j steps), and its relative residual. None when the sum does not
    /// converge in 64 steps: the loop is unstable, or too close to it to have a variance.
    pub fn stationary_covariance(&self) -> Option<(DMatrix<f64>, f64)> {
        let mut p = &self.b * self.b.transpose();
        let mut power = self.a.clone();
        let mut converged = false;
        for _ in 0..64 {
            p += &power * &p * power.transpose();
            power = &power * &power;
            if !power.iter().all(|v| v.is_finite()) {
                return None;
            }
            if power.amax() < 1e-300 {
                converged = true;
                break;
            }
        }
        if !converged {
            return None;
        }
        let scale = p.amax();
        let error = (&self.a * &p * self.a.transpose() + &self.b * self.b.transpose() - &p).amax();
        // A loop the noise cannot reach (full-state feedback) has P = 0, solved exactly.
        let residual = if scale == 0.0 { error } else { error / scale };
        Some((p, residual))
    }

    /// The stationary standard deviations of (z, θ, Δu_front, Δu_rear) per unit noise, from
    /// the stationary covariance `p`.
    pub fn stationary_sigmas(&self, p: &DMatrix<f64>) -> [f64; N_OUT] {
        let y = &self.c * p * self.c.transpose() + &self.d * self.d.transpose();
        std::array::from_fn(|i| libm::sqrt(y[(i, i)]))
    }

    /// The expected population variance over samples `first..=last` of a run whose noise starts
    /// at sample 0 from rest, per unit noise: what a simulation's σ estimates. It is the mean of
    /// each sample's variance less the variance of the window's mean, from the covariance of
    /// the state and of a running sum of the outputs over the window.
    pub fn window_sigmas(&self, first: usize, last: usize) -> [f64; N_OUT] {
        let n = self.a.nrows();
        let m = n + N_OUT;
        let window = (last - first + 1) as f64;
        // The state and the sum: before the window the sum stands still ([A 0; 0 I], [B; 0]);
        // inside it the sum adds each sample's outputs ([A 0; C I], [B; D]).
        let mut skip = DMatrix::<f64>::identity(m, m);
        skip.view_mut((0, 0), (n, n)).copy_from(&self.a);
        let mut skip_in = DMatrix::<f64>::zeros(m, 2);
        skip_in.view_mut((0, 0), (n, 2)).copy_from(&self.b);
        let mut with_sum = skip.clone();
        with_sum.view_mut((n, 0), (N_OUT, n)).copy_from(&self.c);
        let mut noise_in = skip_in.clone();
        noise_in.view_mut((n, 0), (N_OUT, 2)).copy_from(&self.d);
        let mut p = DMatrix::<f64>::zeros(m, m);
        let mut mean_square = [0.0; N_OUT];
        let dd = &self.d * self.d.transpose();
        for k in 0..=last {
            let (step, input) = if k >= first { (&with_sum, &noise_in) } else { (&skip, &skip_in) };
            if k >= first {
                let y = &self.c * p.view((0, 0), (n, n)) * self.c.transpose() + &dd;
                for (i, s) in mean_square.iter_mut().enumerate() {
                    *s += y[(i, i)] / window;
                }
            }
            p = step * &p * step.transpose() + input * input.transpose();
        }
        std::array::from_fn(|i| {
            let mean = p[(n + i, n + i)] / (window * window);
            libm::sqrt((mean_square[i] - mean).max(0.0))
        })
    }

    /// The share of samples whose unconstrained plan breaks a limit (a rate limit or a thrust
    /// limit on the first constrained moves), with the loop's stationary state: what the QP
    /// would have to act on. It is counted over a fixed set of draws of the plan's Gaussian
    /// distribution, so it is the same on every run. `p` is the stationary covariance.
    pub fn constrained_fraction(&self, p: &DMatrix<f64>, sigma: f64) -> f64 {
        let cov =
            (&self.plan_c * p * self.plan_c.transpose() + &self.plan_d * self.plan_d.transpose()) * (sigma * sigma);
        let eigen = cov.symmetric_eigen();
        let root = &eigen.eigenvectors * DMatrix::from_diagonal(&eigen.eigenvalues.map(|v| libm::sqrt(v.max(0.0))));
        let m = root.nrows();
        let moves = (m - 2) / 2;
        let mut rng = <rand_chacha::ChaCha8Rng as rand_core::SeedableRng>::seed_from_u64(0);
        let mut draw = DVector::zeros(m);
        let mut plan = DVector::zeros(m);
        let mut broken = 0;
        for _ in 0..PLAN_DRAWS {
            for v in draw.iter_mut() {
                *v = standard_normal(&mut rng);
            }
            plan.gemv(1.0, &root, &draw, 0.0);
            let l = &self.limits;
            let breaks = (0..model::N_U).any(|j| {
                let mut u = l.hold[j] + plan[2 * moves + j];
                (0..l.moves).any(|i| {
                    let du = plan[2 * i + j];
                    u += du;
                    du < l.du.0 || du > l.du.1 || u < l.u.0 || u > l.u.1
                })
            });
            broken += usize::from(breaks);
        }
        broken as f64 / PLAN_DRAWS as f64
    }
}

/// One standard normal draw (Box–Muller on two uniforms in (0, 1]), by libm: the same bits on
/// every platform.
fn standard_normal(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    use rand_core::RngCore;
    let uniform = |rng: &mut rand_chacha::ChaCha8Rng| ((rng.next_u64() >> 11) + 1) as f64 / (1u64 << 53) as f64;
    let (a, b) = (uniform(rng), uniform(rng));
    libm::sqrt(-2.0 * libm::log(a)) * libm::cos(2.0 * core::f64::consts::PI * b)
}

impl Linearised {
    /// One sample of the linear loop from state `s` with measurement noise `noise`: the next
    /// state and the outputs (z, θ, Δu_front, Δu_rear) of this sample. The order is the
    /// simulation's: measure, estimate, move, send, step the plant, commit.
    fn sample(&self, layout: &Layout, s: &[f64], noise: [f64; 2]) -> (Vec<f64>, Vec<f64>) {
        let plant = [s[0], s[1], s[2], s[3]];
        let before = [s[4], s[5], s[6], s[7]];
        let mut at = 8;
        let mut take = |len: usize| {
            let part = &s[at..at + len];
            at += len;
            part
        };
        let commands = take(2 * layout.commands);
        let history_z = take(layout.history_z);
        let history_theta = take(layout.history_theta);
        let prior = take(if layout.observer { 6 } else { 0 });
        let moves = take(2 * layout.moves);
        let y = [plant[0] + noise[0], plant[2] + noise[1]];
        let samples =
            |now: f64, history: &[f64]| -> Vec<f64> { std::iter::once(now).chain(history.iter().copied()).collect() };
        let dot = |w: &[f64], x: &[f64]| -> f64 { w.iter().zip(x).map(|(a, b)| a * b).sum() };
        let fit = |w: &PolyWeights, x: &[f64]| {
            let delta: Vec<f64> = w.p0.iter().zip(&w.p_dt).map(|(a, b)| a - b).collect();
            let rate: Vec<f64> = w.d0.iter().zip(&w.d_dt).map(|(a, b)| b - a).collect();
            (dot(&delta, x), dot(&rate, x), dot(&w.p0, x))
        };
        let sz = samples(y[0], history_z);
        let st = samples(y[1], history_theta);
        let observe = |measured: [f64; 2]| -> nalgebra::Vector6<f64> {
            let l = self.observer.expect("an observer mode has a gain");
            let prior = nalgebra::Vector6::from_column_slice(prior);
            let innovation = nalgebra::Vector2::new(measured[0] - prior[4], measured[1] - prior[5]);
            prior + l * innovation
        };
        let estimate: nalgebra::Vector6<f64> = match self.feedback {
            Feedback::FullState => nalgebra::Vector6::from([
                plant[0] - before[0],
                plant[1] - before[1],
                plant[2] - before[2],
                plant[3] - before[3],
                plant[0],
                plant[2],
            ]),
            Feedback::Difference => {
                let (dt, z, t) = (self.dt, &sz, &st);
                nalgebra::Vector6::from([
                    z[0] - z[1],
                    (z[0] - 2.0 * z[1] + z[2]) / dt,
                    t[0] - t[1],
                    (t[0] - 2.0 * t[1] + t[2]) / dt,
                    z[0],
                    t[0],
                ])
            }
            Feedback::Polynomial => {
                let (dz, rz, vz) = fit(self.weights_z.as_ref().expect("weights"), &sz);
                let (d_theta, r_theta, v_theta) = fit(self.weights_theta.as_ref().expect("weights"), &st);
                nalgebra::Vector6::from([dz, rz, d_theta, r_theta, vz, v_theta])
            }
            Feedback::Kalman => observe(y),
            Feedback::PolyKalman => {
                let vz = dot(&self.weights_z.as_ref().expect("weights").p0, &sz);
                let vt = dot(&self.weights_theta.as_ref().expect("weights").p0, &st);
                observe([vz, vt])
            }
        };
        // x̃ = A^d_c·x̂ + Σ_{j=1}^{d_c} A^(j−1)·B·Δu(k−j).
        let mut predicted = estimate;
        for _ in 0..layout.moves {
            predicted = self.aug_a * predicted;
        }
        let mut push = Mat6::identity();
        for j in 0..layout.moves {
            predicted += push * self.aug_b * nalgebra::Vector2::new(moves[2 * j], moves[2 * j + 1]);
            push *= self.aug_a;
        }
        let plan = -(&self.gain * DVector::from_column_slice(predicted.as_slice()));
        let du = [plan[0], plan[1]];
        let command = [commands[0] + du[0], commands[1] + du[1]];
        let applied = if layout.delay == 0 {
            command
        } else {
            [commands[2 * (layout.delay - 1)], commands[2 * (layout.delay - 1) + 1]]
        };
        let next_plant = self.plant_a * nalgebra::Vector4::from(plant)
            + self.plant_b * nalgebra::Vector2::new(applied[0], applied[1]);
        let mut next = Vec::with_capacity(s.len());
        next.extend(next_plant.iter());
        next.extend(plant);
        next.extend(command);
        next.extend(&commands[..commands.len() - 2]);
        next.extend(&sz[..layout.history_z]);
        next.extend(&st[..layout.history_theta]);
        if layout.observer {
            // The observer is told the move that reaches the plant as far as it knows: the one
            // sent d_c samples ago, or this one.
            let told = if layout.moves == 0 {
                [du[0], du[1]]
            } else {
                [moves[2 * (layout.moves - 1)], moves[2 * (layout.moves - 1) + 1]]
            };
            next.extend((self.aug_a * estimate + self.aug_b * nalgebra::Vector2::new(told[0], told[1])).iter());
        }
        if layout.moves > 0 {
            next.extend([du[0], du[1]]);
            next.extend(&moves[..moves.len() - 2]);
        }
        let mut out = vec![plant[0], plant[2], du[0], du[1]];
        out.extend(plan.iter());
        out.extend(&commands[..2]);
        (next, out)
    }
}

/// What `cosim predict` computes.
#[derive(Debug, Clone)]
pub struct Prediction {
    pub feedback: Vec<Feedback>,
    pub sigma: Vec<f64>,
    /// The delays whose spectral radius is written, in samples.
    pub delay_steps: Vec<usize>,
    /// Without compensation (false), with it (true), or both.
    pub compensation: Vec<bool>,
    /// The longest delay the margin search tries, in samples.
    pub max_delay_steps: usize,
}

/// How the prediction flies a noise-free run: the scenario in, its summary out.
pub type Free<'a> = &'a (dyn Fn(&Scenario) -> Result<Summary, Error> + Sync);

/// One row of predict.csv: a feedback mode at one noise level.
#[derive(Debug, Clone, Serialize)]
pub struct PredictRow {
    pub feedback: Feedback,
    pub sigma_n: f64,
    /// Totals: the noise part and the noise-free run's σ, added in quadrature.
    pub sigma_z: f64,
    pub sigma_theta: f64,
    pub sigma_du: f64,
    /// The linear noise response over the statistics window.
    pub sigma_z_noise: f64,
    pub sigma_theta_noise: f64,
    pub sigma_du_noise: f64,
    /// The same from the stationary covariance (an endless run).
    pub sigma_z_stationary: f64,
    /// The linear estimate of the share of samples whose unconstrained plan breaks a limit.
    pub constrained_fraction: f64,
    /// The noise-free simulated run's σ_z, σ_θ, σ_Δu (what is left of the step).
    pub sigma_z_free: f64,
    pub sigma_theta_free: f64,
    pub sigma_du_free: f64,
    /// The noise-free run's overshoot (a fraction of the step).
    pub overshoot_noise_free: f64,
    /// The loop's spectral radius without delay.
    pub spectral_radius: f64,
    /// The first delay at which the spectral radius reaches 1, without compensation, in
    /// samples and seconds; empty when none up to the longest tried does.
    pub delay_margin_steps: Option<usize>,
    pub delay_margin: Option<f64>,
    /// The same with the controller told the delay.
    pub delay_margin_steps_compensated: Option<usize>,
    pub delay_margin_compensated: Option<f64>,
    /// The Lyapunov equation's relative residual max|A·P·Aᵀ + B·Bᵀ − P| / max|P|.
    pub lyapunov_residual: f64,
}

/// One row of predict_delays.csv: the spectral radius of one loop with one delay.
#[derive(Debug, Clone, Serialize)]
pub struct DelayRow {
    pub feedback: Feedback,
    pub sigma_n: f64,
    pub delay_steps: usize,
    pub compensated: bool,
    pub spectral_radius: f64,
}

/// `steps` samples of `dt` in seconds, as a decimal reads them (12 samples of 0.1 s are 1.2 s,
/// not 1.2000000000000002).
pub fn seconds(steps: usize, dt: f64) -> f64 {
    steps as f64 / (1.0 / dt)
}

/// `s` with its sensors made perfect, the controller left as it is (a Kalman gain tuned to
/// σ_n stays tuned to it): what is left of the step response when no noise enters.
pub fn without_noise(s: &Scenario) -> Scenario {
    let mut quiet = s.clone();
    quiet.plant.sigma_z = 0.0;
    quiet.plant.sigma_theta = 0.0;
    quiet
}

/// Refuses a scenario the linear loop cannot stand for: a pitch set-point other than 0 (the
/// plant is linearised at θ = 0), or a delay beyond [`MAX_LINEAR_DELAY`]. The network model is
/// left out: its delay, jitter and loss are not part of the linear loop.
pub fn linearisable(s: &Scenario) -> Result<(), Error> {
    if s.run.theta_ref != 0.0 {
        return Err(Error::Argument(format!(
            "the linear prediction holds at θ = 0; this scenario's theta_ref is {}",
            s.run.theta_ref
        )));
    }
    let delay = s.run.delay_steps + s.controller.delay_compensation;
    if delay > MAX_LINEAR_DELAY {
        return Err(Error::Argument(format!(
            "the linear prediction builds loops of at most {MAX_LINEAR_DELAY} samples of delay; this scenario's \
             delay_steps + delay_compensation is {delay}"
        )));
    }
    Ok(())
}

/// The first delay from 0 to `max` whose loop has a spectral radius of 1 or more.
pub fn delay_margin(s: &Scenario, compensated: bool, max: usize) -> Result<Option<usize>, Error> {
    let linearised = Linearised::new(s)?;
    Ok((0..=max).find(|&d| linearised.with_delay(d, if compensated { d } else { 0 }).spectral_radius() >= 1.0))
}

/// The prediction for every mode and noise level of `spec` on `base`, the cases in parallel.
/// `free` flies the noise-free run of a scenario ([`without_noise`]) and summarises it; the
/// prediction adds its σ in quadrature.
pub fn compute(base: &Scenario, spec: &Prediction, free: Free<'_>) -> Result<(Vec<PredictRow>, Vec<DelayRow>), Error> {
    use rayon::prelude::*;
    base.validate()?;
    linearisable(base)?;
    let cases: Vec<(Feedback, f64)> =
        spec.feedback.iter().flat_map(|&f| spec.sigma.iter().map(move |&sigma| (f, sigma))).collect();
    let done: Vec<(PredictRow, Vec<DelayRow>)> =
        cases.par_iter().map(|&(feedback, sigma)| case(base, spec, free, feedback, sigma)).collect::<Result<_, _>>()?;
    let (rows, delays): (Vec<_>, Vec<_>) = done.into_iter().unzip();
    Ok((rows, delays.into_iter().flatten().collect()))
}

/// One feedback mode at one noise level.
fn case(
    base: &Scenario,
    spec: &Prediction,
    free: Free<'_>,
    feedback: Feedback,
    sigma: f64,
) -> Result<(PredictRow, Vec<DelayRow>), Error> {
    let samples = base.samples();
    let (first, last) = (samples.div_ceil(4), samples);
    let dt = base.controller.dt;
    let mut s = base.clone();
    s.set_feedback(feedback);
    s.set_sigma(sigma);
    s.run.network = crate::network::Network::default();
    let quiet = free(&without_noise(&s))?;
    let (free_z, free_theta, free_du) = (quiet.sigma_z, quiet.sigma_theta, quiet.sigma_du);
    // The scenario's own delay, in whole samples (the network model's delay, jitter and loss
    // are not part of the linear loop); the delay rows and margins set their own.
    let linearised = Linearised::new(&s)?;
    let linear = linearised.with_delay(s.run.delay_steps, s.controller.delay_compensation);
    let (noise, stationary, residual, constrained) = match linear.stationary_covariance() {
        Some((p, residual)) => (
            linear.window_sigmas(first, last),
            linear.stationary_sigmas(&p),
            residual,
            linear.constrained_fraction(&p, sigma),
        ),
        None => ([f64::INFINITY; N_OUT], [f64::INFINITY; N_OUT], f64::NAN, 1.0),
    };
    let pooled = |v: [f64; N_OUT]| libm::sqrt((v[2] * v[2] + v[3] * v[3]) / 2.0);
    let (z, theta, du) = (sigma * noise[0], sigma * noise[1], sigma * pooled(noise));
    // The spectral radius of every delay either list or search needs, once each.
    let longest = spec.delay_steps.iter().copied().max().unwrap_or(0).max(spec.max_delay_steps).min(MAX_LINEAR_DELAY);
    let radii = |compensated: bool| -> Vec<f64> {
        (0..=longest).map(|d| linearised.with_delay(d, if compensated { d } else { 0 }).spectral_radius()).collect()
    };
    let (plain, compensated) = (radii(false), radii(true));
    let margin = |r: &[f64]| r[..=spec.max_delay_steps.min(longest)].iter().position(|&r| r >= 1.0);
    let (plain_margin, compensated_margin) = (margin(&plain), margin(&compensated));
    let row = PredictRow {
        feedback,
        sigma_n: sigma,
        sigma_z: libm::hypot(z, free_z),
        sigma_theta: libm::hypot(theta, free_theta),
        sigma_du: libm::hypot(du, free_du),
        sigma_z_noise: z,
        sigma_theta_noise: theta,
        sigma_du_noise: du,
        sigma_z_stationary: sigma * stationary[0],
        constrained_fraction: constrained,
        sigma_z_free: free_z,
        sigma_theta_free: free_theta,
        sigma_du_free: free_du,
        overshoot_noise_free: quiet.overshoot,
        spectral_radius: plain[0],
        delay_margin_steps: plain_margin,
        delay_margin: plain_margin.map(|d| seconds(d, dt)),
        delay_margin_steps_compensated: compensated_margin,
        delay_margin_compensated: compensated_margin.map(|d| seconds(d, dt)),
        lyapunov_residual: residual,
    };
    let delays = spec
        .delay_steps
        .iter()
        .flat_map(|&d| spec.compensation.iter().map(move |&with_compensation| (d, with_compensation)))
        .map(|(d, with_compensation)| DelayRow {
            feedback,
            sigma_n: sigma,
            delay_steps: d,
            compensated: with_compensation,
            spectral_radius: if with_compensation { compensated[d] } else { plain[d] },
        })
        .collect();
    Ok((row, delays))
}

/// The Kalman filter's noise weights to try by theory, and the noise level they are tuned at.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanGrid {
    pub sigma: f64,
    pub q_force: Vec<f64>,
    pub q_state: Vec<f64>,
}

impl Default for KalmanGrid {
    fn default() -> Self {
        Self {
            sigma: 1e-3,
            q_force: vec![1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0],
            q_state: vec![1e-14, 1e-12, 1e-10, 1e-8],
        }
    }
}

/// One row of kalman_tune.csv: a design, its predicted σ at the grid's noise level and its
/// noise-free overshoot.
#[derive(Debug, Clone, Serialize)]
pub struct KalmanDesign {
    pub kalman_q_force: f64,
    pub kalman_q_state: f64,
    pub sigma_n: f64,
    pub sigma_z: f64,
    pub sigma_z_noise: f64,
    pub sigma_du: f64,
    pub overshoot_noise_free: f64,
    pub constrained_fraction: f64,
}

/// The Kalman filter tuned by theory: every design of `grid` on `base` (Kalman feedback)
/// predicted at the grid's σ_n, each with one noise-free run for its overshoot and what is
/// left of its step. The best is the smallest predicted σ_z among the designs whose
/// noise-free overshoot is at most the polynomial tuner's limit and whose limits the theory
/// expects to act in no more than [`LINEAR_REGIME`] of the samples (beyond, the prediction does
/// not hold).
pub fn tune_kalman(
    base: &Scenario,
    grid: &KalmanGrid,
    free: Free<'_>,
) -> Result<(Vec<KalmanDesign>, Option<Scenario>), Error> {
    use rayon::prelude::*;
    let designs: Vec<(f64, f64)> =
        grid.q_force.iter().flat_map(|&f| grid.q_state.iter().map(move |&q| (f, q))).collect();
    let scenario = |(q_force, q_state): (f64, f64)| {
        let mut s = base.clone();
        s.set_feedback(Feedback::Kalman);
        s.set_sigma(grid.sigma);
        s.controller.kalman_q_force = q_force;
        s.controller.kalman_q_state = q_state;
        s
    };
    let spec = Prediction {
        feedback: vec![Feedback::Kalman],
        sigma: vec![grid.sigma],
        delay_steps: vec![],
        compensation: vec![],
        max_delay_steps: 0,
    };
    // A design the controller refuses (its Riccati iteration does not settle, say) is left out;
    // any other failure stops the tuning.
    let tried: Vec<Option<KalmanDesign>> = designs
        .par_iter()
        .map(|&design| {
            let (mut rows, _) = match compute(&scenario(design), &spec, free) {
                Ok(done) => done,
                Err(Error::Invalid(_)) => return Ok(None),
                Err(e) => return Err(e),
            };
            let p = rows.remove(0);
            Ok(Some(KalmanDesign {
                kalman_q_force: design.0,
                kalman_q_state: design.1,
                sigma_n: grid.sigma,
                sigma_z: p.sigma_z,
                sigma_z_noise: p.sigma_z_noise,
                sigma_du: p.sigma_du,
                overshoot_noise_free: p.overshoot_noise_free,
                constrained_fraction: p.constrained_fraction,
            }))
        })
        .collect::<Result<_, Error>>()?;
    let rows: Vec<KalmanDesign> = tried.into_iter().flatten().collect();
    let best = rows
        .iter()
        .filter(|r| r.overshoot_noise_free <= crate::tune::MAX_OVERSHOOT && r.constrained_fraction <= LINEAR_REGIME)
        .filter(|r| r.sigma_z.is_finite())
        .min_by(|a, b| a.sigma_z.total_cmp(&b.sigma_z))
        .map(|r| scenario((r.kalman_q_force, r.kalman_q_state)));
    Ok((rows, best))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{run_in_process, summarize};

    fn scenario(feedback: Feedback, sigma: f64) -> Scenario {
        let mut s = Scenario::default();
        s.set_feedback(feedback);
        s.set_sigma(sigma);
        s
    }

    const MODES: [Feedback; 5] =
        [Feedback::FullState, Feedback::Difference, Feedback::Polynomial, Feedback::Kalman, Feedback::PolyKalman];

    #[test]
    fn every_shipped_mode_is_stable_and_its_lyapunov_equation_solved() {
        for feedback in MODES {
            let linear = LinearLoop::new(&scenario(feedback, 1e-4), 0, 0).unwrap();
            let radius = linear.spectral_radius();
            assert!(radius < 1.0, "{feedback}: ρ = {radius}");
            let (_, residual) = linear.stationary_covariance().unwrap();
            assert!(residual < 1e-10, "{feedback}: residual {residual}");
        }
    }

    #[test]
    fn full_state_feedback_sees_no_noise() {
        let linear = LinearLoop::new(&scenario(Feedback::FullState, 1e-3), 0, 0).unwrap();
        assert_eq!(linear.b.amax(), 0.0);
        assert_eq!(linear.d.amax(), 0.0);
    }

    #[test]
    fn a_long_window_approaches_the_stationary_value() {
        let linear = LinearLoop::new(&scenario(Feedback::Polynomial, 1e-4), 0, 0).unwrap();
        let stationary = linear.stationary_sigmas(&linear.stationary_covariance().unwrap().0);
        let window = linear.window_sigmas(20_000, 60_000);
        for (w, s) in window.iter().zip(stationary) {
            assert!((w / s - 1.0).abs() < 1e-3, "window {w} against stationary {s}");
        }
        // The default run's window (t ≥ 30 s of 120 s) is within 1 % of the stationary value.
        for feedback in &MODES[1..] {
            let s = scenario(*feedback, 1e-4);
            let linear = LinearLoop::new(&s, 0, 0).unwrap();
            let stationary = linear.stationary_sigmas(&linear.stationary_covariance().unwrap().0);
            let n = s.samples();
            let window = linear.window_sigmas(n.div_ceil(4), n);
            for (w, s) in window.iter().zip(stationary) {
                assert!((w / s - 1.0).abs() < 0.01, "{feedback}: window {w} against stationary {s}");
            }
        }
    }

    /// The mean over `seeds` of σ² of the simulation minus the noise-free run's σ², and the
    /// standard error of that mean, for (z, θ, Δu).
    fn simulated_noise_part(s: &Scenario, seeds: u64) -> [(f64, f64); 3] {
        let free = without_noise(s);
        let f = summarize(&free, &run_in_process(&free).unwrap());
        let free = [f.sigma_z, f.sigma_theta, f.sigma_du];
        let parts: Vec<[f64; 3]> = (0..seeds)
            .map(|seed| {
                let mut run = s.clone();
                run.plant.seed = seed;
                let r = summarize(&run, &run_in_process(&run).unwrap());
                let sim = [r.sigma_z, r.sigma_theta, r.sigma_du];
                std::array::from_fn(|i| sim[i] * sim[i] - free[i] * free[i])
            })
            .collect();
        std::array::from_fn(|i| {
            let n = seeds as f64;
            let mean = parts.iter().map(|p| p[i]).sum::<f64>() / n;
            let var = parts.iter().map(|p| (p[i] - mean) * (p[i] - mean)).sum::<f64>() / (n - 1.0);
            (mean, libm::sqrt(var / n))
        })
    }

    fn predicted(s: &Scenario) -> [f64; 3] {
        let linear = LinearLoop::new(s, 0, 0).unwrap();
        let n = s.samples();
        let w = linear.window_sigmas(n.div_ceil(4), n);
        let sigma = s.sigma_noise();
        [sigma * w[0], sigma * w[1], sigma * libm::sqrt((w[2] * w[2] + w[3] * w[3]) / 2.0)]
    }

    #[test]
    fn the_noise_part_matches_the_simulation_where_no_limit_acts() {
        const SEEDS: u64 = 24;
        for feedback in [Feedback::Kalman, Feedback::Polynomial] {
            let s = scenario(feedback, 1e-4);
            let p = predicted(&s);
            let sim = simulated_noise_part(&s, SEEDS);
            for (i, name) in ["σ_z", "σ_θ", "σ_Δu"].iter().enumerate() {
                let (mean, error) = sim[i];
                let want = p[i] * p[i];
                eprintln!("{feedback} {name}: predicted² {want:.4e}, simulated {mean:.4e} ± {error:.1e}");
                assert!(
                    (mean - want).abs() <= 3.0 * error,
                    "{feedback} {name}: predicted² {want:e}, simulated {mean:e} ± {error:e}"
                );
            }
        }
    }

    #[test]
    fn with_a_linear_plant_the_whole_prediction_is_the_simulation() {
        const SEEDS: u64 = 16;
        let mut s = scenario(Feedback::Polynomial, 3e-4);
        s.plant.C_Dw = 0.0;
        s.plant.C_Dq = 0.0;
        s.controller.du_min = -1e3;
        s.controller.du_max = 1e3;
        s.controller.u_min = -1e3;
        s.controller.u_max = 1e3;
        let free = summarize(&without_noise(&s), &run_in_process(&without_noise(&s)).unwrap());
        let p = predicted(&s);
        let total =
            [libm::hypot(p[0], free.sigma_z), libm::hypot(p[1], free.sigma_theta), libm::hypot(p[2], free.sigma_du)];
        let mut mean = [0.0; 3];
        for seed in 0..SEEDS {
            let mut run = s.clone();
            run.plant.seed = seed;
            let r = summarize(&run, &run_in_process(&run).unwrap());
            assert_eq!(r.constrained_fraction, 0.0, "the limits are out of reach");
            for (m, v) in mean.iter_mut().zip([r.sigma_z, r.sigma_theta, r.sigma_du]) {
                *m += v * v / SEEDS as f64;
            }
        }
        for (i, name) in ["σ_z", "σ_θ", "σ_Δu"].iter().enumerate() {
            let simulated = libm::sqrt(mean[i]);
            eprintln!("{name}: predicted {:.4e}, simulated {simulated:.4e}", total[i]);
            assert!((simulated / total[i] - 1.0).abs() < 0.05, "{name}: predicted {} simulated {simulated}", total[i]);
        }
    }

    #[test]
    fn a_delay_the_prediction_calls_unstable_leaves_the_band_in_flight() {
        let s = scenario(Feedback::FullState, 0.0);
        let margin = delay_margin(&s, false, 40).unwrap().expect("full-state feedback has a delay margin");
        let band = |d: usize| {
            let mut run = s.clone();
            run.run.delay_steps = d;
            let rows = run_in_process(&run).unwrap();
            crate::stats::window(&rows).iter().map(|r| (r.z - run.run.z_ref).abs()).fold(0.0, f64::max)
        };
        assert!(band(margin) > 0.01, "a delay of {margin} samples stays within 1 cm");
        assert!(band(margin - 2) < 0.01, "a delay of {} samples leaves 1 cm", margin - 2);
    }

    #[test]
    fn the_predicted_share_of_constrained_samples_follows_the_simulation() {
        for (feedback, sigma) in [(Feedback::Difference, 1e-4), (Feedback::Polynomial, 3e-4), (Feedback::Kalman, 1e-3)]
        {
            let s = scenario(feedback, sigma);
            let linear = LinearLoop::new(&s, 0, 0).unwrap();
            let (p, _) = linear.stationary_covariance().unwrap();
            let predicted = linear.constrained_fraction(&p, sigma);
            let simulated = (0..8)
                .map(|seed| {
                    let mut run = s.clone();
                    run.plant.seed = seed;
                    summarize(&run, &run_in_process(&run).unwrap()).constrained_fraction
                })
                .sum::<f64>()
                / 8.0;
            eprintln!("{feedback} at {sigma}: predicted {predicted}, simulated {simulated}");
            assert!(
                (predicted - simulated).abs() < 0.05,
                "{feedback} at {sigma}: predicted {predicted}, simulated {simulated}"
            );
        }
    }

    #[test]
    fn the_kalman_filter_tuned_by_theory_flies_better_than_the_default() {
        let base = Scenario::default();
        let grid = KalmanGrid { sigma: 1e-3, q_force: vec![1e-2, 1e-1, 1.0, 10.0], q_state: vec![1e-12] };
        let free = |s: &Scenario| Ok(summarize(s, &run_in_process(s)?));
        let (designs, best) = tune_kalman(&base, &grid, &free).unwrap();
        assert_eq!(designs.len(), 4);
        let best = best.expect("a design meets the criterion");
        let chosen = designs.iter().find(|d| d.kalman_q_force == best.controller.kalman_q_force).unwrap();
        let allowed = |d: &&KalmanDesign| {
            d.overshoot_noise_free <= crate::tune::MAX_OVERSHOOT && d.constrained_fraction <= LINEAR_REGIME
        };
        assert!(allowed(&chosen), "{chosen:?}");
        assert!(designs.iter().filter(allowed).all(|d| d.sigma_z >= chosen.sigma_z), "{designs:?}");
        // The theory's choice, flown, beats the shipped weights.
        let flown = |s: &Scenario| {
            (0..3)
                .map(|seed| {
                    let mut run = s.clone();
                    run.plant.seed = seed;
                    summarize(&run, &run_in_process(&run).unwrap()).sigma_z
                })
                .sum::<f64>()
                / 3.0
        };
        let (tuned, default) = (flown(&best), flown(&scenario(Feedback::Kalman, 1e-3)));
        eprintln!("σ_z tuned by theory {tuned:e}, default {default:e}");
        assert!(tuned < default, "tuned {tuned} against default {default}");
    }

    #[test]
    fn the_hover_linearisation_beats_the_controllers_model_as_the_plant() {
        const SEEDS: u64 = 24;
        for feedback in [Feedback::Kalman, Feedback::Polynomial] {
            let s = scenario(feedback, 1e-4);
            let (a, b) = model::continuous(&s.controller);
            let own = Linearised::with_plant(&s, model::zoh(&a, &b, s.controller.dt)).unwrap().with_delay(0, 0);
            let n = s.samples();
            let own = own.window_sigmas(n.div_ceil(4), n);
            let own_du = 1e-4 * libm::sqrt((own[2] * own[2] + own[3] * own[3]) / 2.0);
            let hover = predicted(&s);
            let sim = simulated_noise_part(&s, SEEDS);
            let (sim_z, sim_du) = (libm::sqrt(sim[0].0), libm::sqrt(sim[2].0));
            eprintln!(
                "{feedback}: noise σ_z simulated {sim_z:.4e}, hover {:.4e} ({:+.1}%), controller model {:.4e} ({:+.1}%); \
                 σ_Δu simulated {sim_du:.4e}, hover {:+.1}%, controller model {:+.1}%",
                hover[0],
                100.0 * (hover[0] / sim_z - 1.0),
                1e-4 * own[0],
                100.0 * (1e-4 * own[0] / sim_z - 1.0),
                100.0 * (hover[2] / sim_du - 1.0),
                100.0 * (own_du / sim_du - 1.0)
            );
            // σ_Δu is the noise passed straight through, the same for both plants; σ_z tells.
            assert!((hover[0] - sim_z).abs() < (1e-4 * own[0] - sim_z).abs(), "{feedback}: σ_z");
        }
    }
}
