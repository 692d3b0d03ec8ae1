//! The controller's internal linear model (paper eq. 32 with the signs of docs/model.md §2), its
//! zero-order-hold discretisation, the augmented model with embedded integrator (eqs. 7–8) and
//! the prediction matrices F and Φ (eqs. 16–17).

use nalgebra::{DMatrix, SMatrix};

use crate::ControllerParams;

pub type Mat4 = SMatrix<f64, 4, 4>;
pub type Mat4x2 = SMatrix<f64, 4, 2>;
pub type Mat6 = SMatrix<f64, 6, 6>;
pub type Mat6x2 = SMatrix<f64, 6, 2>;
pub type Mat2x6 = SMatrix<f64, 2, 6>;
pub type Vec6 = nalgebra::SVector<f64, 6>;

/// Number of plant states, inputs and outputs, and of augmented states.
pub const N_X: usize = 4;
pub const N_U: usize = 2;
pub const N_Y: usize = 2;
pub const N_AUG: usize = N_X + N_Y;

/// Continuous-time (A_m, B_m) of the linearised vehicle: hover, cos θ = 1, sin θ = θ,
/// linear damping k_z, k_q.
pub fn continuous(p: &ControllerParams) -> (Mat4, Mat4x2) {
    let mut a = Mat4::zeros();
    a[(0, 1)] = 1.0;
    a[(1, 1)] = -p.k_z / p.m_z;
    a[(2, 3)] = 1.0;
    a[(3, 2)] = -p.z_g * p.W / p.I_y;
    a[(3, 3)] = -p.k_q / p.I_y;
    let mut b = Mat4x2::zeros();
    b[(1, 0)] = 1.0 / p.m_z;
    b[(1, 1)] = 1.0 / p.m_z;
    b[(3, 0)] = -p.x_Tvf / p.I_y;
    b[(3, 1)] = -p.x_Tvr / p.I_y;
    (a, b)
}

/// Zero-order-hold discretisation at period `dt`, from the exponential of the block matrix
/// `[[A, B], [0, 0]]·dt`, whose top blocks are `A_d = e^{A dt}` and `B_d = ∫ e^{A s} ds · B`.
pub fn zoh(a: &Mat4, b: &Mat4x2, dt: f64) -> (Mat4, Mat4x2) {
    let mut block = Mat6::zeros();
    block.fixed_view_mut::<4, 4>(0, 0).copy_from(&(a * dt));
    block.fixed_view_mut::<4, 2>(0, 4).copy_from(&(b * dt));
    let e = expm(&block);
    (e.fixed_view::<4, 4>(0, 0).into_owned(), e.fixed_view::<4, 2>(0, 4).into_owned())
}

/// Taylor terms of the scaled exponential: with ‖M‖ ≤ ½ the first omitted term is below
/// ½²¹/21! ≈ 1e-26, far under one ulp of the identity.
const EXPM_TERMS: u32 = 20;

/// The matrix exponential by scaling and squaring: halve M until its entrywise 1-norm (an
/// upper bound of the induced 1-norm) is at most ½, sum the Taylor series in Horner form, and
/// square back. Only additions, multiplications and exact halvings, so every platform computes
/// the same bits; nalgebra's `exp` picks its Padé degree and scaling with the platform's `pow`
/// and `log2`, whose last bits differ between C libraries.
pub fn expm(m: &Mat6) -> Mat6 {
    let mut scaled = *m;
    let mut squarings = 0;
    // 1100 halvings take any finite norm below ½; a non-finite one stops there and gives a
    // non-finite result, which the parameter checks refuse.
    while scaled.iter().map(|x| x.abs()).sum::<f64>() > 0.5 && squarings < 1100 {
        scaled *= 0.5;
        squarings += 1;
    }
    let mut e = Mat6::identity();
    for k in (1..=EXPM_TERMS).rev() {
        e = Mat6::identity() + scaled * e / f64::from(k);
    }
    for _ in 0..squarings {
        e = e * e;
    }
    e
}

/// Output matrix C_m: depth and pitch.
pub fn c_m() -> SMatrix<f64, 2, 4> {
    let mut c = SMatrix::<f64, 2, 4>::zeros();
    c[(0, 0)] = 1.0;
    c[(1, 2)] = 1.0;
    c
}

/// The augmented model (A, B, C) of eqs. 7–8, state `[Δx_m; y]`.
#[derive(Debug, Clone)]
pub struct Augmented {
    pub a: Mat6,
    pub b: Mat6x2,
    pub c: Mat2x6,
}

impl Augmented {
    pub fn new(ad: &Mat4, bd: &Mat4x2) -> Self {
        let cm = c_m();
        let mut a = Mat6::zeros();
        a.fixed_view_mut::<4, 4>(0, 0).copy_from(ad);
        a.fixed_view_mut::<2, 4>(4, 0).copy_from(&(cm * ad));
        a.fixed_view_mut::<2, 2>(4, 4).copy_from(&SMatrix::<f64, 2, 2>::identity());
        let mut b = Mat6x2::zeros();
        b.fixed_view_mut::<4, 2>(0, 0).copy_from(bd);
        b.fixed_view_mut::<2, 2>(4, 0).copy_from(&(cm * bd));
        let mut c = Mat2x6::zeros();
        c[(0, 4)] = 1.0;
        c[(1, 5)] = 1.0;
        Self { a, b, c }
    }

