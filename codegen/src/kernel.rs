//! One robot's law traced into a named DAG: what the emitters print.
//!
//! [`SymbolicLaw::trace`] runs [`crate::law::trace_law`] over [`Sym`], names every node that a
//! reader or the emitted code needs to see (law quantities like `v3_2`, `sin_q3`, shared
//! sub-expressions like `f2_7_t1`), decides which nodes get a `let`, and counts operations per
//! quantity, next to the naive dense count from the same code over [`Counted`].

use std::collections::HashMap;

use arcgen_controller::inertia::PARAMS_PER_LINK;
use arcgen_controller::law::{InputBlock, Layout};
use arcgen_controller::model::Robot;

use crate::expr::{self, Graph, Node, NodeId, Sym};
use crate::law::{Quantity, trace_law};
use crate::scalar::{Counted, OpCount};

/// One traced quantity: its component nodes and the nodes created while computing it.
#[derive(Clone, Debug)]
pub struct QuantityTrace {
    /// Which quantity.
    pub quantity: Quantity,
    /// Node of each component.
    pub components: Vec<NodeId>,
    /// Node ids `first..end` were created while computing this quantity.
    pub nodes: std::ops::Range<NodeId>,
    /// Operations of the live nodes in `nodes`.
    pub ops: OpCount,
    /// Operations the naive dense formulation spends on the same quantity.
    pub naive: OpCount,
}

/// The symbolic law of one robot, ready to be emitted.
#[derive(Clone, Debug)]
pub struct SymbolicLaw {
    /// Robot it was traced from.
    pub robot: Robot,
    /// The DAG.
    pub graph: Graph,
    /// Output nodes in [`Layout`] order (`τ` then `ȧ`).
    pub outputs: Vec<NodeId>,
    /// Quantities in trace order.
    pub quantities: Vec<QuantityTrace>,
    /// Which nodes the outputs depend on.
    pub live: Vec<bool>,
    /// How many live nodes (and outputs) use each node.
    pub uses: Vec<u32>,
    /// Names of the nodes that get their own binding (inputs, law quantities, trig leaves, shared).
    pub names: HashMap<NodeId, String>,
}

/// Name of input number `i` in generated code: `q1`, `qd1`, `q_d1`, …, `p2_7`, `a2_7`.
pub fn input_name(layout: &Layout, i: usize) -> String {
    for b in InputBlock::ALL {
        let r = layout.block(b);
        if r.contains(&i) {
            let j = i - r.start;
            return if b.per_param() {
                format!("{}{}_{}", b.ident(), j / PARAMS_PER_LINK + 1, j % PARAMS_PER_LINK + 1)
            } else {
                format!("{}{}", b.ident(), j + 1)
            };
        }
    }
    unreachable!("input index {i} outside the layout")
}

/// Name of output number `i`: `tau1`, …, `adot2_7`.
pub fn output_name(layout: &Layout, i: usize) -> String {
    if i < layout.n {
        Quantity::Tau(i).component(0)
    } else {
        let j = i - layout.n;
        Quantity::ADot(j / PARAMS_PER_LINK, j % PARAMS_PER_LINK).component(0)
    }
}

impl SymbolicLaw {
    /// Traces the law of `robot` symbolically and names its nodes.
    pub fn trace(robot: &Robot) -> SymbolicLaw {
        let layout = Layout { n: robot.dof() };
        let mut marks: Vec<(Quantity, Vec<NodeId>, usize)> = Vec::new();
        let (graph, outputs) = expr::trace(|| {
            // Each link's estimates in a group of their own (0 for the other inputs), so that
            // no node mixes two links' estimates.
            let groups = (0..layout.input_len()).map(|i| layout.estimate_link(i).map_or(0, |k| k as u32 + 1)).collect();
            expr::with_graph(|g| g.set_input_groups(groups));
            let input: Vec<Sym> = (0..layout.input_len()).map(Sym::input).collect();
            let out = trace_law(robot, &input, &mut |q, vals: &[Sym]| {
                let len = expr::with_graph(|g| g.len());
                marks.push((q, vals.iter().map(|s| s.0).collect(), len));
            });
            out.into_iter().map(|s| s.0).collect::<Vec<_>>()
        });
        let naive = naive_counts(robot);
        let live = graph.live(&outputs);
        let mut uses = vec![0u32; graph.len()];
        for id in (0..graph.len()).filter(|&i| live[i]) {
            for c in graph.children(id as NodeId) {
                uses[c as usize] += 1;
            }
        }
        for &o in &outputs {
            uses[o as usize] += 1;
        }
        let mut quantities = Vec::with_capacity(marks.len());
        let mut start = layout.input_len(); // the inputs are the first nodes
        for ((quantity, components, end), naive) in marks.into_iter().zip(naive) {
            let ops = (start..end).filter(|&i| live[i]).map(|i| node_ops(graph.node(i as NodeId))).fold(
                OpCount::default(),
                |mut a, b| {
                    a += b;
                    a
                },
            );
            quantities.push(QuantityTrace { quantity, components, nodes: start as NodeId..end as NodeId, ops, naive });
            start = end;
        }
        let mut law =
            SymbolicLaw { robot: robot.clone(), graph, outputs, quantities, live, uses, names: HashMap::new() };
        law.name_nodes(&layout);
        law
    }

