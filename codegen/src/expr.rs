//! A small hash-consed expression DAG over `f64` scalars: the symbolic engine.
//!
//! Every node is built through [`Graph`]'s constructors, which fold constants, apply the
//! identities `x·0 = 0`, `x·1 = x`, `x·(−1) = −x`, `x + 0 = x`, `x − x = 0`, `−(−x) = x`,
//! `c1·(c2·x) = (c1c2)·x`, move negations outwards, and look the result up in a table so that
//! an expression built twice is one node (common sub-expressions are shared for free). Sums
//! are also compared by their linear form over non-additive atoms: terms that cancel go, a
//! `k·sin²x + k·cos²x` pair is `k`, and a sum that is a constant multiple of an existing one
//! is that node scaled (`0.15·a − 0.15·b` is `0.15·(a − b)` once `a − b` exists; `b − a` is
//! `−(a − b)`; another association of the same terms is the same node), and products of
//! inputs with one shared factor are factored (`a2·f − a3·f` is `(a2 − a3)·f`).
//! Node ids grow in creation order, so they are a topological order of the DAG.
//!
//! [`Sym`] is the `Copy` handle used by the generic spatial code; it builds into the graph of
//! the current thread, installed by [`trace`]. This module owns no robot or law knowledge.

use std::cell::RefCell;
use std::collections::HashMap;
use std::ops::{Add, Mul, Neg, Sub};

use arcgen_controller::spatial::sin_cos;

/// Index of a node in its [`Graph`].
pub type NodeId = u32;

/// One operation of the DAG. Constants are stored as bit patterns so nodes hash exactly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant (bits of a finite `f64`; `-0.0` is normalised to `0.0`).
    Const(u64),
    /// Runtime input number `i` of the flat input array.
    Input(u32),
    /// `sin` of a node.
    Sin(NodeId),
    /// `cos` of a node.
    Cos(NodeId),
    /// Sum (operands ordered by id).
    Add(NodeId, NodeId),
    /// Difference.
    Sub(NodeId, NodeId),
    /// Product (operands ordered by id; a constant operand comes first).
    Mul(NodeId, NodeId),
    /// Negation.
    Neg(NodeId),
    /// `c·x` for a constant node `c`, kept whole: the folding rules treat it as an atom, so a
    /// constant factor shared by many products is paid once, here.
    Scaled(NodeId, NodeId),
}

/// The hash-consed DAG.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, NodeId>,
    /// Linear forms of additive nodes, computed on demand (see [`Graph::linear`]).
    linear: HashMap<NodeId, Linear>,
    /// Every additive node by its normalised linear form (first coefficient 1), with the
    /// factor that gives its own form: how a sum finds an existing multiple of itself.
    forms: HashMap<Vec<(NodeId, u64)>, (NodeId, f64)>,
    /// Set while a sum is rebuilt from its linear form (no nested rebuilding).
    rebuilding: bool,
    /// The group of each input (by input number; 0 past the end): only inputs of one group
    /// are factored together (see [`Graph::set_input_groups`]).
    groups: Vec<u32>,
}

/// A node as `Σ c_i · atom_i` over non-additive atoms, sorted by atom; `None` when too large.
type Linear = Option<Vec<(NodeId, f64)>>;

/// Largest linear form tracked: bigger sums count as atoms (correct, only less folding).
const MAX_TERMS: usize = 12;

