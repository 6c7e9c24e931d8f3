//! Orientations as in QGMM (Kim et al. 2017): each Gaussian lives in the tangent space at its
//! own mean quaternion. A rotation q is expressed at a mean μ by the world-frame rotation vector
//! v = log(q μ⁻¹), after choosing the sign of q that is nearer μ (q and −q are one rotation).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The tangent vector of `q` at `mean`: v = log(q μ⁻¹), with the antipodal sign fixed first.
pub fn tangent(q: &UnitQuaternion<f64>, mean: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = nearer_sign(q, mean);
    log(&(q * mean.inverse()))
}

/// The rotation vector of a unit quaternion (w, v) with w ≥ 0: v · 2 atan2(|v|, w) / |v|.
///
/// This runs for every particle and component in every EM iteration, so the common case of a
/// rotation under 43° (|v|/w < 0.4) takes the series of atan(t)/t instead of `atan2`; its terms
/// are cut off below 10⁻¹³ relative.
pub fn log(r: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, v) = (r.w, r.imag());
    let s = v.norm();
    if s < 0.4 * w {
        let t2 = (s / w) * (s / w);
        // atan(t)/t = Σ (−1)ᵏ t²ᵏ / (2k + 1), evaluated by Horner's rule.
        let mut series = 0.0;
        for k in (0..16).rev() {
            let term = 1.0 / (2 * k + 1) as f64;
            series = if k % 2 == 0 { term } else { -term } + t2 * series;
        }
        v * (2.0 * series / w)
    } else {
        v * (2.0 * s.atan2(w) / s)
    }
}

/// The rotation at tangent vector `v` of `mean`: exp(v) μ.
pub fn from_tangent(v: &Vector3<f64>, mean: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*v) * mean
}

/// `q` or `−q`, whichever has the larger dot product with `reference`.
pub fn nearer_sign(
    q: &UnitQuaternion<f64>,
    reference: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    if q.coords.dot(&reference.coords) < 0.0 {
        UnitQuaternion::new_unchecked(Quaternion::from(-q.coords))
    } else {
        *q
    }
}

/// The weighted chordal mean: the sign-aligned quaternions averaged and normalised. Close to
/// the Riemannian mean for concentrated rotations, so a good start for it.
pub fn chordal_mean(
    rotations: impl Iterator<Item = (UnitQuaternion<f64>, f64)>,
    reference: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    let mut sum = nalgebra::Vector4::zeros();
    for (q, w) in rotations {
        sum += nearer_sign(&q, reference).coords * w;
    }
    let norm = sum.norm();
    if norm > 1e-12 {
        UnitQuaternion::new_unchecked(Quaternion::from(sum / norm))
    } else {
        *reference
    }
}

/// Fixed-point iterations of the Riemannian mean at most.
const MEAN_ITERATIONS: usize = 20;

/// The Riemannian mean stops when its update is smaller than this (rad).
const MEAN_TOLERANCE_RAD: f64 = 1e-7;

/// The weighted Riemannian (Karcher) mean of `rotations`, by fixed-point iteration in the
/// tangent space, started at their chordal mean about `start`.
pub fn riemannian_mean(
    rotations: impl Iterator<Item = (UnitQuaternion<f64>, f64)> + Clone,
    start: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    riemannian_mean_and_variance(rotations, start, true).0
}

/// The weighted Riemannian mean and, per tangent axis, the weighted variance about it. The
/// iteration starts at `start`, or at the chordal mean about it when `from_chordal`.
///
/// The variance comes from the last iteration's tangents, taken at a point less than
/// [`MEAN_TOLERANCE_RAD`] from the mean: E[v²] − E[v]², exact to second order in that distance.
pub fn riemannian_mean_and_variance(
    rotations: impl Iterator<Item = (UnitQuaternion<f64>, f64)> + Clone,
    start: &UnitQuaternion<f64>,
    from_chordal: bool,
) -> (UnitQuaternion<f64>, Vector3<f64>) {
    let mut mean = if from_chordal {
        chordal_mean(rotations.clone(), start)
    } else {
        *start
    };
    let mut second_moment = Vector3::zeros();
    for _ in 0..MEAN_ITERATIONS {
        let (mut sum, mut squares, mut total) = (Vector3::zeros(), Vector3::zeros(), 0.0);
        for (q, w) in rotations.clone() {
            let v = tangent(&q, &mean);
            sum += v * w;
            squares += v.component_mul(&v) * w;
            total += w;
        }
        if total <= 0.0 {
            return (mean, Vector3::zeros());
        }
        let step = sum / total;
        second_moment = squares / total - step.component_mul(&step);
        mean = from_tangent(&step, &mean);
        if step.norm() < MEAN_TOLERANCE_RAD {
            break;
        }
    }
    (mean, second_moment.map(|v| v.max(0.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_log_matches_the_exact_one() {
        for angle in [0.0, 1e-9, 1e-4, 0.1, 0.5, 0.7, 0.75, 0.8, 1.5, 3.0, 3.1] {
            for axis in [
                Vector3::x_axis(),
                Vector3::y_axis(),
                nalgebra::Unit::new_normalize(Vector3::new(1.0, -2.0, 0.5)),
            ] {
                let q = UnitQuaternion::from_axis_angle(&axis, angle);
                let exact = q.scaled_axis();
                let fast = log(&q);
                assert!(
                    (fast - exact).norm() <= 1e-12 * (1.0 + angle),
                    "angle {angle}: {fast} vs {exact}"
                );
            }
        }
    }
}
