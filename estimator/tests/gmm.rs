//! Belief compression: EM on synthetic mixtures, orientations at the antipodal boundary, and the
//! entropy bound against Monte Carlo.

use estimator::gmm::em::{EmFitter, EmSettings};
use estimator::gmm::entropy::{entropy_upper_bound, huber_bound, merged_bound};
use estimator::gmm::quaternion::from_tangent;
use estimator::gmm::{Component, Gmm, Linear, Sample};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const N_LINEAR: usize = 10;

fn component(
    heft: f64,
    mean: f64,
    sigma: f64,
    rotation: UnitQuaternion<f64>,
    sigma_rot: f64,
) -> Component {
    let mut mean_linear = Linear::zeros();
    let mut var_linear = Linear::repeat(1.0);
    for d in 0..N_LINEAR {
        mean_linear[d] = mean + 0.01 * d as f64;
        var_linear[d] = sigma * sigma;
    }
    Component {
        heft,
        mean_linear,
        var_linear,
        mean_orientation: rotation,
        var_orientation: Vector3::repeat(sigma_rot * sigma_rot),
    }
}

fn draw(gmm: &Gmm, n: usize, rng: &mut ChaCha8Rng) -> Vec<Sample> {
    (0..n)
        .map(|_| {
            let u: f64 = rng.random();
            let mut acc = 0.0;
            let c = gmm
                .components
                .iter()
                .find(|c| {
                    acc += c.heft;
                    u < acc
                })
                .unwrap_or(gmm.components.last().unwrap());
            let mut linear = Linear::zeros();
            for d in 0..gmm.n_linear {
                linear[d] = c.mean_linear[d]
                    + c.var_linear[d].sqrt() * rng.sample::<f64, _>(StandardNormal);
            }
            let v = Vector3::from_fn(|d, _| {
                c.var_orientation[d].sqrt() * rng.sample::<f64, _>(StandardNormal)
            });
            let mut orientation = from_tangent(&v, &c.mean_orientation);
            if rng.random::<bool>() {
                // The same rotation with the other sign: the fit must not care.
                orientation = UnitQuaternion::new_unchecked(-orientation.into_inner());
            }
            Sample {
                linear,
                orientation,
                weight: 1.0,
            }
        })
        .collect()
}

fn mixture(components: Vec<Component>) -> Gmm {
    Gmm {
        n_linear: N_LINEAR,
        components,
        log_likelihood: 0.0,
        iterations: 0,
    }
}

/// The fitted component closest to `truth` (components come back in no particular order).
fn matching<'a>(fit: &'a Gmm, truth: &Component) -> &'a Component {
    fit.components
        .iter()
        .min_by(|a, b| {
            let da = (a.mean_linear - truth.mean_linear).norm();
            let db = (b.mean_linear - truth.mean_linear).norm();
            da.total_cmp(&db)
        })
        .unwrap()
}

#[test]
fn em_recovers_the_weights_and_means_of_two_components() {
    let identity = UnitQuaternion::identity();
    let truth = mixture(vec![
        component(0.3, 0.0, 0.02, identity, 0.05),
        component(
            0.7,
            0.5,
            0.03,
            UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0),
            0.1,
        ),
    ]);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let samples = draw(&truth, 300, &mut rng);
    let fit = EmFitter::default().fit(&samples, N_LINEAR, &EmSettings::default());
    for t in &truth.components {
        let f = matching(&fit, t);
        assert!(
            (f.heft - t.heft).abs() < 0.06,
            "heft {} vs {}",
            f.heft,
            t.heft
        );
        let tolerance = 4.0 * t.var_linear[0].sqrt() / (t.heft * 300.0).sqrt();
        assert!(
            (f.mean_linear - t.mean_linear).amax() < tolerance,
            "mean off by {}",
            (f.mean_linear - t.mean_linear).amax()
        );
        assert!(f.mean_orientation.angle_to(&t.mean_orientation) < 0.05);
        let ratio = f.var_linear[0] / t.var_linear[0];
        assert!((0.6..1.6).contains(&ratio), "variance ratio {ratio}");
    }
}

