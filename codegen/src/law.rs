//! The recursive Slotine–Li law over any [`Scalar`], with every robot constant folded in.
//!
//! The same equations as `arcgen_controller::law` (DEVELOPERS.md), traced once per robot: over
//! [`crate::expr::Sym`] it yields the DAG that becomes the kernel, over `f64` it is checked
//! against the oracle, over [`crate::scalar::Counted`] it gives the naive operation count.
//! Each finished quantity is reported to an observer, which names it ([`Quantity`]).

use arcgen_controller::inertia::PARAMS_PER_LINK;
use arcgen_controller::law::{InputBlock, Layout};
use arcgen_controller::model::{Geometry, Robot};

use crate::scalar::Scalar;
use crate::spatial::{V6, add, basis, crf, crm, dot, joint_axis, link_transform, mat_t_vec, mat_vec, scale, sub};

/// A named quantity of the law; link and parameter numbers are 0-based here, 1-based in names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Reference velocity `q̇_r,k`.
    Qdr(usize),
    /// Reference acceleration `q̈_r,k`.
    Qddr(usize),
    /// Sliding variable `s_k = q̇_k − q̇_r,k`.
    S(usize),
    /// Link transform `X_k` (36 entries, row-major).
    X(usize),
    /// Link velocity `v_k`.
    V(usize),
    /// Reference velocity `w_k`.
    W(usize),
    /// Reference acceleration `w'_k`.
    Wd(usize),
    /// Velocity error, negated: `ē_k = w_k − v_k = −e_k` (it enters only `ȧ`, whose minus
    /// sign it takes: `ȧ = P ēᵀ f`, without a negation per entry).
    E(usize),
    /// Regressor column `f_k^i`.
    F(usize, usize),
    /// Parameter update `ȧ_k^i`.
    ADot(usize, usize),
    /// Force `F_k` carried down to link `k`.
    BigF(usize),
    /// Joint torque `τ_k`.
    Tau(usize),
}

impl Quantity {
    /// The key users type (`arcgen inspect tau_3`): `qdr_k`, `qddr_k`, `s_k`, `X_k`, `v_k`,
    /// `w_k`, `wd_k`, `ebar_k`, `f_k^i`, `adot_k^i`, `F_k`, `tau_k`.
    pub fn key(&self) -> String {
        match *self {
            Quantity::Qdr(k) => format!("qdr_{}", k + 1),
            Quantity::Qddr(k) => format!("qddr_{}", k + 1),
            Quantity::S(k) => format!("s_{}", k + 1),
            Quantity::X(k) => format!("X_{}", k + 1),
            Quantity::V(k) => format!("v_{}", k + 1),
            Quantity::W(k) => format!("w_{}", k + 1),
            Quantity::Wd(k) => format!("wd_{}", k + 1),
            Quantity::E(k) => format!("ebar_{}", k + 1),
            Quantity::F(k, i) => format!("f_{}^{}", k + 1, i + 1),
            Quantity::ADot(k, i) => format!("adot_{}^{}", k + 1, i + 1),
            Quantity::BigF(k) => format!("F_{}", k + 1),
            Quantity::Tau(k) => format!("tau_{}", k + 1),
        }
    }

    /// Stem of the quantity's identifiers: `v3`, `X3`, `f2_7`, `tau5`, `adot2_7`.
    pub fn stem(&self) -> String {
        match *self {
            Quantity::F(k, i) => format!("f{}_{}", k + 1, i + 1),
            Quantity::ADot(k, i) => format!("adot{}_{}", k + 1, i + 1),
            _ => self.key().replace('_', ""),
        }
    }

    /// Identifier of component `c` in generated code: `v3_2`, `X3_12`, `f2_7_4`, `tau5`.
    pub fn component(&self, c: usize) -> String {
        match *self {
            Quantity::Qdr(_) | Quantity::Qddr(_) | Quantity::S(_) | Quantity::Tau(_) | Quantity::ADot(..) => {
                self.stem()
            }
            Quantity::X(_) => format!("{}_{}{}", self.stem(), c / 6, c % 6),
            _ => format!("{}_{c}", self.stem()),
        }
    }

    /// Where the quantity is computed, for comments in generated code.
    pub fn section(&self) -> String {
        let k = self.link() + 1;
        match self {
            Quantity::Qdr(_) | Quantity::Qddr(_) | Quantity::S(_) => "reference motion".into(),
            Quantity::BigF(_) | Quantity::Tau(_) => format!("link {k}, downward pass"),
            _ => format!("link {k}, upward pass"),
        }
    }

