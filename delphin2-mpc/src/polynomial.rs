//! The paper's polynomial filter (§V, eq. 37): a least-squares polynomial of order `poly_order`
//! fitted to the newest `poly_len` samples of a measured signal gives the signal's value and the
//! one-sample changes of the signal and of its slope, from precomputed linear weights.

use nalgebra::DMatrix;

/// Linear functionals of a least-squares polynomial fitted to the newest samples
/// `s(k), s(k−1), …` at times `0, dt, 2dt, …`: value and slope at 0 and at dt.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyWeights {
    pub p0: Vec<f64>,
    pub p_dt: Vec<f64>,
    pub d0: Vec<f64>,
    pub d_dt: Vec<f64>,
}

impl PolyWeights {
    /// Weights for a fit of `order` on `len` samples (len ≥ order + 1).
    pub fn new(len: usize, order: usize, dt: f64) -> Self {
        // Work in units of dt so the normal equations stay well conditioned, then rescale.
        // i^j by repeated products: exact for these small integers, and no `powi`, which
        // LLVM lowers to the C runtime's `pow` on Windows.
        let v = DMatrix::from_fn(len, order + 1, |i, j| (0..j).fold(1.0, |power, _| power * i as f64));
        let vt = v.transpose();
        let pinv = (&vt * &v).try_inverse().expect("Vandermonde of distinct nodes is invertible") * vt;
        let combine = |coef: &dyn Fn(usize) -> f64| -> Vec<f64> {
            (0..len).map(|s| (0..=order).map(|j| coef(j) * pinv[(j, s)]).sum()).collect()
        };
        // In scaled time τ = t/dt: P(τ) = Σ a_j τ^j; dP/dt = (1/dt) dP/dτ.
        Self {
            p0: combine(&|j| if j == 0 { 1.0 } else { 0.0 }),
            p_dt: combine(&|_| 1.0),
            d0: combine(&|j| if j == 1 { 1.0 / dt } else { 0.0 }),
            d_dt: combine(&|j| j as f64 / dt),
        }
    }

    /// Σ p₀ᵢ²: the variance of the fitted value for white noise of unit variance on the samples.
    pub fn value_variance_gain(&self) -> f64 {
        self.p0.iter().map(|w| w * w).sum()
    }

    /// The phase delay \[s\] of the fitted value at angular frequency `omega` \[rad/s\]: the fit is a
    /// causal FIR filter `H(ω) = Σ p₀ᵢ e^(−jωi·dt)` of the samples, and a sinusoid comes out
    /// `−arg H(ω)/ω` late. A fit of order ≥ 1 follows ramps exactly, so the delay vanishes as
    /// ω → 0 and grows with ω and the length.
    pub fn value_delay(&self, omega: f64, dt: f64) -> f64 {
        let (re, im) = self.p0.iter().enumerate().fold((0.0, 0.0), |(re, im), (i, w)| {
            let a = omega * i as f64 * dt;
            (re + w * libm::cos(a), im - w * libm::sin(a))
        });
        -libm::atan2(im, re) / omega
    }

    /// The phase delay \[s\] of the rate estimate at `omega` against the true derivative (whose
    /// phase leads the signal's by π/2). The fit runs backwards in time (sample i is i·dt in
    /// the past), so the rate is `−d₀·s` with the response `R(ω) = −Σ d₀ᵢ e^(−jωi·dt)`, and
    /// the delay is `−arg(R(ω)/(jω))/ω`.
    pub fn rate_delay(&self, omega: f64, dt: f64) -> f64 {
        let (re, im) = self.d0.iter().enumerate().fold((0.0, 0.0), |(re, im), (i, w)| {
            let a = omega * i as f64 * dt;
            (re - w * libm::cos(a), im + w * libm::sin(a))
        });
        // R/(jω) = (re + j·im)·(−j)/ω = (im − j·re)/ω.
        -libm::atan2(-re, im) / omega
    }

    fn dot(w: &[f64], newest_first: impl Iterator<Item = f64>) -> f64 {
        w.iter().zip(newest_first).map(|(a, b)| a * b).sum()
    }
}

/// Newest-first history of one measured signal, with the polynomial weights for every
/// usable length precomputed (warm-up fits on fewer samples).
#[derive(Debug, Clone)]
pub struct SignalHistory {
    buf: Vec<f64>,
    head: usize,
    count: usize,
    /// weights[n] fits n samples; present for order+1 ≤ n ≤ len.
    weights: Vec<Option<PolyWeights>>,
}

/// The slice of eq. 37 for one signal: `(P(0) − P(dt), −(P'(0) − P'(dt)), P(0))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolyState {
    pub delta: f64,
    pub delta_rate: f64,
    pub value: f64,
}

impl SignalHistory {
    pub fn new(len: usize, order: usize, dt: f64) -> Self {
        let weights = (0..=len).map(|n| (n > order).then(|| PolyWeights::new(n, order, dt))).collect();
        Self { buf: vec![0.0; len], head: 0, count: 0, weights }
    }

    pub fn clear(&mut self) {
        self.count = 0;
        self.head = 0;
    }

    pub fn len(&self) -> usize {
        self.count
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    pub fn push(&mut self, s: f64) {
        let cap = self.buf.len();
        self.head = (self.head + cap - 1) % cap;
        self.buf[self.head] = s;
        self.count = (self.count + 1).min(cap);
    }

    /// The stored samples, newest first.
    pub fn iter(&self) -> impl Iterator<Item = f64> + '_ {
        let cap = self.buf.len();
        (0..self.count).map(move |i| self.buf[(self.head + i) % cap])
    }

