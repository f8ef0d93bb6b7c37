//! Reproducible random states and law inputs, for tests, benchmarks and calibration.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::law::{InputBlock, LawInput};
use crate::model::Robot;

/// The deterministic generator used everywhere a seed is given.
pub type Rng = ChaCha8Rng;

/// A generator from a seed.
pub fn rng(seed: u64) -> Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// `n` values uniform in `[-scale, scale]`.
pub fn uniform(rng: &mut Rng, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-scale..=scale)).collect()
}

/// A random law input: state and desired trajectory of a few rad (rad/s, rad/s²), gains
/// `Λ, K_d ∈ [0.5, 20)`, `P ∈ [0.1, 5)`, and estimates within ±50 % (±0.1) of the robot's.
pub fn law_input(rng: &mut Rng, robot: &Robot) -> LawInput {
    use InputBlock::*;
    let n = robot.dof();
    let mut input = LawInput::zeros(n);
    for (b, scale) in [(Q, 3.0), (QDes, 3.0), (Qd, 2.0), (QdDes, 2.0), (QddDes, 4.0)] {
        input.get_mut(b).copy_from_slice(&uniform(rng, n, scale));
    }
    for b in [Lambda, Kd] {
        let g: Vec<f64> = (0..n).map(|_| rng.random_range(0.5..20.0)).collect();
        input.get_mut(b).copy_from_slice(&g);
    }
    let p: Vec<f64> = (0..10 * n).map(|_| rng.random_range(0.1..5.0)).collect();
    input.get_mut(P).copy_from_slice(&p);
    let a: Vec<f64> =
        robot.params().iter().map(|a| a * rng.random_range(0.5..1.5) + rng.random_range(-0.1..0.1)).collect();
    input.get_mut(AHat).copy_from_slice(&a);
    input
}

/// `len` inputs as a control loop feeds them: the gains `Λ, K_d` and adaptation rates `P` of
/// one [`law_input`] held fixed, while the state, the desired trajectory and the estimates
/// change every cycle (drawn afresh, as [`law_input`] draws them).
pub fn control_stream(rng: &mut Rng, robot: &Robot, len: usize) -> Vec<LawInput> {
    use InputBlock::*;
    let fixed = law_input(rng, robot);
    (0..len)
        .map(|_| {
            let mut input = law_input(rng, robot);
            for b in [Lambda, Kd, P] {
                input.get_mut(b).copy_from_slice(fixed.get(b));
            }
            input
        })
        .collect()
}

/// Largest `|a − b|` over a vector, relative to `max(1, max |b|)`: the tolerance measure of
/// every oracle comparison (relative for large values, absolute for values below 1).
pub fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "compared vectors differ in length");
    let scale = b.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / scale
}
