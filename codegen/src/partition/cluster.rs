//! Cutting a weighted DAG into a given number of tasks whose task graph has a short critical
//! path: the algorithm behind [`super::Partition`], on any DAG (it knows nothing of the law).
//!
//! A *clustering* puts every node in one task; the *task graph* (quotient) has an edge `A → B`
//! when a node of `B` reads a node of `A`, and every task runs as a whole, so its critical path
//! is the longest path of task costs. The clustering must keep the task graph acyclic (every
//! task *convex*). Scalars moved are the distinct `(node, reading task)` pairs across tasks.
//!
//! Two phases, in the manner of multilevel acyclic DAG partitioning (Herrmann, Özkaya, Uçar,
//! Kaya & Çatalyürek, SIAM J. Sci. Comput. 41(4), 2019: acyclic coarsening by merging
//! neighbours, then refinement that moves vertices while the quotient stays acyclic), with the
//! critical path as the objective instead of the edge cut:
//!
//! 1. **Coarsening: edge zeroing under a path bound** (Sarkar's edge zeroing, the idea DSC of
//!    Yang & Gerasoulis refines, with the longest path through the merged task in place of a
//!    communication model). From one task per node, merge two tasks that are joined by an edge
//!    or read common values, if the merge keeps the task graph acyclic (no second path between
//!    them, found by a search pruned by top levels) and the longest path through the merged
//!    task within the bound `B`, best merge first. `B` starts at the DAG's own critical path and
//!    rises, only when no merge fits, to the smallest path a merge would make: the critical path
//!    grows as slowly as the greedy order allows. Merges are also kept within twice the average
//!    task cost (raised by an eighth when nothing else is left). Stop at the asked task count.
//! 2. **Refinement** (Kernighan–Lin / Fiduccia–Mattheyses style local search): move a node, or a
//!    node with the operands only it uses, to a task it reads from or feeds, when the result is
//!    acyclic, within the size cap, and better in (critical path, sum over tasks of the longest
//!    path through each, scalars moved); repeat while a pass improves, at most 12 passes (later
//!    ones moved the presets' critical paths by one operation at most).
//!
//! Three greedy orders are refined and the best result (critical path, then scalars moved) is
//! kept: most scalars saved first, most scalars saved per unit of cost, smallest merge first.
//! Everything is deterministic: ties break on node numbers, never on hash order.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};

/// A DAG in topological order: every predecessor of node `i` is smaller than `i`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Dag {
    /// Cost of each node.
    pub cost: Vec<u64>,
    /// Predecessors of each node (the nodes whose values it reads), each smaller than the node.
    pub preds: Vec<Vec<usize>>,
}

impl Dag {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.cost.len()
    }

    /// Whether the DAG has no node.
    pub fn is_empty(&self) -> bool {
        self.cost.is_empty()
    }

    /// Total cost.
    pub fn total(&self) -> u64 {
        self.cost.iter().sum()
    }

    /// Longest path (sum of node costs): the critical path at the finest grain.
    pub fn critical_path(&self) -> u64 {
        let mut finish = vec![0u64; self.len()];
        for i in 0..self.len() {
            finish[i] = self.preds[i].iter().map(|&p| finish[p]).max().unwrap_or(0) + self.cost[i];
        }
        finish.into_iter().max().unwrap_or(0)
    }
}

/// What the search judges a clustering by, best first: critical path, the sum over tasks of
/// the longest path through each (which rewards shortening near-critical paths too), scalars
/// moved.
type Score = (u64, u64, u64);

