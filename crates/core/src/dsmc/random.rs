//! Random variates for the DSMC engine, built from raw 64-bit words with IEEE-754 basic
//! operations only (+, −, ×, ÷, √, all correctly rounded), so that a seed gives bit-identical
//! runs on every platform. The platform `ln`/`exp`/`cos` of libm are deliberately not used.

use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// `2^-53`.
const TWO_POW_M53: f64 = 1.0 / 9_007_199_254_740_992.0;
/// `2^-31`.
const TWO_POW_M31: f64 = 1.0 / 2_147_483_648.0;

/// A uniform index in `0..n` and an (almost) independent uniform fraction in [0, 1) from one
/// 64-bit word, by Lemire's multiply-high: `r·n = index·2^64 + low`.
///
/// The index is uniform up to a relative bias `n/2^64` (< 1e-12 for any particle count used
/// here); given the index, `low/2^64` is uniform on a grid of spacing `n/2^64`, which is the
/// precision of the acceptance tests it serves.
#[inline(always)]
pub fn index_and_fraction(word: u64, n: u64) -> (usize, f64) {
    let product = (word as u128) * (n as u128);
    // Through i64: x86-64 converts signed integers to f64 in one instruction, unsigned ones not.
    ((product >> 64) as usize, (((product as u64) >> 11) as i64) as f64 * TWO_POW_M53)
}

/// An exactly uniform index in `0..n` from 32 random bits (Lemire's method with rejection),
/// or `None` (probability below `n/2^32`) when the caller must draw again.
#[inline(always)]
pub fn uniform_index_32(word: u32, n: u32) -> Option<u32> {
    let product = word as u64 * n as u64;
    let low = product as u32;
    if low < n {
        let threshold = n.wrapping_neg() % n;
        if low < threshold {
            return None;
        }
    }
    Some((product >> 32) as u32)
}

/// Uniform in [0, 1) with 53 random bits.
#[inline(always)]
pub fn unit_fraction(word: u64) -> f64 {
    ((word >> 11) as i64) as f64 * TWO_POW_M53
}

/// Uniform in [−1, 1) with 53 random bits.
#[inline(always)]
pub fn signed_fraction(word: u64) -> f64 {
    2.0 * unit_fraction(word) - 1.0
}

/// Two uniforms in [−1, 1) with 32 random bits each (resolution 2^-31).
#[inline(always)]
fn signed_pair(word: u64) -> (f64, f64) {
    (((word >> 32) as i64) as f64 * TWO_POW_M31 - 1.0, ((word & 0xffff_ffff) as i64) as f64 * TWO_POW_M31 - 1.0)
}

/// Natural logarithm of a positive normal `x`, to about one ulp, with basic operations only:
/// `x = 2^e m` with `m ∈ [√½, √2)`, `ln m = 2 atanh z`, `z = (m−1)/(m+1)`, `|z| ≤ 0.172`,
/// summed to `z^23` (truncation below 1e-19 relative).
pub fn ln(x: f64) -> f64 {
    debug_assert!(x > 0.0 && x.is_normal());
    // ln 2 split as in fdlibm: LN2_HI has its low 32 bits zero, so e·LN2_HI is exact.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    let bits = x.to_bits();
    let mut exponent = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut mantissa = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if mantissa > std::f64::consts::SQRT_2 {
        mantissa *= 0.5;
        exponent += 1;
    }
    let z = (mantissa - 1.0) / (mantissa + 1.0);
    let z2 = z * z;
    // Horner form of Σ_{k=0}^{11} z^{2k}/(2k+1).
    const INVERSE_ODD: [f64; 12] = [
        1.0,
        1.0 / 3.0,
        1.0 / 5.0,
        1.0 / 7.0,
        1.0 / 9.0,
        1.0 / 11.0,
        1.0 / 13.0,
        1.0 / 15.0,
        1.0 / 17.0,
        1.0 / 19.0,
        1.0 / 21.0,
        1.0 / 23.0,
    ];
    let mut series = INVERSE_ODD[11];
    for k in (0..11).rev() {
        series = series * z2 + INVERSE_ODD[k];
    }
    let e = exponent as f64;
    e * LN2_HI + (2.0 * z * series + e * LN2_LO)
}