impl Graph {
    /// An empty graph.
    pub fn new() -> Graph {
        Graph::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node with id `id`.
    pub fn node(&self, id: NodeId) -> Node {
        self.nodes[id as usize]
    }

    /// The value of a constant node.
    pub fn constant_value(&self, id: NodeId) -> Option<f64> {
        match self.node(id) {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    fn intern(&mut self, node: Node) -> NodeId {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = NodeId::try_from(self.nodes.len()).expect("expression graph exceeds u32 nodes");
        self.nodes.push(node);
        self.index.insert(node, id);
        id
    }

    /// A constant. Panics on a non-finite value: constants come from validated robot files.
    pub fn constant(&mut self, c: f64) -> NodeId {
        assert!(c.is_finite(), "non-finite constant {c} in a symbolic expression");
        let c = if c == 0.0 { 0.0 } else { c };
        self.intern(Node::Const(c.to_bits()))
    }

    /// Sets the group of each input (`groups[i]` for input `i`, 0 for those past the end).
    /// `c·(x·y) + d·(z·y)` is factored into `(c·x + d·z)·y` only for inputs `x`, `z` of one
    /// group: the law keeps each link's estimates in a group of their own, so no node mixes
    /// two links' estimates (each link's may live on its own worker).
    pub fn set_input_groups(&mut self, groups: Vec<u32>) {
        self.groups = groups;
    }

    /// Input number `i`.
    pub fn input(&mut self, i: u32) -> NodeId {
        self.intern(Node::Input(i))
    }

    fn negated(&self, id: NodeId) -> Option<NodeId> {
        match self.node(id) {
            Node::Neg(x) => Some(x),
            _ => None,
        }
    }

    /// `(c, x)` when `id` is `c·x` with a negative constant `c`.
    fn negative_product(&self, id: NodeId) -> Option<(f64, NodeId)> {
        match self.node(id) {
            Node::Mul(c, x) => self.constant_value(c).filter(|c| *c < 0.0).map(|c| (c, x)),
            _ => None,
        }
    }

    /// The linear form of a node: sums, differences, negations and constant multiples are
    /// flattened into `Σ c_i · atom_i`; anything else is an atom with coefficient 1.
    fn linear(&mut self, id: NodeId) -> Linear {
        if let Some(l) = self.linear.get(&id) {
            return l.clone();
        }
        let scaled = |l: Linear, k: f64| l.map(|v| v.into_iter().map(|(a, c)| (a, c * k)).collect::<Vec<_>>());
        let form = match self.node(id) {
            Node::Add(x, y) => combine(self.linear(x), self.linear(y), 1.0),
            Node::Sub(x, y) => combine(self.linear(x), self.linear(y), -1.0),
            Node::Neg(x) => scaled(self.linear(x), -1.0),
            Node::Mul(c, x) if self.constant_value(c).is_some() => {
                let k = self.constant_value(c).unwrap_or_default();
                scaled(self.linear(x), k)
            }
            _ => Some(vec![(id, 1.0)]),
        };
        self.linear.insert(id, form.clone());
        form
    }

    /// A form scaled so that its first coefficient is 1 (the key of [`Graph::forms`]), and
    /// the scale.
    fn normalised(form: &[(NodeId, f64)]) -> (Vec<(NodeId, u64)>, f64) {
        let k = form[0].1;
        (form.iter().map(|&(atom, c)| (atom, (c / k).to_bits())).collect(), k)
    }

    /// Files a new additive node under its normalised linear form (the first node keeps it).
    fn remember_form(&mut self, id: NodeId) {
        if let Some(form) = self.linear(id).filter(|f| f.len() >= 2) {
            let (key, k) = Graph::normalised(&form);
            self.forms.entry(key).or_insert((id, k));
        }
    }

    /// `k·n` when an existing additive node `n` has the linear form `form / k`: the sum is
    /// already known up to a constant factor. Checked exactly: `k · (n's coefficients)` must
    /// give `form`'s coefficients bit for bit.
    fn multiple_of_existing(&mut self, form: &[(NodeId, f64)]) -> Option<NodeId> {
        if form.len() < 2 {
            return None;
        }
        let (key, k) = Graph::normalised(form);
        let &(n, kn) = self.forms.get(&key)?;
        let known = self.linear(n)?;
        let factor = k / kn;
        if known.len() != form.len() || known.iter().zip(form).any(|(&(_, cn), &(_, c))| factor * cn != c) {
            return None;
        }
        Some(match factor {
            1.0 => n,
            // Interned directly: `neg` would turn `−(x − y)` into `y − x`, which finds `n` again.
            -1.0 => self.intern(Node::Neg(n)),
            _ => {
                let f = self.constant(factor);
                self.mul(f, n)
            }
        })
    }

    /// `a + sign·b` rebuilt from the merged linear form when terms cancel (e.g.
    /// `(x − y) + (y − x) = 0`, which arises in `v ×* (R w) + w ×* (R v)`), or as a constant
    /// multiple of a sum that exists already (`0.15·x − 0.15·y` is `0.15·(x − y)` when
    /// `x − y` is a node); `None` otherwise.
    fn cancel(&mut self, a: NodeId, b: NodeId, sign: f64) -> Option<NodeId> {
        if self.rebuilding {
            let merged = combine(self.linear(a), self.linear(b), sign)?;
            return self.multiple_of_existing(&merged);
        }
        let (la, lb) = (self.linear(a)?, self.linear(b)?);
        let before = la.len() + lb.len();
        let mut merged = combine(Some(la), Some(lb), sign)?;
        while self.pythagoras(&mut merged) {}
        while self.common_factor(&mut merged) {}
        if let Some(n) = self.multiple_of_existing(&merged) {
            return Some(n);
        }
        if merged.len() >= before {
            return None;
        }
        self.rebuilding = true;
        let mut acc: Option<NodeId> = None;
        for (atom, c) in merged {
            let k = self.constant(c.abs());
            let term = self.mul(k, atom);
            acc = Some(match (acc, c < 0.0) {
                (None, false) => term,
                (None, true) => self.neg(term),
                (Some(s), false) => self.add(s, term),
                (Some(s), true) => self.sub(s, term),
            });
        }
        self.rebuilding = false;
        Some(acc.unwrap_or_else(|| self.constant(0.0)))
    }

    /// Replaces one pair `c·(x·y) + d·(z·y)` of a linear form, `x` and `z` inputs of one
    /// group, by
    /// `c·((x + (d/c)·z)·y)`; whether it found one. `Σ_i f_k^i â_k^i` has such pairs where two
    /// columns share a component (`a3_2·f3_2_0 − a3_3·f3_2_0`), and products with an input
    /// are made for that sum alone. Products of computed values are left alone: the law
    /// shares them, and factoring them everywhere cost more than it saved (the PUMA 560's law
    /// 1430 → 1466 operations).
    fn common_factor(&mut self, form: &mut Vec<(NodeId, f64)>) -> bool {
        let operands = |g: &Graph, id: NodeId| match g.node(id) {
            Node::Mul(x, y) if g.constant_value(x).is_none() => Some((x, y)),
            _ => None,
        };
        for i in 0..form.len() {
            let Some((p, q)) = operands(self, form[i].0) else { continue };
            for j in i + 1..form.len() {
                let Some((r, t)) = operands(self, form[j].0) else { continue };
                let shared = if p == r {
                    Some((p, q, t))
                } else if p == t {
                    Some((p, q, r))
                } else if q == r {
                    Some((q, p, t))
                } else if q == t {
                    Some((q, p, r))
                } else {
                    None
                };
                let Some((y, x, z)) = shared else { continue };
                let group = |i: u32| self.groups.get(i as usize).copied().unwrap_or(0);
                match (self.node(x), self.node(z)) {
                    (Node::Input(i), Node::Input(j)) if group(i) == group(j) => {}
                    _ => continue,
                }
                let (ci, cj) = (form[i].1, form[j].1);
                let k = self.constant(cj / ci);
                let kz = self.mul(k, z);
                let inner = self.add(x, kz);
                let product = self.mul(inner, y);
                let Some(lp) = self.linear(product) else { continue };
                let rest: Vec<(NodeId, f64)> =
                    form.iter().enumerate().filter(|&(n, _)| n != i && n != j).map(|(_, &t)| t).collect();
                let scaled: Vec<(NodeId, f64)> = lp.into_iter().map(|(a, c)| (a, c * ci)).collect();
                let Some(merged) = combine(Some(rest), Some(scaled), 1.0) else { continue };
                *form = merged;
                return true;
            }
        }
        false
    }

    /// Replaces one pair `k·sin²x + k·cos²x` of a linear form by the constant `k` (the
    /// Pythagorean identity); whether it found one. `X_kᵀ X_k` products of a joint's rotation
    /// leave such pairs, e.g. `0.4318 (sin² q2 + cos² q2)` in the PUMA 560's law.
    fn pythagoras(&mut self, form: &mut Vec<(NodeId, f64)>) -> bool {
        let square_of = |g: &Graph, id: NodeId| match g.node(id) {
            Node::Mul(x, y) if x == y => match g.node(x) {
                Node::Sin(a) => Some((a, true)),
                Node::Cos(a) => Some((a, false)),
                _ => None,
            },
            _ => None,
        };
        for i in 0..form.len() {
            let Some((angle, sine)) = square_of(self, form[i].0) else { continue };
            let partner = (0..form.len())
                .find(|&j| j != i && form[j].1 == form[i].1 && square_of(self, form[j].0) == Some((angle, !sine)));
            if let Some(j) = partner {
                let (k, pair) = (form[i].1, [form[i].0, form[j].0]);
                let one = self.constant(1.0);
                form.retain(|(atom, _)| !pair.contains(atom));
                match form.iter_mut().find(|(atom, _)| *atom == one) {
                    Some(term) => term.1 += k,
                    None => {
                        let at = form.partition_point(|&(atom, _)| atom < one);
                        form.insert(at, (one, k));
                    }
                }
                form.retain(|&(_, c)| c != 0.0);
                return true;
            }
        }
        false
    }

    /// `a + b`.
    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        match (self.constant_value(a), self.constant_value(b)) {
            (Some(x), Some(y)) => return self.constant(x + y),
            (Some(0.0), None) => return b,
            (None, Some(0.0)) => return a,
            (Some(x), None) if x < 0.0 => {
                let c = self.constant(-x);
                return self.sub(b, c);
            }
            (None, Some(y)) if y < 0.0 => {
                let c = self.constant(-y);
                return self.sub(a, c);
            }
            _ => {}
        }
        if let Some(r) = self.cancel(a, b, 1.0) {
            return r;
        }
        for (p, other) in [(b, a), (a, b)] {
            if let Some((c, x)) = self.negative_product(p) {
                let k = self.constant(-c);
                let positive = self.mul(k, x);
                return self.sub(other, positive);
            }
        }
        match (self.negated(a), self.negated(b)) {
            (Some(x), Some(y)) => {
                let s = self.add(x, y);
                self.neg(s)
            }
            (None, Some(y)) => self.sub(a, y),
            (Some(x), None) => self.sub(b, x),
            (None, None) => {
                let id = self.intern(Node::Add(a.min(b), a.max(b)));
                self.remember_form(id);
                id
            }
        }
    }

    /// `a − b`.
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        if a == b {
            return self.constant(0.0);
        }
        match (self.constant_value(a), self.constant_value(b)) {
            (Some(x), Some(y)) => return self.constant(x - y),
            (Some(0.0), None) => return self.neg(b),
            (None, Some(0.0)) => return a,
            (None, Some(y)) if y < 0.0 => {
                let c = self.constant(-y);
                return self.add(a, c);
            }
            _ => {}
        }
        if let Some(r) = self.cancel(a, b, -1.0) {
            return r;
        }
        if let Some((c, x)) = self.negative_product(b) {
            let k = self.constant(-c);
            let positive = self.mul(k, x);
            return self.add(a, positive);
        }
        match (self.negated(a), self.negated(b)) {
            (_, Some(y)) => self.add(a, y),
            (Some(x), None) => {
                let s = self.add(x, b);
                self.neg(s)
            }
            (None, None) => {
                let id = self.intern(Node::Sub(a, b));
                self.remember_form(id);
                id
            }
        }
    }

    /// `a · b`.
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        let (a, b) = match (self.constant_value(a), self.constant_value(b)) {
            (Some(x), Some(y)) => return self.constant(x * y),
            (None, Some(_)) => (b, a),
            _ => (a, b),
        };
        if let Some(c) = self.constant_value(a) {
            if c == 0.0 {
                return self.constant(0.0);
            }
            if c == 1.0 {
                return b;
            }
            if c == -1.0 {
                return self.neg(b);
            }
            if let Some(x) = self.negated(b) {
                let p = self.mul(a, x);
                return self.neg(p);
            }
            if let Node::Mul(inner, x) = self.node(b)
                && let Some(c2) = self.constant_value(inner)
            {
                let k = self.constant(c * c2);
                return self.mul(k, x);
            }
            return self.intern(Node::Mul(a, b));
        }
        match (self.negated(a), self.negated(b)) {
            (Some(x), Some(y)) => self.mul(x, y),
            (Some(x), None) => {
                let p = self.mul(x, b);
                self.neg(p)
            }
            (None, Some(y)) => {
                let p = self.mul(a, y);
                self.neg(p)
            }
            (None, None) => {
                // A constant factor inside either operand moves to the front: c·x·y.
                for (m, other) in [(a, b), (b, a)] {
                    if let Node::Mul(c, x) = self.node(m)
                        && self.constant_value(c).is_some()
                    {
                        let p = self.mul(x, other);
                        return self.mul(c, p);
                    }
                }
                self.intern(Node::Mul(a.min(b), a.max(b)))
            }
        }
    }