#[test]
fn orientations_near_the_antipodal_boundary_are_recovered() {
    // Rotations near π about z: the quaternions' w is near zero, and the samples fall on both
    // sides of the sign flip (draw() also flips half of them).
    let near_pi = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI - 0.02);
    let other = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let truth = mixture(vec![
        component(0.5, 0.0, 0.02, near_pi, 0.08),
        component(0.5, 0.4, 0.02, other, 0.08),
    ]);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let samples = draw(&truth, 300, &mut rng);
    let fit = EmFitter::default().fit(&samples, N_LINEAR, &EmSettings::default());
    for t in &truth.components {
        let f = matching(&fit, t);
        let angle = f.mean_orientation.angle_to(&t.mean_orientation);
        assert!(angle < 0.03, "mean orientation off by {angle} rad");
        for d in 0..3 {
            let ratio = f.var_orientation[d] / t.var_orientation[d];
            assert!(
                (0.6..1.6).contains(&ratio),
                "tangent variance ratio {ratio}: the sign flips must not inflate it"
            );
        }
    }
}

/// −E[log p(x)] over many draws, and its standard error.
fn monte_carlo_entropy(gmm: &Gmm, n: usize, seed: u64) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let values: Vec<f64> = draw(gmm, n, &mut rng)
        .iter()
        .map(|s| -gmm.log_density(s))
        .collect();
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
    (mean, (var / n as f64).sqrt())
}

#[test]
fn the_entropy_bound_is_above_the_monte_carlo_entropy() {
    let identity = UnitQuaternion::identity();
    let turned = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3);
    let cases = [
        (
            "separated",
            vec![
                component(0.5, 0.0, 0.01, identity, 0.05),
                component(0.5, 1.0, 0.01, turned, 0.05),
            ],
        ),
        (
            "overlapping",
            vec![
                component(0.5, 0.0, 0.05, identity, 0.1),
                component(0.5, 0.01, 0.05, identity, 0.1),
            ],
        ),
        (
            "unequal",
            vec![
                component(0.9, 0.0, 0.02, identity, 0.05),
                component(0.1, 0.2, 0.01, turned, 0.02),
            ],
        ),
    ];
    for (seed, (name, components)) in cases.into_iter().enumerate() {
        let gmm = mixture(components);
        let (h_mc, stderr) = monte_carlo_entropy(&gmm, 20_000, 3 + seed as u64);
        let bound = entropy_upper_bound(&gmm);
        println!(
            "{name}: Monte Carlo {h_mc:.3} ± {stderr:.3} nat, Huber {:.3}, merged {:.3}, reported {bound:.3}",
            huber_bound(&gmm),
            merged_bound(&gmm)
        );
        assert!(
            bound >= h_mc - 3.0 * stderr,
            "{name}: bound {bound} below the entropy {h_mc}"
        );
    }
    // When the components coincide, the merge removes Huber's log 2 for the choice.
    let same = mixture(vec![
        component(0.5, 0.0, 0.05, identity, 0.1),
        component(0.5, 0.0, 0.05, identity, 0.1),
    ]);
    assert!((huber_bound(&same) - merged_bound(&same) - std::f64::consts::LN_2).abs() < 1e-9);
}

#[test]
fn unimodal_data_fits_without_trouble() {
    let truth = mixture(vec![component(
        1.0,
        0.2,
        0.02,
        UnitQuaternion::identity(),
        0.05,
    )]);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let samples = draw(&truth, 300, &mut rng);
    let fit = EmFitter::default().fit(&samples, N_LINEAR, &EmSettings::default());
    assert_eq!(fit.components.len(), 2);
    let heft_sum: f64 = fit.components.iter().map(|c| c.heft).sum();
    assert!((heft_sum - 1.0).abs() < 1e-9);
    assert!(entropy_upper_bound(&fit).is_finite());
}
