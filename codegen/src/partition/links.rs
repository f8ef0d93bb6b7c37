//! The whole-link cut: three or four tasks per segment of the chain, so that a schedule can
//! give each worker a contiguous range of it and nothing but the two chains crosses between
//! workers.
//!
//! A segment is one link, or for chains longer than [`MAX_SEGMENTS`] links a run of
//! `⌈n / MAX_SEGMENTS⌉` consecutive links ([`segments`]): each task is then straight-line code
//! over its links, and values that pass from one link to the next inside a segment stay in
//! registers instead of going through the arena (and one task call, with its dispatch, covers
//! several links). Tasks are named `up_k` for a one-link segment, `up_a-b` for links `a..=b`.
//!
//! Per link `k`: `up_k` (the upward chain: `q̇_r,k`, `q̈_r,k`, `s_k`, `X_k`, `v_k`, `w_k`,
//! `w'_k`, `ē_k`), `cols_k` (the regressor columns `f_k^i`, the updates `ȧ_k^i` and every part
//! of `F_k` and `τ_k` that does not depend on the force coming down from link `k + 1`: the local
//! sum `Σ_i f_k^i â_k^i` and `K_d,k s_k`) and `down_k` (the rest: `F_k = X_{k+1}ᵀ F_{k+1} + …`
//! and `τ_k`). On segments of [`TRIG_MIN_LINKS`] links or more, `trig_k` takes the sines and
//! cosines of the joint angles out of `up_k`: they read inputs only, so a helper computes its
//! links' before it waits for the upward chain, and what it does after the wait (on the
//! cycle's critical path) is shorter by them. Link `k`'s upward step and columns read only
//! inputs, angles and upward steps of links at or below `k`; its downward step reads its own
//! link's tasks and those of the links above. A segment's task holds these parts of each of
//! its links, and its `up` comes after its `trig`. So on a split after a segment ending at
//! link `j` the helper waits once for the `up` task that ends at `j` (which implies every
//! upward step and angle below it) and the caller once for the `down` task that starts at
//! `j + 1`; `codegen/tests/partition.rs` checks the edges.

use super::{Grain, Partition};
use crate::expr::{Node, NodeId};
use crate::kernel::SymbolicLaw;
use crate::law::Quantity;

/// The pass of a link's task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Pass {
    Up,
    Cols,
    Down,
}

