//! The previous partitioner, kept as the baseline the clustering is measured and tested
//! against: it cuts along the law's natural units.
//!
//! Per link the upward chain (`q̇_r,k`, `q̈_r,k`, `X_k`, `v_k`, `w_k`, `w'_k`, `ē_k`), the
//! sub-expressions its regressor columns share, groups of regressor columns with their updates
//! (`f_k^i`, `ȧ_k^i`), and the downward step (`s_k`, `F_k`, `τ_k`). Regressor groups are sized
//! to the grain; chain and downward units larger than 1.5 grains are split into contiguous
//! pieces (node ids are a topological order, so a contiguous piece only needs earlier pieces);
//! neighbouring units of one class (chain, downward, one link's regressor work) merge while
//! one of them is smaller than half a grain. The tasks follow the two chains, so the chains'
//! off-path work rides on the critical path: that is what [`super::cluster`] fixes.

use std::collections::{BTreeMap, BTreeSet};

use super::{Grain, Partition, node_cost as cost};
use crate::expr::{Node, NodeId};
use crate::kernel::SymbolicLaw;
use crate::law::Quantity;

/// A unit under construction: name and nodes.
struct Unit {
    name: String,
    nodes: Vec<NodeId>,
    /// Units of one class may merge: `up`, `down`, or `f<k>` (regressor work of link k).
    class: String,
}

/// Which natural unit a quantity's value belongs to: upward chain of link `k`, regressor
/// column `i` of link `k`, or the downward step of link `k`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Natural {
    Up(usize),
    Shared(usize),
    Column(usize, usize),
    Down(usize),
}

fn natural(q: &Quantity) -> Natural {
    match *q {
        Quantity::F(k, i) | Quantity::ADot(k, i) => Natural::Column(k, i),
        Quantity::S(k) | Quantity::BigF(k) | Quantity::Tau(k) => Natural::Down(k),
        _ => Natural::Up(q.link()),
    }
}

/// Cuts `law` into units of about `ops` operations (the task count follows). Units are visited
/// in the order upward chains (links 1..n), regressor columns, downward steps (links n..1); each
/// unit takes every not-yet-taken node its quantities need. So a unit only reads from earlier
/// units, and merging neighbours or splitting a unit into id-ordered pieces keeps the task graph
/// acyclic.
///
/// Units are visited in the order upward chains (links 1..n), regressor columns, downward
/// steps (links n..1); each unit takes every not-yet-taken node its quantities need. So a
/// unit only reads from earlier units, and merging neighbours or splitting a unit into
/// id-ordered pieces keeps the task graph acyclic.
pub fn structural(law: &SymbolicLaw, ops: u64) -> Partition {
    let target = ops.max(1);
    let n = law.robot.dof();
    let mut roots: BTreeMap<Natural, Vec<NodeId>> = BTreeMap::new();
    for q in &law.quantities {
        roots.entry(natural(&q.quantity)).or_default().extend(q.components.iter().map(|&c| law.carrier(c)));
    }
    let order: Vec<Natural> = (0..n)
        .map(Natural::Up)
        .chain((0..n).flat_map(|k| (0..10).map(move |i| Natural::Column(k, i))))
        .chain((0..n).rev().map(Natural::Down))
        .collect();
    let mut taken = vec![false; law.graph.len()];
    let computed = |id: NodeId| law.live[id as usize] && !matches!(law.graph.node(id), Node::Const(_) | Node::Input(_));
    // The not-yet-taken nodes a unit's roots need.
    let reach = |roots: &[NodeId], taken: &[bool]| -> Vec<NodeId> {
        let mut seen = BTreeSet::new();
        let mut stack = roots.to_vec();
        while let Some(id) = stack.pop() {
            if !taken[id as usize] && computed(id) && seen.insert(id) {
                stack.extend(law.graph.children(id));
            }
        }
        seen.into_iter().collect()
    };
    let mut owned: Vec<(Natural, Vec<NodeId>)> = Vec::new();
    let mut take = |unit: Natural, nodes: Vec<NodeId>, taken: &mut Vec<bool>| {
        for &id in &nodes {
            taken[id as usize] = true;
        }
        owned.push((unit, nodes));
    };
    for unit in order {
        if let Natural::Column(k, 0) = unit {
            // Sub-expressions two or more columns of link k share (cross products of v and
            // w, …) form their own unit ahead of the columns, so the columns stay parallel.
            let mut users: BTreeMap<NodeId, u32> = BTreeMap::new();
            for i in 0..10 {
                for id in reach(roots.get(&Natural::Column(k, i)).map_or(&[][..], Vec::as_slice), &taken) {
                    *users.entry(id).or_default() += 1;
                }
            }
            let shared: Vec<NodeId> = users.into_iter().filter(|&(_, n)| n > 1).map(|(id, _)| id).collect();
            take(Natural::Shared(k), shared, &mut taken);
        }
        let nodes = reach(roots.get(&unit).map_or(&[][..], Vec::as_slice), &taken);
        take(unit, nodes, &mut taken);
    }
    let cost_of = |nodes: &[NodeId]| -> u64 { nodes.iter().map(|&id| cost(law.graph.node(id))).sum() };
    let mut units: Vec<Unit> = Vec::new();
    let mut column_group: Option<(usize, usize, usize, Vec<NodeId>)> = None; // link, first, last, nodes
    let flush = |group: &mut Option<(usize, usize, usize, Vec<NodeId>)>, units: &mut Vec<Unit>| {
        if let Some((k, first, last, nodes)) = group.take() {
            units.push(Unit { name: column_name(k, first, last), nodes, class: format!("f{k}") });
        }
    };
    for (unit, nodes) in owned {
        match unit {
            Natural::Up(k) => units.extend(split(format!("up_{}", k + 1), nodes, target, law, "up")),
            Natural::Shared(k) => {
                flush(&mut column_group, &mut units);
                units.extend(split(format!("fshared_{}", k + 1), nodes, target, law, &format!("f{k}")));
            }
            Natural::Down(k) => {
                flush(&mut column_group, &mut units);
                units.extend(split(format!("down_{}", k + 1), nodes, target, law, "down"));
            }
            Natural::Column(k, i) => {
                let fits = column_group
                    .as_ref()
                    .is_some_and(|(gk, _, _, g)| *gk == k && cost_of(g) + cost_of(&nodes) / 2 <= target);
                if !fits {
                    flush(&mut column_group, &mut units);
                }
                let group = column_group.get_or_insert_with(|| (k, i, i, Vec::new()));
                group.2 = i;
                group.3.extend(nodes);
            }
        }
    }
    flush(&mut column_group, &mut units);
    let units = merge_small(units, target, law);
    let units: Vec<(String, Vec<NodeId>)> = units.into_iter().map(|u| (u.name, u.nodes)).collect();
    Partition::from_tasks(law, Grain { name: "structural", cut: super::Cut::Tasks(0) }, units)
}

