//! URDF arms against Pinocchio: the importer's merged parameters, the reference RNEA, CRBA and
//! regressor, and the generated kernels, on the vectors `tests/data/make_pinocchio_vectors.py`
//! wrote with Pinocchio 4.1 (`tests/data/pinocchio/*.json`), so no Python is needed here.

use std::path::Path;

use arcgen::robots::by_name;
use arcgen_controller::dynamics::{crba, rnea};
use arcgen_controller::law::{InputBlock, LawInput, LawOutput, regressor, slotine_li};
use arcgen_controller::model::Robot;
use arcgen_controller::model::export::to_urdf;
use arcgen_controller::model::urdf::{Options, import};
use arcgen_controller::sample::{law_input, rel_err, rng};
use serde_json::Value;

const ROBOTS: [&str; 3] = ["ur5", "panda", "xarm7"];

fn vectors(robot: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/pinocchio/{robot}.json"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(floats).collect()
}

/// Largest `|a − b|` relative to `max(1, max |b|)`.
fn close(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    rel_err(a, b)
}

#[test]
fn imported_parameters_joints_and_limits_equal_pinocchio_s_reduced_model() {
    for name in ROBOTS {
        let data = vectors(name);
        let robot = by_name(name).unwrap().robot().unwrap();
        let joints: Vec<&str> = data["joints"].as_array().unwrap().iter().map(|j| j.as_str().unwrap()).collect();
        assert_eq!(robot.joint_names(), joints, "{name}");
        let links: Vec<&str> = data["links"].as_array().unwrap().iter().map(|j| j.as_str().unwrap()).collect();
        assert_eq!(robot.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(), links, "{name}");
        for (k, expected) in data["params"].as_array().unwrap().iter().enumerate() {
            let e = close(&robot.links[k].inertia.0, &floats(expected));
            assert!(e < 1e-12, "{name} link {k}: parameters differ by {e:e}");
        }
        for (k, lim) in data["limits"].as_array().unwrap().iter().enumerate() {
            let l = &robot.links[k].limits;
            assert_eq!(l.q, Some([lim["lower"].as_f64().unwrap(), lim["upper"].as_f64().unwrap()]), "{name} joint {k}");
            assert_eq!(l.tau, lim["effort"].as_f64(), "{name} joint {k}");
            assert_eq!(l.qd, lim["velocity"].as_f64(), "{name} joint {k}");
        }
    }
}

#[test]
fn reference_rnea_equals_pinocchio() {
    for name in ROBOTS {
        let data = vectors(name);
        let robot = by_name(name).unwrap().robot().unwrap();
        let states = data["rnea"].as_array().unwrap();
        assert!(states.len() >= 50);
        for s in states {
            let tau = rnea(&robot, &floats(&s["q"]), &floats(&s["qd"]), &floats(&s["qdd"]));
            let e = close(tau.as_slice(), &floats(&s["tau"]));
            assert!(e < 1e-9, "{name}: RNEA differs from Pinocchio by {e:e}");
        }
    }
}

/// The law's input that makes its torque the inverse dynamics: `Λ = K_d = 0`, the desired
/// motion equal to the state (so `q̇_r = q̇`, `q̈_r = q̈`), `â` the true parameters.
fn inverse_dynamics_input(robot: &Robot, q: &[f64], qd: &[f64], qdd: &[f64]) -> LawInput {
    use InputBlock::*;
    let mut input = LawInput::zeros(robot.dof());
    for (b, v) in [(Q, q), (QDes, q), (Qd, qd), (QdDes, qd), (QddDes, qdd)] {
        input.get_mut(b).copy_from_slice(v);
    }
    input.get_mut(AHat).copy_from_slice(&robot.params());
    input
}

#[test]
fn generated_kernel_torques_equal_pinocchio() {
    for name in ROBOTS {
        let data = vectors(name);
        let built = by_name(name).unwrap();
        let robot = built.robot().unwrap();
        let mut out = LawOutput::zeros(robot.dof());
        for s in data["rnea"].as_array().unwrap() {
            let input = inverse_dynamics_input(&robot, &floats(&s["q"]), &floats(&s["qd"]), &floats(&s["qdd"]));
            built.step(&input, &mut out).unwrap();
            let e = close(out.tau(), &floats(&s["tau"]));
            assert!(e < 1e-9, "{name}: generated τ differs from Pinocchio by {e:e}");
        }
    }
}

#[test]
fn mass_matrix_and_regressor_equal_pinocchio() {
    for name in ROBOTS {
        let data = vectors(name);
        let robot = by_name(name).unwrap().robot().unwrap();
        let n = robot.dof();
        let states = data["crba"].as_array().unwrap();
        assert!(states.len() >= 10);
        for s in states {
            let h = crba(&robot, &floats(&s["q"]));
            let m: Vec<f64> = matrix(&s["M"]).concat();
            let ours: Vec<f64> = (0..n * n).map(|i| h[(i / n, i % n)]).collect();
            let e = close(&ours, &m);
            assert!(e < 1e-9, "{name}: mass matrix differs from Pinocchio by {e:e}");
        }
        let states = data["regressor"].as_array().unwrap();
        assert!(states.len() >= 10);
        for s in states {
            let (q, qd, qdd) = (floats(&s["q"]), floats(&s["qd"]), floats(&s["qdd"]));
            let y = regressor(&robot, &q, &qd, &qd, &qdd).matrix(&robot);
            let expected = matrix(&s["Y"]);
            let ours: Vec<f64> = (0..n * 10 * n).map(|i| y[(i / (10 * n), i % (10 * n))]).collect();
            let e = close(&ours, &expected.concat());
            assert!(e < 1e-9, "{name}: regressor differs from Pinocchio by {e:e}");
        }
    }
}

/// Every built-in robot written out as URDF and read back has the same dynamics (the export,
/// the DH-to-URDF frames and the URDF importer agree: a robot written both ways); a URDF robot
/// keeps its link frames, so its whole law comes back unchanged.
#[test]
fn export_then_import_gives_the_same_dynamics() {
    for built in arcgen::robots::BUILT {
        let robot = built.robot().unwrap();
        let text = to_urdf(&robot, built.source);
        let options =
            Options { name: robot.name.clone(), gravity: robot.gravity, ..Options::bare(Path::new("x.urdf")).unwrap() };
        let back = import(&text, "exported.urdf", &options).unwrap_or_else(|e| panic!("{}: {e}", built.name));
        assert_eq!(back.dof(), robot.dof());
        let mut rng = rng(5);
        for _ in 0..50 {
            let input = law_input(&mut rng, &robot);
            let (q, qd, qdd) = (input.get(InputBlock::Q), input.get(InputBlock::Qd), input.get(InputBlock::QddDes));
            let e = close(rnea(&back, q, qd, qdd).as_slice(), rnea(&robot, q, qd, qdd).as_slice());
            assert!(e < 1e-12, "{}: the re-imported RNEA differs by {e:e}", built.name);
            if robot.urdf.is_some() {
                let (a, b) = (slotine_li(&robot, &input), slotine_li(&back, &input));
                let e = close(b.tau(), a.tau()).max(close(b.a_dot(), a.a_dot()));
                assert!(e < 1e-12, "{}: the re-imported law differs by {e:e}", built.name);
            }
        }
    }
}