/// The task of each node, tasks numbered `0..k` in order of their first node, with
/// `k = tasks.clamp(1, dag.len())` (no task for an empty DAG).
pub fn cut(dag: &Dag, tasks: usize) -> Vec<usize> {
    let n = dag.len();
    if n == 0 {
        return Vec::new();
    }
    let target = tasks.clamp(1, n);
    let biggest = dag.cost.iter().copied().max().unwrap_or(0);
    let cap = (2 * dag.total()).div_ceil(target as u64).max(biggest);
    let mut best: Option<((u64, u64), Vec<usize>)> = None;
    for order in [Order::Saved, Order::SavedPerCost, Order::Smallest] {
        let mut coarse = Coarsening::new(dag);
        coarse.run(target, cap, order);
        let mut refine = Refinement::new(dag, coarse.owner);
        let cap = refine.cost.iter().copied().max().unwrap_or(0).max(cap);
        let score = refine.run(cap);
        let key = (score.0, score.2);
        if best.as_ref().is_none_or(|(b, _)| key < *b) {
            best = Some((key, refine.of));
        }
    }
    let owner = best.map(|b| b.1).unwrap_or_default();
    let mut id = vec![usize::MAX; n];
    let mut next = 0;
    owner
        .iter()
        .map(|&c| {
            if id[c] == usize::MAX {
                id[c] = next;
                next += 1;
            }
            id[c]
        })
        .collect()
}

/// Most refinement passes.
const PASSES: usize = 12;

/// Which merge the coarsening takes first among those within the bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Order {
    /// Most scalars saved (the edge's volume plus the values both tasks read), then smallest.
    Saved,
    /// Most scalars saved per unit of merged cost.
    SavedPerCost,
    /// Smallest merged cost, then most scalars saved.
    Smallest,
}

/// Heap key of a merge: larger is taken first.
type Key = (u64, Reverse<u64>, Reverse<usize>, Reverse<usize>);

/// The coarsening phase's state: clusters of nodes with the task graph between them.
struct Coarsening {
    owner: Vec<usize>,
    members: Vec<Vec<usize>>,
    cost: Vec<u64>,
    alive: Vec<bool>,
    /// Bumped whenever a cluster changes, so stale heap entries can be told apart.
    stamp: Vec<u32>,
    /// Nodes of other clusters each cluster reads, ascending.
    reads: Vec<Vec<usize>>,
    /// Clusters reading each node, other than its own.
    readers: Vec<Vec<usize>>,
    /// Task-graph edges with the scalars they carry.
    succ: Vec<BTreeMap<usize, u32>>,
    pred: Vec<BTreeMap<usize, u32>>,
    /// Longest path before each cluster starts, and from its start to the end.
    top: Vec<u64>,
    bottom: Vec<u64>,
    count: usize,
    /// Visit marks of the path search.
    seen: Vec<u32>,
    mark: u32,
}

impl Coarsening {
    fn new(dag: &Dag) -> Coarsening {
        let n = dag.len();
        let mut reads: Vec<Vec<usize>> = dag.preds.clone();
        let mut readers = vec![Vec::new(); n];
        let mut succ = vec![BTreeMap::new(); n];
        let mut pred = vec![BTreeMap::new(); n];
        for (i, r) in reads.iter_mut().enumerate() {
            r.sort_unstable();
            r.dedup();
            for &p in r.iter() {
                readers[p].push(i);
                succ[p].insert(i, 1);
                pred[i].insert(p, 1);
            }
        }
        let mut top = vec![0u64; n];
        for i in 0..n {
            top[i] = reads[i].iter().map(|&p| top[p] + dag.cost[p]).max().unwrap_or(0);
        }
        let mut bottom = dag.cost.clone();
        for i in (0..n).rev() {
            for &p in &reads[i] {
                bottom[p] = bottom[p].max(bottom[i] + dag.cost[p]);
            }
        }
        Coarsening {
            owner: (0..n).collect(),
            members: (0..n).map(|i| vec![i]).collect(),
            cost: dag.cost.clone(),
            alive: vec![true; n],
            stamp: vec![0; n],
            reads,
            readers,
            succ,
            pred,
            top,
            bottom,
            count: n,
            seen: vec![0; n],
            mark: 0,
        }
    }

    fn critical_path(&self) -> u64 {
        (0..self.alive.len()).filter(|&c| self.alive[c]).map(|c| self.top[c] + self.bottom[c]).max().unwrap_or(0)
    }

