//! The ten inertial parameters of a link and their spatial-inertia basis.
//!
//! Order: `{Jxx, Jyy, Jzz, Jxy, Jxz, Jyz, px, py, pz, m}`, where `J` is the rotational inertia
//! tensor about the link frame's origin (its entries, so `Jxy = J[0][1]`, which is minus the
//! product of inertia), `p = m·c` the first moment and `m` the mass. The spatial inertia is
//! linear in them: `I_k = Σ_i R_i a_k^i` with the constant sparse 6×6 matrices [`basis`].

use nalgebra::{Matrix3, Matrix6, Vector3};

use crate::model::{MAX_INERTIA, check_bounds, check_inertia_tensor};
use crate::spatial::skew;

/// Number of inertial parameters per link.
pub const PARAMS_PER_LINK: usize = 10;

/// Names of the ten parameters, in order (used in listings and regressor column labels).
pub const PARAM_NAMES: [&str; PARAMS_PER_LINK] = ["Jxx", "Jyy", "Jzz", "Jxy", "Jxz", "Jyz", "px", "py", "pz", "m"];

/// The ten inertial parameters of one link about its frame's origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InertialParams(pub [f64; PARAMS_PER_LINK]);

impl InertialParams {
    /// Mass `m`.
    pub fn mass(&self) -> f64 {
        self.0[9]
    }

    /// First moment `p = m·c`.
    pub fn first_moment(&self) -> Vector3<f64> {
        Vector3::new(self.0[6], self.0[7], self.0[8])
    }

    /// Rotational inertia tensor about the link origin.
    pub fn j_origin(&self) -> Matrix3<f64> {
        let a = &self.0;
        Matrix3::new(a[0], a[3], a[4], a[3], a[1], a[5], a[4], a[5], a[2])
    }

    /// The 6×6 spatial inertia about the link origin, `Σ_i R_i a^i`.
    pub fn spatial(&self) -> Matrix6<f64> {
        (0..PARAMS_PER_LINK).map(|i| basis(i) * self.0[i]).sum()
    }

    /// Centre of mass and rotational inertia about it; `None` for a massless link.
    pub fn com_and_inertia(&self) -> Option<(Vector3<f64>, Matrix3<f64>)> {
        let m = self.mass();
        (m > 0.0).then(|| {
            let c = self.first_moment() / m;
            let cx = skew(&c);
            (c, self.j_origin() + m * cx * cx)
        })
    }

    /// Checks physical consistency: finite, `m ≥ 0`; for `m = 0`, `p = 0`; mass, centre of mass
    /// and inertia within the model's bounds ([`crate::model::MAX_MASS`] and its siblings); the
    /// tensor about the centre of mass symmetric PSD and (when `physical`) obeying the triangle
    /// inequality.
    pub fn check(&self, physical: bool) -> Result<(), String> {
        if let Some(i) = self.0.iter().position(|x| !x.is_finite()) {
            return Err(format!("parameter {} ({}) is not a finite number", i + 1, PARAM_NAMES[i]));
        }
        let m = self.mass();
        if m < 0.0 {
            return Err(format!("mass {m} is negative"));
        }
        if let Some(x) = self.0[..6].iter().find(|x| x.abs() > MAX_INERTIA) {
            return Err(format!("inertia entry {x:e} kg·m² exceeds {MAX_INERTIA:e} kg·m²"));
        }
        match self.com_and_inertia() {
            Some((c, ic)) => {
                check_bounds(m, &c, &ic).map_err(|(_, reason)| reason)?;
                check_inertia_tensor(&ic, physical)
            }
            None if self.first_moment().amax() > 0.0 => {
                Err("a massless link cannot have a first moment (px, py, pz must be 0 when m = 0)".into())
            }
            None => check_inertia_tensor(&self.j_origin(), physical),
        }
    }
}

/// Parameters from mass, centre of mass `c` (link frame) and inertia tensor `ic` about `c`:
/// `J = I_c + m (cᵀc·1 − c cᵀ)` (parallel axis), `p = m c`.
pub fn from_mass_com_inertia(m: f64, c: &Vector3<f64>, ic: &Matrix3<f64>) -> InertialParams {
    let cx = skew(c);
    let j = ic - m * cx * cx;
    let p = m * c;
    InertialParams([j[(0, 0)], j[(1, 1)], j[(2, 2)], j[(0, 1)], j[(0, 2)], j[(1, 2)], p.x, p.y, p.z, m])
}

/// The sparse 6×6 matrix `R_i`: the spatial inertia with parameter `i` equal to 1, the rest 0.
/// With `[angular; linear]` ordering, `I = [[J, p×], [−p×, m·1]]` (`p×` the skew matrix of `p`).
pub fn basis(i: usize) -> Matrix6<f64> {
    assert!(i < PARAMS_PER_LINK, "inertial parameter index {i} out of range");
    let mut r = Matrix6::zeros();
    let sym = |r: &mut Matrix6<f64>, a: usize, b: usize| {
        r[(a, b)] = 1.0;
        r[(b, a)] = 1.0;
    };
    match i {
        0..=2 => r[(i, i)] = 1.0,
        3 => sym(&mut r, 0, 1),
        4 => sym(&mut r, 0, 2),
        5 => sym(&mut r, 1, 2),
        6..=8 => {
            let px = skew(&Vector3::ith(i - 6, 1.0));
            r.fixed_view_mut::<3, 3>(0, 3).copy_from(&px);
            r.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-px));
        }
        _ => r.fixed_view_mut::<3, 3>(3, 3).copy_from(&Matrix3::identity()),
    }
    r
}