    /// `−a`.
    pub fn neg(&mut self, a: NodeId) -> NodeId {
        match self.node(a) {
            Node::Const(bits) => self.constant(-f64::from_bits(bits)),
            Node::Neg(x) => x,
            Node::Sub(x, y) => self.sub(y, x),
            Node::Mul(c, x) if self.constant_value(c).is_some() => {
                let k = self.constant(-self.constant_value(c).unwrap_or_default());
                self.mul(k, x)
            }
            _ => self.intern(Node::Neg(a)),
        }
    }

    /// `c·a` as one atom ([`Node::Scaled`]); plain folding when `c` is 0 or 1 or `a` is constant.
    pub fn scaled(&mut self, c: f64, a: NodeId) -> NodeId {
        let k = self.constant(c);
        if c == 0.0 || c == 1.0 || self.constant_value(a).is_some() {
            return self.mul(k, a);
        }
        self.intern(Node::Scaled(k, a))
    }

    /// `sin a` (exact for constants at multiples of π/2).
    pub fn sin(&mut self, a: NodeId) -> NodeId {
        match self.constant_value(a) {
            Some(x) => self.constant(arcgen_controller::spatial::exact_sin_cos(x).0),
            None => self.intern(Node::Sin(a)),
        }
    }

    /// `cos a` (exact for constants at multiples of π/2).
    pub fn cos(&mut self, a: NodeId) -> NodeId {
        match self.constant_value(a) {
            Some(x) => self.constant(arcgen_controller::spatial::exact_sin_cos(x).1),
            None => self.intern(Node::Cos(a)),
        }
    }

