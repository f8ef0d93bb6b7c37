//! Property-based tests of everything arcgen reads: robot files (valid DH TOML files and
//! mutated ones), `arcgen dynamics` lines, STG task graphs and estimates files. For every
//! input: no panic, a bounded time, and a clear outcome; valid inputs round-trip (a robot file
//! parses to its numbers and survives URDF export and import, an STG graph survives
//! `write_stg`, estimates survive saving, `dynamics` answers with the oracle's torques).
//! Case counts are kept small so the whole file runs in a few seconds optimised.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use arcgen_controller::dynamics::rnea;
use arcgen_controller::model::Robot;
use arcgen_controller::model::export::to_urdf;
use arcgen_controller::sample::rel_err;
use arcgen_controller::schedule::{TaskGraph, parse_stg, write_stg};
use arcgen_controller::simulate::estimates::{self, EstimatesFile, FORMAT};
use proptest::prelude::*;
use proptest::sample::Index;

/// The most one parse may take: far above what any of these inputs needs (microseconds to
/// milliseconds), far below a hang.
const PER_CASE: Duration = Duration::from_secs(1);

/// Runs `f` and fails the case if it took longer than [`PER_CASE`].
fn timed<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    let started = Instant::now();
    let out = f();
    let took = started.elapsed();
    prop_assert!(took < PER_CASE, "{what} took {took:?}");
    Ok(out)
}

/// Text put in place of a number, a value or a span by the mutations: other numbers, values
/// of other types, broken syntax.
const REPLACEMENTS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e400",
    "-1e400",
    "-1",
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "5e-324",
    "18446744073709551616",
    "99999999999999999999999",
    "0x10",
    "1_0",
    "\"x\"",
    "true",
    "[]",
    "{}",
    "[1, 2, 3, 4]",
    "[[0]]",
    "",
    "=",
    "\"",
    "[",
    "]",
    "{",
    "}",
    ",",
    "\u{0}",
    "é",
    "[[links]]",
    "mass = ",
    "#",
    "\n",
];

/// One random edit of `text`: a number replaced, a line deleted, duplicated or swapped, the
/// text truncated, or something inserted; `at` and `other` pick the places.
fn mutate(text: &str, kind: u8, at: Index, other: Index, with: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let pick_line = |i: Index| i.index(lines.len().max(1));
    let char_boundary = |i: Index| {
        let mut k = i.index(text.len() + 1);
        while !text.is_char_boundary(k) {
            k -= 1;
        }
        k
    };
    match kind % 6 {
        0 => {
            // Replace one number (a run of digits, signs, points and exponents).
            let spans: Vec<(usize, usize)> = number_spans(text);
            if spans.is_empty() {
                return format!("{with}{text}");
            }
            let (s, e) = spans[at.index(spans.len())];
            format!("{}{with}{}", &text[..s], &text[e..])
        }
        1 => lines.iter().enumerate().filter(|(i, _)| *i != pick_line(at)).map(|(_, l)| format!("{l}\n")).collect(),
        2 => {
            let dup = pick_line(at);
            lines
                .iter()
                .enumerate()
                .flat_map(|(i, l)| if i == dup { vec![*l, *l] } else { vec![*l] })
                .map(|l| format!("{l}\n"))
                .collect()
        }
        3 => text[..char_boundary(at)].to_string(),
        4 => {
            let (a, b) = (pick_line(at), pick_line(other));
            let mut lines = lines.clone();
            if !lines.is_empty() {
                lines.swap(a, b);
            }
            lines.iter().map(|l| format!("{l}\n")).collect()
        }
        _ => {
            let k = char_boundary(at);
            format!("{}{with}{}", &text[..k], &text[k..])
        }
    }
}

/// Byte ranges of the numbers in `text`.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let start = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE+-_".contains(&bytes[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

fn mutation() -> impl Strategy<Value = (u8, Index, Index, &'static str)> {
    (any::<u8>(), any::<Index>(), any::<Index>(), prop::sample::select(REPLACEMENTS))
}

// ---------------------------------------------------------------------------------------
// Robot files

/// One DH link as generated: every number within the model's bounds and physically valid.
#[derive(Clone, Debug)]
struct GenLink {
    prismatic: bool,
    d: f64,
    a: f64,
    alpha_deg: f64,
    theta: f64,
    mass: f64,
    com: [f64; 3],
    /// Principal moments about the centre of mass (they satisfy the triangle inequality).
    moments: [f64; 3],
    limits: Option<(f64, f64, f64, f64)>,
}

