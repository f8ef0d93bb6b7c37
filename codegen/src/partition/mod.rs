//! Cutting the traced law into tasks: the task graph the scheduler works on.
//!
//! [`Partition::new`] cuts the law's operation DAG (its live nodes, at the finest grain) into
//! the asked number of tasks with [`cluster::cut`], which keeps the task graph acyclic, the
//! tasks within twice the average cost, and its critical path short (then the scalars handed
//! between tasks few); [`units::structural`] is the previous cut along the law's chains, kept
//! as the baseline; [`links::cut`] gives three or four tasks per link or segment for whole-link schedules. Tasks are named after the law quantities their operations were traced for
//! ([`task_names`]): `v_2..3+w_2..3`, `f_2^4..6`, `F_3`.
//!
//! A task's cost is its operation count, with each sin/cos weighted as [`TRIG_COST`]
//! operations. Edges carry the number of distinct scalars one task reads from another.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet};

use crate::expr::{Node, NodeId};
use crate::kernel::{SymbolicLaw, node_ops};
use crate::law::Quantity;

pub mod cluster;
pub mod links;
pub mod units;

/// Operations one sin or cos is counted as in the cost estimate (a libm call costs roughly
/// this many multiply-adds; `arcgen calibrate` replaces estimates by measured times).
pub const TRIG_COST: u64 = 8;

/// A named grain: how the law is cut into tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grain {
    /// Preset name (`coarse`, `fine`, `links`), or `custom`.
    pub name: &'static str,
    /// The cut.
    pub cut: Cut,
}

/// How a grain cuts the law.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cut {
    /// This many tasks with a short critical path ([`cluster::cut`]; a law with fewer
    /// operations gets one task per operation).
    Tasks(usize),
    /// Three tasks per link or segment, `up_k`, `cols_k`, `down_k`, and `trig_k` on segments of
    /// several links ([`links::cut`]), for schedules that give each worker whole links.
    Links,
}

impl Grain {
    /// A custom grain of `tasks` tasks.
    pub const fn tasks(tasks: usize) -> Grain {
        Grain { name: "custom", cut: Cut::Tasks(tasks) }
    }
}

/// The generated presets: the original work's task counts, 38 and 65 tasks (Ziauddin &
/// Zalzal's coarse and fine PUMA 560 graphs), and the whole-link cut, for every robot.
pub const PRESETS: [Grain; 3] = [
    Grain { name: "coarse", cut: Cut::Tasks(38) },
    Grain { name: "fine", cut: Cut::Tasks(65) },
    Grain { name: "links", cut: Cut::Links },
];

/// One task: which DAG nodes it computes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartTask {
    /// Readable name: the law quantities it computes, e.g. `v_3+w_3` or `f_2^4..6`.
    pub name: String,
    /// Nodes it computes, ascending.
    pub nodes: Vec<NodeId>,
    /// Estimated cost in operations.
    pub cost: u64,
    /// `(predecessor task, scalars read from it)`, ascending by task.
    pub preds: Vec<(usize, u32)>,
}

/// The law cut into tasks, in a topological order.
#[derive(Clone, Debug)]
pub struct Partition {
    /// The grain it was cut at.
    pub grain: Grain,
    /// Tasks in a topological order: every predecessor index is smaller than its task's.
    pub tasks: Vec<PartTask>,
    /// Task computing each node (`None` for inputs, constants and dead nodes).
    pub owner: Vec<Option<usize>>,
}

/// Cost of one node in the estimate.
pub fn node_cost(node: Node) -> u64 {
    let o = node_ops(node);
    o.mul + o.add + o.neg + TRIG_COST * o.trig
}

impl Partition {
    /// Cuts `law` as `grain` asks (see the [module documentation](self)).
    pub fn new(law: &SymbolicLaw, grain: Grain) -> Partition {
        let tasks = match grain.cut {
            Cut::Tasks(tasks) => tasks,
            Cut::Links => return links::cut(law, grain),
        };
        let (dag, ids) = law_dag(law);
        let of = cluster::cut(&dag, tasks);
        let k = of.iter().copied().max().map_or(0, |m| m + 1);
        let mut nodes: Vec<Vec<NodeId>> = vec![Vec::new(); k];
        for (i, &t) in of.iter().enumerate() {
            nodes[t].extend(&ids[i]);
        }
        let names = task_names(law, &nodes.iter().map(Vec::as_slice).collect::<Vec<_>>());
        Partition::from_tasks(law, grain, names.into_iter().zip(nodes).collect())
    }

    /// The partition with these tasks (name, nodes), put in a topological order (ties by first
    /// node), with costs and the scalars each edge carries.
    pub fn from_tasks(law: &SymbolicLaw, grain: Grain, units: Vec<(String, Vec<NodeId>)>) -> Partition {
        Partition::from_tasks_ordered(law, grain, units, &[])
    }