    /// The operands of a node.
    pub fn children(&self, id: NodeId) -> Vec<NodeId> {
        match self.node(id) {
            Node::Const(_) | Node::Input(_) => vec![],
            Node::Sin(x) | Node::Cos(x) | Node::Neg(x) => vec![x],
            Node::Add(x, y) | Node::Sub(x, y) | Node::Mul(x, y) | Node::Scaled(x, y) => vec![x, y],
        }
    }

    /// Marks every node that some root depends on (the roots included).
    pub fn live(&self, roots: &[NodeId]) -> Vec<bool> {
        let mut live = vec![false; self.len()];
        for &r in roots {
            live[r as usize] = true;
        }
        for id in (0..self.len()).rev() {
            if live[id] {
                for c in self.children(id as NodeId) {
                    live[c as usize] = true;
                }
            }
        }
        live
    }

    /// Evaluates every node for the given inputs (for tests and checks).
    pub fn eval(&self, inputs: &[f64]) -> Vec<f64> {
        let mut val: Vec<f64> = Vec::with_capacity(self.len());
        for node in &self.nodes {
            let v = match *node {
                Node::Const(bits) => f64::from_bits(bits),
                Node::Input(i) => inputs[i as usize],
                Node::Sin(x) => sin_cos(val[x as usize]).0,
                Node::Cos(x) => sin_cos(val[x as usize]).1,
                Node::Add(x, y) => val[x as usize] + val[y as usize],
                Node::Sub(x, y) => val[x as usize] - val[y as usize],
                Node::Mul(x, y) | Node::Scaled(x, y) => val[x as usize] * val[y as usize],
                Node::Neg(x) => -val[x as usize],
            };
            val.push(v);
        }
        val
    }
}