#[derive(Clone, Debug)]
struct GenRobot {
    modified: bool,
    gravity: [f64; 3],
    links: Vec<GenLink>,
}

fn gen_link() -> impl Strategy<Value = GenLink> {
    (
        any::<bool>(),
        (-1.0..1.0f64, -1.0..1.0f64, prop::sample::select(vec![0.0, 90.0, -90.0, 180.0, 30.0, -45.0]), -3.0..3.0f64),
        (0.05..20.0f64, prop::array::uniform3(-0.3..0.3f64), prop::array::uniform3(0.001..0.5f64)),
        prop::option::of((-3.0..-0.1f64, 0.1..3.0f64, 0.5..10.0f64, 1.0..200.0f64)),
    )
        .prop_map(|(prismatic, (d, a, alpha_deg, theta), (mass, com, xyz), limits)| GenLink {
            prismatic,
            d,
            a,
            alpha_deg,
            theta,
            mass,
            com,
            // x + y ≥ z for any positive x, y, z.
            moments: [xyz[1] + xyz[2], xyz[0] + xyz[2], xyz[0] + xyz[1]],
            limits,
        })
}

fn gen_robot() -> impl Strategy<Value = GenRobot> {
    (any::<bool>(), prop::array::uniform3(-10.0..10.0f64), prop::collection::vec(gen_link(), 1..7))
        .prop_map(|(modified, gravity, links)| GenRobot { modified, gravity, links })
}

impl GenRobot {
    /// The robot file, written as a person would (numbers in Rust's shortest round-trip form).
    fn toml(&self) -> String {
        let mut s = format!(
            "# generated\nname = \"proparm\"\nconvention = \"{}\"\ngravity = [{:?}, {:?}, {:?}]\n",
            if self.modified { "modified" } else { "standard" },
            self.gravity[0],
            self.gravity[1],
            self.gravity[2]
        );
        for l in &self.links {
            s += "\n[[links]]\n";
            if l.prismatic {
                s += "joint = \"prismatic\"\n";
            }
            s += &format!(
                "d = {:?}\na = {:?}\nalpha_deg = {:?}\ntheta = {:?}\nmass = {:?}\n",
                l.d, l.a, l.alpha_deg, l.theta, l.mass
            );
            s += &format!("com = [{:?}, {:?}, {:?}]\n", l.com[0], l.com[1], l.com[2]);
            let [x, y, z] = l.moments;
            s += &format!("inertia = [[{x:?}, 0.0, 0.0], [0.0, {y:?}, 0.0], [0.0, 0.0, {z:?}]]\n");
            if let Some((lo, hi, qd, tau)) = l.limits {
                s += &format!("limits = {{ q = [{lo:?}, {hi:?}], qd = {qd:?}, tau = {tau:?} }}\n");
            }
        }
        s
    }

    /// The ten parameters of each link about its origin: `J = I_c + m(|c|²1 − c cᵀ)`, `p = m c`.
    fn params(&self) -> Vec<f64> {
        let mut out = Vec::new();
        for l in &self.links {
            let (m, c) = (l.mass, l.com);
            let c2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
            let j = |i: usize, k: usize| {
                let ic = if i == k { l.moments[i] } else { 0.0 };
                ic + m * (if i == k { c2 } else { 0.0 } - c[i] * c[k])
            };
            out.extend([j(0, 0), j(1, 1), j(2, 2), j(0, 1), j(0, 2), j(1, 2), m * c[0], m * c[1], m * c[2], m]);
        }
        out
    }
}

