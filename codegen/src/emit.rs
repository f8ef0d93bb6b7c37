//! Rust emission: a [`SymbolicLaw`] as straight-line code, via proc-macro2/quote and prettyplease.
//!
//! Every node with a name gets a `let`, everything else is inlined into its single user, with
//! parentheses exactly where the DAG's evaluation order needs them (so the same DAG always
//! compiles to bit-identical arithmetic, whichever function it is emitted into).

use std::collections::{HashMap, HashSet};

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

use crate::expr::{Graph, Node, NodeId};
use crate::kernel::SymbolicLaw;
use crate::partition::Grain;
use crate::scalar::OpCount;
use arcgen_controller::model::Robot;

/// Prints DAG nodes as Rust expressions, referring to named nodes by name.
pub struct RustExpr<'a> {
    /// The DAG.
    pub graph: &'a Graph,
    /// Nodes bound to a local (printed by name, never inlined).
    pub names: &'a HashMap<NodeId, String>,
    /// Print for a body generic over `L: arcgen_controller::lane::Lane`: constants as `L::c(cpu, ..)`,
    /// `sin_cos` as a method, and every sum with an inlined product as `x.madd(y, z)` (`x·y + z`,
    /// which the fused lane types round once). Otherwise plain `f64` code.
    pub lanes: bool,
}

/// An identifier token.
pub fn ident(name: &str) -> Ident {
    Ident::new(name, Span::call_site())
}

/// The local holding `(sin, cos)` of the angle called `angle`.
fn sin_cos_name(angle: &str) -> Ident {
    ident(&format!("sincos_{angle}"))
}

