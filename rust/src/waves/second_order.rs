//! Second-order wavemaker theory for a piston or flap in a flume of constant
//! depth, after Schäffer (1996), "Second-order wavemaker theory for irregular
//! waves", Ocean Eng. 23(1):47-88: the paddle's second-order motion at the sum
//! (and difference) frequencies of its first-order components that cancels the
//! free waves which first-order generation sends down the flume at those
//! frequencies, leaving only the bound (Stokes) second-order wave. The
//! first-order evanescent modes are kept in both the free-surface forcing and
//! the paddle's boundary condition (Schäffer's new terms), summed over
//! [`EVANESCENT_MODES`] modes.
//!
//! Notation: s = z + h is the height above the floor (0 ≤ s ≤ h), the face at
//! x = f(s) X(t) with X the displacement at the still-water level (f(h) = 1):
//! f = 1 for a piston, (s − l)/(h − l) above a flap's hinge at height l and 0
//! below it. Every quantity is Re{q̂ e^{iωt}}; a first-order mode is
//! A cos(K s) e^{−K x} with ω² = −g K tan(K h): K₀ = i k the progressive mode,
//! K_j = κ_j > 0 the evanescent ones.
//!
//! The second-order problem, Taylor-expanded about x = 0 and z = 0:
//! - free surface: φ₂,tt + g φ₂,z = −∂t|∇φ₁|² + (1/g) φ₁,t ∂z(φ₁,tt + g φ₁,z);
//! - paddle: φ₂,x = f X₂,t + X₁ ∂s(f φ₁,s) (Schäffer's eq. 2.8).
//!
//! A product of modes a and b forces a potential B cos(Q s) e^{−Q x}, Q = K_a + K_b,
//! at Ω = ω_a + ω_b (a difference frequency: b replaced by its conjugate, −ω_b).
//! Projecting the paddle condition of the remaining free solution on the free
//! progressive mode cosh(k_Ω s), its amplitude is zero when
//! iΩ X̂₂ ∫ f cosh(k_Ω s) ds = −∫ (X₁ ∂s(f φ₁,s) − φ_forced,x) cosh(k_Ω s) ds.
//! With the free-surface condition the forced part's projection closes to
//! Q R̂ cosh(k_Ω h) / (g (Q² + k_Ω²)), R̂ the forcing amplitude: no resonance
//! even where Q is near an evanescent wave number of Ω. The paddle part is
//! integrated by parts (the floor term vanishes).

use nalgebra::Complex;
use std::f64::consts::PI;

use super::wave_number;

type C = Complex<f64>;

const I: C = C { re: 0.0, im: 1.0 };

/// Evanescent modes summed at first order (per component); the second-order
/// sums converge like 1/N (tested: 400 and 800 modes agree to a few 1e-4).
pub const EVANESCENT_MODES: usize = 400;

/// The face's shape f(s) = α + β s on [s₀, h], 0 below s₀.
#[derive(Clone, Copy, Debug)]
pub struct FaceShape {
    depth: f64,
    s0: f64,
    alpha: f64,
    beta: f64,
}

impl FaceShape {
    /// A piston in depth h: f = 1.
    pub fn piston(depth: f64) -> Self {
        FaceShape { depth, s0: 0.0, alpha: 1.0, beta: 0.0 }
    }

    /// A flap hinged at height `hinge` above the floor (negative: below it), in depth h.
    pub fn flap(depth: f64, hinge: f64) -> Self {
        let d = depth - hinge;
        FaceShape { depth, s0: hinge.max(0.0), alpha: -hinge / d, beta: 1.0 / d }
    }