/// Cuts `law` into `trig_k`, `up_k`, `cols_k` and `down_k` for every link, then joins each
/// pass's tasks of a segment into one (see the module documentation).
///
/// A value of `F_k` or `τ_k` that reads a higher link's estimates (the forces coming down)
/// goes to the highest link whose `F_k` or `τ_k` needs it (the downward chain runs from the
/// tip); one that reads link `k`'s estimates and none higher, with every such value under
/// it, is link `k`'s local term, in `cols_k`. Reading estimates, not the nodes of `F_{k+1}`,
/// decides: the DAG may spell `τ_2` from link 2's own terms, with no node of `F_2` left in it,
/// and so may a sum of `F_1` that reads it. Any other value goes to the lowest link
/// that needs it: to `trig_k` if it is a sine or cosine (or computes the angle of one), to
/// `cols_k` if only link `k`'s columns, updates or local force terms need it, else to `up_k`
/// (so `X_3`'s sine is `trig_2`'s when link 2's tasks read it first). Robots with twists of 0
/// or ±90° share values across links (a component of `w_5` can be one of `w_4`'s), and a value
/// link 4's columns share with link 5's upward chain is then computed by `up_4`, which link 5
/// waits for anyway, never by a task of link 5.
pub fn cut(law: &SymbolicLaw, grain: Grain) -> Partition {
    let n = law.robot.dof();
    let len = law.graph.len();
    let computed = |id: NodeId| law.live[id as usize] && !matches!(law.graph.node(id), Node::Const(_) | Node::Input(_));
    // The highest link whose estimates each value reads (ids are a topological order:
    // children first). Link k's downward step is what reads a higher link's estimates: the
    // forces coming down, however the DAG spelled them (`τ_2`'s sum, rebuilt from link 2's
    // terms, holds no node of `F_2`, yet `F_1` reads it).
    let layout = law.layout();
    let mut top: Vec<Option<usize>> = vec![None; len];
    for id in 0..len as NodeId {
        top[id as usize] = match law.graph.node(id) {
            Node::Input(i) => layout.estimate_link(i as usize),
            _ => law.graph.children(id).iter().map(|&c| top[c as usize]).max().flatten(),
        };
    }
    let roots = |link: usize, pass: Pass| -> Vec<NodeId> {
        law.quantities
            .iter()
            .filter(|q| q.quantity.link() == link && pass_of(&q.quantity) == pass)
            .flat_map(|q| q.components.iter().map(|&c| law.carrier(c)))
            .collect()
    };
    const NONE: usize = usize::MAX;
    // The downward values, claimed from the tip down; the other values they read are link k's
    // local terms (or values of the upward chain, which the rule below places by their own users).
    // A local term read by the chain below too (the tip's `F_n` is all local, and link n−1's
    // force reads it) stays the highest link's: its columns then hold the products with its
    // estimates, and its `cols` task can host their update.
    let mut down_of = vec![NONE; len];
    let mut local_of = vec![NONE; len];
    let mut local: Vec<Vec<NodeId>> = vec![Vec::new(); n];
    for k in (0..n).rev() {
        let mut stack = roots(k, Pass::Down);
        while let Some(id) = stack.pop() {
            let i = id as usize;
            if !computed(id) || down_of[i] != NONE || local_of[i] != NONE {
                continue;
            }
            if top[i].is_some_and(|j| j > k) {
                down_of[i] = k;
                stack.extend(law.graph.children(id));
            } else {
                // A local term, and every term under it that reads link k's estimates: those
                // are link k's too, whichever lower link's force reads them as well.
                local_of[i] = k;
                local[k].push(id);
                stack.extend(law.graph.children(id).into_iter().filter(|&c| top[c as usize].is_some()));
            }
        }
    }
    // Every other value: the lowest link whose upward chain needs it, and the links whose
    // columns, updates or local terms need it.
    let (mut up_min, mut cols_min, mut cols_max) = (vec![NONE; len], vec![NONE; len], vec![0; len]);
    let mut seen = vec![usize::MAX; len];
    let mut visit = |start: Vec<NodeId>, mark: &mut dyn FnMut(usize), unit: usize| {
        let mut stack = start;
        while let Some(id) = stack.pop() {
            let i = id as usize;
            if !computed(id) || down_of[i] != NONE || seen[i] == unit {
                continue;
            }
            seen[i] = unit;
            mark(i);
            stack.extend(law.graph.children(id));
        }
    };
    for (k, local) in local.iter().enumerate() {
        visit(roots(k, Pass::Up), &mut |i| up_min[i] = up_min[i].min(k), 2 * k);
        let mut cols = roots(k, Pass::Cols);
        cols.extend(local);
        visit(
            cols,
            &mut |i| {
                cols_min[i] = cols_min[i].min(k);
                cols_max[i] = cols_max[i].max(k);
            },
            2 * k + 1,
        );
    }
    // The joint angles' sines and cosines (and what computes their arguments): they read
    // inputs only, so a worker can compute them before the upward chain reaches its links
    // (in `trig` tasks where segments are long enough to pay for them, see [`TRIG_MIN_LINKS`]).
    let segments = segments(n);
    let mut angle = vec![false; len];
    if segments[0].1 - segments[0].0 >= TRIG_MIN_LINKS {
        for id in (0..len as NodeId).rev() {
            if computed(id) && (angle[id as usize] || matches!(law.graph.node(id), Node::Sin(_) | Node::Cos(_))) {
                angle[id as usize] = true;
                for c in law.graph.children(id) {
                    angle[c as usize] = true;
                }
            }
        }
    }
    let mut up: Vec<Vec<NodeId>> = vec![Vec::new(); n];
    let (mut trig, mut cols, mut down) = (up.clone(), up.clone(), up.clone());
    for id in (0..len as NodeId).filter(|&id| computed(id)) {
        let i = id as usize;
        let lowest = up_min[i].min(cols_min[i]);
        if down_of[i] != NONE {
            down[down_of[i]].push(id);
        } else if angle[i] && lowest != NONE {
            trig[lowest].push(id);
        } else if up_min[i] == NONE && cols_min[i] != NONE && cols_min[i] == cols_max[i] {
            cols[cols_min[i]].push(id);
        } else if lowest != NONE {
            up[lowest].push(id);
        }
    }
    let name = |pass: &str, &(a, b): &(usize, usize)| match b - a {
        1 => format!("{pass}_{b}"),
        _ => format!("{pass}_{}-{b}", a + 1),
    };
    let take = |tasks: &mut Vec<Vec<NodeId>>, &(a, b): &(usize, usize)| -> Vec<NodeId> {
        tasks[a..b].iter_mut().flat_map(std::mem::take).collect()
    };
    let mut units: Vec<(String, Vec<NodeId>)> = Vec::with_capacity(4 * segments.len());
    units.extend(segments.iter().map(|s| (name("trig", s), take(&mut trig, s))));
    units.extend(segments.iter().map(|s| (name("up", s), take(&mut up, s))));
    units.extend(segments.iter().map(|s| (name("cols", s), take(&mut cols, s))));
    units.extend(segments.iter().rev().map(|s| (name("down", s), take(&mut down, s))));
    // A segment's `down` comes after its `cols` even where it reads nothing from it (a fused
    // product can take the last value it did read, see `keep_fused_products`): so every task
    // that reads link k's estimates comes after the one that updates them, its `cols`.
    // A segment's `up` comes after its `trig` even where it reads nothing from it, so that the
    // one `up` task a helper waits for implies every angle below it (link 1 may need the next
    // joint's angle, and link 2's worker then only its `up`).
    let order: Vec<(String, String)> =
        segments.iter().flat_map(|s| [(name("trig", s), name("up", s)), (name("cols", s), name("down", s))]).collect();
    Partition::from_tasks_ordered(law, grain, units, &order)
}

