//! The generic law traced over `f64` equals the oracle: the code the generator expands is the
//! law of DEVELOPERS.md, before any folding.

use arcgen_codegen::law::trace_law;
use arcgen_controller::law::slotine_li;
use arcgen_controller::model::Robot;
use arcgen_controller::sample::{law_input, rel_err, rng};

#[test]
fn generic_law_over_f64_equals_reference() {
    for name in ["puma560", "planar2", "stanford"] {
        let robot = Robot::from_file(format!("{}/../robots/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
        let mut r = rng(3);
        for _ in 0..200 {
            let input = law_input(&mut r, &robot);
            let mut seen = 0;
            let out = trace_law(&robot, input.as_slice(), &mut |_, _| seen += 1);
            let oracle = slotine_li(&robot, &input);
            let n = robot.dof();
            assert!(rel_err(&out[..n], oracle.tau()) < 1e-12, "{name}: τ");
            assert!(rel_err(&out[n..], oracle.a_dot()) < 1e-12, "{name}: ȧ");
            assert_eq!(seen, n * (3 + 5 + 20 + 2), "{name}: every quantity is reported once");
        }
    }
}