    /// ∫₀ʰ f(s) cos(γ s) ds for complex γ.
    fn int_cos(&self, gamma: C) -> C {
        let (a, b) = (self.s0, self.depth);
        let w0 = C::new(self.alpha, 0.0);
        let w1 = C::new(self.beta, 0.0);
        let span = (b - a).max(b);
        if gamma.norm() * span < 0.5 {
            // Taylor series of cos: no cancellation for small γ.
            let mut sum = C::new(0.0, 0.0);
            let mut term = C::new(1.0, 0.0); // (−γ²)ⁿ / (2n)!
            for n in 0..20 {
                let p = 2 * n;
                let i0 = (b.powi(p + 1) - a.powi(p + 1)) / (p + 1) as f64;
                let i1 = (b.powi(p + 2) - a.powi(p + 2)) / (p + 2) as f64;
                sum += term * (w0 * i0 + w1 * i1);
                term *= -gamma * gamma / (((p + 1) * (p + 2)) as f64);
            }
            return sum;
        }
        let prim = |s: f64| {
            let (sn, cs) = ((gamma * s).sin(), (gamma * s).cos());
            w0 * sn / gamma + w1 * (sn * s / gamma + cs / (gamma * gamma))
        };
        prim(b) - prim(a)
    }
}

/// Evanescent wave numbers κ_j (rad/m), j = 1..n, of ω² = −g κ tan(κ h): the root
/// of y sin y + ν cos y (y = κh, ν = ω² h / g) in ((j − ½)π, jπ), by bisection.
pub fn evanescent_wave_numbers(omega: f64, depth: f64, g: f64, n: usize) -> Vec<f64> {
    let nu = omega * omega * depth / g;
    (1..=n)
        .map(|j| {
            let f = |y: f64| y * y.sin() + nu * y.cos();
            let (mut lo, mut hi) = ((j as f64 - 0.5) * PI, j as f64 * PI);
            let flo = f(lo);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid == lo || mid == hi {
                    break;
                }
                if (f(mid) > 0.0) == (flo > 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi) / depth
        })
        .collect()
}

/// A first-order component's potential: frequency (signed: a conjugated
/// component has −ω), the paddle's displacement X̂ at the still-water level, and
/// its modes (K, A).
#[derive(Clone, Debug)]
struct ModalField {
    omega: f64,
    x_hat: C,
    modes: Vec<(C, C)>,
}

impl ModalField {
    /// The field that makes the progressive elevation η = Re{a e^{i(ωt − kx)}}.
    fn new(shape: &FaceShape, g: f64, omega: f64, a: C, evanescent: usize) -> Self {
        let h = shape.depth;
        let k = wave_number(omega, h, g);
        let ks: Vec<C> = std::iter::once(I * k).chain(evanescent_wave_numbers(omega, h, g, evanescent).into_iter().map(|kj| C::new(kj, 0.0))).collect();
        // ∫ cos(K s)² ds = (h/2)(1 + sin(2Kh)/(2Kh)); ∫ f cos(K s) ds; paddle: −K A N = iω X̂ F.
        let norm = |kk: C| h * 0.5 * (1.0 + (kk * 2.0 * h).sin() / (kk * 2.0 * h));
        let k0 = ks[0];
        // η = −(1/g) φ_t at z = 0: a = −(iω/g) A₀ cos(K₀ h)
        let a0 = a * g / (-I * omega * (k0 * h).cos());
        let x_hat = -a0 * k0 * norm(k0) / (I * omega * shape.int_cos(k0));
        let modes = ks.iter().map(|&kk| (kk, -I * omega * x_hat * shape.int_cos(kk) / (kk * norm(kk)))).collect();
        ModalField { omega, x_hat, modes }
    }

    /// The complex conjugate as a component of frequency −ω.
    fn conj(&self) -> Self {
        ModalField { omega: -self.omega, x_hat: self.x_hat.conj(), modes: self.modes.iter().map(|(k, a)| (k.conj(), a.conj())).collect() }
    }
}

