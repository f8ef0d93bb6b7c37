//! The parallel adaptive controller with resident estimates against the serial one: torques and
//! estimates bit for bit equal every cycle, for every robot, every remedy and every split of
//! the chain (one, two and three workers), through rejected inputs and replaced estimates.
//! Run it optimised too: `cargo test --release --test parallel_control`.

use arcgen::robots::{BUILT, BuiltRobot, GeneratedKernel};
use arcgen_controller::control::{AdaptiveController, Controller, Desired, ParallelAdaptiveController, Remedy};
use arcgen_controller::executor::{Config, Executor, ExecutorError, Pin, Wait};
use arcgen_controller::law::{InputBlock, LawOutput};
use arcgen_controller::sample::{Rng, law_input, rng, uniform};
use arcgen_controller::schedule::{CommModel, Schedule, cp_misf, from_lists};
use arcgen_controller::simulate::Gains;
use arcgen_controller::taskgraph::GeneratedGraph;
use rand::RngExt;

fn links(built: &BuiltRobot) -> &'static GeneratedGraph {
    built.graphs.iter().copied().find(|g| g.preset == "links").expect("every robot has the links preset")
}

/// One worker; every split of the chain between two; one into three.
fn splits(graph: &GeneratedGraph) -> Vec<(String, Schedule)> {
    let tg = graph.task_graph();
    let comm = CommModel::none();
    let splits = graph.link_splits();
    let mut starts: Vec<Vec<usize>> = vec![vec![]];
    starts.extend(splits.iter().map(|&j| vec![j]));
    if let [first, .., last] = splits[..] {
        starts.push(vec![first, last]);
    }
    starts
        .into_iter()
        .map(|s| {
            let lists = graph.link_lists(&s).unwrap();
            (format!("links {s:?}"), from_lists(&tg, &lists, &comm).unwrap())
        })
        .collect()
}

/// The remedies, each set so that it acts in a run of random states.
fn remedies(params: &[f64], r: &mut Rng) -> Vec<(&'static str, Remedy)> {
    let lower: Vec<f64> = params.iter().map(|a| a - 0.02 * a.abs() - 1e-3).collect();
    let upper: Vec<f64> = params.iter().map(|a| a + 0.02 * a.abs() + 1e-3).collect();
    let anchor: Vec<f64> = params.iter().map(|a| a * r.random_range(0.8..1.2)).collect();
    vec![
        ("none", Remedy::None),
        ("projection", Remedy::Projection { lower, upper }),
        ("sigma", Remedy::Sigma { rate: 3.0, anchor }),
        ("dead zone", Remedy::DeadZone { width: 4.0 }),
    ]
}

