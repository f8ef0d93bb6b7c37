//! The generated kernels against the numeric reference law (the oracle).

use arcgen::robots::{BUILT, by_name};
use arcgen_controller::law::{LawInput, LawOutput, slotine_li};
use arcgen_controller::sample::{law_input, rel_err, rng};

const STATES: usize = 1000;

#[test]
fn every_robot_file_is_built() {
    let files = arcgen_codegen::robot_files(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots")).unwrap();
    assert_eq!(files.len(), BUILT.len(), "robots/ and the built-in table disagree");
    for name in ["puma560", "planar2", "stanford"] {
        assert!(by_name(name).is_some(), "{name} not built");
    }
}

#[test]
fn generated_kernel_equals_reference_law() {
    for built in BUILT {
        let robot = built.robot().unwrap();
        let mut rng = rng(11);
        let mut out = LawOutput::zeros(robot.dof());
        let (mut worst_tau, mut worst_a) = (0.0_f64, 0.0_f64);
        for _ in 0..STATES {
            let input = law_input(&mut rng, &robot);
            built.step(&input, &mut out).unwrap();
            let oracle = slotine_li(&robot, &input);
            worst_tau = worst_tau.max(rel_err(out.tau(), oracle.tau()));
            worst_a = worst_a.max(rel_err(out.a_dot(), oracle.a_dot()));
        }
        assert!(worst_tau < 1e-12, "{}: τ differs from the reference by {worst_tau:e}", built.name);
        assert!(worst_a < 1e-12, "{}: ȧ differs from the reference by {worst_a:e}", built.name);
    }
}

/// The fused build (FMA on this CPU, if it has one) and the plain one differ only in rounding,
/// every lane of the batched kernel is the one-state kernel's bits, and each equals the
/// reference law to 1e-12.
#[test]
fn kernel_variants_agree() {
    for built in BUILT {
        let robot = built.robot().unwrap();
        let layout = arcgen_controller::law::Layout { n: robot.dof() };
        let mut rng = rng(12);
        let (mut fused, mut plain) = (LawOutput::zeros(robot.dof()), LawOutput::zeros(robot.dof()));
        let mut worst = 0.0_f64;
        for _ in 0..250 {
            let inputs: Vec<LawInput> = (0..4).map(|_| law_input(&mut rng, &robot)).collect();
            let batch: Vec<[f64; 4]> =
                (0..layout.input_len()).map(|i| std::array::from_fn(|j| inputs[j].as_slice()[i])).collect();
            let mut out4 = vec![[0.0; 4]; layout.output_len()];
            built.step4(&batch, &mut out4).unwrap();
            for (j, input) in inputs.iter().enumerate() {
                built.step(input, &mut fused).unwrap();
                built.step_plain(input, &mut plain).unwrap();
                let lane: Vec<f64> = out4.iter().map(|o| o[j]).collect();
                // The same operations in lanes, the same sines and cosines: the lane is the
                // one-state kernel of this CPU (fused or plain) bit for bit.
                let one = if arcgen_controller::lane::has_fma() { &fused } else { &plain };
                let same = lane.iter().zip(one.as_slice()).all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "{}: lane {j} of step4 is not the one-state kernel's bits", built.name);
                let oracle = slotine_li(&robot, input);
                let e = rel_err(&lane[..robot.dof()], oracle.tau()).max(rel_err(&lane[robot.dof()..], oracle.a_dot()));
                assert!(e < 1e-12, "{}: lane {j} of step4 differs from the reference by {e:e}", built.name);
                worst = worst.max(rel_err(fused.as_slice(), plain.as_slice())).max(rel_err(&lane, fused.as_slice()));
            }
        }
        assert!(worst <= 1e-14, "{}: the variants differ by {worst:e}", built.name);
    }
}

#[test]
fn generated_kernel_rejects_wrong_joint_count() {
    let puma = by_name("puma560").unwrap();
    let err = puma.step(&LawInput::zeros(2), &mut LawOutput::zeros(6)).unwrap_err();
    assert_eq!(err.to_string(), "robot `puma560` has 6 joints, but the input is laid out for 2");
}

#[test]
fn generated_law_is_at_least_ten_times_leaner_than_dense() {
    let puma = by_name("puma560").unwrap();
    let ops = puma.ops[0] + puma.ops[1];
    let naive = puma.naive_ops[0] + puma.naive_ops[1];
    assert!(naive >= 10 * ops, "generated {ops} vs naive {naive} multiplications + additions");
}

#[test]
fn one_pass_update_is_bit_for_bit_step_update_step() {
    use arcgen_controller::law::InputBlock;
    // An update that touches every estimate and depends on every `ȧ`.
    let update = |a_dot: &[f64], a: &mut [f64]| {
        for (j, (a, r)) in a.iter_mut().zip(a_dot).enumerate() {
            *a += 1e-3 * r - 1e-4 * j as f64;
        }
    };
    for built in BUILT {
        let robot = built.robot().unwrap();
        let mut rng = rng(29);
        let (mut want, mut got) = (LawOutput::zeros(robot.dof()), LawOutput::zeros(robot.dof()));
        for _ in 0..200 {
            let mut input = law_input(&mut rng, &robot);
            let mut two = input.clone();
            built.step(&two, &mut want).unwrap();
            let a_dot = want.a_dot().to_vec();
            update(&a_dot, two.get_mut(InputBlock::AHat));
            built.step(&two, &mut want).unwrap();
            let mut seen = Vec::new();
            built
                .step_updating(&mut input, &mut got, &mut |a_dot, a| {
                    seen = a_dot.to_vec();
                    update(a_dot, a);
                })
                .unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&seen), bits(&a_dot), "{}: the update saw another ȧ", built.name);
            assert_eq!(bits(got.as_slice()), bits(want.as_slice()), "{}: τ or ȧ differ", built.name);
            assert_eq!(bits(input.as_slice()), bits(two.as_slice()), "{}: the estimates differ", built.name);
        }
    }
}