/// Forcing of the free progressive mode at Ω = ω_a + ω_b by components a and b
/// (symmetric in a, b): ∫ (X₁ ∂s(f φ₁,s) − φ_forced,x) cosh(k_Ω s) ds, the terms
/// with e^{iΩt}; and the bound elevation's amplitude at x = 0 from the
/// progressive modes. `p` = i k_Ω.
fn pair(shape: &FaceShape, g: f64, a: &ModalField, b: &ModalField, p: C) -> (C, C) {
    let h = shape.depth;
    let (wa, wb) = (a.omega, b.omega);
    let omega = wa + wb;
    let cph = (p * h).cos();
    // X̂_a ∫ ∂s(f ∂s φ_b) cosh(k_Ω s) ds = X̂_a Σ A [(ω_b²/g) cos(K h) cosh(k_Ω h) + K k_Ω ∫ f sin(K s) sinh(k_Ω s) ds]
    let paddle = |x_hat: C, f: &ModalField| -> C {
        let w2 = f.omega * f.omega / g;
        let sum: C = f.modes.iter().map(|&(kk, aa)| aa * (w2 * (kk * h).cos() * cph - 0.5 * kk * p * (shape.int_cos(kk - p) - shape.int_cos(kk + p)))).sum();
        x_hat * sum
    };
    let paddle_part = 0.5 * (paddle(a.x_hat, b) + paddle(b.x_hat, a));
    let (wa2, wb2) = (wa * wa / g, wb * wb / g);
    let mut forced = C::new(0.0, 0.0);
    let mut bound = C::new(0.0, 0.0);
    for (ia, &(ka, aa)) in a.modes.iter().enumerate() {
        let psi_a = aa * (ka * h).cos();
        for (ib, &(kb, ab)) in b.modes.iter().enumerate() {
            let psi_b = ab * (kb * h).cos();
            let q = ka + kb;
            // R̂ / (ψ_a ψ_b): −iΩ (K_a K_b + ω_a²ω_b²/g²) − (i/2)[ω_a (ω_b⁴/g² + K_b²) + ω_b (ω_a⁴/g² + K_a²)]
            let bracket = -I * omega * (ka * kb + wa2 * wb2) - 0.5 * I * (wa * (wb2 * wb2 + kb * kb) + wb * (wa2 * wa2 + ka * ka));
            let r = psi_a * psi_b * bracket;
            forced += q * r * cph / (g * (q * q - p * p));
            if ia == 0 && ib == 0 {
                // η₂ = −(1/g)[φ₂,t + ½|∇φ₁|²] + (1/g²) φ₁,t φ₁,tz at z = 0, with the
                // bound potential B cos(Q s) e^{−Qx}, B = R̂ / (−Ω² cos Qh − g Q sin Qh).
                let bb = r / (-omega * omega * (q * h).cos() - g * q * (q * h).sin());
                bound = -(I * omega * bb * (q * h).cos()) / g
                    - 0.5 * (ka * kb + wa2 * wb2) * psi_a * psi_b / g
                    - 0.5 * wa * wb * (wa2 + wb2) * psi_a * psi_b / (g * g);
            }
        }
    }
    (paddle_part - forced, bound)
}

/// One second-order harmonic of the paddle's motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SecondHarmonic {
    /// Frequency Ω, rad/s (> 0).
    pub omega: f64,
    /// The paddle's displacement at the still-water level that cancels the free
    /// wave: X₂ = Re{x_hat e^{iΩt}}, m.
    pub x_hat: C,
    /// The free wave's elevation at the paddle without that motion (first-order
    /// generation): Re{free e^{i(Ωt − k_Ω x)}}, m.
    pub free: C,
    /// The bound (Stokes) elevation at the paddle: Re{bound e^{iΩt}}, m.
    pub bound: C,
}