    /// Scalars a merge of `a` and `b` saves: the edge between them and the values both read.
    fn saved(&self, a: usize, b: usize) -> u64 {
        let edge = self.succ[a].get(&b).or_else(|| self.succ[b].get(&a)).copied().unwrap_or(0) as u64;
        let (x, y) = (&self.reads[a], &self.reads[b]);
        let (mut i, mut j, mut common) = (0, 0, 0);
        while i < x.len() && j < y.len() {
            match x[i].cmp(&y[j]) {
                std::cmp::Ordering::Less => i += 1,
                std::cmp::Ordering::Greater => j += 1,
                std::cmp::Ordering::Equal => {
                    common += 1;
                    i += 1;
                    j += 1;
                }
            }
        }
        edge + common
    }

    fn key(&self, a: usize, b: usize, order: Order) -> Key {
        let (saved, size) = (self.saved(a, b), self.cost[a] + self.cost[b]);
        let ids = (Reverse(a.min(b)), Reverse(a.max(b)));
        match order {
            Order::Saved => (saved, Reverse(size), ids.0, ids.1),
            Order::SavedPerCost => (saved * 1024 / size.max(1), Reverse(size), ids.0, ids.1),
            Order::Smallest => (u64::MAX - size, Reverse(u64::MAX - saved), ids.0, ids.1),
        }
    }

    /// The longest path through `a` and `b` merged. Valid merges have no path between the two
    /// through a third task, so the merged task's predecessors and successors keep their levels.
    fn path_through(&self, a: usize, b: usize) -> u64 {
        let outside = |c: &usize| *c != a && *c != b;
        let start = [a, b]
            .iter()
            .flat_map(|&c| self.pred[c].keys().filter(|c| outside(c)))
            .map(|&p| self.top[p] + self.cost[p])
            .max()
            .unwrap_or(0);
        let tail =
            [a, b].iter().flat_map(|&c| self.succ[c].keys().filter(|c| outside(c))).map(|&s| self.bottom[s]).max();
        start + self.cost[a] + self.cost[b] + tail.unwrap_or(0)
    }

    /// Whether a path through some third cluster leads from `a` to `b`. Levels grow strictly
    /// along edges of positive cost, so clusters that start after `b` cannot reach it.
    fn detour(&mut self, a: usize, b: usize) -> bool {
        self.mark += 1;
        let mut stack: Vec<usize> = self.succ[a].keys().copied().filter(|&s| s != b).collect();
        while let Some(x) = stack.pop() {
            if self.seen[x] == self.mark || self.top[x] > self.top[b] {
                continue;
            }
            self.seen[x] = self.mark;
            for &s in self.succ[x].keys() {
                if s == b {
                    return true;
                }
                stack.push(s);
            }
        }
        false
    }

    /// Clusters `c` could merge with: its neighbours in the task graph and the clusters that
    /// read a value `c` reads.
    fn partners(&self, c: usize) -> Vec<usize> {
        let mut out: Vec<usize> = self.pred[c].keys().chain(self.succ[c].keys()).copied().collect();
        for &n in &self.reads[c] {
            out.extend(self.readers[n].iter().copied());
        }
        out.sort_unstable();
        out.dedup();
        out.retain(|&d| d != c);
        out
    }

    /// Merges `a` and `b`; returns the surviving cluster.
    fn merge(&mut self, a: usize, b: usize) -> usize {
        let (w, x) = if self.members[a].len() >= self.members[b].len() { (a, b) } else { (b, a) };
        let moved = std::mem::take(&mut self.members[x]);
        for &n in &moved {
            self.owner[n] = w;
        }
        self.members[w].extend(moved);
        self.cost[w] += self.cost[x];
        let mut reads: Vec<usize> = std::mem::take(&mut self.reads[w]);
        reads.extend(std::mem::take(&mut self.reads[x]));
        reads.sort_unstable();
        reads.dedup();
        for &n in &reads {
            let r = &mut self.readers[n];
            r.retain(|&c| c != x && c != w);
            if self.owner[n] != w {
                r.push(w);
            }
        }
        reads.retain(|&n| self.owner[n] != w);
        let old_preds: Vec<usize> = self.pred[w].keys().chain(self.pred[x].keys()).copied().collect();
        for p in old_preds {
            self.succ[p].remove(&w);
            self.succ[p].remove(&x);
        }
        let mut pred: BTreeMap<usize, u32> = BTreeMap::new();
        for &n in &reads {
            *pred.entry(self.owner[n]).or_default() += 1;
        }
        for (&p, &v) in &pred {
            self.succ[p].insert(w, v);
        }
        self.reads[w] = reads;
        self.pred[w] = pred;
        self.pred[x].clear();
        let mut succ = std::mem::take(&mut self.succ[w]);
        for (s, v) in std::mem::take(&mut self.succ[x]) {
            *succ.entry(s).or_default() += v;
        }
        succ.remove(&w);
        succ.remove(&x);
        for (&s, &v) in &succ {
            self.pred[s].remove(&x);
            self.pred[s].insert(w, v);
        }
        self.succ[w] = succ;
        self.alive[x] = false;
        self.stamp[w] += 1;
        self.stamp[x] += 1;
        self.count -= 1;
        self.relevel(w);
        w
    }

