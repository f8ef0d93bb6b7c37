//! `arcgen simulate` end to end on the generated PUMA 560 kernel: the adaptive controller beats
//! PD and computed torque, the Lyapunov function does not increase, runs are reproducible,
//! invalid sensor input is rejected safely, learned estimates survive a round trip, the
//! robustness remedies stop the noise-driven drift, and a control cycle allocates nothing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;
use std::process::Command;

use arcgen::robots::{BuiltRobot, GeneratedKernel, by_name};
use arcgen_controller::dynamics::gravity_torque;
use arcgen_controller::model::Robot;
use arcgen_controller::simulate::estimates::{self, EstimatesError};
use arcgen_controller::simulate::{
    AdaptiveController, ComputedTorque, Config, Controller, Desired, Gains, Outcome, PdGravity, Remedy, Robust,
    StepError, Trajectory, Tuning, run,
};

/// Counts heap allocations per thread, so a test can check a stretch of code allocates nothing.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the counter is a const-initialised thread local,
// whose access never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn puma() -> (&'static BuiltRobot, Robot) {
    let built = by_name("puma560").expect("puma560 is built in");
    (built, built.robot().expect("the built-in robot file parses"))
}

fn simulate(config: &Config) -> Outcome {
    let (built, robot) = puma();
    run(&robot, config, &GeneratedKernel(built), &|_| {}).unwrap_or_else(|e| panic!("{e}"))
}

fn short(duration: f64) -> Config {
    Config { duration, ..Config::default() }
}

/// The headline claim, on a 2 s run with the default settings.
#[test]
fn adaptive_beats_pd_and_computed_torque_in_two_seconds() {
    let r = simulate(&short(2.0)).report;
    let (a, pd, ct) = (&r.adaptive, &r.pd, &r.computed_torque);
    assert!(5.0 * a.rms_last <= pd.rms_last, "adaptive {} vs PD {} rad RMS", a.rms_last, pd.rms_last);
    assert!(a.rms_last < ct.rms_last, "adaptive {} vs computed torque {} rad RMS", a.rms_last, ct.rms_last);
    assert!(a.rms_last < a.rms_first, "the adaptive error must shrink: {} → {}", a.rms_first, a.rms_last);
    assert!(r.adaptation.prediction_error_last < 0.5 * r.adaptation.prediction_error_first);
    assert_eq!(r.cycles, 2000);
}

/// The same claim on every other arm, the URDF imports and the 12-joint arm included, each with
/// the default gains from its own model (10 s runs with the default 2.5 kg payload).
#[test]
fn adaptive_beats_the_baselines_on_every_arm() {
    for name in ["ur5", "panda", "xarm7", "stanford", "arm12"] {
        let built = by_name(name).unwrap();
        let robot = built.robot().unwrap();
        let r = run(&robot, &short(10.0), &GeneratedKernel(built), &|_| {})
            .unwrap_or_else(|e| panic!("{name}: {e}"))
            .report;
        let (a, pd, ct) = (&r.adaptive, &r.pd, &r.computed_torque);
        assert!(
            a.rms_last < pd.rms_last && a.rms_last < ct.rms_last,
            "{name}: adaptive {} vs PD {} and CT {} rad",
            a.rms_last,
            pd.rms_last,
            ct.rms_last
        );
        // It shrinks, or stays at the 1 mrad level it started at (Stanford's payload is light for it).
        assert!(
            a.rms_last < a.rms_first.max(2e-3),
            "{name}: the adaptive error must shrink: {} → {}",
            a.rms_first,
            a.rms_last
        );
    }
}

/// The controller type a user's loop calls (`AdaptiveController::with_defaults`, what the C and
/// Python bindings build) is the controller `arcgen simulate` runs: driven by hand on the same
/// plant, it ends with the very estimates the simulation reports, bit for bit (the default 20 s
/// run: the default gains are sized for it).
#[test]
fn the_user_facing_controller_is_simulate_s_controller() {
    let (built, robot) = puma();
    let config = Config::default();
    let outcome = simulate(&config);
    let mut ctl = AdaptiveController::with_defaults(GeneratedKernel(built), &robot, config.period()).unwrap();
    let trajectory = Trajectory::multisine(&robot);
    let mut desired = Desired::zeros(6);
    trajectory.eval(0.0, &mut desired);
    let truth = arcgen_controller::simulate::plant::with_payload(&robot, &config.payload);
    let mut plant = arcgen_controller::simulate::Plant::new(truth, &desired.q, &desired.qd);
    for k in 0..config.cycles() {
        trajectory.eval(k as f64 * config.period(), &mut desired);
        let tau = ctl.step(plant.q(), plant.qd(), &desired, config.period()).unwrap().to_vec();
        plant.advance(&tau, config.period(), config.substeps);
    }
    assert_eq!(bits(ctl.estimates()), bits(&outcome.estimates));
}