    /// The link (0-based) the quantity belongs to.
    pub fn link(&self) -> usize {
        match *self {
            Quantity::Qdr(k)
            | Quantity::Qddr(k)
            | Quantity::S(k)
            | Quantity::X(k)
            | Quantity::V(k)
            | Quantity::W(k)
            | Quantity::Wd(k)
            | Quantity::E(k)
            | Quantity::F(k, _)
            | Quantity::ADot(k, _)
            | Quantity::BigF(k)
            | Quantity::Tau(k) => k,
        }
    }

    /// The defining equation, in DEVELOPERS.md's notation, for `robot`'s link.
    pub fn equation(&self, robot: &Robot) -> String {
        let (k, km) = (self.link() + 1, self.link());
        let axis_in_child = robot.links.get(self.link()).is_some_and(|l| !l.axis_in_parent());
        let modified = robot.links.get(self.link()).is_some_and(|l| matches!(l.geometry, Geometry::ModifiedDh(_)));
        match *self {
            Quantity::Qdr(_) => format!("q̇_r,{k} = q̇_d,{k} − Λ_{k}(q_{k} − q_d,{k})"),
            Quantity::Qddr(_) => format!("q̈_r,{k} = q̈_d,{k} − Λ_{k}(q̇_{k} − q̇_d,{k})"),
            Quantity::S(_) => format!("s_{k} = q̇_{k} − q̇_r,{k}"),
            Quantity::X(_) if modified => format!("X_{k} = X_{k}^{km}(q_{k}), the modified DH link transform"),
            Quantity::X(_) if axis_in_child => {
                format!("X_{k} = X_J(q_{k}, axis_{k}) · X_origin,{k}, the URDF joint transform")
            }
            Quantity::X(_) => format!("X_{k} = X_{k}^{km}(q_{k}), the DH link transform"),
            Quantity::V(_) if axis_in_child => format!("v_{k} = X_{k} v_{km} + d q̇_{k}"),
            Quantity::V(_) => format!("v_{k} = X_{k}(v_{km} + d q̇_{k})"),
            Quantity::W(_) if axis_in_child => format!("w_{k} = X_{k} w_{km} + d q̇_r,{k}"),
            Quantity::W(_) => format!("w_{k} = X_{k}(w_{km} + d q̇_r,{k})"),
            Quantity::Wd(_) if axis_in_child => format!("w'_{k} = X_{k} w'_{km} + d q̈_r,{k} + v_{k} × d q̇_r,{k}"),
            Quantity::Wd(_) => format!("w'_{k} = X_{k}(w'_{km} + d q̈_r,{k} + v_{km} × d q̇_r,{k})"),
            Quantity::E(_) => format!("ē_{k} = w_{k} − v_{k} = −e_{k}, the velocity error negated"),
            Quantity::F(_, i) => format!(
                "f_{k}^{0} = R_{0} w'_{k} + ½[v_{k} ×* (R_{0} w_{k}) + w_{k} ×* (R_{0} v_{k}) + R_{0} (w_{k} × v_{k})]",
                i + 1
            ),
            Quantity::ADot(_, i) => {
                format!("ȧ_{k}^{0} = −P_{k}^{0} e_{k}ᵀ f_{k}^{0} = P_{k}^{0} ē_{k}ᵀ f_{k}^{0}", i + 1)
            }
            Quantity::BigF(_) => format!("F_{k} = X_{}ᵀ F_{} + Σ_i f_{k}^i â_{k}^i", k + 1, k + 1),
            Quantity::Tau(_) if axis_in_child => format!("τ_{k} = dᵀ F_{k} − K_d,{k} s_{k}"),
            Quantity::Tau(_) => format!("τ_{k} = dᵀ(X_{k}ᵀ F_{k}) − K_d,{k} s_{k}"),
        }
    }
}