/// A float literal token stream (negative values as a unary minus).
pub fn float(c: f64) -> TokenStream {
    let lit = Literal::f64_unsuffixed(c.abs());
    if c.is_sign_negative() && c != 0.0 { quote!(-#lit) } else { quote!(#lit) }
}

impl RustExpr<'_> {
    /// The named nodes the expression of node `id` reads (itself, if it is named).
    pub fn named_operands(&self, id: NodeId) -> Vec<NodeId> {
        let (mut found, mut stack) = (Vec::new(), vec![id]);
        while let Some(n) = stack.pop() {
            if self.names.contains_key(&n) {
                found.push(n);
            } else {
                stack.extend(self.graph.children(n));
            }
        }
        found
    }

    /// The named nodes the definition of node `id` reads.
    pub fn definition_operands(&self, id: NodeId) -> Vec<NodeId> {
        self.graph.children(id).into_iter().flat_map(|c| self.named_operands(c)).collect()
    }

    /// A reference to node `id`: its name if it has one, else its inlined expression.
    pub fn operand(&self, id: NodeId) -> TokenStream {
        match self.names.get(&id) {
            Some(name) => {
                let n = ident(name);
                quote!(#n)
            }
            None => self.definition(id),
        }
    }

    fn is_sum(&self, id: NodeId) -> bool {
        !self.names.contains_key(&id) && matches!(self.graph.node(id), Node::Add(..) | Node::Sub(..))
    }

    fn is_atom(&self, id: NodeId) -> bool {
        self.names.contains_key(&id)
            || matches!(self.graph.node(id), Node::Input(_) | Node::Sin(_) | Node::Cos(_))
            || self.graph.constant_value(id).is_some_and(|c| c >= 0.0 || self.lanes)
    }

    /// The factors of an inlined product (a multiply-add candidate), in lane mode.
    fn inline_product(&self, id: NodeId) -> Option<(NodeId, NodeId)> {
        match self.graph.node(id) {
            Node::Mul(x, y) if self.lanes && !self.names.contains_key(&id) => Some((x, y)),
            _ => None,
        }
    }

    /// `x.madd(y, z)`, the receiver parenthesised unless it is an atom, `neg_x` negating it.
    fn madd(&self, x: NodeId, y: NodeId, z: TokenStream, neg_x: bool) -> TokenStream {
        let (xt, yt) = (self.wrapped(x, !self.is_atom(x)), self.operand(y));
        if neg_x { quote!((-#xt).madd(#yt, #z)) } else { quote!(#xt.madd(#yt, #z)) }
    }

    fn wrapped(&self, id: NodeId, paren: bool) -> TokenStream {
        let t = self.operand(id);
        if paren { quote!((#t)) } else { t }
    }

    /// What must precede node `id`'s `let`: for the first sine or cosine of a named angle in a
    /// function, `let sincos_q = sin_cos(q);`, which both then read (one range reduction).
    pub fn prelude(&self, id: NodeId, paired: &mut HashSet<NodeId>) -> TokenStream {
        match self.graph.node(id) {
            Node::Sin(x) | Node::Cos(x) if self.names.contains_key(&x) && paired.insert(x) => {
                let (pair, angle) = (sin_cos_name(&self.names[&x]), ident(&self.names[&x]));
                if self.lanes {
                    quote!(let #pair = #angle.sin_cos();)
                } else {
                    quote!(let #pair = arcgen_controller::spatial::sin_cos(#angle);)
                }
            }
            _ => TokenStream::new(),
        }
    }

    /// The expression that computes node `id` from its operands.
    pub fn definition(&self, id: NodeId) -> TokenStream {
        match self.graph.node(id) {
            Node::Const(bits) if self.lanes => {
                let c = float(f64::from_bits(bits));
                quote!(L::c(cpu, #c))
            }
            Node::Const(bits) => float(f64::from_bits(bits)),
            Node::Input(_) => unreachable!("inputs are always named"),
            Node::Sin(x) | Node::Cos(x) if self.names.contains_key(&x) => {
                let pair = sin_cos_name(&self.names[&x]);
                if matches!(self.graph.node(id), Node::Sin(_)) { quote!(#pair.0) } else { quote!(#pair.1) }
            }
            Node::Sin(x) if self.lanes => {
                let t = self.wrapped(x, !self.is_atom(x));
                quote!(#t.sin_cos().0)
            }
            Node::Cos(x) if self.lanes => {
                let t = self.wrapped(x, !self.is_atom(x));
                quote!(#t.sin_cos().1)
            }
            Node::Sin(x) => {
                let t = self.wrapped(x, !self.is_atom(x));
                quote!(#t.sin())
            }
            Node::Cos(x) => {
                let t = self.wrapped(x, !self.is_atom(x));
                quote!(#t.cos())
            }
            // a + x·y and x·y + b: one multiply-add (commuting an addition changes no bit).
            Node::Add(a, b) if self.inline_product(b).is_some() => {
                let (x, y) = self.inline_product(b).expect("checked");
                self.madd(x, y, self.operand(a), false)
            }
            Node::Add(a, b) if self.inline_product(a).is_some() => {
                let (x, y) = self.inline_product(a).expect("checked");
                self.madd(x, y, self.operand(b), false)
            }
            // a − x·y = (−x)·y + a and x·y − b = x·y + (−b), exactly (negation is exact).
            Node::Sub(a, b) if self.inline_product(b).is_some() => {
                let (x, y) = self.inline_product(b).expect("checked");
                self.madd(x, y, self.operand(a), true)
            }
            Node::Sub(a, b) if self.inline_product(a).is_some() => {
                let (x, y) = self.inline_product(a).expect("checked");
                let b = self.wrapped(b, !self.is_atom(b));
                self.madd(x, y, quote!(-#b), false)
            }
            Node::Add(a, b) => {
                let (a, b) = (self.operand(a), self.wrapped(b, self.is_sum(b)));
                quote!(#a + #b)
            }
            Node::Sub(a, b) => {
                let (a, b) = (self.operand(a), self.wrapped(b, self.is_sum(b)));
                quote!(#a - #b)
            }
            Node::Mul(a, b) => {
                let right_paren =
                    self.is_sum(b) || (!self.names.contains_key(&b) && matches!(self.graph.node(b), Node::Mul(..)));
                let (a, b) = (self.wrapped(a, self.is_sum(a)), self.wrapped(b, right_paren));
                quote!(#a * #b)
            }
            Node::Neg(x) => {
                let t = self.wrapped(x, !self.is_atom(x));
                quote!(-#t)
            }
            Node::Scaled(c, x) => {
                let (c, x) = (self.operand(c), self.wrapped(x, !self.is_atom(x)));
                quote!(#c * #x)
            }
        }
    }
}

/// Formats a token stream of items as a Rust source file, with a header comment.
pub fn format_file(header: &str, tokens: TokenStream) -> String {
    let file: syn::File = syn::parse2(tokens).expect("generated code must parse");
    format!("{header}{}", prettyplease::unparse(&file))
}

fn ops_array(c: OpCount) -> TokenStream {
    let [m, a, n, t] = [c.mul, c.add, c.neg, c.trig].map(Literal::u64_unsuffixed);
    quote!([#m, #a, #n, #t])
}

/// The `kernel.rs` of a robot: constants describing the law and the fused `step` function.
pub fn kernel_file(law: &SymbolicLaw, source: &str) -> String {
    let layout = law.layout();
    let [n, nin, nout] = [layout.n, layout.input_len(), layout.output_len()].map(Literal::usize_unsuffixed);
    let printer = RustExpr { graph: &law.graph, names: &law.names, lanes: true };
    let mut body = TokenStream::new();
    let mut last_section = None;
    let mut ids: Vec<NodeId> = law
        .names
        .keys()
        .copied()
        .filter(|&id| law.live[id as usize] && !matches!(law.graph.node(id), Node::Input(_)))
        .collect();
    ids.sort_unstable();
    let owner = owners(law);
    let mut paired = HashSet::new();
    // Each input is loaded right before its first use, and each output stored as soon as the
    // last value it reads is known: LLVM keeps such loads and stores where they are, so neither
    // stays live across the body. (Loaded all at the top, the 27n inputs were spilled and
    // reloaded; stored all at the end, the 11n outputs were.)
    let mut loaded = HashSet::new();
    // Every joint angle's sine and cosine first, one statement each (the batched kernels take
    // four states' at a time in SIMD lanes, the same bits as one at a time).
    let angles = hoistable_angles(law);
    for &a in &angles {
        let name = ident(&law.names[&a]);
        if matches!(law.graph.node(a), Node::Input(_)) {
            load_inputs(law, &[a], &mut loaded, &mut body);
        } else {
            load_inputs(law, &printer.definition_operands(a), &mut loaded, &mut body);
            let value = printer.definition(a);
            body.extend(quote!(let #name = #value;));
        }
        let pair = sin_cos_name(&law.names[&a]);
        body.extend(quote!(let #pair = #name.sin_cos();));
        paired.insert(a);
    }
    let position: HashMap<NodeId, usize> = ids.iter().enumerate().map(|(p, &id)| (id, p)).collect();
    let mut stores: Vec<Vec<usize>> = vec![Vec::new(); ids.len() + 1];
    for (i, &o) in law.outputs.iter().enumerate() {
        let ready = printer
            .named_operands(o)
            .iter()
            .filter(|id| !angles.contains(id))
            .filter_map(|id| position.get(id).map(|p| p + 1))
            .max()
            .unwrap_or(0);
        stores[ready].push(i);
    }
    let store = |i: usize, loaded: &mut HashSet<NodeId>, body: &mut TokenStream| {
        load_inputs(law, &printer.named_operands(law.outputs[i]), loaded, body);
        let value = printer.operand(law.outputs[i]);
        let i = Literal::usize_unsuffixed(i);
        body.extend(quote!(out[#i] = L::store(#value);));
    };
    for &i in &stores[0] {
        store(i, &mut loaded, &mut body);
    }
    for (position, id) in ids.into_iter().enumerate() {
        if !angles.contains(&id) {
            if let Some(section) = owner.get(&id)
                && last_section != Some(section)
            {
                let comment = format!(" {MARKER}{section}");
                // A scheduling boundary: LLVM then schedules each section on its own, which keeps
                // fewer values live than scheduling the whole body as one region.
                body.extend(quote!(#[doc = #comment] let _ = (); arcgen_controller::lane::section_boundary();));
                last_section = Some(section);
            }
            load_inputs(law, &printer.definition_operands(id), &mut loaded, &mut body);
            body.extend(printer.prelude(id, &mut paired));
            let (name, value) = (ident(&law.names[&id]), printer.definition(id));
            body.extend(quote!(let #name = #value;));
        }
        for &i in &stores[position + 1] {
            store(i, &mut loaded, &mut body);
        }
    }
    let name = &law.robot.name;
    let ops = ops_array(law.total_ops());
    let naive = ops_array(law.total_naive());
    let step_doc = format!(
        " One cycle of the Slotine–Li adaptive law specialised to `{name}`: reads the flat input \
         (layout `arcgen_controller::law::Layout {{ n: {n} }}`) and writes `τ` then `ȧ`. On x86-64 \
         with AVX2 and FMA (detected at run time) every `a·b + c` is one fused multiply-add \
         (rounded once; within 1e-14 of [`step_plain`]); elsewhere it is [`step_plain`]."
    );
    let plain_doc = " The same law in plain arithmetic (`a·b + c` rounded twice), compiled for AVX2 where the \
         CPU has it (same bits either way: Rust never fuses what it is not asked to): what [`step`] \
         computes on a CPU without FMA.";
    let step4_doc = " Four cycles of the law at once, one per SIMD lane: element `i` of the input holds input \
         scalar `i` of the four states (`input[i][j]`, state `j`), likewise the output. Fused on \
         x86-64 with AVX2 and FMA, like [`step`], with the same sines and cosines in lanes \
         ([`arcgen_controller::trig::sin_cos_table_avx`]): each lane gives `step`'s bits for its \
         state.";
    let law_doc = format!(
        " `{name}`'s generated law as an `arcgen_controller::law::LawKernel` (running [`step`]): what \
         `arcgen_controller::control::AdaptiveController` runs."
    );
    let updating_doc = " One adaptive cycle in one pass, as [`step`] computes it: `ȧ`, then `update(ȧ, â)` \
         changes the estimates (the input's `â` block, in place), then `τ` from the changed estimates: \
         the same bits as `step`, `update`, `step` (what `arcgen_controller::control::AdaptiveController` \
         did), for the price of one run.";
    let (est_start, est_len) = (
        Literal::usize_unsuffixed(layout.estimates_start()),
        Literal::usize_unsuffixed(layout.input_len() - layout.estimates_start()),
    );
    let tokens = quote! {
        /// Number of joints.
        pub const DOF: usize = #n;
        /// Length of the flat input (`27·DOF`).
        pub const INPUT_LEN: usize = #nin;
        /// Length of the flat output (`11·DOF`).
        pub const OUTPUT_LEN: usize = #nout;
        /// Operations of `step`: multiplications, additions, negations, sin/cos.
        pub const OPS: [u64; 4] = #ops;
        /// Operations of the naive dense 6×6 formulation of the same law.
        pub const NAIVE_OPS: [u64; 4] = #naive;
        #[doc = #step_doc]
        pub fn step(input: &[f64; INPUT_LEN], out: &mut [f64; OUTPUT_LEN]) {
            #[cfg(target_arch = "x86_64")]
            if arcgen_controller::lane::has_fma() {
                // SAFETY: the CPU has the features `step_fma` is compiled for (just detected).
                return unsafe { step_fma(input, out) };
            }
            let (head, est) = parts(input);
            law::<f64, _>((), head, est, out)
        }
        #[doc = #plain_doc]
        pub fn step_plain(input: &[f64; INPUT_LEN], out: &mut [f64; OUTPUT_LEN]) {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (just detected).
                return unsafe { step_plain_avx2(input, out) };
            }
            let (head, est) = parts(input);
            law::<f64, _>((), head, est, out)
        }
        #[doc = #updating_doc]
        pub fn step_updating(input: &mut [f64; INPUT_LEN], out: &mut [f64; OUTPUT_LEN], update: &mut arcgen_controller::law::EstimateUpdate<'_>) {
            let (head, estimates) = input.split_first_chunk_mut::<ESTIMATES_START>().expect("the input holds the estimates' block");
            let estimates: &mut [f64; ESTIMATES_LEN] = estimates.try_into().expect("the estimates fill the rest of the input");
            let updating = arcgen_controller::law::Updating { estimates, update };
            #[cfg(target_arch = "x86_64")]
            if arcgen_controller::lane::has_fma() {
                // SAFETY: the CPU has the features `step_updating_fma` is compiled for (just detected).
                return unsafe { step_updating_fma(head, updating, out) };
            }
            law::<f64, _>((), head, updating, out)
        }
        #[doc = #step4_doc]
        pub fn step4(input: &[[f64; 4]; INPUT_LEN], out: &mut [[f64; 4]; OUTPUT_LEN]) {
            #[cfg(target_arch = "x86_64")]
            if let Some(cpu) = arcgen_controller::lane::AvxFma::detect() {
                // SAFETY: the CPU has the features `step4_fma` is compiled for (the token proves it).
                return unsafe { step4_fma(cpu, input, out) };
            }
            let (head, est) = parts(input);
            law::<arcgen_controller::lane::X4, _>((), head, est, out)
        }
        /// `step` with fused multiply-adds.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn step_fma(input: &[f64; INPUT_LEN], out: &mut [f64; OUTPUT_LEN]) {
            let (head, est) = parts(input);
            law::<arcgen_controller::lane::Fused, _>((), head, est, out)
        }
        /// `step_updating` with fused multiply-adds.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn step_updating_fma(head: &[f64; ESTIMATES_START], updating: arcgen_controller::law::Updating<'_, ESTIMATES_LEN>, out: &mut [f64; OUTPUT_LEN]) {
            law::<arcgen_controller::lane::Fused, _>((), head, updating, out)
        }
        /// `step_plain` compiled for AVX2.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn step_plain_avx2(input: &[f64; INPUT_LEN], out: &mut [f64; OUTPUT_LEN]) {
            let (head, est) = parts(input);
            law::<f64, _>((), head, est, out)
        }
        /// `step4` with fused multiply-adds, in a 32-byte-aligned frame ([`arcgen_controller::lane::align_frame`]).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn step4_fma(cpu: arcgen_controller::lane::AvxFma, input: &[[f64; 4]; INPUT_LEN], out: &mut [[f64; 4]; OUTPUT_LEN]) {
            arcgen_controller::lane::align_frame();
            let (head, est) = parts(input);
            law::<arcgen_controller::lane::X4Avx, _>(cpu, head, est, out)
        }
        /// Where the estimates `â` start in the input (they fill the rest).
        const ESTIMATES_START: usize = #est_start;
        /// Estimates `â`: ten per link.
        const ESTIMATES_LEN: usize = #est_len;
        /// The input before the estimates, and the estimates.
        #[inline(always)]
        fn parts<E>(input: &[E; INPUT_LEN]) -> (&[E; ESTIMATES_START], &[E; ESTIMATES_LEN]) {
            let (head, est) = input.split_first_chunk::<ESTIMATES_START>().expect("the input holds the estimates' block");
            (head, est.try_into().expect("the estimates fill the rest of the input"))
        }
        /// The law itself, over any lane type, inlined into each build; the force sums read the
        /// estimates `estimates` resolves once every `ȧ` is stored.
        #[inline(always)]
        fn law<L: arcgen_controller::lane::Lane, A: arcgen_controller::law::Estimates<L::Elem, ESTIMATES_LEN>>(
            cpu: L::Cpu,
            input: &[L::Elem; ESTIMATES_START],
            mut estimates: A,
            out: &mut [L::Elem; OUTPUT_LEN],
        ) {
            #body
        }
        #[doc = #law_doc]
        #[derive(Clone, Copy, Debug, Default)]
        pub struct Law;
        impl arcgen_controller::law::LawKernel for Law {
            fn dof(&self) -> usize {
                DOF
            }
            fn run(&mut self, input: &arcgen_controller::law::LawInput, out: &mut arcgen_controller::law::LawOutput) {
                let input = input.as_slice().try_into().expect("the law input is laid out for DOF joints");
                step(input, out.as_mut_slice().try_into().expect("the law output is laid out for DOF joints"));
            }
            fn run_updating(
                &mut self,
                input: &mut arcgen_controller::law::LawInput,
                out: &mut arcgen_controller::law::LawOutput,
                update: &mut arcgen_controller::law::EstimateUpdate<'_>,
            ) {
                let input = input.as_mut_slice().try_into().expect("the law input is laid out for DOF joints");
                step_updating(input, out.as_mut_slice().try_into().expect("the law output is laid out for DOF joints"), update);
            }
        }
    };
    let text = format_file(&header(source), tokens);
    strip_link_markers(&text)
}

/// `let`s for the inputs among `operands` not loaded yet. The estimates `â` come from `est`,
/// which the first of them binds (`estimates.resolve(ȧ)`: every `ȧ` is stored by then, since
/// `ȧ` does not depend on `â`, and the nodes that read `â` come after all the others).
fn load_inputs(law: &SymbolicLaw, operands: &[NodeId], loaded: &mut HashSet<NodeId>, body: &mut TokenStream) {
    let layout = law.layout();
    let start = layout.estimates_start();
    for &id in operands {
        if let Node::Input(i) = law.graph.node(id)
            && loaded.insert(id)
        {
            let name = ident(&law.names[&id]);
            let i = i as usize;
            if i < start {
                let i = Literal::usize_unsuffixed(i);
                body.extend(quote!(let #name = L::load(cpu, input[#i]);));
                continue;
            }
            if !loaded.contains(&ESTIMATES_RESOLVED) {
                loaded.insert(ESTIMATES_RESOLVED);
                let n = Literal::usize_unsuffixed(layout.n);
                body.extend(quote!(let est = estimates.resolve(&out[#n..]);));
            }
            let j = Literal::usize_unsuffixed(i - start);
            body.extend(quote!(let #name = L::load(cpu, est[#j]);));
        }
    }
}

/// A node id no graph reaches, marking in `load_inputs`' set that `est` is bound.
const ESTIMATES_RESOLVED: NodeId = NodeId::MAX;

/// The named angles whose sine or cosine the law takes and that depend on inputs and constants
/// only (so they can be computed first), ascending.
fn hoistable_angles(law: &SymbolicLaw) -> Vec<NodeId> {
    let g = &law.graph;
    let from_inputs = |root: NodeId| {
        let mut stack = vec![root];
        while let Some(id) = stack.pop() {
            match g.node(id) {
                Node::Input(_) | Node::Const(_) => {}
                _ if id != root && law.names.contains_key(&id) => return false,
                _ => stack.extend(g.children(id)),
            }
        }
        true
    };
    let mut angles: Vec<NodeId> = (0..g.len() as NodeId)
        .filter(|&id| law.live[id as usize])
        .filter_map(|id| match g.node(id) {
            Node::Sin(x) | Node::Cos(x) if law.names.contains_key(&x) && from_inputs(x) => Some(x),
            _ => None,
        })
        .collect();
    angles.sort_unstable();
    angles.dedup();
    angles
}

/// `mod.rs` of a robot's folder: includes the kernel and the task files, lists the task graphs,
/// and embeds the robot's files (`embedded`: the path as named, and the path `include_str!`
/// reads from the robot's folder) and the listing.
pub fn module_file(robot: &Robot, source: &str, grains: &[Grain], embedded: &[(String, String)]) -> String {
    let name = &robot.name;
    let mut s = header(source);
    s.push_str(&format!(
        "// The generated module of `{name}`: `arcgen_controller::include_robot!({name});` declares it.\n\n"
    ));
    s.push_str("include!(\"kernel.rs\");\n");
    for g in grains {
        s.push_str(&format!(
            "\n/// Task functions and graph at the `{0}` grain.\npub mod tasks_{0} {{\n    include!(\"tasks_{0}.rs\");\n}}\n",
            g.name
        ));
    }
    let graphs: Vec<String> = grains.iter().map(|g| format!("&tasks_{}::GRAPH", g.name)).collect();
    s.push_str(&format!(
        "\n/// The task graphs, one per grain.\npub static GRAPHS: &[&arcgen_controller::taskgraph::GeneratedGraph] = &[{}];\n",
        graphs.join(", ")
    ));
    s.push_str("\n/// The files the robot was read from, `(path, text)`: the robot file first, then the URDF it names.\npub static SOURCES: &[(&str, &str)] = &[\n");
    for (shown, include) in embedded {
        s.push_str(&format!("    ({shown:?}, include_str!({include:?})),\n"));
    }
    s.push_str("];\n");
    s.push_str(
        "\n/// The equations listing (`EQUATIONS.md`).\npub static EQUATIONS: &str = include_str!(\"EQUATIONS.md\");\n",
    );
    s.push_str(&format!(
        "\n/// `{name}`'s model, read from the embedded files (the same model the code was generated from).\npub fn robot() -> Result<arcgen_controller::model::Robot, arcgen_controller::model::ModelError> {{\n    arcgen_controller::model::Robot::from_embedded(SOURCES)\n}}\n"
    ));
    s
}

/// The header line every generated Rust file starts with.
pub fn header(source: &str) -> String {
    format!(
        "// generated by arcgen-codegen from {source} — do not edit.\n// Regenerated by `cargo build` when the robot file or the generator changes.\n\n"
    )
}

/// The section ("link 3, upward pass") each computed node belongs to, for comments.
fn owners(law: &SymbolicLaw) -> HashMap<NodeId, String> {
    let mut owner = HashMap::new();
    for q in &law.quantities {
        let section = q.quantity.section();
        for id in q.nodes.clone() {
            owner.insert(id, section.clone());
        }
    }
    owner
}

/// Prefix of the doc attributes that carry section comments through prettyplease.
const MARKER: &str = "@section ";

/// prettyplease drops comments, so section markers travel as doc attributes on a dummy
/// statement and become plain `// link k, upward pass` comments here.
fn strip_link_markers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix("/// ").and_then(|r| r.strip_prefix(MARKER))
            && lines.peek().is_some_and(|l| l.trim() == "let _ = ();")
        {
            lines.next();
            let indent = &line[..line.len() - trimmed.len()];
            out.push_str(&format!("{indent}// {rest}\n"));
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}