    /// As [`Partition::from_tasks`], with each `(before, after)` pair of unit names an edge
    /// that carries nothing (a unit that does not exist, or ends up empty, is left out).
    pub fn from_tasks_ordered(
        law: &SymbolicLaw,
        grain: Grain,
        mut units: Vec<(String, Vec<NodeId>)>,
        order: &[(String, String)],
    ) -> Partition {
        keep_fused_products(law, &mut units);
        units.retain(|u| !u.1.is_empty());
        for u in &mut units {
            u.1.sort_unstable();
        }
        let mut owner = vec![None; law.graph.len()];
        for (t, u) in units.iter().enumerate() {
            for &id in &u.1 {
                owner[id as usize] = Some(t);
            }
        }
        let mut reads: Vec<BTreeMap<usize, BTreeSet<NodeId>>> = units
            .iter()
            .enumerate()
            .map(|(t, u)| {
                let mut reads: BTreeMap<usize, BTreeSet<NodeId>> = BTreeMap::new();
                for &id in &u.1 {
                    for c in law.graph.children(id) {
                        if let Some(p) = owner[c as usize].filter(|&p| p != t) {
                            reads.entry(p).or_default().insert(c);
                        }
                    }
                }
                reads
            })
            .collect();
        let index_of = |name: &str| units.iter().position(|u| u.0 == name);
        for (before, after) in order {
            if let (Some(b), Some(a)) = (index_of(before), index_of(after)) {
                reads[a].entry(b).or_default();
            }
        }
        // Topological order of the units (Kahn), ties by first node: deterministic.
        let mut missing: Vec<usize> = reads.iter().map(BTreeMap::len).collect();
        let mut ready: BTreeSet<(NodeId, usize)> =
            (0..units.len()).filter(|&t| missing[t] == 0).map(|t| (units[t].1[0], t)).collect();
        let mut order = Vec::with_capacity(units.len());
        while let Some((_, t)) = ready.pop_first() {
            order.push(t);
            for (s, r) in reads.iter().enumerate() {
                if r.contains_key(&t) {
                    missing[s] -= 1;
                    if missing[s] == 0 {
                        ready.insert((units[s].1[0], s));
                    }
                }
            }
        }
        assert_eq!(order.len(), units.len(), "the unit graph of the law has a cycle (generator bug)");
        let mut index = vec![0; units.len()];
        for (new, &old) in order.iter().enumerate() {
            index[old] = new;
        }
        for o in owner.iter_mut().flatten() {
            *o = index[*o];
        }
        let mut slots: Vec<Option<(String, Vec<NodeId>)>> = units.into_iter().map(Some).collect();
        let tasks = order
            .iter()
            .map(|&old| {
                let u = slots[old].take().expect("each unit is placed once");
                let preds = reads[old].iter().map(|(p, s)| (index[*p], s.len() as u32)).collect::<BTreeMap<_, _>>();
                let cost = u.1.iter().map(|&id| node_cost(law.graph.node(id))).sum();
                PartTask { name: u.0, nodes: u.1, cost, preds: preds.into_iter().collect() }
            })
            .collect();
        Partition { grain, tasks, owner }
    }

    /// Tasks the grain asked for: the count of a [`Cut::Tasks`] grain, else the tasks made.
    pub fn tasks_asked(&self) -> usize {
        match self.grain.cut {
            Cut::Tasks(tasks) => tasks,
            Cut::Links => self.tasks.len(),
        }
    }

    /// Critical path of the task graph (task costs, no communication).
    pub fn critical_path(&self) -> u64 {
        let mut finish = vec![0u64; self.tasks.len()];
        for (t, task) in self.tasks.iter().enumerate() {
            finish[t] = task.preds.iter().map(|&(p, _)| finish[p]).max().unwrap_or(0) + task.cost;
        }
        finish.into_iter().max().unwrap_or(0)
    }

    /// Scalars handed between tasks per cycle: the edges' volumes added up (a value read by
    /// three other tasks counts three times; [`Partition::shared_nodes`] counts it once).
    pub fn cut_scalars(&self) -> u64 {
        self.tasks.iter().flat_map(|t| t.preds.iter().map(|&(_, v)| v as u64)).sum()
    }

    /// Total estimated work.
    pub fn total_cost(&self) -> u64 {
        self.tasks.iter().map(|t| t.cost).sum()
    }

    /// Nodes some other task (or an output) reads from the task that computes them, ascending:
    /// they live in the shared slot arena.
    pub fn shared_nodes(&self, law: &SymbolicLaw) -> Vec<NodeId> {
        let mut shared = BTreeSet::new();
        for (t, task) in self.tasks.iter().enumerate() {
            for &id in &task.nodes {
                for c in law.graph.children(id) {
                    if self.owner[c as usize].is_some_and(|p| p != t) {
                        shared.insert(c);
                    }
                }
            }
        }
        shared.into_iter().collect()
    }
}