/// `a + sign·b` of two linear forms, equal atoms merged and zero coefficients dropped.
fn combine(a: Linear, b: Linear, sign: f64) -> Linear {
    let (a, b) = (a?, b?);
    let mut out: Vec<(NodeId, f64)> = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let take_a = j == b.len() || (i < a.len() && a[i].0 <= b[j].0);
        let take_b = i == a.len() || (j < b.len() && b[j].0 <= a[i].0);
        let (atom, c) = match (take_a, take_b) {
            (true, true) => (a[i].0, a[i].1 + sign * b[j].1),
            (true, false) => (a[i].0, a[i].1),
            _ => (b[j].0, sign * b[j].1),
        };
        i += usize::from(take_a);
        j += usize::from(take_b);
        if c != 0.0 {
            out.push((atom, c));
        }
    }
    (out.len() <= MAX_TERMS).then_some(out)
}

thread_local! {
    static CURRENT: RefCell<Option<Graph>> = const { RefCell::new(None) };
}

/// Runs `f` with a fresh graph installed for [`Sym`] arithmetic and returns the graph.
pub fn trace<R>(f: impl FnOnce() -> R) -> (Graph, R) {
    CURRENT.with(|g| {
        let previous = g.borrow_mut().replace(Graph::new());
        assert!(previous.is_none(), "nested symbolic traces are not supported");
    });
    let result = f();
    let graph = CURRENT.with(|g| g.borrow_mut().take()).expect("trace graph vanished");
    (graph, result)
}

/// Applies `f` to the current thread's graph (the one [`trace`] installed).
pub fn with_graph<R>(f: impl FnOnce(&mut Graph) -> R) -> R {
    CURRENT.with(|g| f(g.borrow_mut().as_mut().expect("symbolic arithmetic outside `expr::trace`")))
}

/// A symbolic scalar: a node of the current trace's graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sym(pub NodeId);

impl Sym {
    /// Runtime input number `i`.
    pub fn input(i: usize) -> Sym {
        Sym(with_graph(|g| g.input(u32::try_from(i).expect("input index exceeds u32"))))
    }
}

impl Add for Sym {
    type Output = Sym;
    fn add(self, o: Sym) -> Sym {
        Sym(with_graph(|g| g.add(self.0, o.0)))
    }
}

impl Sub for Sym {
    type Output = Sym;
    fn sub(self, o: Sym) -> Sym {
        Sym(with_graph(|g| g.sub(self.0, o.0)))
    }
}

impl Mul for Sym {
    type Output = Sym;
    fn mul(self, o: Sym) -> Sym {
        Sym(with_graph(|g| g.mul(self.0, o.0)))
    }
}

