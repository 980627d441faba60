//! The register machine that runs a tape's code over lanes.
//!
//! Every register holds `lanes` values side by side (register r is `regs[r * lanes..][..lanes]`),
//! one per lane: per constraint of a block for a kernel of fixed stencil, per corner for the term
//! of a cyclic sum. Each instruction is dispatched once and then applied to all lanes in a loop
//! the compiler vectorises, so the cost of interpretation is paid once per instruction and block,
//! not once per instruction and constraint.

use rigidity_codegen::graph::{sign, step};
use rigidity_codegen::tape::{Instr, Reg};

/// What a load instruction reads: a graph variable or a graph parameter, by index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Load {
    Var(usize),
    Param(usize),
}

// Index loops over slices cut to one length: the form the compiler vectorises.
#[inline(always)]
fn unary(dst: &mut [f64], a: &[f64], f: impl Fn(f64) -> f64) {
    let a = &a[..dst.len()];
    for i in 0..dst.len() {
        dst[i] = f(a[i]);
    }
}

#[inline(always)]
fn binary(dst: &mut [f64], a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64) {
    let (a, b) = (&a[..dst.len()], &b[..dst.len()]);
    for i in 0..dst.len() {
        dst[i] = f(a[i], b[i]);
    }
}

/// Run `code` over `lanes` lanes; `load` fills the lanes of a variable or parameter.
/// `regs` holds at least `code.len() * lanes` values.
pub(super) fn run(
    code: &[Instr],
    regs: &mut [f64],
    lanes: usize,
    mut load: impl FnMut(Load, &mut [f64]),
) {
    for (d, ins) in code.iter().enumerate() {
        let (lo, hi) = regs.split_at_mut(d * lanes);
        let dst = &mut hi[..lanes];
        let r = |a: Reg| &lo[a as usize * lanes..][..lanes];
        match *ins {
            Instr::Var(i) => load(Load::Var(i as usize), dst),
            Instr::Param(i) => load(Load::Param(i as usize), dst),
            Instr::Const(x) => dst.fill(x),
            Instr::Add(a, b) => binary(dst, r(a), r(b), |x, y| x + y),
            Instr::Sub(a, b) => binary(dst, r(a), r(b), |x, y| x - y),
            Instr::Mul(a, b) => binary(dst, r(a), r(b), |x, y| x * y),
            Instr::Neg(a) => unary(dst, r(a), |x| -x),
            Instr::Powi(a, 2) => unary(dst, r(a), |x| x * x),
            Instr::Powi(a, n) => unary(dst, r(a), |x| x.powi(n)),
            Instr::Powf(a, c) => binary(dst, r(a), r(c), f64::powf),
            Instr::Sqrt(a) => unary(dst, r(a), f64::sqrt),
            Instr::Exp(a) => unary(dst, r(a), f64::exp),
            Instr::Ln(a) => unary(dst, r(a), f64::ln),
            Instr::Sin(a) => unary(dst, r(a), f64::sin),
            Instr::Cos(a) => unary(dst, r(a), f64::cos),
            Instr::Tan(a) => unary(dst, r(a), f64::tan),
            Instr::Atan2(y, x) => binary(dst, r(y), r(x), f64::atan2),
            Instr::Abs(a) => unary(dst, r(a), f64::abs),
            Instr::Acos(a) => unary(dst, r(a), f64::acos),
            Instr::Asin(a) => unary(dst, r(a), f64::asin),
            Instr::Sign(a) => unary(dst, r(a), sign),
            Instr::Step(a) => unary(dst, r(a), step),
            Instr::Recip(a) => unary(dst, r(a), |x| 1.0 / x),
        }
    }
}

/// The lanes of register `r`.
#[inline]
pub(super) fn lanes_of(regs: &[f64], r: Reg, lanes: usize) -> &[f64] {
    &regs[r as usize * lanes..][..lanes]
}
