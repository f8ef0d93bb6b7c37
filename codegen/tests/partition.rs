//! The partitioner on the real robots: every computed node in exactly one task, the asked task
//! count, costs that add up, an acyclic task graph in topological order, tasks within twice
//! the average, and a critical path never above the previous partitioner's at the same count.

use arcgen_codegen::expr::Node;
use arcgen_codegen::kernel::SymbolicLaw;
use arcgen_codegen::partition::{Cut, Grain, PRESETS, Partition, law_dag, links, node_cost, units};
use arcgen_controller::model::Robot;

fn law(name: &str) -> SymbolicLaw {
    let robot = Robot::from_file(format!("{}/../robots/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    SymbolicLaw::trace(&robot)
}

/// The properties every partition of `law` must have; returns its critical path.
fn check(law: &SymbolicLaw, part: &Partition, asked: usize, what: &str) -> u64 {
    let (dag, _) = law_dag(law);
    assert_eq!(part.tasks.len(), asked.min(dag.len()), "{what}: task count");
    cover(law, part, what);
    let k = asked.min(dag.len()) as u64;
    let cap = (2 * dag.total()).div_ceil(k).max(dag.cost.iter().copied().max().unwrap());
    let biggest = part.tasks.iter().map(|t| t.cost).max().unwrap();
    assert!(biggest <= cap + cap / 2, "{what}: a task of {biggest} against an average of {}", dag.total() / k);
    let cp = part.critical_path();
    assert!(cp >= dag.critical_path(), "{what}: critical path below the operation level's");
    cp
}

/// Every computed node in exactly one task, nodes ascending, a topological task order, costs
/// that add up to the law's, and an angle's sine and cosine in one task.
fn cover(law: &SymbolicLaw, part: &Partition, what: &str) {
    let (dag, _) = law_dag(law);
    let mut count = vec![0u32; law.graph.len()];
    for (t, task) in part.tasks.iter().enumerate() {
        assert!(!task.nodes.is_empty(), "{what}: task {t} is empty");
        assert!(task.nodes.windows(2).all(|w| w[0] < w[1]), "{what}: task {t}'s nodes not ascending");
        for &id in &task.nodes {
            count[id as usize] += 1;
            assert_eq!(part.owner[id as usize], Some(t), "{what}: owner of node {id}");
        }
        for &(p, v) in &task.preds {
            assert!(p < t, "{what}: task {t} reads task {p}, which comes later: not topological");
            // The whole-link cut orders a segment's `down` after its `cols`, and its `up`
            // after its `trig`, even where no scalar crosses.
            let order = task.name.strip_prefix("down_").is_some_and(|k| part.tasks[p].name == format!("cols_{k}"))
                || task.name.strip_prefix("up_").is_some_and(|k| part.tasks[p].name == format!("trig_{k}"));
            assert!(v > 0 || order, "{what}: an edge without scalars");
        }
        let cost: u64 = task.nodes.iter().map(|&id| node_cost(law.graph.node(id))).sum();
        assert_eq!(task.cost, cost, "{what}: task {t}'s cost");
    }
    for (id, &n) in count.iter().enumerate() {
        let computed = law.live[id] && !matches!(law.graph.node(id as u32), Node::Const(_) | Node::Input(_));
        assert_eq!(n, u32::from(computed), "{what}: node {id} is in {n} tasks");
    }
    assert_eq!(part.total_cost(), dag.total(), "{what}: costs add up to the law's");
    // One `sin_cos` per angle and task: an angle's sine and cosine are never split.
    for id in 0..law.graph.len() as u32 {
        if let Node::Sin(x) = law.graph.node(id)
            && let Some(cos) = (0..law.graph.len() as u32).find(|&c| law.graph.node(c) == Node::Cos(x))
            && law.live[id as usize]
            && law.live[cos as usize]
        {
            assert_eq!(part.owner[id as usize], part.owner[cos as usize], "{what}: sin and cos of node {x} split");
        }
    }
}

#[test]
fn presets_on_every_robot() {
    for name in ["puma560", "stanford", "planar2", "ur5", "panda", "xarm7", "arm12"] {
        let law = law(name);
        for grain in PRESETS {
            let Cut::Tasks(tasks) = grain.cut else { continue };
            let part = Partition::new(&law, grain);
            let cp = check(&law, &part, tasks, &format!("{name} {}", grain.name));
            // The previous partitioner at its own preset grains cut into about as many tasks
            // or more (more tasks can only shorten a critical path) and its path is longer.
            let old = units::structural(&law, if grain.name == "coarse" { 57 } else { 34 });
            assert!(
                cp <= old.critical_path(),
                "{name} {}: critical path {cp} above the structural cut's {} ({} tasks)",
                grain.name,
                old.critical_path(),
                old.tasks.len()
            );
        }
    }
}

#[test]
fn never_above_the_structural_cut_at_its_task_count() {
    for (name, ops) in [("puma560", 57), ("puma560", 34), ("stanford", 45), ("ur5", 80), ("panda", 120)] {
        let law = law(name);
        let old = units::structural(&law, ops);
        let k = old.tasks.len();
        let part = Partition::new(&law, Grain::tasks(k));
        let cp = check(&law, &part, k, &format!("{name} at {k} tasks"));
        assert!(cp <= old.critical_path(), "{name} at {k} tasks: {cp} against {}", old.critical_path());
        assert!(
            part.cut_scalars() <= old.cut_scalars() * 5 / 4,
            "{name} at {k} tasks: {} scalars cut against {}",
            part.cut_scalars(),
            old.cut_scalars()
        );
    }
}

#[test]
fn the_puma_560_presets_keep_the_laws_parallelism() {
    // The original work's graphs: 38 tasks at parallelism 2.65, 65 tasks at 4.34.
    let law = law("puma560");
    for (grain, original) in PRESETS.into_iter().zip([2.65, 4.34]) {
        let part = Partition::new(&law, grain);
        let parallelism = part.total_cost() as f64 / part.critical_path() as f64;
        assert!(
            parallelism >= original,
            "{}: parallelism {parallelism:.2} below the original's {original}",
            grain.name
        );
    }
}

#[test]
fn small_and_odd_task_counts() {
    let law = law("planar2");
    let nodes = law_dag(&law).0.len();
    for k in [1, 2, 3, 7, nodes - 1, nodes, nodes + 10] {
        let part = Partition::new(&law, Grain::tasks(k));
        check(&law, &part, k, &format!("planar2 at {k} tasks"));
    }
}

/// `robots/arm12.toml`'s links repeated `copies` times (as `benches/scale/run.sh` makes its
/// long arms): a chain longer than [`links::MAX_SEGMENTS`] links at every multiple.
fn long_arm(copies: usize) -> SymbolicLaw {
    let text = std::fs::read_to_string(format!("{}/../robots/arm12.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let at = text.find("[[links]]").unwrap();
    let name = format!("arm{}", 12 * copies);
    let long = text[..at].replace("name = \"arm12\"", &format!("name = \"{name}\"")) + &text[at..].repeat(copies);
    SymbolicLaw::trace(&Robot::from_toml(&long, &format!("{name}.toml")).unwrap())
}

/// Segments cover the chain from the base in order, at most [`links::MAX_SEGMENTS`] of them,
/// all of one length but the last, which is no longer; a link each up to that many links.
#[test]
fn segments_cover_the_chain() {
    for n in 1..=60 {
        let segs = links::segments(n);
        assert!(segs.len() <= links::MAX_SEGMENTS, "{n} links: {} segments", segs.len());
        assert_eq!(segs.first().unwrap().0, 0, "{n} links");
        assert_eq!(segs.last().unwrap().1, n, "{n} links");
        assert!(segs.windows(2).all(|w| w[0].1 == w[1].0), "{n} links: {segs:?} not contiguous");
        let len = segs[0].1 - segs[0].0;
        assert!(segs.iter().all(|&(a, b)| b > a && b - a <= len), "{n} links: {segs:?}");
        assert!(segs[..segs.len() - 1].iter().all(|&(a, b)| b - a == len), "{n} links: {segs:?}");
        assert_eq!(len == 1, n <= links::MAX_SEGMENTS, "{n} links: {segs:?}");
    }
}

/// The whole-link cut: `trig` (on segments of two links or more), `up`, `cols`, `down` per
/// segment (`up_k`, or `up_a-b` for links `a..=b`), every computed node once, every sine and
/// cosine in a `trig` task that reads no other task where there are `trig` tasks, and edges
/// only along the chains: into a segment's upward step or columns from upward steps or angles
/// of segments below it (or from its own upward step, angles or columns), into a segment's
/// downward step from anything of its own segment or of segments above it. So a split of the chain at any segment boundary moves only the upward
/// chain one way and the downward chain the other.
#[test]
fn links_cut_crosses_links_only_along_the_chains() {
    let grain = PRESETS.iter().copied().find(|g| g.cut == Cut::Links).unwrap();
    let robots = ["puma560", "stanford", "planar2", "ur5", "panda", "xarm7", "arm12"];
    let laws = robots.iter().map(|&name| law(name)).chain([long_arm(2)]);
    for law in laws {
        let (name, n) = (law.robot.name.clone(), law.robot.dof());
        let segs = links::segments(n);
        let part = Partition::new(&law, grain);
        let tasks = part.tasks.len();
        assert!(
            tasks <= 4 * segs.len() && tasks >= 2 * segs.len(),
            "{name}: {tasks} tasks for {} segments",
            segs.len()
        );
        cover(&law, &part, &format!("{name} links"));
        let trig = part.tasks.iter().any(|t| t.name.starts_with("trig_"));
        assert_eq!(trig, segs[0].1 - segs[0].0 >= links::TRIG_MIN_LINKS, "{name}: trig tasks {trig}");
        // (pass, segment index) of a task, from its name.
        let of = |t: usize| -> (&str, usize) {
            let (pass, range) = part.tasks[t].name.split_once('_').unwrap();
            let (a, b) = range.split_once('-').unwrap_or((range, range));
            let (a, b): (usize, usize) = (a.parse().unwrap(), b.parse().unwrap());
            let seg =
                segs.iter().position(|&s| s == (a - 1, b)).unwrap_or_else(|| panic!("{name}: task {pass}_{range}"));
            (pass, seg)
        };
        for (t, task) in part.tasks.iter().enumerate() {
            let (pass, k) = of(t);
            assert!(["trig", "up", "cols", "down"].contains(&pass), "{name}: task {}", task.name);
            // The angles' sines and cosines read inputs only, so that a worker can compute
            // its links' before the upward chain reaches them.
            assert!(pass != "trig" || task.preds.is_empty(), "{name}: {} reads another task", task.name);
            for &id in &task.nodes {
                let angle = matches!(law.graph.node(id), Node::Sin(_) | Node::Cos(_));
                assert!(!angle || pass == "trig" || !trig, "{name}: {} computes a sine or cosine", task.name);
            }
            for &(p, _) in &task.preds {
                let (from, kp) = of(p);
                // Angles and upward steps: what every later link may read.
                let upward = ["trig", "up"].contains(&from);
                let along = match pass {
                    "up" => upward && kp <= k,
                    "cols" => (upward && kp <= k) || (from == "cols" && kp == k),
                    _ => (from == "down" && kp > k) || (from != "down" && kp >= k) || (upward && kp < k),
                };
                assert!(along, "{name}: {} reads {}", task.name, part.tasks[p].name);
            }
            // Link j's estimates are read only by its own segment's `cols` and `down`: what
            // keeping them resident on that segment's worker needs (a sum whose component
            // the consumers took through its sign, `F2_3 = −(…)`, included).
            let layout = law.layout();
            for &id in &task.nodes {
                for c in law.graph.children(id) {
                    if let Node::Input(i) = law.graph.node(c)
                        && let Some(j) = layout.estimate_link(i as usize)
                    {
                        let own = segs.iter().position(|&(a, b)| (a..b).contains(&j)).unwrap();
                        assert!(pass != "up" && k == own, "{name}: {} reads link {}'s estimates", task.name, j + 1);
                    }
                }
            }
        }
    }
}