/// `V = ½ sᵀHs + ½ ãᵀP⁻¹ã` never rises above its running minimum by more than integration
/// error (here 0; 1.2·10⁻⁶ V(0) over the default 20 s run), for the plain law and for the
/// default projection (whose box holds the true parameters).
#[test]
fn lyapunov_function_does_not_increase() {
    for robust in [Robust::None, Config::default().robust] {
        let l = simulate(&Config { robust, ..short(2.0) }).report.lyapunov;
        assert!(l.applies, "{robust:?}: the theory should apply");
        assert!(l.start > 0.0 && l.end < l.start, "{robust:?}: V {} → {}", l.start, l.end);
        assert!(l.max_increase <= 1e-6 * l.start, "{robust:?}: V rose by {:e} (V(0) = {:e})", l.max_increase, l.start);
    }
}

#[test]
fn runs_are_deterministic_for_a_fixed_seed() {
    let noisy = Config { noise_q: 1e-4, noise_qd: 1e-2, seed: 7, ..short(0.5) };
    let json = |o: &Outcome| {
        let mut r = o.report.clone();
        r.wall_seconds = 0.0;
        serde_json::to_string(&r).unwrap()
    };
    let (a, b) = (simulate(&noisy), simulate(&noisy));
    assert_eq!(json(&a), json(&b));
    assert_eq!(a.trace, b.trace);
    assert_eq!(a.estimates, b.estimates);
    let other = simulate(&Config { seed: 8, ..noisy });
    assert_ne!(json(&a), json(&other), "the seed must matter when there is noise");
}

/// The robot with the given parameters, for the expected gravity-hold torque.
fn with_params(robot: &Robot, params: &[f64]) -> Robot {
    let mut r = robot.clone();
    for (k, link) in r.links.iter_mut().enumerate() {
        link.inertia.0.copy_from_slice(&params[10 * k..10 * k + 10]);
    }
    r
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn assert_gravity_hold(tau: &[f64], robot: &Robot, params: &[f64], q: &[f64]) {
    let g = gravity_torque(&with_params(robot, params), q);
    for (t, g) in tau.iter().zip(g.iter()) {
        assert!((t - g).abs() <= 1e-9 * (1.0 + g.abs()), "safe torque {tau:?} is not gravity hold {g:?}");
    }
}

#[test]
fn non_finite_input_gives_gravity_hold_and_keeps_estimates() {
    let (built, robot) = puma();
    let trajectory = Trajectory::multisine(&robot);
    let gains = Gains::for_robot(&robot, &trajectory, 2.0, 1e-3, &Tuning::default());
    let mut ctl = AdaptiveController::new(GeneratedKernel(built), &gains, &robot.params(), Remedy::None).unwrap();
    let mut desired = Desired::zeros(6);
    trajectory.eval(0.0, &mut desired);

    // Nothing accepted yet: zero torque.
    let err = ctl.step(&[f64::NAN; 6], &desired.qd, &desired, 1e-3).unwrap_err();
    assert!(matches!(err, StepError::NonFinite { what: "q", joint: 0, value } if value.is_nan()), "{err}");
    assert_eq!(ctl.tau(), &[0.0; 6]);
    assert_eq!(bits(ctl.estimates()), bits(&robot.params()));

    // Some valid cycles off the trajectory, so that the estimates move.
    let mut q = vec![0.0; 6];
    for k in 0..50 {
        trajectory.eval(k as f64 * 1e-3, &mut desired);
        q.iter_mut().zip(&desired.q).for_each(|(q, d)| *q = d + 0.02);
        ctl.step(&q, &desired.qd, &desired, 1e-3).unwrap();
    }
    assert_ne!(bits(ctl.estimates()), bits(&robot.params()), "the estimates should have adapted");

    let before = bits(ctl.estimates());
    let mut bad_q = q.clone();
    bad_q[2] = f64::NAN;
    let mut bad_qd = desired.qd.clone();
    bad_qd[4] = f64::INFINITY;
    let cases: [(&[f64], &[f64], &str); 3] = [
        (&bad_q, &desired.qd, "input `q[2]` is NaN, not a finite number"),
        (&q, &bad_qd, "input `qd[4]` is inf, not a finite number"),
        (&q[..5], &desired.qd, "input `q` has 5 entries, the robot has 6 joints"),
    ];
    for (q_in, qd_in, message) in cases {
        let err = ctl.step(q_in, qd_in, &desired, 1e-3).unwrap_err();
        assert_eq!(err.to_string(), message);
        assert_eq!(bits(ctl.estimates()), before, "estimates changed on {err}");
        assert_gravity_hold(ctl.tau(), &robot, ctl.estimates(), &q);
    }

    // The baselines hold the arm with their fixed model.
    let model = robot.params();
    let mut pd = PdGravity::new(GeneratedKernel(built), &gains, &model).unwrap();
    let mut ct = ComputedTorque::new(GeneratedKernel(built), &gains, &model).unwrap();
    for ctl in [&mut pd as &mut dyn Controller, &mut ct] {
        ctl.step(&q, &desired.qd, &desired, 1e-3).unwrap();
        assert!(ctl.step(&bad_q, &desired.qd, &desired, 1e-3).is_err());
        assert_gravity_hold(ctl.tau(), &robot, &model, &q);
    }

    // A time step that is not positive and finite is rejected the same way.
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        let err = ctl.step(&q, &desired.qd, &desired, dt).unwrap_err();
        assert!(matches!(err, StepError::TimeStep(x) if x.to_bits() == dt.to_bits()), "{err}");
        assert_eq!(bits(ctl.estimates()), before, "estimates changed on {err}");
    }

    // After the faults, valid input is accepted again.
    ctl.step(&q, &desired.qd, &desired, 1e-3).unwrap();
    ctl.step(&q, &desired.qd, &desired, 1e-3).unwrap();
    assert_ne!(bits(ctl.estimates()), before);
}