/// Two independent standard normal variates (Marsaglia's polar method).
pub fn standard_normal_pair<R: Rng>(rng: &mut R) -> (f64, f64) {
    loop {
        let u = signed_fraction(rng.next_u64());
        let v = signed_fraction(rng.next_u64());
        let s = u * u + v * v;
        if s < 1.0 && s > 0.0 {
            let factor = (-2.0 * ln(s) / s).sqrt();
            return (u * factor, v * factor);
        }
    }
}

/// A unit vector `ŝ` with density `(ŝ·ĝ) Θ(ŝ·ĝ) / B_1` on the unit sphere (the collision-normal
/// distribution of hard spheres with relative velocity `g`), `B_1 = π^{(d−1)/2}/Γ((d+1)/2)`.
///
/// `g_norm` must be `|g| > 0`. Exact for both dimensions:
/// - d = 2: `ŝ = √(1−t²) ĝ + t ĝ⊥` with `t = sin ψ` uniform in (−1, 1): the density of the
///   angle ψ to ĝ is then `cos ψ / 2` on (−π/2, π/2).
/// - d = 3: `(x, y)` uniform in the unit disk (by rejection) and `z = √(1 − x² − y²)` give the
///   cosine-weighted hemisphere about the z axis (the projection of the disk onto it, Malley's
///   method); `ŝ = z ĝ + x e₁ + y e₂` carries it onto the one about ĝ (see `hemisphere_about`).
///   No trigonometric function is evaluated.
#[inline(always)]
pub fn collision_normal<const D: usize, R: Rng>(g: &[f64; D], g_norm: f64, rng: &mut R) -> [f64; D] {
    let mut s_hat = [0.0; D];
    if D == 2 {
        let inverse = 1.0 / g_norm;
        let t = signed_fraction(rng.next_u64());
        let c = (1.0 - t * t).sqrt() * inverse;
        let t = t * inverse;
        s_hat[0] = c * g[0] - t * g[1];
        s_hat[1] = c * g[1] + t * g[0];
    } else {
        s_hat = normal_about(g, g_norm, cosine_hemisphere_point(rng));
    }
    s_hat
}

/// A point `(x, y, z)` of the unit hemisphere `z > 0` with density `z/π` (cosine-weighted):
/// `(x, y)` uniform in the unit disk by rejection, `z = √(1 − x² − y²)` (Malley's method: the
/// disk's projection onto the hemisphere).
#[inline(always)]
pub fn cosine_hemisphere_point<R: Rng>(rng: &mut R) -> [f64; 3] {
    loop {
        let (x, y) = signed_pair(rng.next_u64());
        let r2 = x * x + y * y;
        if r2 < 1.0 {
            return [x, y, (1.0 - r2).sqrt()];
        }
    }
}

/// Words drawn per refill of [`HemispherePoints`] (about 50 points).
const HEMISPHERE_WORDS: usize = 64;

/// [`cosine_hemisphere_point`]s drawn ahead, a block at a time: the disk rejection (one point
/// in five) then costs no mispredicted branch, and the square root is off the collision's
/// dependency chain. The points are the same as drawn one by one from the same words; which
/// words they take depends only on the sequence of draws, so runs stay reproducible.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HemispherePoints {
    points: Vec<[f64; 3]>,
    next: usize,
    len: usize,
}

impl Default for HemispherePoints {
    fn default() -> Self {
        HemispherePoints { points: vec![[0.0; 3]; HEMISPHERE_WORDS], next: 0, len: 0 }
    }
}

impl HemispherePoints {
    /// Whether the block is one [`HemispherePoints::take`] can use (a restored one may not be).
    pub fn is_consistent(&self) -> bool {
        self.points.len() == HEMISPHERE_WORDS && self.next <= self.len && self.len <= HEMISPHERE_WORDS
    }