/// The product the emitted code fuses into node `id` (`x·y + z` as one multiply-add), if any:
/// an unnamed product (so its one user is `id`), picked as `RustExpr::definition` picks it.
fn fused_product(law: &SymbolicLaw, id: NodeId) -> Option<NodeId> {
    let product = |x: NodeId| !law.names.contains_key(&x) && matches!(law.graph.node(x), Node::Mul(..));
    match law.graph.node(id) {
        Node::Add(a, b) | Node::Sub(a, b) if law.live[id as usize] => [b, a].into_iter().find(|&x| product(x)),
        _ => None,
    }
}

/// Moves every product the kernel fuses into a multiply-add (an unnamed `x·y` whose one user
/// is a sum) into its user's unit. A product handed between tasks would be rounded on its own
/// and added later, where the kernel rounds `x·y + z` once: with it next to its sum, the task
/// functions compute the kernel's bits in every build. Its factors cross instead, and since
/// they come from units before the product's, which came before its user's, no cycle appears.
fn keep_fused_products(law: &SymbolicLaw, units: &mut [(String, Vec<NodeId>)]) {
    let mut unit_of = vec![usize::MAX; law.graph.len()];
    for (u, (_, nodes)) in units.iter().enumerate() {
        for &id in nodes {
            unit_of[id as usize] = u;
        }
    }
    let mut moves = Vec::new();
    for id in 0..law.graph.len() as NodeId {
        if let Some(m) = fused_product(law, id)
            && unit_of[id as usize] != usize::MAX
            && unit_of[m as usize] != usize::MAX
            && unit_of[m as usize] != unit_of[id as usize]
        {
            moves.push((m, unit_of[m as usize], unit_of[id as usize]));
        }
    }
    for (m, from, to) in moves {
        units[from].1.retain(|&x| x != m);
        units[to].1.push(m);
    }
}

/// The law's computed live nodes (no inputs, constants or dead nodes) as a DAG with the
/// estimate's costs, and the law nodes of each DAG node: the finest grain, whose critical path
/// bounds every partition's. A sine and a cosine of one angle are one DAG node (cost of both),
/// because the emitted code computes them with one `sin_cos` call: split over two tasks they
/// would cost two. So are a product and the sum it is fused into (`keep_fused_products`).
pub fn law_dag(law: &SymbolicLaw) -> (cluster::Dag, Vec<Vec<NodeId>>) {
    let mut index = vec![usize::MAX; law.graph.len()];
    let mut nodes: Vec<Vec<NodeId>> = Vec::new();
    let mut dag = cluster::Dag::default();
    // The first of each angle's sine and cosine, by angle.
    let mut trig: BTreeMap<NodeId, usize> = BTreeMap::new();
    // A product the kernel fuses into its sum joins the sum's node (see `keep_fused_products`).
    let fused: BTreeMap<NodeId, NodeId> =
        (0..law.graph.len() as NodeId).filter_map(|id| Some((id, fused_product(law, id)?))).collect();
    let products: BTreeSet<NodeId> = fused.values().copied().collect();
    for id in 0..law.graph.len() as NodeId {
        let node = law.graph.node(id);
        if !law.live[id as usize] || matches!(node, Node::Const(_) | Node::Input(_)) || products.contains(&id) {
            continue;
        }
        if let Node::Sin(x) | Node::Cos(x) = node {
            if let Some(&i) = trig.get(&x) {
                // Its partner came first and has the same operand: the pair stays in order.
                index[id as usize] = i;
                nodes[i].push(id);
                dag.cost[i] += node_cost(node);
                continue;
            }
            trig.insert(x, nodes.len());
        }
        let members = fused.get(&id).map_or_else(|| vec![id], |&m| vec![m, id]);
        let i = nodes.len();
        for &x in &members {
            index[x as usize] = i;
        }
        dag.cost.push(members.iter().map(|&x| node_cost(law.graph.node(x))).sum());
        let mut preds: Vec<usize> = members
            .iter()
            .flat_map(|&x| law.graph.children(x))
            .map(|c| index[c as usize])
            .filter(|&c| c != usize::MAX && c != i)
            .collect();
        preds.sort_unstable();
        preds.dedup();
        dag.preds.push(preds);
        nodes.push(members);
    }
    (dag, nodes)
}

