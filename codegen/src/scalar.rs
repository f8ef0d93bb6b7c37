//! The `Scalar` trait: what the generic spatial code and the law need from a number.
//!
//! Three implementations: `f64` (numeric check of the generic code), [`Sym`] (the symbolic
//! trace that becomes the generated kernel) and [`Counted`] (counts every operation of the
//! dense formulation, folding nothing: the "naive" operation count).

use std::cell::Cell;
use std::ops::{Add, Mul, Neg, Sub};

use arcgen_controller::spatial::exact_sin_cos;

use crate::expr::{Sym, with_graph};

/// A number the law can be traced over.
pub trait Scalar: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self> {
    /// A constant.
    fn constant(c: f64) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// `0`.
    fn zero() -> Self {
        Self::constant(0.0)
    }
    /// `1`.
    fn one() -> Self {
        Self::constant(1.0)
    }
    /// `c·self`, kept as one value: over [`Sym`] the folding rules do not pull `c` out of the
    /// products it enters ([`crate::expr::Node::Scaled`]), so `c` is paid once here.
    fn scaled(self, c: f64) -> Self {
        Self::constant(c) * self
    }
    /// `(sin c, cos c)` of a constant angle, exact at multiples of π/2.
    fn sin_cos_const(c: f64) -> (Self, Self) {
        let (s, c) = exact_sin_cos(c);
        (Self::constant(s), Self::constant(c))
    }
}

impl Scalar for f64 {
    fn constant(c: f64) -> f64 {
        c
    }
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    fn cos(self) -> f64 {
        f64::cos(self)
    }
}

impl Scalar for Sym {
    fn constant(c: f64) -> Sym {
        Sym(with_graph(|g| g.constant(c)))
    }
    fn scaled(self, c: f64) -> Sym {
        Sym(with_graph(|g| g.scaled(c, self.0)))
    }
    fn sin(self) -> Sym {
        Sym(with_graph(|g| g.sin(self.0)))
    }
    fn cos(self) -> Sym {
        Sym(with_graph(|g| g.cos(self.0)))
    }
}

/// Operation counts: multiplications, additions (and subtractions), negations, sin/cos.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    /// Multiplications.
    pub mul: u64,
    /// Additions and subtractions.
    pub add: u64,
    /// Negations.
    pub neg: u64,
    /// Sines and cosines.
    pub trig: u64,
}

impl OpCount {
    /// Multiplications plus additions, the figure the design's targets use.
    pub fn arithmetic(&self) -> u64 {
        self.mul + self.add
    }
}

impl std::ops::AddAssign for OpCount {
    fn add_assign(&mut self, o: OpCount) {
        self.mul += o.mul;
        self.add += o.add;
        self.neg += o.neg;
        self.trig += o.trig;
    }
}

impl std::ops::Sub for OpCount {
    type Output = OpCount;
    fn sub(self, o: OpCount) -> OpCount {
        OpCount { mul: self.mul - o.mul, add: self.add - o.add, neg: self.neg - o.neg, trig: self.trig - o.trig }
    }
}

thread_local! {
    static COUNTS: Cell<OpCount> = const { Cell::new(OpCount { mul: 0, add: 0, neg: 0, trig: 0 }) };
}

/// A value-less scalar whose every operation is counted (nothing folds): tracing the law over
/// it measures the naive dense formulation.
#[derive(Clone, Copy, Debug)]
pub struct Counted;

impl Counted {
    /// Counts so far on this thread.
    pub fn counts() -> OpCount {
        COUNTS.with(Cell::get)
    }

    /// Resets this thread's counts to zero.
    pub fn reset() {
        COUNTS.with(|c| c.set(OpCount::default()));
    }

    fn bump(f: impl FnOnce(&mut OpCount)) -> Counted {
        COUNTS.with(|c| {
            let mut n = c.get();
            f(&mut n);
            c.set(n);
        });
        Counted
    }
}

impl Add for Counted {
    type Output = Counted;
    fn add(self, _: Counted) -> Counted {
        Counted::bump(|n| n.add += 1)
    }
}

impl Sub for Counted {
    type Output = Counted;
    fn sub(self, _: Counted) -> Counted {
        Counted::bump(|n| n.add += 1)
    }
}

impl Mul for Counted {
    type Output = Counted;
    fn mul(self, _: Counted) -> Counted {
        Counted::bump(|n| n.mul += 1)
    }
}

impl Neg for Counted {
    type Output = Counted;
    fn neg(self) -> Counted {
        Counted::bump(|n| n.neg += 1)
    }
}

impl Scalar for Counted {
    fn constant(_: f64) -> Counted {
        Counted
    }
    fn sin(self) -> Counted {
        Counted::bump(|n| n.trig += 1)
    }
    fn cos(self) -> Counted {
        Counted::bump(|n| n.trig += 1)
    }
}