fn column_name(k: usize, first: usize, last: usize) -> String {
    if first == last {
        format!("f_{}^{}", k + 1, first + 1)
    } else {
        format!("f_{}^{}..{}", k + 1, first + 1, last + 1)
    }
}

/// Splits a unit larger than 1.5 grains into contiguous pieces of about one grain.
fn split(name: String, nodes: Vec<NodeId>, target: u64, law: &SymbolicLaw, class: &str) -> Vec<Unit> {
    let total: u64 = nodes.iter().map(|&id| cost(law.graph.node(id))).sum();
    let class = class.to_string();
    if 2 * total <= 3 * target {
        return vec![Unit { name, nodes, class }];
    }
    let pieces = total.div_ceil(target);
    let per = total.div_ceil(pieces);
    let mut out: Vec<Unit> = Vec::new();
    let mut current = Vec::new();
    let mut have = 0;
    for id in nodes {
        current.push(id);
        have += cost(law.graph.node(id));
        if have >= per {
            let piece = Unit {
                name: format!("{name}.{}", out.len() + 1),
                nodes: std::mem::take(&mut current),
                class: class.clone(),
            };
            out.push(piece);
            have = 0;
        }
    }
    if !current.is_empty() {
        out.push(Unit { name: format!("{name}.{}", out.len() + 1), nodes: current, class });
    }
    out
}

/// Merges neighbouring units of one class when one is smaller than half a grain and the
/// merged unit stays within the grain (neighbours in unit order: merging them cannot create
/// a cycle).
fn merge_small(units: Vec<Unit>, target: u64, law: &SymbolicLaw) -> Vec<Unit> {
    let unit_cost = |u: &Unit| -> u64 { u.nodes.iter().map(|&id| cost(law.graph.node(id))).sum() };
    let mut out: Vec<Unit> = Vec::new();
    for u in units {
        if let Some(prev) = out.last_mut().filter(|p| p.class == u.class) {
            let (a, b) = (unit_cost(prev), unit_cost(&u));
            if (2 * a < target || 2 * b < target) && a + b <= target {
                prev.name = format!("{}+{}", prev.name, u.name);
                prev.nodes.extend(u.nodes);
                continue;
            }
        }
        out.push(u);
    }
    out
}