/// The second-order harmonics for first-order components η = Σ Re{aₙ e^{i(ωₙt − kₙx)}}
/// at the paddle (`components`: (aₙ, ωₙ)): the sum frequencies 2ωₙ and ωₙ + ωₘ,
/// and the difference frequencies |ωₙ − ωₘ| (n ≠ m; a single component's zero
/// frequency, the return current, is left out). `evanescent`: modes kept per
/// component ([`EVANESCENT_MODES`]; 0 is the progressive-mode-only theory that
/// Madsen (1971) gives in closed form for a piston).
pub fn second_order_harmonics(shape: &FaceShape, g: f64, components: &[(C, f64)], evanescent: usize) -> Vec<SecondHarmonic> {
    let h = shape.depth;
    let fields: Vec<ModalField> = components.iter().map(|&(a, w)| ModalField::new(shape, g, w, a, evanescent)).collect();
    let harmonic = |forcing: C, bound: C, omega: f64| {
        let p = I * wave_number(omega, h, g);
        let x_hat = -forcing / (I * omega * shape.int_cos(p));
        // Free mode: −K A N = projection ⇒ A = −forcing / (p N); η = −(iΩ/g) A cos(p h).
        let norm = h * 0.5 * (1.0 + (p * 2.0 * h).sin() / (p * 2.0 * h));
        let amp = -forcing / (p * norm);
        SecondHarmonic { omega, x_hat, free: -I * omega * amp * (p * h).cos() / g, bound }
    };
    let mut out = Vec::new();
    for n in 0..fields.len() {
        for m in n..fields.len() {
            let (a, b) = (&fields[n], &fields[m]);
            let omega = a.omega + b.omega;
            let p = I * wave_number(omega, h, g);
            let (forcing, bound) = pair(shape, g, a, b, p);
            // a self-interaction counts once, a pair twice (n, m and m, n)
            let half = if n == m { 0.5 } else { 1.0 };
            out.push(harmonic(half * forcing, half * bound, omega));
        }
    }
    for n in 0..fields.len() {
        for m in n + 1..fields.len() {
            let (hi, lo) = if fields[n].omega >= fields[m].omega { (&fields[n], &fields[m]) } else { (&fields[m], &fields[n]) };
            let omega = hi.omega - lo.omega;
            if omega <= 0.0 {
                continue;
            }
            let p = I * wave_number(omega, h, g);
            let (forcing, bound) = pair(shape, g, hi, &lo.conj(), p);
            out.push(harmonic(forcing, bound, omega));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.81;

    fn regular(shape: &FaceShape, kh: f64, ka: f64, evanescent: usize) -> (f64, f64, f64, SecondHarmonic) {
        let h = shape.depth;
        let k = kh / h;
        let omega = (G * k * kh.tanh()).sqrt();
        let a = ka / k;
        let s = second_order_harmonics(shape, G, &[(C::new(a, 0.0), omega)], evanescent);
        assert_eq!(s.len(), 1);
        (k, omega, a, s[0])
    }

    #[test]
    fn evanescent_roots_solve_the_dispersion_relation() {
        let (omega, h) = (4.0, 0.4);
        let ks = evanescent_wave_numbers(omega, h, G, 50);
        for (j, &kj) in ks.iter().enumerate() {
            let res = omega * omega + G * kj * (kj * h).tan();
            assert!(res.abs() < 1e-9 * omega * omega, "mode {}: {res}", j + 1);
            assert!(kj * h > (j as f64 + 0.5) * PI && kj * h < (j as f64 + 1.0) * PI);
        }
    }

    /// The first-order part is Biesel's: the stroke 2|X̂| for elevation amplitude a
    /// is 2a / (H/S), for a piston and a flap hinged on the floor and above it.
    #[test]
    fn first_order_is_biesel() {
        let (h, omega) = (0.4, 4.3);
        let k = wave_number(omega, h, G);
        for (shape, hs) in [
            (FaceShape::piston(h), super::super::piston_height_to_stroke(k * h)),
            (FaceShape::flap(h, 0.0), super::super::flap_height_to_stroke(k * h)),
            (FaceShape::flap(h, 0.1), super::super::flap_height_to_stroke_hinged(k * h, k * 0.1)),
            (FaceShape::flap(h, -0.2), super::super::flap_height_to_stroke_hinged(k * h, -k * 0.2)),
        ] {
            let f = ModalField::new(&shape, G, omega, C::new(0.01, 0.0), 20);
            let stroke = 2.0 * f.x_hat.norm();
            assert!((stroke * hs / 0.02 - 1.0).abs() < 1e-12, "{shape:?}: {stroke} vs {}", 0.02 / hs);
            // X = (S/2) sin ωt makes η = a cos ωt: X̂ = −i S/2
            assert!(f.x_hat.re.abs() < 1e-12 * stroke && f.x_hat.im < 0.0);
        }
    }

    /// The bound elevation at 2ω is Stokes' second order, a₂ = k a² cosh kh (2 + cosh 2kh) / (4 sinh³ kh),
    /// in phase with the crest; it does not depend on the paddle.
    #[test]
    fn bound_harmonic_is_stokes() {
        for kh in [0.3, 1.0, 2.5] {
            for shape in [FaceShape::piston(0.5), FaceShape::flap(0.5, 0.0)] {
                let (k, _, a, s) = regular(&shape, kh, 0.1, 10);
                let stokes = k * a * a * kh.cosh() * (2.0 + (2.0 * kh).cosh()) / (4.0 * kh.sinh().powi(3));
                assert!((s.bound.re / stokes - 1.0).abs() < 1e-10 && s.bound.im.abs() < 1e-10 * stokes, "kh {kh}: {:?} vs {stokes}", s.bound);
                assert!((s.omega - 2.0 * (G * k * kh.tanh()).sqrt()).abs() < 1e-12);
            }
        }
    }

    /// Madsen (1971), a long-wave theory: a piston's second-order motion for a
    /// regular wave X₂ = (H²/32h)(3 cosh kh / sinh³ kh − 2/m₁) sin 2ωt, m₁ = H/S
    /// Biesel's. Its first term makes the piston's volume flux that of Stokes'
    /// bound wave, where the theory here projects on the free mode cosh(k₂ s):
    /// the two agree as kh → 0, to (kh)⁴ relative (with and without the
    /// evanescent modes, which a piston in shallow water barely makes), and
    /// part in intermediate depth (printed).
    #[test]
    fn piston_in_shallow_water_is_madsen() {
        let h = 0.4;
        let mut prev = None;
        for kh in [0.025, 0.05, 0.1, 0.2, 0.4, 1.0] {
            for evanescent in [0, EVANESCENT_MODES] {
                let (_, _, a, s) = regular(&FaceShape::piston(h), kh, 0.05 * kh, evanescent);
                let height = 2.0 * a;
                let m1 = super::super::piston_height_to_stroke(kh);
                let madsen = height * height / (32.0 * h) * (3.0 * kh.cosh() / kh.sinh().powi(3) - 2.0 / m1);
                // sin 2ωt is Re{−i e^{2iωt}}
                let ratio = s.x_hat / C::new(0.0, -madsen);
                let diff = (ratio - 1.0).norm();
                println!(
                    "kh {kh}, {evanescent} evanescent modes: X2 / Madsen's = {:.6} {:+.2e}i, |diff| / (kh)^4 = {:.3}",
                    ratio.re,
                    ratio.im,
                    diff / kh.powi(4)
                );
                if kh <= 0.2 {
                    assert!(diff < 0.7 * kh.powi(4), "kh {kh}: {ratio}");
                }
                if evanescent == 0 {
                    if let Some((kh0, d0)) = prev {
                        if kh <= 0.2 {
                            let order = f64::ln(diff / d0) / f64::ln(kh / kh0);
                            assert!((order - 4.0).abs() < 0.1, "order {order}");
                        }
                    }
                    prev = Some((kh, diff));
                }
            }
        }
    }

    /// The evanescent sums converge like 1/N (the piston's corner with the free
    /// surface): X₂(50) − X₂(200) is about 6 times X₂(200) − X₂(400), and
    /// [`EVANESCENT_MODES`] = 400 is within a few 1e-4 of the limit.
    #[test]
    fn evanescent_sums_converge() {
        for shape in [FaceShape::piston(0.4), FaceShape::flap(0.4, 0.0), FaceShape::flap(0.4, 0.15), FaceShape::flap(0.4, -0.2)] {
            let x: Vec<C> = [0, 50, 200, 400, 800].iter().map(|&n| regular(&shape, 1.0, 0.12, n).3.x_hat).collect();
            let rate = (x[1] - x[2]).norm() / (x[2] - x[3]).norm();
            let change = (x[3] - x[4]).norm() / x[4].norm();
            println!("{shape:?}: X2 with 0, 50, 200, 400, 800 evanescent modes {:.5e}, {:.5e}, {:.5e}, {:.5e}, {:.5e}; (50 - 200)/(200 - 400) = {rate:.2}, 400 to 800 changes it by {change:.1e}", x[0], x[1], x[2], x[3], x[4]);
            assert!((3.0..12.0).contains(&rate), "{rate}");
            assert!(change < 1e-3);
            assert_eq!(regular(&shape, 1.0, 0.12, EVANESCENT_MODES).3.x_hat, x[3]);
        }
    }
}