    /// The newest stored sample.
    pub fn newest(&self) -> Option<f64> {
        self.iter().next()
    }

    /// The polynomial state with `current` as the newest sample on top of the stored ones
    /// (not stored: the controller commits at doStep). None while fewer than order+1 samples.
    pub fn poly_state(&self, current: f64) -> Option<PolyState> {
        let cap = self.buf.len();
        let n = (self.count + 1).min(cap);
        let w = self.weights[n].as_ref()?;
        let samples = || std::iter::once(current).chain(self.iter()).take(n);
        let p0 = PolyWeights::dot(&w.p0, samples());
        let p_dt = PolyWeights::dot(&w.p_dt, samples());
        let d0 = PolyWeights::dot(&w.d0, samples());
        let d_dt = PolyWeights::dot(&w.d_dt, samples());
        // The time vector runs into the past, so the physical rate is −dP/dt.
        Some(PolyState { delta: p0 - p_dt, delta_rate: -(d0 - d_dt), value: p0 })
    }

    pub fn to_vec(&self) -> Vec<f64> {
        self.iter().collect()
    }

    /// Restores the samples (newest first), as saved by [`to_vec`](Self::to_vec).
    pub fn restore(&mut self, newest_first: &[f64]) {
        self.clear();
        for &s in newest_first.iter().take(self.buf.len()).rev() {
            self.push(s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomial_fit_is_exact_on_quadratics() {
        let dt = 0.1;
        for (len, order) in [(8, 2), (5, 2), (3, 2), (6, 3)] {
            let mut h = SignalHistory::new(len, order, dt);
            // A signal s(t) = 0.3 + 0.8 t − 1.7 t²  sampled at t = k dt.
            let s = |t: f64| 0.3 + 0.8 * t - 1.7 * t * t;
            let ds = |t: f64| 0.8 - 3.4 * t;
            let k_now = 20;
            for k in 0..k_now {
                h.push(s(k as f64 * dt));
            }
            let t = k_now as f64 * dt;
            let st = h.poly_state(s(t)).unwrap();
            assert!((st.value - s(t)).abs() < 1e-12, "len {len}");
            assert!((st.delta - (s(t) - s(t - dt))).abs() < 1e-12);
            assert!((st.delta_rate - (ds(t) - ds(t - dt))).abs() < 1e-10, "len {len}: {}", st.delta_rate);
        }
    }

    #[test]
    fn the_value_delay_vanishes_at_low_frequency_and_grows_with_length() {
        let dt = 0.1;
        let short = PolyWeights::new(5, 2, dt);
        let long = PolyWeights::new(20, 2, dt);
        assert!(short.value_delay(1e-4, dt).abs() < 1e-6, "{}", short.value_delay(1e-4, dt));
        // A moving average (order 0) of n samples is late by (n − 1)·dt/2 at every low frequency.
        let average = PolyWeights { p0: vec![0.25; 4], p_dt: vec![], d0: vec![], d_dt: vec![] };
        assert!((average.value_delay(1e-3, dt) - 1.5 * dt).abs() < 1e-9);
        assert!(long.value_delay(2.0, dt).abs() > short.value_delay(2.0, dt).abs());
        assert!((short.value_variance_gain() - short.p0.iter().map(|w| w * w).sum::<f64>()).abs() < 1e-15);
        assert!(long.value_variance_gain() < short.value_variance_gain());
        // The slope of an order-2 fit is exact on ramps and parabolas: no delay at low
        // frequency; a longer fit is later at the vehicle's frequencies.
        assert!(short.rate_delay(1e-3, dt).abs() < 1e-4, "{}", short.rate_delay(1e-3, dt));
        assert!(long.rate_delay(2.0, dt) > short.rate_delay(2.0, dt));
    }

    #[test]
    fn polynomial_fit_averages_noise() {
        // White noise of unit variance on the samples: the variance of each estimate is the
        // sum of its squared weights. The fitted value must be quieter than a raw sample and
        // the rate far quieter than the two-sample difference (variance 2/dt²).
        let dt = 0.1;
        let w = PolyWeights::new(8, 2, dt);
        let gain = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
        assert!(gain(&w.p0) < 0.75, "{}", gain(&w.p0));
        assert!(gain(&w.d0) < 0.2 * 2.0 / (dt * dt), "{}", gain(&w.d0));
        // Weights of a value reproduce constants; weights of a slope annihilate them.
        assert!((w.p0.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(w.d0.iter().sum::<f64>().abs() < 1e-9);
    }

    #[test]
    fn warm_up_needs_order_plus_one_samples() {
        let mut h = SignalHistory::new(5, 2, 0.1);
        assert!(h.poly_state(1.0).is_none());
        h.push(1.0);
        assert!(h.poly_state(1.0).is_none());
        h.push(1.0);
        assert!(h.poly_state(1.0).is_some());
    }

    #[test]
    fn history_keeps_the_newest_samples_and_restores() {
        let mut h = SignalHistory::new(3, 1, 0.1);
        for s in 1..=5 {
            h.push(s as f64);
        }
        assert_eq!(h.to_vec(), vec![5.0, 4.0, 3.0]);
        let mut g = SignalHistory::new(3, 1, 0.1);
        g.restore(&h.to_vec());
        assert_eq!(g.to_vec(), h.to_vec());
    }
}