/// Traces one control cycle of the law. `input` follows [`Layout`]; the result is the flat
/// output (`τ` then `ȧ`). `observe` is told every quantity as soon as it is computed.
pub fn trace_law<S: Scalar>(robot: &Robot, input: &[S], observe: &mut dyn FnMut(Quantity, &[S])) -> Vec<S> {
    use InputBlock::*;
    let n = robot.dof();
    let layout = Layout { n };
    assert_eq!(input.len(), layout.input_len(), "input length does not match the robot");
    let get = |b: InputBlock, k: usize| input[layout.block(b).start + k];

    let mut qd_r = Vec::with_capacity(n);
    let mut qdd_r = Vec::with_capacity(n);
    let mut s = Vec::with_capacity(n);
    for k in 0..n {
        qd_r.push(get(QdDes, k) - get(Lambda, k) * (get(Q, k) - get(QDes, k)));
        observe(Quantity::Qdr(k), &qd_r[k..=k]);
        qdd_r.push(get(QddDes, k) - get(Lambda, k) * (get(Qd, k) - get(QdDes, k)));
        observe(Quantity::Qddr(k), &qdd_r[k..=k]);
        s.push(get(Qd, k) - qd_r[k]);
        observe(Quantity::S(k), &s[k..=k]);
    }

    let g = robot.gravity;
    let mut v: V6<S> = [S::zero(); 6];
    let mut w: V6<S> = [S::zero(); 6];
    let mut wd: V6<S> = std::array::from_fn(|i| if i < 3 { S::zero() } else { S::constant(-g[i - 3]) });
    let mut xs = Vec::with_capacity(n);
    let mut out = vec![S::zero(); layout.output_len()];
    let mut fs: Vec<[V6<S>; PARAMS_PER_LINK]> = Vec::with_capacity(n);
    for k in 0..n {
        let link = &robot.links[k];
        let x = link_transform(link, get(Q, k));
        observe(Quantity::X(k), x.as_flattened());
        let d = joint_axis::<S>(link);
        let in_parent = link.axis_in_parent();
        let v_prev = v;
        v = if in_parent {
            mat_vec(&x, &add(&v, &scale(&d, get(Qd, k))))
        } else {
            add(&mat_vec(&x, &v), &scale(&d, get(Qd, k)))
        };
        observe(Quantity::V(k), &v);
        w = if in_parent {
            mat_vec(&x, &add(&w, &scale(&d, qd_r[k])))
        } else {
            add(&mat_vec(&x, &w), &scale(&d, qd_r[k]))
        };
        observe(Quantity::W(k), &w);
        wd = if in_parent {
            let coriolis = mat_vec(&crm(&v_prev), &scale(&d, qd_r[k]));
            mat_vec(&x, &add(&add(&wd, &scale(&d, qdd_r[k])), &coriolis))
        } else {
            let coriolis = mat_vec(&crm(&v), &scale(&d, qd_r[k]));
            add(&add(&mat_vec(&x, &wd), &scale(&d, qdd_r[k])), &coriolis)
        };
        observe(Quantity::Wd(k), &wd);
        // ȧ = −P eᵀ f with e = v − w, computed as P ēᵀ f with ē = w − v, without a negation
        // per entry. IEEE negation is exact and rounding symmetric, so only the order in which
        // the DAG rebuilds a component's difference of sums can change the rounding.
        let e_bar = sub(&w, &v);
        observe(Quantity::E(k), &e_bar);
        // The bracket is bilinear in v, so its ½ goes into v once (exactly: ½ is a power of
        // two) instead of into every component of every column.
        let v_half = v.map(|x| x.scaled(0.5));
        let (crf_v, crf_w, w_x_v) = (crf(&v_half), crf(&w), mat_vec(&crm(&w), &v_half));
        let f: [V6<S>; PARAMS_PER_LINK] = std::array::from_fn(|i| {
            let r = basis::<S>(i);
            let bracket = add(
                &add(&mat_vec(&crf_v, &mat_vec(&r, &w)), &mat_vec(&crf_w, &mat_vec(&r, &v_half))),
                &mat_vec(&r, &w_x_v),
            );
            let f = add(&mat_vec(&r, &wd), &bracket);
            observe(Quantity::F(k, i), &f);
            let j = PARAMS_PER_LINK * k + i;
            out[n + j] = get(P, j) * dot(&e_bar, &f);
            observe(Quantity::ADot(k, i), &out[n + j..=n + j]);
            f
        });
        fs.push(f);
        xs.push(x);
    }

    let mut big_f: V6<S> = [S::zero(); 6];
    for k in (0..n).rev() {
        // The local force sum Σ_i f_k^i â_k^i on its own, then one addition onto the downward
        // chain: the columns' work stays off the chain (DEVELOPERS.md, "Generated code").
        let mut local: V6<S> = [S::zero(); 6];
        for (i, f) in fs[k].iter().enumerate() {
            local = add(&local, &scale(f, get(AHat, PARAMS_PER_LINK * k + i)));
        }
        big_f = if k + 1 < n { add(&mat_t_vec(&xs[k + 1], &big_f), &local) } else { local };
        observe(Quantity::BigF(k), &big_f);
        let link = &robot.links[k];
        let d = joint_axis::<S>(link);
        let tau = if link.axis_in_parent() { dot(&d, &mat_t_vec(&xs[k], &big_f)) } else { dot(&d, &big_f) };
        out[k] = tau - get(Kd, k) * s[k];
        observe(Quantity::Tau(k), &out[k..=k]);
    }
    out
}
