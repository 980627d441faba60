//! The run-time back-end's program: the nodes of one graph that a value, its gradient and its
//! Hessian need, in an order that computes every operand before its use.
//!
//! A [`Block`] is one graph (the outer expression, or the term of one cyclic sum) as a list of
//! [`Instr`]uctions; instruction `r` writes register `r`, so registers are numbered as the code.
//! The code comes in three phases: `code[..value_end]` computes the value, `code[..gradient_end]`
//! the gradient as well, the whole code the Hessian too; an evaluation runs only the phases it
//! needs. The gradient and the Hessian's upper triangle are lists of the registers holding their
//! non-zero entries (entries that fold to the constant 0 are not computed). A [`Tape`] is one
//! constraint: its outer block and one block per cyclic sum, combined by the chain rule exactly
//! as the compile-time emitter combines them.

use crate::derive::derivatives;
use crate::graph::{Graph, Id, Op};
use crate::lower::{Lowered, ParamRef, Program, Slot};
use crate::spec::{InputKind, ParamKind, Periodic, Spec};

/// A register: the index of the instruction that writes it.
pub type Reg = u32;

/// One operation, reading registers written earlier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Instr {
    /// Graph variable `i` (its meaning is [`Block::vars`]`[i]`).
    Var(u32),
    /// Graph parameter `i` (its meaning is [`Block::params`]`[i]`).
    Param(u32),
    Const(f64),
    Add(Reg, Reg),
    Sub(Reg, Reg),
    Mul(Reg, Reg),
    Neg(Reg),
    Powi(Reg, i32),
    Powf(Reg, Reg),
    Sqrt(Reg),
    Exp(Reg),
    Ln(Reg),
    Sin(Reg),
    Cos(Reg),
    Tan(Reg),
    Atan2(Reg, Reg),
    Abs(Reg),
    Acos(Reg),
    Asin(Reg),
    /// sign(x), 0 at 0.
    Sign(Reg),
    /// 1 for x > 0, else 0.
    Step(Reg),
    Recip(Reg),
}

/// One graph with its derivatives, as code.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    pub code: Vec<Instr>,
    /// End of the value phase.
    pub value_end: usize,
    /// End of the gradient phase.
    pub gradient_end: usize,
    /// What each graph variable stands for.
    pub vars: Vec<Slot>,
    /// What each graph parameter reads.
    pub params: Vec<ParamRef>,
    /// The register holding the value.
    pub value: Reg,
    /// (variable, register) for every non-zero gradient entry.
    pub gradient: Vec<(usize, Reg)>,
    /// (i, j, register), i <= j, for every non-zero entry of the Hessian's upper triangle.
    pub hessian: Vec<(usize, usize, Reg)>,
}

/// One compiled constraint.
#[derive(Debug, Clone, PartialEq)]
pub struct Tape {
    /// The function's name.
    pub name: String,
    /// Its doc comment, lines joined.
    pub doc: String,
    /// The differentiated inputs, in stencil order.
    pub inputs: Vec<(String, InputKind)>,
    /// The parameters, in declaration order.
    pub params: Vec<(String, ParamKind)>,
    /// The outer expression (its variables: fixed slots and the sums' values).
    pub outer: Block,
    /// The term of each cyclic sum (its variables: fixed slots and corner slots).
    pub sums: Vec<Block>,
    /// The input index of each sum's polygon, whose corners its corner slots are.
    pub sum_polygon: Vec<usize>,
    /// For each parameter: the input index of the polygon a per-corner parameter follows.
    pub param_polygon: Vec<Option<usize>>,
    /// The value is `pos(..)` ([`Spec::one_sided`]).
    pub one_sided: bool,
    /// Where a periodic constraint's implicit inputs and parameters sit ([`Spec::periodic`]).
    pub periodic: Option<Periodic>,
}

impl Tape {
    /// Order the lowered program into code.
    pub fn new(spec: &Spec, prog: Program) -> Self {
        let Program { mut outer, value, sums, sum_polygon, param_polygon } = prog;
        let outer = Block::new(&mut outer, value);
        let sums = sums.into_iter().map(|(mut w, t)| Block::new(&mut w, t)).collect();
        Self {
            name: spec.name.to_string(),
            doc: doc_text(&spec.attrs),
            inputs: spec.inputs.iter().map(|i| (i.name.to_string(), i.kind)).collect(),
            params: spec.params.iter().map(|p| (p.name.to_string(), p.kind)).collect(),
            outer,
            sums,
            sum_polygon,
            param_polygon,
            one_sided: spec.one_sided(),
            periodic: spec.periodic.clone(),
        }
    }

    /// Whether the constraint reads a polygon (its stencil length is then 2 or 3 per corner plus
    /// the fixed slots).
    pub fn has_polygon(&self) -> bool {
        self.inputs.iter().any(|(_, k)| k.is_polygon())
    }

    /// The input indices of the polygons, in order.
    pub fn polygons(&self) -> Vec<usize> {
        (0..self.inputs.len()).filter(|&i| self.inputs[i].1.is_polygon()).collect()
    }

    /// Stencil slots of the inputs other than the polygons.
    pub fn fixed_slots(&self) -> usize {
        self.inputs.iter().map(|(_, k)| k.fixed_slots()).sum()
    }
}

fn doc_text(attrs: &[syn::Attribute]) -> String {
    let lines: Vec<String> = attrs
        .iter()
        .filter_map(|a| match &a.meta {
            syn::Meta::NameValue(nv) => match &nv.value {
                syn::Expr::Lit(syn::ExprLit { lit: syn::Lit::Str(s), .. }) => {
                    Some(s.value().trim().to_string())
                }
                _ => None,
            },
            _ => None,
        })
        .collect();
    lines.join(" ").trim().to_string()
}