    /// Updates the levels after a merge into `w`. Paths only grow, so relaxing forward from `w`
    /// (top levels) and backward (bottom levels) is exact.
    fn relevel(&mut self, w: usize) {
        self.top[w] = self.pred[w].keys().map(|&p| self.top[p] + self.cost[p]).max().unwrap_or(0);
        self.bottom[w] = self.succ[w].keys().map(|&s| self.bottom[s]).max().unwrap_or(0) + self.cost[w];
        let mut stack = vec![w];
        while let Some(c) = stack.pop() {
            let finish = self.top[c] + self.cost[c];
            for &s in self.succ[c].keys() {
                if self.top[s] < finish {
                    self.top[s] = finish;
                    stack.push(s);
                }
            }
        }
        stack.push(w);
        while let Some(c) = stack.pop() {
            let tail = self.bottom[c];
            for &p in self.pred[c].keys() {
                if self.bottom[p] < tail + self.cost[p] {
                    self.bottom[p] = tail + self.cost[p];
                    stack.push(p);
                }
            }
        }
    }

    /// Merges until `target` clusters remain (see the module documentation).
    fn run(&mut self, target: usize, cap: u64, order: Order) {
        let n = self.alive.len();
        let mut bound = self.critical_path();
        let mut cap = cap;
        // Merges within the bound, best first; those beyond it by the path they would make
        // (a lower bound: paths only grow); those over the size cap until it rises.
        type Entry = (usize, usize, u32, u32);
        let mut ready: BinaryHeap<(Key, Entry)> = BinaryHeap::new();
        let mut deferred: BinaryHeap<(Reverse<u64>, Entry)> = BinaryHeap::new();
        let mut oversized: Vec<(usize, usize)> = Vec::new();
        for c in 0..n {
            for d in self.partners(c) {
                if c < d {
                    deferred.push((Reverse(0), (c, d, 0, 0)));
                }
            }
        }
        while self.count > target {
            let Some((_, (a, b, sa, sb))) = ready.pop() else {
                // Nothing fits: raise the bound to the smallest path among the deferred merges
                // and release every merge within it, or else raise the size cap.
                let mut raised = false;
                while let Some(&(Reverse(path), (a, b, sa, sb))) = deferred.peek() {
                    if raised && path > bound {
                        break;
                    }
                    deferred.pop();
                    if !self.alive[a] || !self.alive[b] || self.stamp[a] != sa || self.stamp[b] != sb {
                        continue;
                    }
                    if self.cost[a] + self.cost[b] > cap {
                        oversized.push((a, b));
                        continue;
                    }
                    let now = self.path_through(a, b);
                    if now > path {
                        deferred.push((Reverse(now), (a, b, sa, sb)));
                        continue;
                    }
                    bound = bound.max(now);
                    raised = true;
                    ready.push((self.key(a, b, order), (a, b, sa, sb)));
                }
                if !raised {
                    if oversized.is_empty() {
                        break;
                    }
                    cap += cap / 8 + 1;
                    for (a, b) in oversized.drain(..) {
                        if self.alive[a] && self.alive[b] {
                            deferred.push((Reverse(0), (a, b, self.stamp[a], self.stamp[b])));
                        }
                    }
                }
                continue;
            };
            if !self.alive[a] || !self.alive[b] || self.stamp[a] != sa || self.stamp[b] != sb {
                continue;
            }
            if self.cost[a] + self.cost[b] > cap {
                oversized.push((a, b));
                continue;
            }
            let path = self.path_through(a, b);
            if path > bound {
                deferred.push((Reverse(path), (a, b, sa, sb)));
                continue;
            }
            if self.detour(a, b) || self.detour(b, a) {
                continue; // for good: a path, once there, stays
            }
            let w = self.merge(a, b);
            for d in self.partners(w) {
                let (a, b) = (w.min(d), w.max(d));
                let entry = (a, b, self.stamp[a], self.stamp[b]);
                if self.cost[a] + self.cost[b] > cap {
                    oversized.push((a, b));
                } else {
                    let path = self.path_through(a, b);
                    if path <= bound {
                        ready.push((self.key(a, b, order), entry));
                    } else {
                        deferred.push((Reverse(path), entry));
                    }
                }
            }
        }
        // Clusters with nothing in common (separate components): merge neighbours in a
        // topological order, which never closes a cycle, cheapest path first.
        while self.count > target {
            let order = self.topological_order();
            let (a, b) = order
                .windows(2)
                .map(|w| (w[0], w[1]))
                .min_by_key(|&(a, b)| (self.path_through(a, b), a, b))
                .expect("more than one cluster");
            self.merge(a, b);
        }
    }

