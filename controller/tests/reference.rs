//! The numeric reference (the oracle) checked against external values and physical identities.

mod common;

use arcgen_controller::dynamics::{aba, crba, gravity_torque, rnea, rnea_with_gravity};
use arcgen_controller::inertia::{InertialParams, basis, from_mass_com_inertia};
use arcgen_controller::law::{InputBlock, LawInput, reference_motion, regressor, slotine_li};
use arcgen_controller::model::Robot;
use common::{law_input, rel_err, rng, robot, robots, vec};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

const STATES: usize = 200;

#[test]
fn rnea_matches_robotics_toolbox_puma560() {
    // roboticstoolbox-python `models.DH.Puma560()`, friction and motor inertia off (`.nofriction()`, Jm = 0).
    let q = [
        -1.091838144097851,
        0.8647867495847734,
        -0.3796016403638114,
        1.7390410645051047,
        1.6475186167910625,
        2.9048722970640295,
    ];
    let qd = [
        -1.9664249785351893,
        -0.21426550517542609,
        1.2386626276704864,
        0.49907796621157186,
        1.149484703694902,
        -1.8634043858854605,
    ];
    let qdd = [
        -1.7758603420132069,
        -0.9519943827738278,
        2.710726781703303,
        -2.8675291295399,
        -4.053522581270696,
        -0.02917521240948595,
    ];
    let expected = [
        -3.4955258568639396,
        22.383523218404928,
        -2.7516265641958135,
        0.004489280217067924,
        -0.027619766663390093,
        9.371735754996694e-05,
    ];
    assert_matches_toolbox("puma560", &q, &qd, &qdd, &expected);
}

#[test]
fn rnea_matches_robotics_toolbox_stanford() {
    // roboticstoolbox-python `models.DH.Stanford().nofriction()` with Jm = 0; joint 3 is prismatic.
    let q = [0.3, -0.7, 0.6, 1.1, -0.4, 2.0];
    let qd = [0.5, -1.2, 0.3, 0.8, -0.6, 1.5];
    let qdd = [-1.0, 0.7, 0.2, -2.1, 1.3, 0.4];
    let expected = [
        23.21104074308175,
        -2.1122391201770885,
        82.906_418_480_037_79,
        -3.3505846099143866,
        8.874_025_705_530_912,
        -8.564_475_296_241_795e-4,
    ];
    assert_matches_toolbox("stanford", &q, &qd, &qdd, &expected);
}

/// RNEA of a robot file against a Robotics Toolbox value, every joint to 1e-9 relative.
fn assert_matches_toolbox(name: &str, q: &[f64], qd: &[f64], qdd: &[f64], expected: &[f64]) {
    let tau = rnea(&robot(name), q, qd, qdd);
    for k in 0..expected.len() {
        let err = (tau[k] - expected[k]).abs() / expected[k].abs();
        assert!(err < 1e-9, "{name} joint {k}: {} vs toolbox {} (relative error {err:e})", tau[k], expected[k]);
    }
}

#[test]
fn planar2_matches_closed_form() {
    // Point masses at the link tips (com = 0 in the link frame, which sits at the tip), plus Izz.
    let r = robot("planar2");
    let (l1, l2, m1, m2, i1, i2, g) = (1.0, 0.8, 2.0, 1.5, 0.02, 0.02, 9.81);
    let mut rng = rng(7);
    for _ in 0..STATES {
        let (q, qd, qdd) = (vec(&mut rng, 2, 3.0), vec(&mut rng, 2, 2.0), vec(&mut rng, 2, 4.0));
        let c2 = q[1].cos();
        let h11 = i1 + i2 + m1 * l1 * l1 + m2 * (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c2);
        let h12 = i2 + m2 * (l2 * l2 + l1 * l2 * c2);
        let h22 = i2 + m2 * l2 * l2;
        let h = m2 * l1 * l2 * q[1].sin();
        let g1 = (m1 + m2) * g * l1 * q[0].cos() + m2 * g * l2 * (q[0] + q[1]).cos();
        let g2 = m2 * g * l2 * (q[0] + q[1]).cos();
        let tau1 = h11 * qdd[0] + h12 * qdd[1] - h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]) + g1;
        let tau2 = h12 * qdd[0] + h22 * qdd[1] + h * qd[0] * qd[0] + g2;
        let tau = rnea(&r, &q, &qd, &qdd);
        assert!(rel_err(tau.as_slice(), &[tau1, tau2]) < 1e-12, "{tau} vs closed form {tau1}, {tau2}");
        let hm = crba(&r, &q);
        assert!(rel_err(hm.as_slice(), &[h11, h12, h12, h22]) < 1e-12, "H = {hm}");
    }
}