/// One cycle's measurement and desired motion; every 37th is rejected (a NaN velocity).
fn cycle_input(r: &mut Rng, built: &BuiltRobot, c: usize) -> (Vec<f64>, Vec<f64>, Desired) {
    let n = built.dof;
    let mut qd = uniform(r, n, 2.0);
    if c % 37 == 36 {
        qd[c % n] = f64::NAN;
    }
    let desired = Desired { q: uniform(r, n, 3.0), qd: uniform(r, n, 2.0), qdd: uniform(r, n, 4.0) };
    (uniform(r, n, 3.0), qd, desired)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn same_as_serial(built: &'static BuiltRobot, cycles: usize) {
    let robot = built.robot().unwrap();
    let graph = links(built);
    let mut r = rng(23);
    let start = law_input(&mut r, &robot);
    let gains = Gains {
        lambda: start.get(InputBlock::Lambda).to_vec(),
        kd: start.get(InputBlock::Kd).to_vec(),
        p: start.get(InputBlock::P).to_vec(),
        ..Gains::default()
    };
    let estimates = start.get(InputBlock::AHat).to_vec();
    let replaced: Vec<f64> = estimates.iter().map(|a| a * 1.01).collect();
    let config = Config { wait: Wait::default(), pin: Pin::None, deadline: None };
    for (rname, remedy) in remedies(&estimates, &mut r) {
        for (sname, schedule) in splits(graph) {
            let what = format!("{} {rname} {sname}", built.name);
            let mut serial =
                AdaptiveController::new(GeneratedKernel(built), &gains, &estimates, remedy.clone()).unwrap();
            let mut parallel =
                ParallelAdaptiveController::new(graph, &schedule, config, &gains, &estimates, remedy.clone())
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
            let mut r = rng(5);
            for c in 0..cycles {
                if c == cycles / 2 {
                    serial.set_estimates(&replaced).unwrap();
                    parallel.set_estimates(&replaced).unwrap();
                }
                let (q, qd, desired) = cycle_input(&mut r, built, c);
                let dt = 1e-3 * (1.0 + (c % 3) as f64);
                let want = serial.step(&q, &qd, &desired, dt).map(<[f64]>::to_vec);
                let got = parallel.step(&q, &qd, &desired, dt).map(<[f64]>::to_vec);
                assert_eq!(want.is_ok(), got.is_ok(), "{what}: cycle {c} accepted by one controller only");
                assert_eq!(bits(serial.tau()), bits(parallel.tau()), "{what}: cycle {c}: torques differ");
                assert_eq!(
                    bits(serial.estimates()),
                    bits(&parallel.estimates()),
                    "{what}: cycle {c}: estimates differ"
                );
            }
            assert_ne!(bits(serial.estimates()), bits(&replaced), "{what}: the estimates never moved");
        }
    }
}

#[test]
fn parallel_controller_is_bit_for_bit_the_serial_one_for_every_robot_remedy_and_split() {
    for built in BUILT {
        same_as_serial(built, 120);
    }
}

#[test]
fn estimates_stay_resident_and_only_the_links_preset_hosts_them_all() {
    let built = arcgen::robots::by_name("puma560").unwrap();
    let robot = built.robot().unwrap();
    let rule = arcgen_controller::control::Adaptation::new(Remedy::None, 60).unwrap();
    let a = robot.params();
    for graph in built.graphs {
        let schedule = cp_misf(&graph.task_graph(), 2, &CommModel::none());
        let made = Executor::with_estimates(graph, &schedule, Config::default(), rule.clone(), &a);
        match graph.preset {
            "links" => assert!(made.is_ok(), "links: {:?}", made.err()),
            p => assert!(matches!(made, Err(ExecutorError::EstimatesShared { .. })), "{p}: {:?}", made.err()),
        }
    }
    let graph = links(built);
    let schedule = from_lists(&graph.task_graph(), &graph.link_lists(&[3]).unwrap(), &CommModel::none()).unwrap();
    let mut ex = Executor::with_estimates(graph, &schedule, Config::default(), rule, &a).unwrap();
    // A plain step uses the resident estimates, not the input's, and leaves them alone.
    let mut r = rng(3);
    let mut input = law_input(&mut r, &robot);
    input.get_mut(InputBlock::AHat).copy_from_slice(&a);
    let (mut want, mut got) = (LawOutput::zeros(6), LawOutput::zeros(6));
    built.step(&input, &mut want).unwrap();
    input.get_mut(InputBlock::AHat).fill(7.0);
    ex.step(&input, &mut got).unwrap();
    assert_eq!(bits(want.as_slice()), bits(got.as_slice()));
    assert_eq!(bits(&ex.estimates().unwrap()), bits(&a));
    // Bad estimates are refused and change nothing.
    let mut bad = a.clone();
    bad[4] = f64::INFINITY;
    assert!(matches!(ex.set_estimates(&bad), Err(ExecutorError::Estimates { .. })));
    assert!(matches!(ex.set_estimates(&a[..59]), Err(ExecutorError::Estimates { .. })));
    assert_eq!(bits(&ex.estimates().unwrap()), bits(&a));
    // Without resident estimates there is nothing to adapt.
    let mut plain = Executor::new(graph, &schedule, Config::default()).unwrap();
    let tick = arcgen_controller::control::Tick { dt: 1e-3, integrate: true, adapt: true };
    assert!(matches!(plain.step_adapting(&input, tick, &mut got), Err(ExecutorError::NotResident)));
    assert!(matches!(plain.estimates(), Err(ExecutorError::NotResident)));
}