    fn topological_order(&self) -> Vec<usize> {
        let n = self.alive.len();
        let mut missing: Vec<usize> = (0..n).map(|c| self.pred[c].len()).collect();
        let mut ready: std::collections::BTreeSet<(u64, usize)> =
            (0..n).filter(|&c| self.alive[c] && missing[c] == 0).map(|c| (self.top[c], c)).collect();
        let mut order = Vec::with_capacity(self.count);
        while let Some((_, c)) = ready.pop_first() {
            order.push(c);
            for &s in self.succ[c].keys() {
                missing[s] -= 1;
                if missing[s] == 0 {
                    ready.insert((self.top[s], s));
                }
            }
        }
        order
    }
}

/// The refinement phase's state: an assignment of nodes to `k` tasks with the task graph's edge
/// counts, updated as single nodes move.
struct Refinement<'a> {
    dag: &'a Dag,
    succs: Vec<Vec<usize>>,
    of: Vec<usize>,
    cost: Vec<u64>,
    size: Vec<usize>,
    /// `out[p]`: `(c, n)` for the `n` node-level edges from task `p` into task `c ≠ p`.
    out: Vec<Vec<(usize, u32)>>,
    /// Per node: the tasks reading it and how many of their nodes do.
    readers: Vec<Vec<(usize, u32)>>,
    /// Distinct `(node, reading task)` pairs across tasks.
    volume: u64,
    // Scratch space of `score`, and the marks of `private_cone`.
    order: Vec<usize>,
    missing: Vec<usize>,
    top: Vec<u64>,
    bottom: Vec<u64>,
    in_cone: Vec<u32>,
    mark: u32,
}