/// The robot read back from its URDF export.
fn through_urdf(robot: &Robot) -> Result<Robot, String> {
    let text = to_urdf(robot, "generated");
    Robot::from_sources(Path::new("proparm.urdf"), &mut |_: &Path| Ok(text.clone())).map_err(|e| e.to_string())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn valid_robot_files_parse_to_their_numbers_and_survive_urdf_export(g in gen_robot(), state in prop::collection::vec(-2.0..2.0f64, 18)) {
        let text = g.toml();
        let robot = timed("parsing a robot file", || Robot::from_toml(&text, "proparm.toml"))?
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(robot.dof(), g.links.len());
        let (got, want) = (robot.params(), g.params());
        prop_assert!(rel_err(&got, &want) < 1e-12, "parameters {got:?} for {want:?}");
        let mut back = timed("URDF export and import", || through_urdf(&robot))?.map_err(TestCaseError::fail)?;
        // URDF has no gravity (the import takes (0, 0, −9.81); `arcgen export` says so).
        back.gravity = robot.gravity;
        prop_assert_eq!(back.dof(), robot.dof());
        let n = robot.dof();
        let (q, qd, qdd) = (&state[..n], &state[6..6 + n], &state[12..12 + n]);
        let (a, b) = (rnea(&robot, q, qd, qdd), rnea(&back, q, qd, qdd));
        prop_assert!(rel_err(b.as_slice(), a.as_slice()) < 1e-9, "RNEA {a} against {b} after URDF");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_robot_files_are_refused_or_valid_never_a_panic(g in gen_robot(), (kind, at, other, with) in mutation()) {
        let text = mutate(&g.toml(), kind, at, other, with);
        match timed("parsing a mutated robot file", || Robot::from_toml(&text, "proparm.toml"))? {
            Ok(robot) => {
                prop_assert!(robot.dof() >= 1);
                prop_assert!(robot.params().iter().all(|x| x.is_finite()), "non-finite parameters accepted:\n{text}");
            }
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("proparm.toml"), "the error names the file: {e}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// STG files

/// A random DAG in task order: each task's predecessors come before it.
fn gen_graph() -> impl Strategy<Value = Vec<(u64, Vec<usize>)>> {
    prop::collection::vec((0..1000u64, prop::collection::vec(any::<Index>(), 0..4)), 1..40).prop_map(|tasks| {
        tasks
            .into_iter()
            .enumerate()
            .map(|(i, (cost, preds))| {
                let mut p: Vec<usize> = if i == 0 { vec![] } else { preds.iter().map(|x| x.index(i)).collect() };
                p.sort_unstable();
                p.dedup();
                (cost, p)
            })
            .collect()
    })
}

/// The graph in STG format, with the comments and spacing real files have.
fn stg_text(tasks: &[(u64, Vec<usize>)], spaces: &str) -> String {
    let mut s = format!("# generated\n{}\n", tasks.len());
    for (i, (cost, preds)) in tasks.iter().enumerate() {
        s += &format!("{spaces}{i}{spaces}{cost}{spaces}{}", preds.len());
        for p in preds {
            s += &format!("{spaces}{p}");
        }
        s += "\n";
    }
    s + "# trailing lines are ignored\n"
}

fn same_graph(g: &TaskGraph, tasks: &[(u64, Vec<usize>)]) -> bool {
    g.len() == tasks.len()
        && g.tasks().iter().zip(tasks).all(|(t, (cost, preds))| {
            t.cost == *cost
                && t.preds.iter().map(|e| e.from).collect::<Vec<_>>() == *preds
                && t.preds.iter().all(|e| e.volume == 0)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn valid_stg_files_parse_to_their_graph_and_round_trip(tasks in gen_graph(), spaces in prop::sample::select(vec![" ", "  ", "\t", " \t "])) {
        let text = stg_text(&tasks, spaces);
        let g = timed("parsing an STG file", || parse_stg(&text, "gen.stg"))?.map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(same_graph(&g, &tasks), "{text}");
        let again = timed("re-parsing write_stg", || parse_stg(&write_stg(&g), "again.stg"))?
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(same_graph(&again, &tasks));
        prop_assert_eq!(again.topological_order().len(), tasks.len());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_stg_files_are_refused_with_a_line_or_are_a_dag(tasks in gen_graph(), (kind, at, other, with) in mutation()) {
        let text = mutate(&stg_text(&tasks, " "), kind, at, other, with);
        match timed("parsing a mutated STG file", || parse_stg(&text, "gen.stg"))? {
            Ok(g) => {
                prop_assert_eq!(g.topological_order().len(), g.len(), "a parsed graph is acyclic");
                prop_assert!(g.tasks().iter().enumerate().all(|(i, t)| t.preds.iter().all(|e| e.from < g.len() && e.from != i)));
            }
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("gen.stg:"), "the error names the file and line: {e}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Estimates files

fn puma() -> Robot {
    arcgen::robots::by_name("puma560").unwrap().robot().unwrap()
}

fn estimates_text(params: &[f64]) -> String {
    let file = EstimatesFile { format: FORMAT.into(), robot: "puma560".into(), dof: 6, params: params.to_vec() };
    serde_json::to_string_pretty(&file).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn valid_estimates_round_trip(params in prop::collection::vec(prop_oneof![-1e3..1e3f64, -1e300..1e300f64, Just(0.0)], 60)) {
        let robot = puma();
        let text = estimates_text(&params);
        let back = timed("parsing estimates", || estimates::parse(&text, &robot, "est.json"))?
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        // serde_json (without `float_roundtrip`) reads numbers back to within an ulp.
        for (a, b) in back.iter().zip(&params) {
            prop_assert!((a - b).abs() <= f64::EPSILON * b.abs(), "{} read back as {}", b, a);
        }
    }

    #[test]
    fn mutated_estimates_are_refused_naming_the_file_or_are_valid(
        params in prop::collection::vec(-10.0..10.0f64, 60),
        (kind, at, other, with) in mutation(),
    ) {
        let robot = puma();
        let text = mutate(&estimates_text(&params), kind, at, other, with);
        match timed("parsing mutated estimates", || estimates::parse(&text, &robot, "est.json"))? {
            Ok(p) => prop_assert!(p.len() == 60 && p.iter().all(|x| x.is_finite())),
            Err(e) => prop_assert!(e.to_string().starts_with("est.json: "), "{}", e),
        }
    }
}

#[test]
fn estimates_in_an_array_are_refused() {
    let text = format!("[\"{FORMAT}\", \"puma560\", 6, [{}]]", vec!["0.0"; 60].join(","));
    let e = estimates::parse(&text, &puma(), "est.json").unwrap_err().to_string();
    assert!(e.contains("expected a JSON object") && e.contains("found an array"), "{e}");
}

// ---------------------------------------------------------------------------------------
// `arcgen dynamics` lines

/// What the test reads a query as, independently of the command: the documented object.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Query {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

fn query_line(state: &[f64]) -> String {
    serde_json::json!({"q": state[0..2], "qd": state[2..4], "qdd": state[4..6]}).to_string()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    /// A batch of valid and mutated lines through `arcgen dynamics` (one process per case):
    /// every line is answered once, on stdout or as `stdin:N:` on stderr, in order; every
    /// answer is finite and is the oracle's τ for the line as the documented object reads it.
    #[test]
    fn dynamics_answers_every_line_once_with_the_oracles_torque(
        lines in prop::collection::vec((prop::collection::vec(-3.0..3.0f64, 6), any::<bool>(), mutation()), 1..24),
        generated in any::<bool>(),
    ) {
        let robot = arcgen::robots::by_name("planar2").unwrap().robot().unwrap();
        let texts: Vec<String> = lines
            .iter()
            .map(|(state, keep, (kind, at, other, with))| {
                let line = query_line(state);
                if *keep { line } else { mutate(&line, *kind, *at, *other, with).replace('\n', " ") }
            })
            .collect();
        let input: String = texts.iter().map(|l| format!("{l}\n")).collect();
        let engine = if generated { "generated" } else { "reference" };
        let started = Instant::now();
        let mut child = Command::new(env!("CARGO_BIN_EXE_arcgen"))
            .args(["dynamics", "--robot", "planar2", "--engine", engine])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
        let out = child.wait_with_output().unwrap();
        prop_assert!(started.elapsed() < Duration::from_secs(10), "dynamics took {:?}", started.elapsed());
        let (stdout, stderr) = (String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap());
        prop_assert!(!stderr.contains("panicked"), "{}", stderr);
        let refused: Vec<usize> = stderr
            .lines()
            .map(|l| l.strip_prefix("stdin:").and_then(|r| r.split(':').next()).and_then(|n| n.parse().ok()))
            .collect::<Option<_>>()
            .ok_or_else(|| TestCaseError::fail(format!("a message without its line: {stderr}")))?;
        prop_assert!(refused.windows(2).all(|w| w[0] < w[1]), "{}", stderr);
        prop_assert_eq!(out.status.success(), refused.is_empty());
        let answered: Vec<usize> =
            (1..=texts.len()).filter(|n| !refused.contains(n) && !texts[n - 1].trim().is_empty()).collect();
        let taus: Vec<&str> = stdout.lines().collect();
        prop_assert_eq!(taus.len(), answered.len(), "one answer per good line:\n{}\n{}", stdout, stderr);
        for (&n, tau) in answered.iter().zip(taus) {
            let v: serde_json::Value = serde_json::from_str(tau).unwrap();
            let tau: Vec<f64> = v["tau"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            let query: Query = serde_json::from_str(&texts[n - 1])
                .map_err(|e| TestCaseError::fail(format!("line {n} was answered but is not a query ({e}): {}", texts[n - 1])))?;
            let want = rnea(&robot, &query.q, &query.qd, &query.qdd);
            prop_assert!(tau.iter().all(|t| t.is_finite()));
            prop_assert!(rel_err(&tau, want.as_slice()) < 1e-12, "line {}: {:?} against {}", n, tau, want);
        }
        for (k, (_, keep, _)) in lines.iter().enumerate() {
            prop_assert!(!*keep || answered.contains(&(k + 1)), "valid line {} refused: {}", k + 1, stderr);
        }
    }
}