    fn name_nodes(&mut self, layout: &Layout) {
        let mut names = HashMap::new();
        for id in 0..self.graph.len() as NodeId {
            if let Node::Input(i) = self.graph.node(id) {
                names.insert(id, input_name(layout, i as usize));
            }
        }
        for q in &self.quantities {
            for (c, &id) in q.components.iter().enumerate() {
                if self.live[id as usize] && !matches!(self.graph.node(id), Node::Const(_)) {
                    names.entry(id).or_insert_with(|| q.quantity.component(c));
                }
            }
        }
        // A component its consumers took through a sign or a factor: its carrier is named
        // after it (`F2_3_neg`, `v3_1_unscaled`), as the value a reader looks for.
        for q in &self.quantities {
            for (c, &id) in q.components.iter().enumerate() {
                let carrier = self.carrier(id);
                if carrier != id && self.live[carrier as usize] && !matches!(self.graph.node(carrier), Node::Input(_)) {
                    let how = if matches!(self.graph.node(id), Node::Neg(_)) { "neg" } else { "unscaled" };
                    names.entry(carrier).or_insert_with(|| format!("{}_{how}", q.quantity.component(c)));
                }
            }
        }
        for q in &self.quantities {
            let stem = q.quantity.stem();
            let mut temp = 0;
            for id in q.nodes.clone() {
                if !self.live[id as usize] || names.contains_key(&id) {
                    continue;
                }
                let name = match self.graph.node(id) {
                    Node::Sin(x) | Node::Cos(x) if names.contains_key(&x) => {
                        let f = if matches!(self.graph.node(id), Node::Sin(_)) { "sin" } else { "cos" };
                        format!("{f}_{}", names[&x])
                    }
                    Node::Const(_) => continue,
                    _ if self.uses[id as usize] > 1 => {
                        temp += 1;
                        format!("{stem}_t{temp}")
                    }
                    _ => continue,
                };
                names.insert(id, name);
            }
        }
        self.names = names;
    }

    /// The live node that carries a component's value: the component itself, or the node
    /// under it when every consumer took the value through its sign or a constant factor
    /// (`−x` and `c·x` fold into their consumers), which leaves the component node unused.
    pub fn carrier(&self, id: NodeId) -> NodeId {
        let mut id = id;
        while !self.live[id as usize] {
            match self.graph.node(id) {
                Node::Neg(x) => id = x,
                Node::Mul(c, x) if self.graph.constant_value(c).is_some() => id = x,
                _ => break,
            }
        }
        id
    }

    /// Total operations of the generated law.
    pub fn total_ops(&self) -> OpCount {
        self.sum(|q| q.ops)
    }

    /// Total operations of the naive dense formulation.
    pub fn total_naive(&self) -> OpCount {
        self.sum(|q| q.naive)
    }

    fn sum(&self, f: impl Fn(&QuantityTrace) -> OpCount) -> OpCount {
        let mut t = OpCount::default();
        for q in &self.quantities {
            t += f(q);
        }
        t
    }

    /// The flat layout of this robot's law.
    pub fn layout(&self) -> Layout {
        Layout { n: self.robot.dof() }
    }
}

/// The operations one node costs.
pub fn node_ops(node: Node) -> OpCount {
    let mut c = OpCount::default();
    match node {
        Node::Add(..) | Node::Sub(..) => c.add = 1,
        Node::Mul(..) | Node::Scaled(..) => c.mul = 1,
        Node::Neg(_) => c.neg = 1,
        Node::Sin(_) | Node::Cos(_) => c.trig = 1,
        Node::Const(_) | Node::Input(_) => {}
    }
    c
}

/// Per-quantity operation counts of the naive dense formulation (the same code over [`Counted`]).
fn naive_counts(robot: &Robot) -> Vec<OpCount> {
    let layout = Layout { n: robot.dof() };
    Counted::reset();
    let input = vec![Counted; layout.input_len()];
    let mut counts = Vec::new();
    let mut last = OpCount::default();
    trace_law(robot, &input, &mut |_, _: &[Counted]| {
        let now = Counted::counts();
        counts.push(now - last);
        last = now;
    });
    counts
}