impl<'a> Refinement<'a> {
    fn new(dag: &'a Dag, of: Vec<usize>) -> Refinement<'a> {
        let n = dag.len();
        let k = of.iter().copied().max().map_or(0, |m| m + 1);
        let mut succs = vec![Vec::new(); n];
        for (i, ps) in dag.preds.iter().enumerate() {
            for &p in ps {
                succs[p].push(i);
            }
        }
        for s in &mut succs {
            s.sort_unstable();
            s.dedup();
        }
        let mut r = Refinement {
            dag,
            succs,
            cost: vec![0; k],
            size: vec![0; k],
            out: vec![Vec::new(); k],
            readers: vec![Vec::new(); n],
            volume: 0,
            order: Vec::with_capacity(k),
            missing: vec![0; k],
            top: vec![0; k],
            bottom: vec![0; k],
            in_cone: vec![0; n],
            mark: 0,
            of,
        };
        for i in 0..n {
            r.cost[r.of[i]] += dag.cost[i];
            r.size[r.of[i]] += 1;
        }
        for i in 0..n {
            for j in 0..dag.preds[i].len() {
                r.read(dag.preds[i][j], r.of[i], 1);
            }
        }
        r
    }

    /// Counts `d` more (or fewer) reads of node `p` by task `c`.
    fn read(&mut self, p: usize, c: usize, d: i64) {
        let list = &mut self.readers[p];
        let before = list.iter().find(|&&(x, _)| x == c).map_or(0, |&(_, n)| n);
        bump(list, c, d);
        let owner = self.of[p];
        if owner != c {
            let after = (before as i64 + d) as u32;
            if before == 0 && after > 0 {
                self.volume += 1;
            } else if before > 0 && after == 0 {
                self.volume -= 1;
            }
            bump(&mut self.out[owner], c, d);
        }
    }

    /// Moves node `u` to task `to`.
    fn shift(&mut self, u: usize, to: usize) {
        let from = self.of[u];
        for i in 0..self.dag.preds[u].len() {
            self.read(self.dag.preds[u][i], from, -1);
        }
        let readers = std::mem::take(&mut self.readers[u]);
        for &(c, n) in &readers {
            if c != from {
                self.volume -= 1;
                bump(&mut self.out[from], c, -(n as i64));
            }
        }
        self.cost[from] -= self.dag.cost[u];
        self.size[from] -= 1;
        self.of[u] = to;
        self.cost[to] += self.dag.cost[u];
        self.size[to] += 1;
        for &(c, n) in &readers {
            if c != to {
                self.volume += 1;
                bump(&mut self.out[to], c, n as i64);
            }
        }
        self.readers[u] = readers;
        for i in 0..self.dag.preds[u].len() {
            self.read(self.dag.preds[u][i], to, 1);
        }
    }

    /// The score of the current assignment, or `None` if its task graph has a cycle or its
    /// critical path exceeds `limit` (then the rest of the score is not needed).
    fn score(&mut self, limit: u64) -> Option<Score> {
        let k = self.cost.len();
        self.order.clear();
        self.missing.iter_mut().for_each(|m| *m = 0);
        for p in 0..k {
            for &(c, _) in &self.out[p] {
                self.missing[c] += 1;
            }
        }
        self.order.extend((0..k).filter(|&c| self.missing[c] == 0));
        let mut i = 0;
        while i < self.order.len() {
            let c = self.order[i];
            i += 1;
            for &(s, _) in &self.out[c] {
                self.missing[s] -= 1;
                if self.missing[s] == 0 {
                    self.order.push(s);
                }
            }
        }
        if self.order.len() < k {
            return None;
        }
        self.top.iter_mut().for_each(|t| *t = 0);
        let mut cp = 0;
        for &c in &self.order {
            let finish = self.top[c] + self.cost[c];
            cp = cp.max(finish);
            for &(s, _) in &self.out[c] {
                self.top[s] = self.top[s].max(finish);
            }
        }
        if cp > limit {
            return None;
        }
        let mut through = 0;
        for &c in self.order.iter().rev() {
            self.bottom[c] = self.out[c].iter().map(|&(s, _)| self.bottom[s]).max().unwrap_or(0) + self.cost[c];
            through += self.top[c] + self.bottom[c];
        }
        Some((cp, through, self.volume))
    }

    /// `u` and the nodes of its task that only `u`'s operand tree uses.
    fn private_cone(&mut self, u: usize) -> Vec<usize> {
        let c = self.of[u];
        self.mark += 1;
        let mark = self.mark;
        self.in_cone[u] = mark;
        let mut group = vec![u];
        let mut i = 0;
        while i < group.len() {
            let x = group[i];
            i += 1;
            for &p in &self.dag.preds[x] {
                if self.of[p] == c && self.in_cone[p] != mark && self.succs[p].iter().all(|&s| self.in_cone[s] == mark)
                {
                    self.in_cone[p] = mark;
                    group.push(p);
                }
            }
        }
        group
    }

    /// Local search (see the module documentation); returns the final score.
    fn run(&mut self, cap: u64) -> Score {
        let mut best = self.score(u64::MAX).expect("the coarsening keeps the task graph acyclic");
        let k = self.cost.len();
        // Moves out of tasks far from the critical path are tried only when they save scalars.
        let window = self.dag.total() / k.max(1) as u64;
        let mut path: Vec<u64> = (0..k).map(|c| self.top[c] + self.bottom[c]).collect();
        // A pass costs about one score per boundary node; stop when one finds nothing.
        for _ in 0..PASSES {
            let mut improved = false;
            for u in 0..self.dag.len() {
                let from = self.of[u];
                let near = path[from] + window >= best.0;
                let cone = self.private_cone(u);
                let groups: Vec<Vec<usize>> = if cone.len() > 1 { vec![vec![u], cone] } else { vec![vec![u]] };
                let mut choice: Option<(Score, usize, usize)> = None;
                for (g, group) in groups.iter().enumerate() {
                    if self.size[from] == group.len() {
                        continue; // a task never empties: the count stays as asked
                    }
                    let weight: u64 = group.iter().map(|&x| self.dag.cost[x]).sum();
                    let mut targets: Vec<usize> = group
                        .iter()
                        .flat_map(|&x| self.dag.preds[x].iter().chain(&self.succs[x]))
                        .map(|&v| self.of[v])
                        .filter(|&c| c != from && self.cost[c] + weight <= cap)
                        .collect();
                    targets.sort_unstable();
                    targets.dedup();
                    for to in targets {
                        let volume = self.volume;
                        for &x in group {
                            self.shift(x, to);
                        }
                        if near || self.volume < volume {
                            let incumbent = choice.map_or(best, |c| c.0);
                            if let Some(s) = self.score(incumbent.0)
                                && s < incumbent
                            {
                                choice = Some((s, g, to));
                            }
                        }
                        for &x in group {
                            self.shift(x, from);
                        }
                    }
                }
                if let Some((_, g, to)) = choice {
                    for &x in &groups[g] {
                        self.shift(x, to);
                    }
                    best = self.score(u64::MAX).expect("the chosen move keeps the task graph acyclic");
                    for (c, p) in path.iter_mut().enumerate() {
                        *p = self.top[c] + self.bottom[c];
                    }
                    improved = true;
                }
            }
            if !improved {
                break;
            }
        }
        best
    }
}

/// Adds `d` to the count of `c` in a small list of counts, dropping it at zero.
fn bump(list: &mut Vec<(usize, u32)>, c: usize, d: i64) {
    match list.iter().position(|&(x, _)| x == c) {
        Some(i) => {
            let v = (list[i].1 as i64 + d) as u32;
            if v == 0 {
                list.swap_remove(i);
            } else {
                list[i].1 = v;
            }
        }
        None => list.push((c, d as u32)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64*: a small seeded generator, so the tests need no crate.
    struct Rng(u64);

    impl Rng {
        fn below(&mut self, n: usize) -> usize {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 33) as usize % n.max(1)
        }
    }

    /// A random DAG like a traced law: most operands are recent nodes, some are far back, a few
    /// nodes have no operand, costs are 1 with an occasional 8.
    fn random_dag(r: &mut Rng, n: usize) -> Dag {
        let mut dag = Dag::default();
        for i in 0..n {
            let arity = if i == 0 || r.below(12) == 0 { 0 } else { 1 + r.below(2) };
            let mut preds: Vec<usize> =
                (0..arity).map(|_| if r.below(4) == 0 { r.below(i) } else { i - 1 - r.below(i.min(12)) }).collect();
            preds.sort_unstable();
            preds.dedup();
            dag.preds.push(preds);
            dag.cost.push(if r.below(10) == 0 { 8 } else { 1 });
        }
        dag
    }

    /// The task graph of a clustering: critical path, or `None` if it has a cycle.
    fn quotient_critical_path(dag: &Dag, of: &[usize]) -> Option<u64> {
        let k = of.iter().copied().max().map_or(0, |m| m + 1);
        let mut cost = vec![0u64; k];
        let mut succ = vec![std::collections::BTreeSet::new(); k];
        let mut indegree = vec![0usize; k];
        for i in 0..dag.len() {
            cost[of[i]] += dag.cost[i];
            for &p in &dag.preds[i] {
                if of[p] != of[i] && succ[of[p]].insert(of[i]) {
                    indegree[of[i]] += 1;
                }
            }
        }
        let mut ready: Vec<usize> = (0..k).filter(|&c| indegree[c] == 0).collect();
        let mut top = vec![0u64; k];
        let (mut done, mut cp) = (0, 0);
        while let Some(c) = ready.pop() {
            done += 1;
            cp = cp.max(top[c] + cost[c]);
            for &s in &succ[c] {
                top[s] = top[s].max(top[c] + cost[c]);
                indegree[s] -= 1;
                if indegree[s] == 0 {
                    ready.push(s);
                }
            }
        }
        (done == k).then_some(cp)
    }

    /// Contiguous runs of the topological order, of about equal cost: a naive cut to beat.
    fn runs(dag: &Dag, k: usize) -> Vec<usize> {
        let per = dag.total().div_ceil(k as u64);
        let (mut t, mut have) = (0, 0);
        (0..dag.len())
            .map(|i| {
                let left = dag.len() - i;
                if (have >= per && t + 1 < k) || left + t < k {
                    t += 1;
                    have = 0;
                }
                have += dag.cost[i];
                t
            })
            .collect()
    }

    #[test]
    fn a_chain_and_two_branches() {
        // 0 → 1 → 2 → 3 with 4 and 5 hanging off 0, joining at 3.
        let dag =
            Dag { cost: vec![1, 5, 5, 1, 5, 5], preds: vec![vec![], vec![0], vec![1], vec![2, 5], vec![0], vec![4]] };
        assert_eq!(dag.critical_path(), 12);
        // With four tasks the branches run side by side: the critical path stays 12.
        let of = cut(&dag, 4);
        assert_eq!(of.iter().max(), Some(&3));
        assert_ne!(of[1], of[4], "the two branches stay apart");
        assert_eq!(quotient_critical_path(&dag, &of), Some(12));
        // With three, the start or the end must join a branch, and the branches stay apart.
        let of = cut(&dag, 3);
        assert_ne!(of[1], of[4], "the two branches stay apart");
        assert_eq!(quotient_critical_path(&dag, &of), Some(22));
        assert_eq!(cut(&dag, 1), vec![0; 6]);
        assert_eq!(cut(&dag, 99), (0..6).collect::<Vec<_>>());
        assert!(cut(&Dag::default(), 4).is_empty());
    }

    #[test]
    fn random_dags() {
        let mut r = Rng(0x9e37_79b9_7f4a_7c15);
        for case in 0..60 {
            let n = 2 + r.below(if case < 50 { 120 } else { 600 });
            let dag = random_dag(&mut r, n);
            let k = 1 + r.below(n.min(70));
            let of = cut(&dag, k);
            let what = format!("case {case}: {n} nodes, {k} tasks");
            assert_eq!(of.len(), n, "{what}: every node in a task");
            assert_eq!(of.iter().copied().max(), Some(k - 1), "{what}: task count");
            let mut seen = vec![false; k];
            for (i, &t) in of.iter().enumerate() {
                assert!(seen[t] || of[..i].iter().all(|&u| u < t), "{what}: tasks numbered by first node");
                seen[t] = true;
            }
            let cp = quotient_critical_path(&dag, &of).unwrap_or_else(|| panic!("{what}: the task graph has a cycle"));
            assert!(cp >= dag.critical_path(), "{what}");
            let naive = quotient_critical_path(&dag, &runs(&dag, k)).expect("runs of a topological order");
            assert!(cp <= naive, "{what}: critical path {cp} above the naive cut's {naive}");
            // Determinism: the generated code depends on it.
            assert_eq!(cut(&dag, k), of, "{what}: the same cut twice");
        }
    }
}