    /// F (2Np × 6) and Φ (2Np × 2Nc): `Y = F x(k) + Φ ΔU` with Y stacked by time, outputs
    /// inside, and ΔU stacked by move, thrusters inside.
    pub fn prediction(&self, np: usize, nc: usize) -> (DMatrix<f64>, DMatrix<f64>) {
        let mut f = DMatrix::zeros(N_Y * np, N_AUG);
        let mut phi = DMatrix::zeros(N_Y * np, N_U * nc);
        // markov[i] = C A^i B, the response at i+1 samples to a move now.
        let mut a_pow = Mat6::identity();
        let mut markov = Vec::with_capacity(np);
        for i in 0..np {
            markov.push(self.c * a_pow * self.b);
            a_pow *= self.a;
            f.fixed_view_mut::<2, 6>(N_Y * i, 0).copy_from(&(self.c * a_pow));
        }
        for row in 0..np {
            for col in 0..nc.min(row + 1) {
                phi.fixed_view_mut::<2, 2>(N_Y * row, N_U * col).copy_from(&markov[row - col]);
            }
        }
        (f, phi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm_matches_closed_forms() {
        // Diagonal: the scalar exponentials.
        let d = Mat6::from_diagonal(&Vec6::from([0.0, 1.0, -1.0, 0.25, 7.5, -30.0]));
        for (i, x) in [0.0, 1.0, -1.0, 0.25, 7.5, -30.0].into_iter().enumerate() {
            let exact = libm::exp(x);
            assert!((expm(&d)[(i, i)] - exact).abs() <= 1e-14 * exact, "e^{x}");
        }
        // A rotation generator (needs squarings at ω = 5): cos and sin off the diagonal.
        let omega = 5.0;
        let mut rotation = Mat6::zeros();
        rotation[(0, 1)] = -omega;
        rotation[(1, 0)] = omega;
        let r = expm(&rotation);
        let (sin, cos) = libm::sincos(omega);
        for (got, want) in [(r[(0, 0)], cos), (r[(0, 1)], -sin), (r[(1, 0)], sin), (r[(1, 1)], cos), (r[(2, 2)], 1.0)] {
            assert!((got - want).abs() <= 1e-14, "{got} vs {want}");
        }
        // Nilpotent (the ZOH's input block): exactly I + N.
        let mut nilpotent = Mat6::zeros();
        nilpotent[(0, 4)] = 0.1;
        nilpotent[(1, 5)] = -0.3;
        assert_eq!(expm(&nilpotent), Mat6::identity() + nilpotent);
        // The model's own block at a long period: e^{2M} = (e^M)².
        let p = ControllerParams::default();
        let (a, b) = continuous(&p);
        let mut block = Mat6::zeros();
        block.fixed_view_mut::<4, 4>(0, 0).copy_from(&(a * 5.0));
        block.fixed_view_mut::<4, 2>(0, 4).copy_from(&(b * 5.0));
        let (once, twice) = (expm(&(block * 2.0)), expm(&block) * expm(&block));
        let scale = once.iter().map(|x| x.abs()).fold(1.0, f64::max);
        assert!((once - twice).amax() <= 1e-13 * scale);
        assert!(!expm(&(Mat6::identity() * f64::INFINITY)).iter().all(|x| x.is_finite()));
    }

    #[test]
    fn zoh_matches_fine_euler_integration() {
        let p = ControllerParams::default();
        let (a, b) = continuous(&p);
        let (ad, bd) = zoh(&a, &b, p.dt);
        // Integrate x' = A x + B u from x0 with u held, by many tiny steps.
        let x0 = nalgebra::Vector4::new(0.1, -0.2, 0.05, 0.3);
        let u = nalgebra::Vector2::new(3.0, -1.0);
        let n = 200_000;
        let h = p.dt / n as f64;
        let mut x = x0;
        for _ in 0..n {
            // midpoint rule, second order
            let k1 = a * x + b * u;
            let k2 = a * (x + 0.5 * h * k1) + b * u;
            x += h * k2;
        }
        let exact = ad * x0 + bd * u;
        assert!((x - exact).norm() < 1e-10, "{}", (x - exact).norm());
    }

    #[test]
    fn prediction_matches_simulating_the_augmented_model() {
        let p = ControllerParams::default();
        let (a, b) = continuous(&p);
        let (ad, bd) = zoh(&a, &b, p.dt);
        let aug = Augmented::new(&ad, &bd);
        let (np, nc) = (12, 4);
        let (f, phi) = aug.prediction(np, nc);
        let x0 = nalgebra::SVector::<f64, 6>::from_column_slice(&[0.01, 0.02, -0.01, 0.0, 0.5, 0.02]);
        let du: Vec<f64> = (0..N_U * nc).map(|i| (i as f64 * 0.7).sin()).collect();
        let y =
            &f * nalgebra::DVector::from_column_slice(x0.as_slice()) + &phi * nalgebra::DVector::from_column_slice(&du);
        let mut x = x0;
        for k in 0..np {
            let u = if k < nc { nalgebra::Vector2::new(du[2 * k], du[2 * k + 1]) } else { nalgebra::Vector2::zeros() };
            x = aug.a * x + aug.b * u;
            let yk = aug.c * x;
            assert!((yk[0] - y[2 * k]).abs() < 1e-12 && (yk[1] - y[2 * k + 1]).abs() < 1e-12);
        }
    }
}