    /// The next point, refilling from `rng` when the block is used up.
    #[inline(always)]
    pub fn take<R: Rng>(&mut self, rng: &mut R) -> [f64; 3] {
        while self.next == self.len {
            self.refill(rng);
        }
        // SAFETY: next < len ≤ points.len().
        let point = unsafe { *self.points.get_unchecked(self.next) };
        self.next += 1;
        point
    }

    #[inline(never)]
    fn refill<R: Rng>(&mut self, rng: &mut R) {
        let points = &mut self.points[..HEMISPHERE_WORDS];
        let mut len = 0;
        for _ in 0..HEMISPHERE_WORDS {
            let (x, y) = signed_pair_by_bits(rng.next_u64());
            let r2 = x * x + y * y;
            // Written always, kept (len advanced) only inside the disk: no branch.
            // SAFETY: len ≤ the number of words drawn before this one < HEMISPHERE_WORDS.
            unsafe { *points.get_unchecked_mut(len) = [x, y, r2] };
            len += (r2 < 1.0) as usize;
        }
        for point in &mut points[..len] {
            point[2] = (1.0 - point[2]).sqrt();
        }
        self.len = len;
        self.next = 0;
    }
}

/// [`signed_pair`] through the bits of `2^52 + k` (the same values, exactly), which vectorises.
#[inline(always)]
fn signed_pair_by_bits(word: u64) -> (f64, f64) {
    const TWO_POW_52: u64 = 0x4330_0000_0000_0000;
    let offset = 4_503_599_627_370_496.0 + 2_147_483_648.0; // 2^52 + 2^31
    let high = f64::from_bits(TWO_POW_52 | (word >> 32)) - offset;
    let low = f64::from_bits(TWO_POW_52 | (word & 0xffff_ffff)) - offset;
    (high * TWO_POW_M31, low * TWO_POW_M31)
}

/// `ŝ` of density `(ŝ·ĝ)Θ(ŝ·ĝ)/π` in d = 3 from a cosine-weighted hemisphere point
/// (`point = (x, y, z)`): `ŝ = z ĝ + x e₁ + y e₂` (see `hemisphere_about`). `g_norm = |g| > 0`.
#[inline(always)]
pub fn normal_about<const D: usize>(g: &[f64; D], g_norm: f64, point: [f64; 3]) -> [f64; D] {
    let [x, y, z] = point;
    // |g|(|g| + |g_z|) must neither underflow nor overflow; far outside the range of any run
    // (a well-predicted branch), the basis is built about ĝ instead.
    if g_norm > 1e-150 && g_norm < 1e150 {
        hemisphere_about(g, g_norm, x, y, z)
    } else {
        let g_hat: [f64; D] = std::array::from_fn(|k| g[k] / g_norm);
        hemisphere_about(&g_hat, 1.0, x, y, z)
    }
}

/// `ŝ = z ĝ + x e₁ + y e₂` for the orthonormal basis `(e₁, e₂, ĝ)` of Duff et al. (2017,
/// "Building an orthonormal basis, revisited"), written in `g` itself: with `σ = sign g_z`,
/// `q = 1/(|g| (|g| + |g_z|))` and `p = x g_x + y g_y`,
/// `ŝ = (x + g_x (z/|g| − q p), y + g_y (z/|g| − q p), (z g_z − σ p)/|g|)`, where
/// `1/|g| = q (|g| + |g_z|)`: one division and no square root on the chain from `g` to `ŝ`
/// beyond `|g|` itself (the basis is continuous except across g_z = 0, where both signs
/// give a valid basis).
#[inline(always)]
fn hemisphere_about<const D: usize>(g: &[f64; D], g_norm: f64, x: f64, y: f64, z: f64) -> [f64; D] {
    let mut s_hat = [0.0; D];
    let (gx, gy, gz) = (g[0], g[1], g[D - 1]);
    let l_plus = g_norm + gz.abs();
    let q = 1.0 / (g_norm * l_plus);
    let p = x * gx + y * gy;
    let along = q * (z * l_plus - p);
    s_hat[0] = x + gx * along;
    s_hat[1] = y + gy * along;
    s_hat[D - 1] = (z * gz - 1.0f64.copysign(gz) * p) * (q * l_plus);
    s_hat
}