#[test]
fn aba_inverts_rnea() {
    for r in robots() {
        let n = r.dof();
        let mut rng = rng(1);
        for _ in 0..STATES {
            let (q, qd, qdd) = (vec(&mut rng, n, 3.0), vec(&mut rng, n, 2.0), vec(&mut rng, n, 4.0));
            let tau = rnea(&r, &q, &qd, &qdd);
            let back = aba(&r, &q, &qd, tau.as_slice());
            assert!(rel_err(back.as_slice(), &qdd) < 1e-8, "{}: ABA(RNEA(q̈)) = {back} ≠ {qdd:?}", r.name);
        }
    }
}

#[test]
fn crba_is_spd_and_equals_rnea_columns() {
    for r in robots() {
        let n = r.dof();
        let mut rng = rng(2);
        let zero = vec![0.0; n];
        for _ in 0..STATES {
            let q = vec(&mut rng, n, 3.0);
            let h = crba(&r, &q);
            assert!((&h - h.transpose()).amax() < 1e-14 * h.amax(), "{}: H not symmetric", r.name);
            assert!(h.clone().cholesky().is_some(), "{}: H not positive definite at {q:?}", r.name);
            for j in 0..n {
                let mut e = zero.clone();
                e[j] = 1.0;
                let col = rnea_with_gravity(&r, &q, &zero, &e, &Vector3::zeros());
                assert!(rel_err(col.as_slice(), h.column(j).as_slice()) < 1e-13, "{}: column {j}", r.name);
            }
        }
    }
}

#[test]
fn gravity_torque_is_rnea_at_rest() {
    let r = robot("puma560");
    let mut rng = rng(3);
    for _ in 0..STATES {
        let q = vec(&mut rng, 6, 3.0);
        // Virtual work: g(q) = ∂U/∂q with U the potential energy, checked by central differences.
        let g = gravity_torque(&r, &q);
        let energy = |q: &[f64]| potential_energy(&r, q);
        for k in 0..6 {
            let h = 1e-6;
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[k] += h;
            qm[k] -= h;
            let d = (energy(&qp) - energy(&qm)) / (2.0 * h);
            assert!((d - g[k]).abs() < 1e-6 * (1.0 + g[k].abs()), "joint {k}: ∂U/∂q = {d}, g = {}", g[k]);
        }
    }
}

/// Potential energy `Σ −m_k gᵀ c_k` with world-frame centres of mass from the DH chain.
fn potential_energy(r: &Robot, q: &[f64]) -> f64 {
    use arcgen_controller::spatial::link_transform;
    // Compose the Plücker transforms; the base-to-link pose is recovered from X = [E 0; −E p× E].
    let mut x = nalgebra::Matrix6::<f64>::identity();
    let mut u = 0.0;
    for (k, link) in r.links.iter().enumerate() {
        x = link_transform(link, q[k]) * x;
        let e = x.fixed_view::<3, 3>(0, 0).into_owned();
        let b = x.fixed_view::<3, 3>(3, 0).into_owned(); // −E p×
        let px = -e.transpose() * b;
        let p = Vector3::new(px[(2, 1)], px[(0, 2)], px[(1, 0)]);
        let m = link.inertia.mass();
        if m > 0.0 {
            let c = p + e.transpose() * (link.inertia.first_moment() / m);
            u -= m * r.gravity.dot(&c);
        }
    }
    u
}

