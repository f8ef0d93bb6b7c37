//! The simulator's parts on their own, with the numeric reference law as the kernel: exact
//! trajectory derivatives within limits, RK4 convergence, Gaussian noise, window statistics,
//! gains, setup and configuration errors, and a short closed-loop run on the planar arm.

use arcgen_controller::dynamics::{aba, crba};
use arcgen_controller::law::ReferenceLaw;
use arcgen_controller::model::Robot;
use arcgen_controller::simulate::noise::SensorNoise;
use arcgen_controller::simulate::plant::with_payload;
use arcgen_controller::simulate::report::{WindowStats, Windows};
use arcgen_controller::simulate::{
    AdaptiveController, Config, Desired, Gains, Payload, Plant, Remedy, Robust, SetupError, SimError, Trajectory,
    TrajectoryKind, Tuning, run,
};

/// Loads `robots/<name>.toml` from the workspace root.
fn load(name: &str) -> Robot {
    let path = format!("{}/../robots/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Robot::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Central differences of `q_d` and `q̇_d` match `q̇_d` and `q̈_d`.
fn check_derivatives(trajectory: &Trajectory, duration: f64) {
    let n = trajectory.dof();
    let (mut lo, mut mid, mut hi) = (Desired::zeros(n), Desired::zeros(n), Desired::zeros(n));
    let h = 1e-5;
    // Off the quintic segments' joints, where the jerk jumps and central differences lose an order.
    for k in 0..200 {
        let t = duration * (k as f64 + 0.37) / 200.0;
        trajectory.eval(t - h, &mut lo);
        trajectory.eval(t, &mut mid);
        trajectory.eval(t + h, &mut hi);
        for i in 0..n {
            let v = (hi.q[i] - lo.q[i]) / (2.0 * h);
            let a = (hi.qd[i] - lo.qd[i]) / (2.0 * h);
            assert!((v - mid.qd[i]).abs() < 1e-6 * (1.0 + v.abs()), "t = {t}, joint {i}: q̇ {} vs {v}", mid.qd[i]);
            assert!((a - mid.qdd[i]).abs() < 1e-5 * (1.0 + a.abs()), "t = {t}, joint {i}: q̈ {} vs {a}", mid.qdd[i]);
        }
    }
}

#[test]
fn trajectories_have_exact_derivatives_and_respect_limits() {
    for name in ["puma560", "planar2", "stanford"] {
        let robot = load(name);
        let duration = 12.0;
        for kind in [TrajectoryKind::MultiSine, TrajectoryKind::Quintic] {
            let trajectory = Trajectory::new(kind, &robot, duration, 3);
            check_derivatives(&trajectory, duration);
            let mut d = Desired::zeros(robot.dof());
            trajectory.eval(0.0, &mut d);
            assert!(d.qd.iter().all(|&v| v == 0.0), "{name} {kind:?}: must start at rest");
            for k in 0..=2400 {
                trajectory.eval(duration * k as f64 / 2400.0, &mut d);
                for (i, link) in robot.links.iter().enumerate() {
                    if let Some([lo, hi]) = link.limits.q {
                        assert!(
                            lo <= d.q[i] && d.q[i] <= hi,
                            "{name} {kind:?}: joint {i} at {} leaves its limits",
                            d.q[i]
                        );
                    }
                    if let Some(limit) = link.limits.qd {
                        assert!(d.qd[i].abs() <= limit, "{name} {kind:?}: joint {i} too fast");
                    }
                }
            }
        }
    }
}

#[test]
fn quintic_moves_stop_at_every_waypoint_and_depend_on_the_seed() {
    let robot = load("puma560");
    let a = Trajectory::quintic(&robot, 6.0, 1);
    let Trajectory::Quintic { waypoints, segment } = &a else { panic!("not quintic") };
    let mut d = Desired::zeros(6);
    for (j, w) in waypoints.iter().enumerate() {
        a.eval(j as f64 * segment, &mut d);
        for (i, w) in w.iter().enumerate() {
            assert!((d.q[i] - w).abs() < 1e-12 && d.qd[i].abs() < 1e-12 && d.qdd[i].abs() < 1e-9);
        }
    }
    // After the last waypoint the pose is held.
    a.eval(1e3, &mut d);
    assert_eq!(&d.q, waypoints.last().unwrap());
    assert_ne!(a, Trajectory::quintic(&robot, 6.0, 2));
    assert_eq!(a, Trajectory::quintic(&robot, 6.0, 1));
}

#[test]
fn payload_adds_a_point_mass_to_the_last_link() {
    let robot = load("puma560");
    let payload = Payload { mass: 2.0, offset: [0.1, 0.0, 0.2] };
    let truth = with_payload(&robot, &payload);
    let (a, b) = (robot.params(), truth.params());
    assert_eq!(a[..50], b[..50], "only the last link changes");
    let d: Vec<f64> = (50..60).map(|j| b[j] - a[j]).collect();
    let expected = [2.0 * 0.04, 2.0 * 0.05, 2.0 * 0.01, 0.0, -2.0 * 0.02, 0.0, 0.2, 0.0, 0.4, 2.0];
    for (x, y) in d.iter().zip(expected) {
        assert!((x - y).abs() < 1e-12, "{d:?} vs {expected:?}");
    }
}

/// RK4 is fourth order: halving the step divides the error by about 16.
#[test]
fn plant_integration_converges_at_fourth_order() {
    let truth = with_payload(&load("puma560"), &Payload { mass: 2.5, offset: [0.0, 0.0, 0.1] });
    let (q0, qd0) = (vec![0.3, -0.4, 0.5, 0.6, -0.7, 0.8], vec![1.0, -0.5, 0.8, 1.5, -1.2, 2.0]);
    let tau = [5.0, 40.0, 10.0, 0.2, 0.5, 0.01];
    let end = |substeps: usize| {
        let mut plant = Plant::new(truth.clone(), &q0, &qd0);
        for _ in 0..50 {
            plant.advance(&tau, 1e-3, substeps);
        }
        plant.q().iter().chain(plant.qd()).copied().collect::<Vec<f64>>()
    };
    let reference = end(64);
    let error = |s: usize| end(s).iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let (e1, e2) = (error(1), error(2));
    assert!(e1 > 0.0 && e1 < 1e-6, "one RK4 step per millisecond: error {e1:e}");
    let order = (e1 / e2).log2();
    assert!((3.5..4.6).contains(&order), "convergence order {order} ({e1:e} → {e2:e})");
    // The state moves as the forward dynamics say.
    let mut plant = Plant::new(truth.clone(), &q0, &qd0);
    plant.advance(&tau, 1e-6, 1);
    let qdd = aba(&truth, &q0, &qd0, &tau);
    for i in 0..6 {
        assert!(((plant.qd()[i] - qd0[i]) / 1e-6 - qdd[i]).abs() < 1e-4 * (1.0 + qdd[i].abs()));
    }
    assert!(plant.is_finite());
    let mut nan = Plant::new(truth, &q0, &qd0);
    nan.advance(&[f64::NAN; 6], 1e-3, 1);
    assert!(!nan.is_finite());
}

#[test]
fn sensor_noise_is_gaussian_and_seeded() {
    let mut noise = SensorNoise::new(5, 0.0, 0.0);
    let n = 200_000;
    let samples: Vec<f64> = (0..n).map(|_| noise.standard_normal()).collect();
    let mean = samples.iter().sum::<f64>() / n as f64;
    let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
    let beyond_2 = samples.iter().filter(|x| x.abs() > 2.0).count() as f64 / n as f64;
    assert!(mean.abs() < 0.01 && (var - 1.0).abs() < 0.01, "mean {mean}, variance {var}");
    assert!((beyond_2 - 0.0455).abs() < 0.003, "P(|z| > 2) = {beyond_2}");

    let (q, qd) = ([0.1, 0.2], [1.0, -1.0]);
    let measure = |seed, q_std, qd_std| {
        let mut noise = SensorNoise::new(seed, q_std, qd_std);
        let (mut qm, mut qdm) = ([0.0; 2], [0.0; 2]);
        noise.measure(&q, &qd, &mut qm, &mut qdm);
        (qm, qdm)
    };
    assert_eq!(measure(1, 0.0, 0.0), (q, qd), "no noise: exact measurements");
    assert_eq!(measure(1, 1e-3, 1e-2), measure(1, 1e-3, 1e-2));
    assert_ne!(measure(1, 1e-3, 1e-2), measure(2, 1e-3, 1e-2));
}

#[test]
fn window_statistics() {
    let w = Windows::new(1000);
    assert_eq!(w.width, 100);
    assert!(w.first(99) && !w.first(100) && w.last(900) && !w.last(899));
    assert_eq!(Windows::new(3).width, 1, "every window holds at least one tick");
    let mut s = WindowStats::default();
    s.add(&[3.0, 4.0]);
    s.add(&[0.0, 0.0]);
    assert!((s.rms() - (12.5_f64).sqrt()).abs() < 1e-15);
    assert_eq!(s.max(), 5.0);
    assert_eq!(s.rms_per_component(), vec![(4.5_f64).sqrt(), 8.0_f64.sqrt()]);
    assert_eq!(WindowStats::default().rms(), 0.0);
}

#[test]
fn gains_are_positive_and_respect_the_sampling_limit() {
    for name in ["puma560", "planar2", "stanford"] {
        let robot = load(name);
        let trajectory = Trajectory::multisine(&robot);
        let period = 1e-3;
        let g = Gains::for_robot(&robot, &trajectory, 20.0, period, &Tuning::default());
        let h = crba(&robot, &trajectory.centre());
        for i in 0..robot.dof() {
            assert!(g.kd[i] > 0.0 && g.kd[i] * period / h[(i, i)] <= 0.25 + 1e-12, "{name}: K_d[{i}] = {}", g.kd[i]);
            assert_eq!(g.lambda[i], Tuning::default().lambda);
        }
        assert!(g.p.iter().all(|p| p.is_finite() && *p > 0.0), "{name}: P must be positive: {:?}", g.p);
        assert!(g.param_scale.iter().all(|s| *s > 0.0));
        assert!(g.safe_change.iter().all(|s| *s > 0.0));
        // A faster adaptation rate scales P.
        let fast =
            Gains::for_robot(&robot, &trajectory, 20.0, period, &Tuning { adaptation: 20.0, ..Tuning::default() });
        for (a, b) in fast.p.iter().zip(&g.p) {
            assert!((a / b - 2.0).abs() < 1e-12);
        }
    }
}

#[test]
fn controller_setup_errors_name_the_problem() {
    let robot = load("planar2");
    let trajectory = Trajectory::multisine(&robot);
    let gains = Gains::for_robot(&robot, &trajectory, 2.0, 1e-3, &Tuning::default());
    let a = robot.params();
    let kernel = || ReferenceLaw(robot.clone());
    let new = |estimates: &[f64], remedy| AdaptiveController::new(kernel(), &gains, estimates, remedy);
    let err = |r: Result<_, SetupError>| r.map(|_| ()).unwrap_err().to_string();
    let negative = Gains { p: vec![-1.0; 20], ..gains.clone() };
    assert_eq!(
        err(AdaptiveController::new(kernel(), &negative, &a, Remedy::None)),
        "`p[0]` is -1; gains must not be negative"
    );
    assert_eq!(
        err(new(&a[..19], Remedy::None)),
        "the law kernel is for 2 joints, so `estimates` needs 20 entries, not 19"
    );
    let mut nan = a.clone();
    nan[3] = f64::NAN;
    assert_eq!(err(new(&nan, Remedy::None)), "`estimates[3]` is NaN, not a finite number");
    let empty = Remedy::Projection { lower: vec![1.0; 20], upper: vec![0.0; 20] };
    assert!(err(new(&a, empty)).contains("projection bounds [1, 0] of parameter 0 are empty"));
    let short = Remedy::Sigma { rate: 0.5, anchor: vec![0.0; 3] };
    assert!(err(new(&a, short)).contains("`anchor` needs 20 entries, not 3"));
    assert!(err(new(&a, Remedy::Sigma { rate: -1.0, anchor: a.clone() })).contains("σ = -1"));
    assert!(err(new(&a, Remedy::DeadZone { width: f64::INFINITY })).contains("dead-zone width inf"));
    assert!(new(&a, Remedy::DeadZone { width: 0.1 }).is_ok());
}

#[test]
fn invalid_settings_are_rejected_before_running() {
    let robot = load("planar2");
    let kernel = ReferenceLaw(robot.clone());
    let bad = [
        (Config { duration: -1.0, ..Config::default() }, "duration must be positive and finite, not -1"),
        (Config { rate: f64::NAN, ..Config::default() }, "rate must be positive and finite, not NaN"),
        (Config { duration: 1e-4, ..Config::default() }, "less than one control cycle"),
        (Config { duration: 1e9, ..Config::default() }, "control cycles is more than"),
        (Config { substeps: 0, ..Config::default() }, "substeps must be between 1 and 1000, not 0"),
        (Config { substeps: 5000, ..Config::default() }, "substeps must be between 1 and 1000, not 5000"),
        (Config { duration: 1e6, substeps: 2, ..Config::default() }, "control cycles is more than 1e8"),
        (Config { duration: 1e4, substeps: 1000, ..Config::default() }, "plant steps is more than 1e9"),
        (Config { payload: Payload { mass: 1e300, offset: [0.0; 3] }, ..Config::default() }, "more than 1e6 kg"),
        (Config { payload: Payload { mass: 1.0, offset: [1e5, 0.0, 0.0] }, ..Config::default() }, "within 1e3 m"),
        (Config { record_every: 0, ..Config::default() }, "record interval"),
        (Config { payload: Payload { mass: -1.0, offset: [0.0; 3] }, ..Config::default() }, "payload mass"),
        (Config { payload: Payload { mass: 1.0, offset: [0.0, f64::INFINITY, 0.0] }, ..Config::default() }, "offset"),
        (Config { noise_qd: -0.1, ..Config::default() }, "velocity noise"),
        (Config { tuning: Tuning { lambda: 0.0, ..Tuning::default() }, ..Config::default() }, "lambda"),
        (Config { robust: Robust::Projection { width: 0.0 }, ..Config::default() }, "projection width"),
        (Config { initial_estimates: Some(vec![0.0; 3]), ..Config::default() }, "`initial estimates` needs 20"),
    ];
    for (config, message) in bad {
        let err = run(&robot, &config, &kernel, &|_| {}).unwrap_err();
        assert!(err.to_string().contains(message), "`{err}` should mention `{message}`");
    }
    let err = run(&robot, &Config::default(), &ReferenceLaw(load("puma560")), &|_| {}).unwrap_err();
    assert!(matches!(err, SimError::Kernel { kernel: 6, dof: 2, .. }), "{err}");
}

/// A long run records at most `MAX_RECORDED` samples: memory stays bounded whatever the duration.
#[test]
fn long_runs_record_less_often() {
    use arcgen_controller::simulate::config::MAX_RECORDED;
    let long = Config { duration: 10_000.0, record_every: 1, ..Config::default() };
    assert_eq!(long.record_interval(), 50, "10⁷ cycles recorded every 50th");
    assert!(long.cycles().div_ceil(long.record_interval()) <= MAX_RECORDED);
    assert_eq!(Config::default().record_interval(), 10, "short runs keep --record-every");
}

/// A short closed loop on the planar arm with the reference law as the kernel: the adaptive
/// controller learns the payload, `V` does not increase, progress is reported in full and the
/// CSV has one row per sample.
#[test]
fn closed_loop_on_the_planar_arm() {
    let robot = load("planar2");
    let config = Config { duration: 1.0, payload: Payload { mass: 1.0, offset: [0.0; 3] }, ..Config::default() };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let progress = |n: usize| {
        done.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    };
    let outcome = run(&robot, &config, &ReferenceLaw(robot.clone()), &progress).unwrap();
    let r = &outcome.report;
    assert_eq!(done.into_inner(), 3 * 1000);
    assert!(3.0 * r.adaptive.rms_last < r.pd.rms_last, "{} vs PD {}", r.adaptive.rms_last, r.pd.rms_last);
    assert!(r.adaptive.rms_last < r.computed_torque.rms_last);
    assert!(r.lyapunov.applies && r.lyapunov.max_increase <= 1e-6 * r.lyapunov.start, "{:?}", r.lyapunov);
    assert!(r.adaptation.prediction_error_last < 0.5 * r.adaptation.prediction_error_first, "{:?}", r.adaptation);
    let mut csv = Vec::new();
    outcome.trace.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1 + outcome.trace.t.len());
    let columns = lines[0].split(',').count();
    assert_eq!(columns, 1 + 2 + 3 * 4 + 20 + 3);
    assert!(lines[1..].iter().all(|l| l.split(',').count() == columns));
}