/// `2³² mod n`: Lemire's multiply-shift `⌊word·n/2³²⌋` is exactly uniform on `0..n` when
/// the words whose low product half is below this are rejected (0 for n = 0).
pub(super) fn lemire_threshold(n: u32) -> u32 {
    if n == 0 {
        0
    } else {
        n.wrapping_neg() % n
    }
}

/// [`draw_index`] with its rejection threshold precomputed (`lemire_threshold(n)`): the same
/// index from the same words.
#[inline(always)]
pub(super) fn draw_index_below(rng: &mut Xoshiro256PlusPlus, first: u32, n: u32, threshold: u32) -> usize {
    debug_assert_eq!(threshold, lemire_threshold(n));
    let mut word = first;
    loop {
        let product = word as u64 * n as u64;
        if product as u32 >= threshold {
            return (product >> 32) as usize;
        }
        word = (rng.next_u64() >> 32) as u32;
    }
}

/// A uniform index in `0..n` (exactly), from the 32-bit halves of fresh words as needed.
#[inline(always)]
pub(super) fn draw_index(rng: &mut Xoshiro256PlusPlus, first: u32, n: u32) -> usize {
    let mut word = first;
    loop {
        if let Some(k) = uniform_index_32(word, n) {
            return k as usize;
        }
        word = (rng.next_u64() >> 32) as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn ln_matches_std_to_an_ulp_or_two() {
        let mut x = 1e-300_f64;
        while x < 1e300 {
            for m in [1.0, 1.1, 1.3, 1.41, 1.42, 1.7, 1.999] {
                let y = x * m;
                let reference = y.ln();
                assert!((ln(y) - reference).abs() <= 4.0 * f64::EPSILON * reference.abs().max(1.0), "{y}");
            }
            x *= 1.37e7;
        }
        assert_eq!(ln(1.0), 0.0);
    }

    #[test]
    fn normal_pairs_have_unit_variance_and_gaussian_fourth_moment() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let n = 200_000;
        let (mut m2, mut m4) = (0.0, 0.0);
        for _ in 0..n {
            let (a, b) = standard_normal_pair(&mut rng);
            m2 += a * a + b * b;
            m4 += a.powi(4) + b.powi(4);
        }
        let samples = 2.0 * n as f64;
        // Standard errors: sqrt(2/n) for ⟨x²⟩, sqrt(96/n) for ⟨x⁴⟩.
        assert!((m2 / samples - 1.0).abs() < 5.0 * (2.0 / samples).sqrt());
        assert!((m4 / samples - 3.0).abs() < 5.0 * (96.0 / samples).sqrt());
    }

    fn check_cosine_law<const D: usize>(mut normal: impl FnMut(&[f64; D], f64, &mut Xoshiro256PlusPlus) -> [f64; D]) {
        // ⟨(ŝ·ĝ)^k⟩ over the density (ŝ·ĝ)Θ/B_1 is B_{k+1}/B_1, B_k = π^{(d−1)/2} Γ((k+1)/2)/Γ((k+d)/2):
        // d=2: ⟨cos⟩ = π/4, ⟨cos²⟩ = 2/3; d=3: ⟨cos⟩ = 2/3, ⟨cos²⟩ = 1/2.
        let (first, second) = if D == 2 { (std::f64::consts::PI / 4.0, 2.0 / 3.0) } else { (2.0 / 3.0, 0.5) };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let n = 400_000;
        let (mut m1, mut m2, mut worst_norm, mut negative) = (0.0, 0.0, 0.0_f64, 0);
        let mut transverse = [0.0; D];
        for trial in 0..n {
            let mut g = [0.0; D];
            for (k, c) in g.iter_mut().enumerate() {
                *c = ((trial * 7 + k * 3) % 11) as f64 - 5.0 + 0.25;
            }
            let g_norm = g.iter().map(|c| c * c).sum::<f64>().sqrt();
            let s = normal(&g, g_norm, &mut rng);
            let norm = s.iter().map(|c| c * c).sum::<f64>().sqrt();
            worst_norm = worst_norm.max((norm - 1.0).abs());
            let cos: f64 = s.iter().zip(&g).map(|(a, b)| a * b).sum::<f64>() / g_norm;
            if cos < 0.0 {
                negative += 1;
            }
            m1 += cos;
            m2 += cos * cos;
            for k in 0..D {
                transverse[k] += s[k] - cos * g[k] / g_norm;
            }
        }
        let n = n as f64;
        assert!(worst_norm < 4.0 * f64::EPSILON, "ŝ not unit: {worst_norm}");
        assert_eq!(negative, 0);
        // Standard deviations of cos and cos² are below 0.3: 5σ bounds.
        assert!((m1 / n - first).abs() < 5.0 * 0.3 / n.sqrt(), "⟨cos⟩ = {}", m1 / n);
        assert!((m2 / n - second).abs() < 5.0 * 0.3 / n.sqrt(), "⟨cos²⟩ = {}", m2 / n);
        for t in transverse {
            assert!((t / n).abs() < 5.0 / n.sqrt(), "transverse mean {}", t / n);
        }
    }

    #[test]
    fn collision_normals_follow_the_cosine_law_2d() {
        check_cosine_law::<2>(|g, g_norm, rng| collision_normal(g, g_norm, rng));
    }

    #[test]
    fn collision_normals_follow_the_cosine_law_3d() {
        check_cosine_law::<3>(|g, g_norm, rng| collision_normal(g, g_norm, rng));
    }

    #[test]
    fn hemisphere_points_drawn_ahead_follow_the_cosine_law_3d() {
        let mut points = HemispherePoints::default();
        check_cosine_law::<3>(|g, g_norm, rng| normal_about(g, g_norm, points.take(rng)));
    }

    #[test]
    fn signed_pairs_by_bits_are_the_signed_pairs() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        for word in [0, u64::MAX, 1 << 31, (1 << 31) << 32, 0x8000_0000_7fff_ffff].into_iter().chain((0..10_000).map(|_| rng.next_u64())) {
            assert_eq!(signed_pair_by_bits(word), signed_pair(word));
        }
    }

    #[test]
    fn hemisphere_points_drawn_ahead_are_the_ones_drawn_one_by_one() {
        let (mut ahead, mut one_by_one) = (Xoshiro256PlusPlus::seed_from_u64(3), Xoshiro256PlusPlus::seed_from_u64(3));
        let mut points = HemispherePoints::default();
        for _ in 0..1000 {
            assert_eq!(points.take(&mut ahead), cosine_hemisphere_point(&mut one_by_one));
        }
    }

    #[test]
    fn normals_about_tiny_and_huge_relative_velocities_are_unit_and_forward() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        for scale in [1e-150, 1e-100, 1.0, 1e100, 1e150] {
            for g in [[0.3, -0.4, 1e-3], [1.0, 2.0, -3.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]] {
                let g = g.map(|c: f64| c * scale);
                let g_norm = g.iter().map(|c| c * c).sum::<f64>().sqrt();
                let s = normal_about(&g, g_norm, cosine_hemisphere_point(&mut rng));
                let norm = s.iter().map(|c| c * c).sum::<f64>().sqrt();
                assert!((norm - 1.0).abs() < 4.0 * f64::EPSILON, "{scale} {g:?}: |ŝ| = {norm}");
                assert!(s.iter().zip(&g).map(|(a, b)| a * b).sum::<f64>() >= 0.0);
            }
        }
    }
}