#[test]
fn inertial_parameters_round_trip() {
    let m = 3.2;
    let c = Vector3::new(0.1, -0.2, 0.05);
    let ic = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.25, 0.03, -0.02, 0.03, 0.2);
    let a = from_mass_com_inertia(m, &c, &ic);
    let (c2, ic2) = a.com_and_inertia().unwrap();
    assert!((c2 - c).amax() < 1e-15 && (ic2 - ic).amax() < 1e-15);
    // Σ R_i a_i is Featherstone's mcI(m, c, I_c) = [[I_c + m c× c×ᵀ, m c×], [m c×ᵀ, m 1]].
    let cx = arcgen_controller::spatial::skew(&c);
    let mut mci = nalgebra::Matrix6::zeros();
    mci.fixed_view_mut::<3, 3>(0, 0).copy_from(&(ic + m * cx * cx.transpose()));
    mci.fixed_view_mut::<3, 3>(0, 3).copy_from(&(m * cx));
    mci.fixed_view_mut::<3, 3>(3, 0).copy_from(&(m * cx.transpose()));
    mci.fixed_view_mut::<3, 3>(3, 3).copy_from(&(m * Matrix3::identity()));
    assert!((a.spatial() - mci).amax() < 1e-15);
    // Each R_i has exactly the pattern of its parameter.
    let nonzeros: Vec<usize> = (0..10).map(|i| basis(i).iter().filter(|x| **x != 0.0).count()).collect();
    assert_eq!(nonzeros, [1, 1, 1, 2, 2, 2, 4, 4, 4, 3]);
    assert!(InertialParams([0.0; 10]).check(true).is_ok());
}

/// A law input whose reference motion is exactly `(q̇_r, q̈_r) = (q̇, q̈)` and `s = 0`.
fn tracking_input(r: &Robot, q: &[f64], qd: &[f64], qdd: &[f64], a: &[f64]) -> LawInput {
    use InputBlock::*;
    let mut input = LawInput::zeros(r.dof());
    input.get_mut(Q).copy_from_slice(q);
    input.get_mut(QDes).copy_from_slice(q);
    input.get_mut(Qd).copy_from_slice(qd);
    input.get_mut(QdDes).copy_from_slice(qd);
    input.get_mut(QddDes).copy_from_slice(qdd);
    input.get_mut(AHat).copy_from_slice(a);
    input
}

#[test]
fn law_with_true_parameters_is_rnea() {
    for r in robots() {
        let n = r.dof();
        let mut rng = rng(4);
        for _ in 0..STATES {
            let (q, qd, qdd) = (vec(&mut rng, n, 3.0), vec(&mut rng, n, 2.0), vec(&mut rng, n, 4.0));
            let out = slotine_li(&r, &tracking_input(&r, &q, &qd, &qdd, &r.params()));
            let tau = rnea(&r, &q, &qd, &qdd);
            assert!(rel_err(out.tau(), tau.as_slice()) < 1e-12, "{}: Y·a = {:?}, RNEA = {tau}", r.name, out.tau());
            let y = regressor(&r, &q, &qd, &qd, &qdd).matrix(&r);
            let ya = &y * DVector::from_vec(r.params());
            assert!(rel_err(ya.as_slice(), tau.as_slice()) < 1e-12, "{}: explicit Y·a ≠ RNEA", r.name);
        }
    }
}

#[test]
fn law_is_linear_in_the_estimates_and_updates_by_minus_p_yt_s() {
    use InputBlock::*;
    for r in robots() {
        let n = r.dof();
        let mut rng = rng(5);
        for _ in 0..STATES {
            let input = law_input(&mut rng, &r);
            let out = slotine_li(&r, &input);
            let (qd_r, qdd_r, s) = reference_motion(&input);
            let reg = regressor(&r, input.get(Q), input.get(Qd), &qd_r, &qdd_r);
            let y = reg.matrix(&r);
            // τ = Σ_i f^i a^i − K_d s, column by column.
            let a = DVector::from_column_slice(input.get(AHat));
            let s = DVector::from_vec(s);
            let kd_s = DVector::from_iterator(n, input.get(Kd).iter().zip(s.iter()).map(|(k, s)| k * s));
            let tau = &y * &a - kd_s;
            assert!(rel_err(out.tau(), tau.as_slice()) < 1e-12, "{}: recursive τ ≠ Y â − K_d s", r.name);
            let p = DMatrix::from_diagonal(&DVector::from_column_slice(input.get(P)));
            let a_dot = -(p * y.transpose() * &s);
            assert!(rel_err(out.a_dot(), a_dot.as_slice()) < 1e-12, "{}: ȧ ≠ −P Yᵀ s", r.name);
        }
    }
}