/// One family's part of a task name while it is gathered: family, first node, cost, and the
/// columns of each link.
type NamePart = (&'static str, NodeId, u64, BTreeMap<usize, BTreeSet<usize>>);

/// Most parts a task's name lists; the rest show as `+…`.
const NAME_PARTS: usize = 4;

/// Each task's name from the law quantities its nodes were traced for: one part per family
/// (`v_2..3`, `F_4`, `f_2^4..6`, `adot_3^1,5`), in trace order, leaving out the families that
/// hold less than a tenth of the task's cost (shown as `+…`) and keeping at most
/// `NAME_PARTS`; names that repeat get `.1`, `.2`, … in task order.
pub fn task_names(law: &SymbolicLaw, tasks: &[&[NodeId]]) -> Vec<String> {
    let starts: Vec<NodeId> = law.quantities.iter().map(|q| q.nodes.start).collect();
    let quantity_of = |id: NodeId| -> Option<Quantity> {
        let i = starts.partition_point(|&s| s <= id).checked_sub(1)?;
        let q = &law.quantities[i];
        q.nodes.contains(&id).then_some(q.quantity)
    };
    let mut names: Vec<String> = tasks
        .iter()
        .map(|nodes| {
            let mut parts: Vec<NamePart> = Vec::new();
            for &id in nodes.iter() {
                let Some(q) = quantity_of(id) else { continue };
                let (family, link, column) = family(&q);
                let i = match parts.iter().position(|p| p.0 == family) {
                    Some(i) => i,
                    None => {
                        parts.push((family, id, 0, BTreeMap::new()));
                        parts.len() - 1
                    }
                };
                parts[i].2 += node_cost(law.graph.node(id));
                let columns = parts[i].3.entry(link).or_default();
                columns.extend(column);
            }
            let total: u64 = parts.iter().map(|p| p.2).sum();
            let mut kept: Vec<usize> = (0..parts.len()).collect();
            kept.sort_by_key(|&i| Reverse(parts[i].2));
            let all = kept.len();
            kept.retain(|&i| 10 * parts[i].2 >= total);
            kept.truncate(NAME_PARTS.max(1));
            if kept.is_empty() && all > 0 {
                kept.push(0);
            }
            kept.sort_by_key(|&i| parts[i].1);
            let mut name: Vec<String> = kept.iter().map(|&i| label(parts[i].0, &parts[i].3)).collect();
            if kept.len() < all {
                name.push("…".to_string());
            }
            if name.is_empty() { "task".to_string() } else { name.join("+") }
        })
        .collect();
    let mut count: BTreeMap<String, usize> = BTreeMap::new();
    for n in &names {
        *count.entry(n.clone()).or_default() += 1;
    }
    let mut next: BTreeMap<String, usize> = BTreeMap::new();
    for n in names.iter_mut() {
        if count[n.as_str()] > 1 {
            let i = next.entry(n.clone()).or_default();
            *i += 1;
            *n = format!("{n}.{i}");
        }
    }
    names
}

/// Family, link and (for regressor columns and their updates) column of a quantity.
fn family(q: &Quantity) -> (&'static str, usize, Option<usize>) {
    match *q {
        Quantity::Qdr(k) => ("qdr", k, None),
        Quantity::Qddr(k) => ("qddr", k, None),
        Quantity::S(k) => ("s", k, None),
        Quantity::X(k) => ("X", k, None),
        Quantity::V(k) => ("v", k, None),
        Quantity::W(k) => ("w", k, None),
        Quantity::Wd(k) => ("wd", k, None),
        Quantity::E(k) => ("ebar", k, None),
        Quantity::F(k, i) => ("f", k, Some(i)),
        Quantity::ADot(k, i) => ("adot", k, Some(i)),
        Quantity::BigF(k) => ("F", k, None),
        Quantity::Tau(k) => ("tau", k, None),
    }
}

/// `1..3`, `2,5`, `1..2,6` of 0-based indices, printed 1-based.
fn ranges(set: impl IntoIterator<Item = usize>) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut run: Option<(usize, usize)> = None;
    let flush = |run: Option<(usize, usize)>, out: &mut Vec<String>| {
        if let Some((a, b)) = run {
            out.push(if a == b { format!("{}", a + 1) } else { format!("{}..{}", a + 1, b + 1) });
        }
    };
    for i in set {
        run = match run {
            Some((a, b)) if i == b + 1 => Some((a, i)),
            r => {
                flush(r, &mut out);
                Some((i, i))
            }
        };
    }
    flush(run, &mut out);
    out.join(",")
}

/// One family's part of a task name: `v_1..3`, or `f_2^4..6` (columns of one link), `f_2^9..10,3^1`.
fn label(family: &str, links: &BTreeMap<usize, BTreeSet<usize>>) -> String {
    if links.values().all(BTreeSet::is_empty) {
        return format!("{family}_{}", ranges(links.keys().copied()));
    }
    let per: Vec<String> =
        links.iter().map(|(k, cols)| format!("{}^{}", k + 1, ranges(cols.iter().copied()))).collect();
    format!("{family}_{}", per.join(","))
}