/// Code for the nodes of one graph, each emitted once.
struct Coder<'a> {
    g: &'a Graph,
    reg: Vec<Option<Reg>>,
    code: Vec<Instr>,
}

impl Coder<'_> {
    /// Emit every node `roots` need that is not emitted yet, in index order (operands first).
    fn emit(&mut self, roots: &[Id]) {
        let mut need = vec![false; self.g.nodes.len()];
        let mut stack: Vec<Id> = roots.to_vec();
        while let Some(id) = stack.pop() {
            if need[id] || self.reg[id].is_some() {
                continue;
            }
            need[id] = true;
            stack.extend(self.g.nodes[id].operands());
        }
        for id in (0..self.g.nodes.len()).filter(|&id| need[id]) {
            let r = |a: Id| self.reg[a].expect("operands come first");
            let ins = match self.g.nodes[id] {
                Op::Const(bits) => Instr::Const(f64::from_bits(bits)),
                Op::Var(i) => Instr::Var(i as u32),
                Op::Param(i) => Instr::Param(i as u32),
                Op::Add(a, b) => Instr::Add(r(a), r(b)),
                Op::Sub(a, b) => Instr::Sub(r(a), r(b)),
                Op::Mul(a, b) => Instr::Mul(r(a), r(b)),
                Op::Neg(a) => Instr::Neg(r(a)),
                Op::Powi(a, n) => Instr::Powi(r(a), n),
                Op::Powf(a, c) => Instr::Powf(r(a), r(c)),
                Op::Sqrt(a) => Instr::Sqrt(r(a)),
                Op::Exp(a) => Instr::Exp(r(a)),
                Op::Ln(a) => Instr::Ln(r(a)),
                Op::Sin(a) => Instr::Sin(r(a)),
                Op::Cos(a) => Instr::Cos(r(a)),
                Op::Tan(a) => Instr::Tan(r(a)),
                Op::Atan2(y, x) => Instr::Atan2(r(y), r(x)),
                Op::Abs(a) => Instr::Abs(r(a)),
                Op::Acos(a) => Instr::Acos(r(a)),
                Op::Asin(a) => Instr::Asin(r(a)),
                Op::Sign(a) => Instr::Sign(r(a)),
                Op::Step(a) => Instr::Step(r(a)),
                Op::Recip(a) => Instr::Recip(r(a)),
            };
            self.reg[id] = Some(self.code.len() as Reg);
            self.code.push(ins);
        }
    }
}

impl Block {
    fn new(low: &mut Lowered, value: Id) -> Self {
        let nvars = low.vars.len();
        let d = derivatives(&mut low.graph, value, nvars);
        let g = &low.graph;
        let nonzero = |id: Id| g.constant(id) != Some(0.0);
        let grad: Vec<(usize, Id)> =
            d.grad.iter().copied().enumerate().filter(|&(_, id)| nonzero(id)).collect();
        let hess: Vec<(usize, usize, Id)> = (0..nvars)
            .flat_map(|i| (i..nvars).map(move |j| (i, j)))
            .map(|(i, j)| (i, j, d.h(i, j)))
            .filter(|&(_, _, id)| nonzero(id))
            .collect();
        let mut c = Coder { g, reg: vec![None; g.nodes.len()], code: Vec::new() };
        c.emit(&[value]);
        let value_end = c.code.len();
        c.emit(&grad.iter().map(|&(_, id)| id).collect::<Vec<_>>());
        let gradient_end = c.code.len();
        c.emit(&hess.iter().map(|&(_, _, id)| id).collect::<Vec<_>>());
        let reg = |id: Id| c.reg[id].expect("every root is emitted");
        Self {
            value: reg(value),
            gradient: grad.iter().map(|&(i, id)| (i, reg(id))).collect(),
            hessian: hess.iter().map(|&(i, j, id)| (i, j, reg(id))).collect(),
            code: c.code,
            value_end,
            gradient_end,
            vars: low.vars.clone(),
            params: low.params.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_order_operands_first_and_skip_zero_entries() {
        let tapes = crate::compile("fn f(x: f64, y: f64) -> f64 { x * x * y + 3.0 * x }").unwrap();
        let b = &tapes[0].outer;
        for (r, ins) in b.code.iter().enumerate() {
            let ops: Vec<Reg> = match *ins {
                Instr::Add(a, c) | Instr::Sub(a, c) | Instr::Mul(a, c) => vec![a, c],
                Instr::Powi(a, _) => vec![a],
                _ => vec![],
            };
            assert!(ops.iter().all(|&a| (a as usize) < r), "{ins:?} at {r}");
        }
        assert!(b.value_end <= b.gradient_end && b.gradient_end <= b.code.len());
        // d2f/dy2 = 0 is not an entry; d2f/dx2 = 2y and d2f/dxdy = 2x are.
        assert_eq!(b.hessian.iter().map(|&(i, j, _)| (i, j)).collect::<Vec<_>>(), [(0, 0), (0, 1)]);
        assert_eq!(b.gradient.len(), 2);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = crate::compile("fn f(x: f64) -> f64 {\n    x + foo\n}").unwrap_err();
        assert_eq!(e.len(), 1);
        assert_eq!((e[0].line, e[0].column), (2, 9), "{}", e[0]);
        assert!(e[0].message.contains("cannot find `foo`"), "{}", e[0]);
    }
}