impl Neg for Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        Sym(with_graph(|g| g.neg(self.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph() -> (Graph, NodeId, NodeId) {
        let mut g = Graph::new();
        let x = g.input(0);
        let y = g.input(1);
        (g, x, y)
    }

    #[test]
    fn hash_consing_shares_identical_expressions() {
        let (mut g, x, y) = graph();
        let a = g.mul(x, y);
        let s1 = g.add(a, x);
        let before = g.len();
        let b = g.mul(y, x); // commuted
        let s2 = g.add(x, b);
        assert_eq!((a, s1), (b, s2));
        assert_eq!(g.len(), before, "rebuilding the same expression must add no node");
        let c1 = g.constant(2.5);
        assert_eq!(c1, g.constant(2.5));
        assert_eq!(g.constant(0.0), g.constant(-0.0));
    }

    #[test]
    fn identities_fold() {
        let (mut g, x, y) = graph();
        let zero = g.constant(0.0);
        let one = g.constant(1.0);
        let m1 = g.constant(-1.0);
        assert_eq!(g.mul(x, zero), zero);
        assert_eq!(g.mul(zero, x), zero);
        assert_eq!(g.mul(x, one), x);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.add(zero, x), x);
        assert_eq!(g.sub(x, zero), x);
        assert_eq!(g.sub(x, x), zero);
        let nx = g.neg(x);
        assert_eq!(g.neg(nx), x);
        assert_eq!(g.mul(m1, x), nx);
        assert_eq!(g.sub(zero, x), nx);
        assert_eq!(g.add(y, nx), g.sub(y, x));
        let nxy = g.mul(nx, y);
        let xy = g.mul(x, y);
        assert_eq!(nxy, g.neg(xy), "negation moves out of products");
        let ny = g.neg(y);
        let nn = g.mul(nx, ny);
        assert_eq!(nn, xy);
    }

    #[test]
    fn constants_fold_and_products_of_constants_combine() {
        let (mut g, x, _) = graph();
        let (c2, c3) = (g.constant(2.0), g.constant(3.0));
        assert_eq!(g.add(c2, c3), g.constant(5.0));
        assert_eq!(g.mul(c2, c3), g.constant(6.0));
        let c3x = g.mul(c3, x);
        let c2c3x = g.mul(c2, c3x);
        let c6 = g.constant(6.0);
        assert_eq!(c2c3x, g.mul(c6, x), "c1·(c2·x) = (c1c2)·x");
        let xc3 = g.mul(x, c3);
        assert_eq!(xc3, c3x, "constant goes first");
        let neg = g.constant(-0.5);
        let sum = g.add(x, neg);
        let c05 = g.constant(0.5);
        assert_eq!(g.node(sum), Node::Sub(x, c05), "x + (−c) is x − c");
        let half = g.constant(0.5);
        let hx = g.mul(half, x);
        let nhx = g.mul(neg, x);
        assert_eq!(g.neg(hx), nhx, "−(c·x) = (−c)·x");
        let (y, minus_half_x) = (g.input(1), g.mul(neg, x));
        let half_x = g.mul(half, x);
        assert_eq!(g.add(y, minus_half_x), g.sub(y, half_x), "y + (−c)·x = y − c·x");
        assert_eq!(g.sub(y, minus_half_x), g.add(y, half_x), "y − (−c)·x = y + c·x");
    }

    #[test]
    fn opposite_terms_cancel_across_sums() {
        let (mut g, a, b) = graph();
        // Computed atoms (products of inputs with a shared factor would be factored).
        let (x, y, z) = (g.sin(a), g.sin(b), g.input(2));
        let (xy, yx) = (g.mul(x, y), g.mul(y, x));
        let (d1, d2) = (g.sub(xy, z), g.sub(z, yx));
        assert_eq!(g.add(d1, d2), g.constant(0.0), "(xy − z) + (z − yx) = 0");
        let xz = g.mul(x, z);
        let (s1, s2) = (g.add(xy, xz), g.sub(xy, z));
        let r = g.sub(s1, s2);
        let expected = g.add(xz, z);
        assert_eq!(r, expected, "(xy + xz) − (xy − z) = xz + z");
        let half = g.constant(0.5);
        let (hx, hx2) = (g.mul(half, x), g.mul(half, x));
        let sum = g.add(hx, hx2);
        let v = g.eval(&[0.5, 0.0, 0.0]);
        assert_eq!(v[sum as usize], 0.5_f64.sin(), "½x + ½x = x");
    }

    #[test]
    fn sine_squared_plus_cosine_squared_is_one() {
        use crate::scalar::Scalar;
        let (graph, (plain, scaled, mixed, other)) = trace(|| {
            let (x, y) = (Sym::input(0), Sym::input(1));
            let theta = x + Sym::constant(0.3);
            let (s, c) = (theta.sin(), theta.cos());
            let k = Sym::constant(0.4318);
            let plain = s * s + c * c;
            let scaled = k * (s * s) + (k * c) * c;
            let mixed = (y - c * c * k) + (s * s * k + y * y) + Sym::constant(2.0) * (k * c * c);
            // Different angles or different weights are not the identity.
            let (s2, c2) = (x.sin(), y.cos());
            let other = s2 * s2 + c2 * c2 + (s * s + Sym::constant(2.0) * (c * c));
            (plain, scaled, mixed, other)
        });
        assert_eq!(graph.constant_value(plain.0), Some(1.0));
        assert_eq!(graph.constant_value(scaled.0), Some(0.4318));
        for (x, y) in [(0.7, -1.3), (-2.9, 0.25), (10.0, 3.5)] {
            let v = graph.eval(&[x, y]);
            let (s, c) = (x + 0.3_f64).sin_cos();
            let want_mixed = y - c * c * 0.4318 + s * s * 0.4318 + y * y + 2.0 * 0.4318 * c * c;
            assert!((v[mixed.0 as usize] - want_mixed).abs() < 1e-12, "{} vs {want_mixed}", v[mixed.0 as usize]);
            let want_other = x.sin().powi(2) + y.cos().powi(2) + s * s + 2.0 * c * c;
            assert!((v[other.0 as usize] - want_other).abs() < 1e-12);
        }
        assert!(graph.constant_value(other.0).is_none());
    }

    #[test]
    fn a_constant_multiple_of_an_existing_sum_reuses_it() {
        let (mut g, a, b) = graph();
        let c = g.input(2);
        // Computed atoms (products of inputs with a shared factor would be factored).
        let (x, y, z) = (g.sin(a), g.sin(b), g.cos(c));
        let (xz, yz) = (g.mul(x, z), g.mul(y, z));
        let d = g.sub(yz, xz); // z·y − z·x, as v3_2 = v2_1·X3_00 − v2_0·X3_01 is
        let k = g.constant(0.15005);
        let (kx, ky) = (g.mul(k, xz), g.mul(k, yz));
        let kd = g.sub(ky, kx);
        assert_eq!(g.node(kd), Node::Mul(k, d), "0.15·zy − 0.15·zx is 0.15·(zy − zx)");
        let opposite = g.sub(xz, yz);
        assert_eq!(g.node(opposite), Node::Neg(d), "zx − zy is −(zy − zx)");
        let negated = g.neg(d);
        assert_eq!(negated, opposite, "and so is the negation of the node");
        let minus_k = g.constant(-2.5);
        let (mx, my) = (g.mul(minus_k, xz), g.mul(minus_k, yz));
        let nmx = g.neg(mx);
        let md = g.add(my, nmx);
        let factor = g.constant(-2.5);
        assert_eq!(g.node(md), Node::Mul(factor, d), "−2.5·zy + 2.5·zx is −2.5·(zy − zx)");
        // Another association of the same sum is the same node.
        let (xy, sum1) = (g.add(x, y), g.add(x, y));
        let s1 = g.add(xy, z);
        let yz_sum = g.add(y, z);
        let s2 = g.add(x, yz_sum);
        assert_eq!((xy, s1), (sum1, s2), "(x + y) + z is x + (y + z)");
        // Coefficients in another ratio are not a multiple.
        let c = g.constant(0.16);
        let other = g.mul(c, xz);
        let not_multiple = g.sub(ky, other);
        assert!(matches!(g.node(not_multiple), Node::Sub(..)), "{:?}", g.node(not_multiple));
        for inputs in [[0.7, -1.3, 2.2], [-2.9, 0.25, -0.6], [10.0, 3.5, 1e-3]] {
            let v = g.eval(&inputs);
            let [x, y, z] = [inputs[0].sin(), inputs[1].sin(), inputs[2].cos()];
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * (1.0 + b.abs());
            assert!(close(v[kd as usize], 0.15005 * (z * y) - 0.15005 * (z * x)));
            assert!(close(v[opposite as usize], z * x - z * y));
            assert!(close(v[md as usize], -2.5 * (z * y) + 2.5 * (z * x)));
            assert!(close(v[s2 as usize], x + (y + z)));
            assert!(close(v[not_multiple as usize], 0.15005 * (z * y) - 0.16 * (z * x)));
        }
    }

    #[test]
    fn products_of_inputs_with_a_shared_factor_are_factored() {
        let (mut g, a2, a3) = graph();
        let (a1, q) = (g.input(2), g.input(3));
        let f = g.sin(q); // a computed value, as a regressor column's component is
        let h = g.cos(q);
        let (p2, p3, p1) = (g.mul(a2, f), g.mul(a3, f), g.mul(a1, h));
        let s = g.add(p1, p2);
        let local = g.sub(s, p3); // a1·h + a2·f − a3·f
        let d = g.sub(a2, a3);
        let df = g.mul(d, f);
        assert!(g.live(&[local])[df as usize], "{:?}", g.node(local));
        assert!(!g.live(&[local])[p2 as usize] && !g.live(&[local])[p3 as usize]);
        let k = g.constant(2.5);
        let (kp2, kp3) = (g.mul(k, p2), g.mul(k, p3));
        let scaled = g.add(kp2, kp3); // 2.5·a2·f + 2.5·a3·f = 2.5·(a2 + a3)·f
        // Inputs of different groups are not factored together.
        g.set_input_groups(vec![1, 2]);
        let (b2, b3) = (g.mul(a2, h), g.mul(a3, h));
        let apart = g.sub(b2, b3);
        assert_eq!(g.node(apart), Node::Sub(b2, b3), "a2·h − a3·h with a2, a3 in groups 1 and 2");
        // Computed factors keep their products: they are shared elsewhere in the law.
        let (fh, hh) = (g.mul(f, h), g.mul(h, h));
        let computed = g.add(fh, hh);
        assert_eq!(g.node(computed), Node::Add(fh.min(hh), fh.max(hh)));
        for inputs in [[0.7, -1.3, 2.2, 0.4], [-2.9, 0.25, -0.6, 3.0], [10.0, 3.5, 1e-3, -1.1]] {
            let v = g.eval(&inputs);
            let [a2, a3, a1, q] = inputs;
            let (f, h) = (q.sin(), q.cos());
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * (1.0 + b.abs());
            assert!(close(v[local as usize], a1 * h + a2 * f - a3 * f));
            assert!(close(v[scaled as usize], 2.5 * a2 * f + 2.5 * a3 * f));
        }
    }

    #[test]
    fn a_scaled_atom_keeps_its_constant_out_of_products() {
        let (mut g, x, y) = graph();
        let half = g.constant(0.5);
        // A plain constant multiple is pulled to the front of the product: 0.5·(x·y).
        let plain = g.mul(half, x);
        let p = g.mul(plain, y);
        assert!(matches!(g.node(p), Node::Mul(c, _) if c == half), "{:?}", g.node(p));
        // A scaled atom is not: (½x)·y stays one product of two atoms, and it is shared.
        let x_half = g.scaled(0.5, x);
        assert_eq!(g.node(x_half), Node::Scaled(half, x));
        assert_eq!(g.scaled(0.5, x), x_half, "hash-consed");
        let q = g.mul(x_half, y);
        assert_eq!(g.node(q), Node::Mul(x_half.min(y), x_half.max(y)));
        assert_eq!(g.eval(&[3.0, 5.0])[q as usize], 7.5);
        // Trivial scales fold as products do.
        assert_eq!(g.scaled(1.0, x), x);
        let zero = g.scaled(0.0, x);
        assert_eq!(g.constant_value(zero), Some(0.0));
    }

    #[test]
    fn trig_of_dh_constants_is_exact() {
        let mut g = Graph::new();
        let half_pi = g.constant(std::f64::consts::FRAC_PI_2);
        let (c, s) = (g.cos(half_pi), g.sin(half_pi));
        assert_eq!((g.constant_value(c), g.constant_value(s)), (Some(0.0), Some(1.0)));
        let minus_half_pi = g.constant(-std::f64::consts::FRAC_PI_2);
        let s = g.sin(minus_half_pi);
        assert_eq!(g.constant_value(s), Some(-1.0));
        let pi = g.constant(std::f64::consts::PI);
        let s = g.sin(pi);
        assert_eq!(g.constant_value(s), Some(0.0));
        let q = g.input(0);
        let (s1, s2) = (g.sin(q), g.sin(q));
        assert_eq!(s1, s2, "sin q is one leaf");
    }

    #[test]
    fn eval_matches_direct_arithmetic() {
        let (graph, (r, e)) = trace(|| {
            let (x, y) = (Sym::input(0), Sym::input(1));
            let r = (x * y - x) * (y + x) + -(x * x);
            let e = y - y;
            (r, e)
        });
        let (x, y) = (0.7_f64, -1.3_f64);
        let v = graph.eval(&[x, y]);
        assert_eq!(v[r.0 as usize], (x * y - x) * (y + x) - x * x);
        assert_eq!(graph.constant_value(e.0), Some(0.0));
    }

    #[test]
    fn live_marks_only_dependencies() {
        let (mut g, x, y) = graph();
        let used = g.mul(x, y);
        let unused = g.add(x, y);
        let live = g.live(&[used]);
        assert!(live[used as usize] && live[x as usize] && live[y as usize]);
        assert!(!live[unused as usize]);
    }
}