/// A fresh, empty folder under the system's temporary folder.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("arcgen-simulate-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn entries(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// serde_json (without its `float_roundtrip` feature) reads numbers back to within an ulp.
fn assert_round_trip(loaded: &[f64], saved: &[f64]) {
    assert_eq!(loaded.len(), saved.len());
    for (a, b) in loaded.iter().zip(saved) {
        assert!((a - b).abs() <= f64::EPSILON * b.abs(), "{a} read back as {b}");
    }
}

#[test]
fn estimates_round_trip_and_bad_files_are_rejected() {
    let (_, robot) = puma();
    let dir = temp_dir("estimates");
    let path = dir.join("puma.json");
    let params: Vec<f64> = robot.params().iter().enumerate().map(|(j, a)| a + 1e-3 * j as f64 / 7.0).collect();
    estimates::save(&path, &robot, &params).unwrap();
    assert_round_trip(&estimates::load(&path, &robot).unwrap(), &params);
    assert_eq!(entries(&dir), ["puma.json"], "no temporary file left behind");

    let good = std::fs::read_to_string(&path).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let truncated = write("truncated.json", &good[..good.len() / 2]);
    let other_robot = write("other.json", &good.replace("\"puma560\"", "\"stanford\""));
    let short = write("short.json", &good.replacen(",\n    ", ",\n    1.0, ", 0).replace("\"dof\": 6", "\"dof\": 5"));
    let overflow = write("overflow.json", &good.replacen("0.0", "1e999", 1));
    let huge = write("huge.json", &good.replacen(&format!("{}", params[1]), "1e308", 1));
    let cases = [
        (&truncated, "not an estimates file"),
        (&other_robot, "estimates are for robot `stanford`, not `puma560`"),
        (&short, "estimates are for 5 joints, robot `puma560` has 6"),
        (&overflow, "not an estimates file"),
        (&dir.join("missing.json"), "cannot read estimates"),
    ];
    for (file, reason) in cases {
        let err = estimates::load(file, &robot).unwrap_err().to_string();
        assert!(err.starts_with(&file.display().to_string()), "error must name the file: {err}");
        assert!(err.contains(reason), "`{err}` should say `{reason}`");
    }
    assert!(estimates::load(&huge, &robot).is_ok(), "large finite numbers are fine");
    let wrong_len = dir.join("wrong_len.json");
    let err = estimates::save(&wrong_len, &robot, &params[..59]).unwrap_err();
    assert!(matches!(err, EstimatesError::Invalid { .. }), "{err}");
    assert!(err.to_string().contains("`params` has 59 numbers, robot `puma560` needs 60"), "{err}");
    let err = estimates::save(&wrong_len, &robot, &[f64::NAN; 60]).unwrap_err();
    assert!(err.to_string().contains("`params[0]` is NaN"), "{err}");
    assert!(!wrong_len.exists(), "nothing is written for invalid estimates");

    // A save that fails at the rename (the target is a folder) leaves nothing half-written.
    let blocked = dir.join("blocked");
    std::fs::create_dir(&blocked).unwrap();
    let before = entries(&dir);
    let err = estimates::save(&blocked, &robot, &params).unwrap_err();
    assert!(matches!(err, EstimatesError::Io { action: "cannot write estimates", .. }), "{err}");
    assert_eq!(entries(&dir), before, "the temporary file must be removed");
    // Overwriting an existing file replaces it whole.
    estimates::save(&path, &robot, &robot.params()).unwrap();
    assert_round_trip(&estimates::load(&path, &robot).unwrap(), &robot.params());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Loaded estimates start the adaptive controller where an earlier run ended: the second run's
/// early error is far below the first's.
#[test]
fn learned_estimates_carry_over_to_the_next_run() {
    let first = simulate(&short(1.0));
    let second = simulate(&Config { initial_estimates: Some(first.estimates.clone()), ..short(1.0) });
    let (a, b) = (&first.report.adaptation, &second.report.adaptation);
    assert!(
        b.prediction_error_first < 0.5 * a.prediction_error_first,
        "{} vs {}",
        b.prediction_error_first,
        a.prediction_error_first
    );
    assert!(second.report.adaptive.rms_first < first.report.adaptive.rms_first);
}

/// Parameter drift under sensor noise, the classic failure of adaptive control: with heavy noise
/// the plain law's estimates wander far (and its loop eventually bursts), the projection keeps
/// them in their box. A 6 s run stands in for the 300 s (see the ignored test below).
#[test]
fn remedies_keep_noisy_estimates_bounded() {
    let noisy = Config { noise_q: 1e-3, noise_qd: 5e-2, ..short(6.0) };
    let clean = simulate(&Config { robust: Robust::None, ..short(6.0) }).report.adaptation;
    let plain = simulate(&Config { robust: Robust::None, ..noisy.clone() }).report.adaptation;
    let width = Robust::PROJECTION_WIDTH;
    let projected = simulate(&Config { robust: Robust::Projection { width }, ..noisy.clone() }).report.adaptation;
    assert!(
        plain.estimate_excursion_max > 1.5 * clean.estimate_excursion_max,
        "noise should make the plain law drift: {} vs {} without noise",
        plain.estimate_excursion_max,
        clean.estimate_excursion_max
    );
    assert!(plain.estimate_excursion_max > 3.0 * width, "plain law: {}", plain.estimate_excursion_max);
    assert!(projected.estimate_excursion_max <= width + 1e-9, "projection: {}", projected.estimate_excursion_max);
    assert!(projected.estimate_norm_max < plain.estimate_norm_max);
}

/// The long version: 300 s with moderate noise. About 100 s in `--release`
/// (`cargo test --release --test simulate -- --ignored`); too slow for the dev-profile suite.
#[test]
#[ignore]
fn remedies_keep_estimates_bounded_over_300_s() {
    let noisy = Config { noise_q: 3e-4, noise_qd: 2e-2, ..short(300.0) };
    let width = Robust::PROJECTION_WIDTH;
    let (_, robot) = puma();
    let plain = run(&robot, &Config { robust: Robust::None, ..noisy.clone() }, &GeneratedKernel(puma().0), &|_| {});
    let projected = simulate(&Config { robust: Robust::Projection { width }, ..noisy }).report.adaptation;
    assert!(projected.estimate_excursion_max <= width + 1e-9);
    // The plain law either bursts (diverges) or ends far outside the box.
    if let Ok(plain) = plain {
        let a = plain.report.adaptation;
        assert!(a.estimate_excursion_max > 3.0 * width, "plain law: {}", a.estimate_excursion_max);
    }
}

/// One control cycle of each controller allocates nothing (buffers are preallocated).
#[test]
fn a_control_cycle_allocates_nothing() {
    let (built, robot) = puma();
    let trajectory = Trajectory::multisine(&robot);
    let gains = Gains::for_robot(&robot, &trajectory, 2.0, 1e-3, &Tuning::default());
    let width = Robust::PROJECTION_WIDTH;
    let bounds =
        (robot.params().iter().map(|a| a - width).collect(), robot.params().iter().map(|a| a + width).collect());
    let remedies = [
        Remedy::None,
        Remedy::Projection { lower: bounds.0, upper: bounds.1 },
        Remedy::Sigma { rate: 0.5, anchor: robot.params() },
        Remedy::DeadZone { width: 0.01 },
    ];
    let model = robot.params();
    let mut controllers: Vec<Box<dyn Controller>> = remedies
        .into_iter()
        .map(|r| Box::new(AdaptiveController::new(GeneratedKernel(built), &gains, &model, r).unwrap()) as _)
        .collect();
    controllers.push(Box::new(PdGravity::new(GeneratedKernel(built), &gains, &model).unwrap()));
    controllers.push(Box::new(ComputedTorque::new(GeneratedKernel(built), &gains, &model).unwrap()));
    let mut desired = Desired::zeros(6);
    let mut q = vec![0.0; 6];
    let bad = [f64::NAN; 6];
    let before = allocations();
    drop(std::hint::black_box(vec![0_u8; 16]));
    assert!(allocations() > before, "the allocation counter must work");
    for ctl in &mut controllers {
        for k in 0..20 {
            trajectory.eval(k as f64 * 1e-3, &mut desired);
            q.iter_mut().zip(&desired.q).for_each(|(q, d)| *q = d + 0.01);
            let before = allocations();
            let ok = ctl.step(&q, &desired.qd, &desired, 1e-3).is_ok();
            let rejected = ctl.step(&bad, &desired.qd, &desired, 1e-3).is_err();
            assert_eq!(allocations(), before, "a control cycle allocated");
            assert!(ok && rejected);
        }
    }
}

/// The CLI: `--json` has the documented keys, `--csv` and `--plot` write their files, and bad
/// options are errors naming the problem.
#[test]
fn cli_json_csv_plots_and_errors() {
    let dir = temp_dir("cli");
    let (csv, plots, saved) = (dir.join("run.csv"), dir.join("plots"), dir.join("est.json"));
    let out = Command::new(env!("CARGO_BIN_EXE_arcgen"))
        .args(["simulate", "--duration", "0.3", "--json", "--csv"])
        .arg(&csv)
        .arg("--plot")
        .arg(&plots)
        .arg("--save-estimates")
        .arg(&saved)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for controller in ["adaptive", "pd", "computed_torque"] {
        for key in ["rms_first", "rms_last", "max_last"] {
            assert!(json[controller][key].is_f64(), "{controller}.{key} missing");
        }
    }
    for key in ["start", "end", "max_increase"] {
        assert!(json["lyapunov"][key].is_f64(), "lyapunov.{key} missing");
    }
    assert_eq!(json["cycles"], 300);
    assert!(json["sim_seconds"].is_f64() && json["wall_seconds"].is_f64());
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 31, "header and one row per 10 cycles, plus the last");
    assert!(text.starts_with("t,q_d0,"));
    for name in ["tracking_error", "tracking_error_norm", "torques", "estimates", "lyapunov"] {
        for ext in ["png", "svg"] {
            let f = plots.join(format!("{name}.{ext}"));
            assert!(std::fs::metadata(&f).is_ok_and(|m| m.len() > 1000), "{} missing or empty", f.display());
            let bytes = std::fs::read(&f).unwrap();
            let whole =
                if ext == "png" { bytes.starts_with(b"\x89PNG\r\n\x1a\n") } else { bytes.ends_with(b"</svg>\n") };
            assert!(whole, "{} is not a whole {ext} file", f.display());
        }
    }
    let stray: Vec<_> = std::fs::read_dir(&plots)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(stray.is_empty(), "temporary files left behind: {stray:?}");
    let loaded = Command::new(env!("CARGO_BIN_EXE_arcgen"))
        .args(["simulate", "--duration", "0.1", "--load-estimates"])
        .arg(&saved)
        .output()
        .unwrap();
    assert!(loaded.status.success(), "{}", String::from_utf8_lossy(&loaded.stderr));
    assert!(String::from_utf8_lossy(&loaded.stdout).contains("Lyapunov"));

    // A robot file that is not built in runs on the reference law.
    let custom = dir.join("myarm.toml");
    let planar = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/planar2.toml")).unwrap();
    std::fs::write(&custom, planar.replace("name = \"planar2\"", "name = \"myarm\"")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_arcgen"))
        .args(["simulate", "--duration", "0.2", "--json", "--robot"])
        .arg(&custom)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("numeric reference law"));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["robot"], "myarm");

    std::fs::write(&saved, "{").unwrap();
    let bad_runs: [(&[&str], &str); 4] = [
        (&["--payload-offset", "0,0"], "--payload-offset needs three numbers"),
        (&["--duration=-1"], "duration must be positive"),
        (&["--robust", "none", "--robust-param", "1"], "--robust-param needs"),
        (&["--load-estimates", saved.to_str().unwrap()], "not an estimates file"),
    ];
    for (args, message) in bad_runs {
        let out = Command::new(env!("CARGO_BIN_EXE_arcgen")).arg("simulate").args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(stderr.starts_with("error: ") && stderr.contains(message), "{args:?}: {stderr}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