/// Segments of at least this many links get `trig` tasks; one-link segments keep their angles
/// in `up`. A task costs its dispatch on every worker, and takes off the chain only what a
/// helper computes while it waits. Measured (`arcgen bench --max-workers 2`): with a `trig`
/// task per link, the PUMA 560's one-worker resident cycle 1.14× longer and its splits
/// slower; at two links a segment (arm12) that cycle 1.05× longer and the resident split
/// the same within the noise; at three and six (24 and 48 links) the resident split
/// 1.01–1.03× → 1.11× and 1.08–1.11× → 1.26–1.28× the fused kernel.
pub const TRIG_MIN_LINKS: usize = 2;

/// At most this many segments per chain: enough for two or more per worker on up to four
/// workers, few enough that a task's fixed cost (the call and its dispatch, about 50
/// instructions) stays small against its links' work.
pub const MAX_SEGMENTS: usize = 8;

/// The chain of `n` links cut into segments of `⌈n / MAX_SEGMENTS⌉` links (the last may be
/// shorter), as 0-based half-open ranges from the base.
pub fn segments(n: usize) -> Vec<(usize, usize)> {
    let len = n.div_ceil(MAX_SEGMENTS).max(1);
    (0..n).step_by(len).map(|a| (a, (a + len).min(n))).collect()
}

/// The pass whose task computes a quantity.
fn pass_of(q: &Quantity) -> Pass {
    match q {
        Quantity::F(..) | Quantity::ADot(..) => Pass::Cols,
        Quantity::BigF(_) | Quantity::Tau(_) => Pass::Down,
        _ => Pass::Up,
    }
}