#[test]
fn h_dot_minus_two_c_is_skew() {
    for r in robots() {
        let n = r.dof();
        let mut flat = r.clone();
        flat.gravity = Vector3::zeros();
        let a = r.params();
        let mut rng = rng(6);
        let zero = vec![0.0; n];
        for _ in 0..STATES {
            let (q, qd, x) = (vec(&mut rng, n, 3.0), vec(&mut rng, n, 2.0), vec(&mut rng, n, 1.0));
            // C(q, q̇) from the law: g = 0, q̈_r = 0, q̇_r = e_j (Λ = 0, q̇_d = e_j) gives column j of C.
            let c = DMatrix::from_fn(n, n, |i, j| {
                let mut e = zero.clone();
                e[j] = 1.0;
                let mut input = tracking_input(&flat, &q, &qd, &zero, &a);
                input.get_mut(InputBlock::QdDes).copy_from_slice(&e);
                slotine_li(&flat, &input).tau()[i]
            });
            let h = 1e-5;
            let shifted = |sign: f64| -> Vec<f64> { q.iter().zip(&qd).map(|(q, v)| q + sign * h * v).collect() };
            let h_dot = (crba(&r, &shifted(1.0)) - crba(&r, &shifted(-1.0))) / (2.0 * h);
            let x = DVector::from_vec(x);
            let skew = (x.transpose() * (&h_dot - 2.0 * &c) * &x)[0];
            let scale = (x.transpose() * &h_dot * &x)[0].abs() + (x.transpose() * &c * &x)[0].abs() + 1e-3;
            assert!(skew.abs() < 1e-6 * scale, "{}: xᵀ(Ḣ − 2C)x = {skew:e} (scale {scale:e})", r.name);
            // And the inertia part: Y(q, q̇ = 0, q̇_r = 0, q̈_r = x) a = H x.
            let yh = regressor(&flat, &q, &zero, &zero, x.as_slice()).matrix(&flat) * DVector::from_vec(a.clone());
            let hx = crba(&r, &q) * &x;
            assert!(rel_err(yh.as_slice(), hx.as_slice()) < 1e-12, "{}: inertia part of the law ≠ H x", r.name);
        }
    }
}

/// planar2 again, in modified (Craig) DH: frame k sits at joint k, so each point mass is at
/// `(l_k, 0, 0)` and link 2 carries `a = l_1`. The dynamics must be the same arm's.
const PLANAR2_MODIFIED: &str = r#"
name = "planar2_modified"
convention = "modified"
gravity = [0.0, -9.81, 0.0]

[[links]]
d = 0.0
a = 0.0
alpha = 0.0
mass = 2.0
com = [1.0, 0.0, 0.0]
inertia = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.02]]

[[links]]
d = 0.0
a = 1.0
alpha = 0.0
mass = 1.5
com = [0.8, 0.0, 0.0]
inertia = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.02]]
"#;

#[test]
fn modified_dh_gives_the_same_arm() {
    let standard = robot("planar2");
    let modified = Robot::from_toml(PLANAR2_MODIFIED, "planar2_modified.toml").unwrap();
    let mut rng = rng(8);
    for _ in 0..STATES {
        let (q, qd, qdd) = (vec(&mut rng, 2, 3.0), vec(&mut rng, 2, 2.0), vec(&mut rng, 2, 4.0));
        let (a, b) = (rnea(&standard, &q, &qd, &qdd), rnea(&modified, &q, &qd, &qdd));
        assert!(rel_err(b.as_slice(), a.as_slice()) < 1e-12, "modified {b} vs standard {a}");
        let out = slotine_li(&modified, &tracking_input(&modified, &q, &qd, &qdd, &modified.params()));
        assert!(rel_err(out.tau(), a.as_slice()) < 1e-12, "modified-DH law Y·a ≠ RNEA");
        let back = aba(&modified, &q, &qd, b.as_slice());
        assert!(rel_err(back.as_slice(), &qdd) < 1e-9, "modified-DH ABA");
    }
}
