//! A hash-consed graph of scalar expressions, with constant folding and the identities that keep
//! derivative code small (x + 0, x * 1, x * 0, x - x, -(-x), commutative operands in one order).

use std::collections::HashMap;

/// Index of a node in its graph. Nodes are created bottom-up, so a node's operands always have
/// smaller indices: index order is a topological order.
pub type Id = usize;

/// A scalar operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Op {
    /// A constant (bits of an f64).
    Const(u64),
    /// A differentiated variable.
    Var(usize),
    /// A parameter: read at run time, not differentiated.
    Param(usize),
    Add(Id, Id),
    Sub(Id, Id),
    Mul(Id, Id),
    Neg(Id),
    Powi(Id, i32),
    /// x^c with c free of variables.
    Powf(Id, Id),
    Sqrt(Id),
    Exp(Id),
    Ln(Id),
    Sin(Id),
    Cos(Id),
    Tan(Id),
    Atan2(Id, Id),
    Abs(Id),
    Acos(Id),
    Asin(Id),
    /// sign(x), with sign(0) = 0 (the derivative of |x| away from 0, extended by 0).
    Sign(Id),
    /// The step 1 for x > 0, 0 for x <= 0 (the derivative of max(x, 0), taken as 0 at 0).
    Step(Id),
    /// 1 / x: divisions by one node share one reciprocal.
    Recip(Id),
}

/// sign(x), with sign(0) = 0: the derivative of |x|, extended by 0 at 0.
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The step 1 for x > 0, 0 for x <= 0.
pub fn step(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else {
        0.0
    }
}

impl Op {
    /// The nodes this operation reads (none, one or two).
    pub fn operands(self) -> impl Iterator<Item = Id> {
        let (a, b) = match self {
            Op::Const(_) | Op::Var(_) | Op::Param(_) => (None, None),
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Powf(a, b) | Op::Atan2(a, b) => {
                (Some(a), Some(b))
            }
            Op::Neg(a)
            | Op::Powi(a, _)
            | Op::Sqrt(a)
            | Op::Exp(a)
            | Op::Ln(a)
            | Op::Sin(a)
            | Op::Cos(a)
            | Op::Tan(a)
            | Op::Abs(a)
            | Op::Acos(a)
            | Op::Asin(a)
            | Op::Sign(a)
            | Op::Step(a)
            | Op::Recip(a) => (Some(a), None),
        };
        a.into_iter().chain(b)
    }
}

/// The graph.
#[derive(Debug, Default, Clone)]
pub struct Graph {
    pub nodes: Vec<Op>,
    index: HashMap<Op, Id>,
    /// Whether each node depends on a variable.
    varying: Vec<bool>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    fn intern(&mut self, op: Op) -> Id {
        if let Some(&id) = self.index.get(&op) {
            return id;
        }
        let varying = match op {
            Op::Const(_) | Op::Param(_) => false,
            Op::Var(_) => true,
            op => op.operands().any(|a| self.varying[a]),
        };
        let id = self.nodes.len();
        self.nodes.push(op);
        self.varying.push(varying);
        self.index.insert(op, id);
        id
    }

    /// Whether `id` depends on a variable.
    pub fn is_varying(&self, id: Id) -> bool {
        self.varying[id]
    }

    pub fn constant(&self, id: Id) -> Option<f64> {
        match self.nodes[id] {
            Op::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    pub fn c(&mut self, x: f64) -> Id {
        // One zero: -0.0 and 0.0 fold together.
        let x = if x == 0.0 { 0.0 } else { x };
        self.intern(Op::Const(x.to_bits()))
    }

    pub fn var(&mut self, i: usize) -> Id {
        self.intern(Op::Var(i))
    }

    pub fn param(&mut self, i: usize) -> Id {
        self.intern(Op::Param(i))
    }

    fn is(&self, id: Id, x: f64) -> bool {
        self.constant(id) == Some(x)
    }

    pub fn add(&mut self, a: Id, b: Id) -> Id {
        match (self.constant(a), self.constant(b)) {
            (Some(x), Some(y)) => return self.c(x + y),
            (Some(0.0), _) => return b,
            (_, Some(0.0)) => return a,
            _ => {}
        }
        if let Op::Neg(nb) = self.nodes[b] {
            return self.sub(a, nb);
        }
        if let Op::Neg(na) = self.nodes[a] {
            return self.sub(b, na);
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.intern(Op::Add(a, b))
    }

    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        match (self.constant(a), self.constant(b)) {
            (Some(x), Some(y)) => return self.c(x - y),
            (Some(0.0), _) => return self.neg(b),
            (_, Some(0.0)) => return a,
            _ => {}
        }
        if a == b {
            return self.c(0.0);
        }
        if let Op::Neg(nb) = self.nodes[b] {
            return self.add(a, nb);
        }
        self.intern(Op::Sub(a, b))
    }

    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        match (self.constant(a), self.constant(b)) {
            (Some(x), Some(y)) => return self.c(x * y),
            (Some(0.0), _) => return a,
            (_, Some(0.0)) => return b,
            (Some(1.0), _) => return b,
            (_, Some(1.0)) => return a,
            (Some(-1.0), _) => return self.neg(b),
            (_, Some(-1.0)) => return self.neg(a),
            _ => {}
        }
        // Pull negations out: (-a) b = -(a b).
        if let Op::Neg(na) = self.nodes[a] {
            let m = self.mul(na, b);
            return self.neg(m);
        }
        if let Op::Neg(nb) = self.nodes[b] {
            let m = self.mul(a, nb);
            return self.neg(m);
        }
        // Constants gather: c1 (c2 x) = (c1 c2) x.
        let (ca, cb) = (self.constant(a), self.constant(b));
        if let Some(c1) = ca.or(cb) {
            let other = if ca.is_some() { b } else { a };
            if let Op::Mul(x, y) = self.nodes[other] {
                if let Some(c2) = self.constant(x) {
                    let c = self.c(c1 * c2);
                    return self.mul(c, y);
                }
                if let Some(c2) = self.constant(y) {
                    let c = self.c(c1 * c2);
                    return self.mul(c, x);
                }
            }
        }
        if a == b {
            return self.intern(Op::Powi(a, 2));
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.intern(Op::Mul(a, b))
    }

    pub fn div(&mut self, a: Id, b: Id) -> Id {
        match (self.constant(a), self.constant(b)) {
            (Some(x), Some(y)) if y != 0.0 => return self.c(x / y),
            (Some(0.0), _) => return a,
            (_, Some(1.0)) => return a,
            (_, Some(-1.0)) => return self.neg(a),
            _ => {}
        }
        if a == b {
            return self.c(1.0);
        }
        if let Op::Neg(na) = self.nodes[a] {
            let d = self.div(na, b);
            return self.neg(d);
        }
        if let Some(y) = self.constant(b) {
            let r = self.c(1.0 / y);
            return self.mul(a, r);
        }
        // a / b = a * (1 / b): every quotient by b shares one division.
        let r = self.recip(b);
        self.mul(a, r)
    }

    pub fn recip(&mut self, a: Id) -> Id {
        if let Some(x) = self.constant(a) {
            return self.c(1.0 / x);
        }
        if let Op::Recip(x) = self.nodes[a] {
            return x;
        }
        self.intern(Op::Recip(a))
    }

    pub fn neg(&mut self, a: Id) -> Id {
        if let Some(x) = self.constant(a) {
            return self.c(-x);
        }
        if let Op::Neg(x) = self.nodes[a] {
            return x;
        }
        if let Op::Sub(x, y) = self.nodes[a] {
            return self.sub(y, x);
        }
        self.intern(Op::Neg(a))
    }

    pub fn powi(&mut self, a: Id, n: i32) -> Id {
        match n {
            0 => return self.c(1.0),
            1 => return a,
            _ => {}
        }
        if let Some(x) = self.constant(a) {
            return self.c(x.powi(n));
        }
        self.intern(Op::Powi(a, n))
    }

    pub fn powf(&mut self, a: Id, c: Id) -> Id {
        if self.is(c, 1.0) {
            return a;
        }
        if self.is(c, 0.0) {
            return self.c(1.0);
        }
        if self.is(c, 0.5) {
            return self.sqrt(a);
        }
        if let (Some(x), Some(y)) = (self.constant(a), self.constant(c)) {
            return self.c(x.powf(y));
        }
        self.intern(Op::Powf(a, c))
    }

    fn unary(&mut self, a: Id, f: fn(f64) -> f64, op: fn(Id) -> Op) -> Id {
        if let Some(x) = self.constant(a) {
            return self.c(f(x));
        }
        self.intern(op(a))
    }

    pub fn sqrt(&mut self, a: Id) -> Id {
        self.unary(a, f64::sqrt, Op::Sqrt)
    }
    pub fn exp(&mut self, a: Id) -> Id {
        self.unary(a, f64::exp, Op::Exp)
    }
    pub fn ln(&mut self, a: Id) -> Id {
        self.unary(a, f64::ln, Op::Ln)
    }
    pub fn sin(&mut self, a: Id) -> Id {
        self.unary(a, f64::sin, Op::Sin)
    }
    pub fn cos(&mut self, a: Id) -> Id {
        self.unary(a, f64::cos, Op::Cos)
    }
    pub fn tan(&mut self, a: Id) -> Id {
        self.unary(a, f64::tan, Op::Tan)
    }
    pub fn abs(&mut self, a: Id) -> Id {
        self.unary(a, f64::abs, Op::Abs)
    }
    pub fn sign(&mut self, a: Id) -> Id {
        self.unary(a, sign, Op::Sign)
    }
    pub fn step(&mut self, a: Id) -> Id {
        self.unary(a, step, Op::Step)
    }
    pub fn acos(&mut self, a: Id) -> Id {
        self.unary(a, f64::acos, Op::Acos)
    }
    pub fn asin(&mut self, a: Id) -> Id {
        self.unary(a, f64::asin, Op::Asin)
    }
    /// max(x, 0) = x step(x): its derivative is the step, 0 at and below 0.
    pub fn pos(&mut self, a: Id) -> Id {
        let st = self.step(a);
        self.mul(a, st)
    }
    pub fn atan2(&mut self, y: Id, x: Id) -> Id {
        if let (Some(a), Some(b)) = (self.constant(y), self.constant(x)) {
            return self.c(a.atan2(b));
        }
        self.intern(Op::Atan2(y, x))
    }

    /// d(node)/d(var), memoised in `memo` (one map per variable).
    pub fn derivative(&mut self, id: Id, var: usize, memo: &mut HashMap<(Id, usize), Id>) -> Id {
        if !self.varying[id] {
            return self.c(0.0);
        }
        if let Some(&d) = memo.get(&(id, var)) {
            return d;
        }
        let d = match self.nodes[id] {
            Op::Const(_) | Op::Param(_) => self.c(0.0),
            Op::Var(i) => self.c(if i == var { 1.0 } else { 0.0 }),
            Op::Add(a, b) => {
                let (da, db) = (self.derivative(a, var, memo), self.derivative(b, var, memo));
                self.add(da, db)
            }
            Op::Sub(a, b) => {
                let (da, db) = (self.derivative(a, var, memo), self.derivative(b, var, memo));
                self.sub(da, db)
            }
            Op::Mul(a, b) => {
                let (da, db) = (self.derivative(a, var, memo), self.derivative(b, var, memo));
                let (x, y) = (self.mul(da, b), self.mul(a, db));
                self.add(x, y)
            }
            Op::Neg(a) => {
                let da = self.derivative(a, var, memo);
                self.neg(da)
            }
            Op::Powi(a, n) => {
                let da = self.derivative(a, var, memo);
                let p = self.powi(a, n - 1);
                let k = self.c(n as f64);
                let t = self.mul(k, p);
                self.mul(t, da)
            }
            Op::Powf(a, c) => {
                let da = self.derivative(a, var, memo);
                let one = self.c(1.0);
                let cm1 = self.sub(c, one);
                let p = self.powf(a, cm1);
                let t = self.mul(c, p);
                self.mul(t, da)
            }
            Op::Sqrt(a) => {
                // (1/2) da / sqrt a
                let da = self.derivative(a, var, memo);
                let half = self.c(0.5);
                let r = self.recip(id);
                let t = self.mul(half, r);
                self.mul(t, da)
            }
            Op::Recip(a) => {
                // -da / a^2 = -(1/a)^2 da
                let da = self.derivative(a, var, memo);
                let r2 = self.powi(id, 2);
                let t = self.mul(r2, da);
                self.neg(t)
            }
            Op::Exp(a) => {
                let da = self.derivative(a, var, memo);
                self.mul(id, da)
            }
            Op::Ln(a) => {
                let da = self.derivative(a, var, memo);
                self.div(da, a)
            }
            Op::Sin(a) => {
                let da = self.derivative(a, var, memo);
                let c = self.cos(a);
                self.mul(c, da)
            }
            Op::Cos(a) => {
                let da = self.derivative(a, var, memo);
                let s = self.sin(a);
                let t = self.mul(s, da);
                self.neg(t)
            }
            Op::Tan(a) => {
                let da = self.derivative(a, var, memo);
                let one = self.c(1.0);
                let t2 = self.powi(id, 2);
                let s = self.add(one, t2);
                self.mul(s, da)
            }
            Op::Atan2(y, x) => {
                // (x dy - y dx) / (x^2 + y^2)
                let (dy, dx) = (self.derivative(y, var, memo), self.derivative(x, var, memo));
                let (a, b) = (self.mul(x, dy), self.mul(y, dx));
                let num = self.sub(a, b);
                let (x2, y2) = (self.powi(x, 2), self.powi(y, 2));
                let den = self.add(x2, y2);
                self.div(num, den)
            }
            Op::Abs(a) => {
                let da = self.derivative(a, var, memo);
                let s = self.sign(a);
                self.mul(s, da)
            }
            Op::Acos(a) | Op::Asin(a) => {
                // -+da / sqrt(1 - a^2)
                let da = self.derivative(a, var, memo);
                let one = self.c(1.0);
                let a2 = self.powi(a, 2);
                let m = self.sub(one, a2);
                let r = self.sqrt(m);
                let d = self.div(da, r);
                if matches!(self.nodes[id], Op::Acos(_)) {
                    self.neg(d)
                } else {
                    d
                }
            }
            Op::Sign(_) | Op::Step(_) => self.c(0.0),
        };
        memo.insert((id, var), d);
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identities_fold() {
        let mut g = Graph::new();
        let x = g.var(0);
        let zero = g.c(0.0);
        let one = g.c(1.0);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.mul(x, one), x);
        assert_eq!(g.mul(x, zero), zero);
        assert_eq!(g.sub(x, x), zero);
        let nx = g.neg(x);
        assert_eq!(g.neg(nx), x);
        let y = g.var(1);
        // Commutative operands are ordered: x y and y x are one node.
        assert_eq!(g.mul(x, y), g.mul(y, x));
        assert_eq!(g.add(x, y), g.add(y, x));
    }

    #[test]
    fn derivative_of_a_product_and_a_root() {
        let mut g = Graph::new();
        let (x, y) = (g.var(0), g.var(1));
        let xy = g.mul(x, y);
        let mut memo = HashMap::new();
        assert_eq!(g.derivative(xy, 0, &mut memo), y);
        let r = g.sqrt(x);
        let d = g.derivative(r, 0, &mut memo);
        // 0.5 / sqrt x: a constant times a reciprocal.
        match g.nodes[d] {
            Op::Mul(c, r) => {
                assert_eq!(g.constant(c), Some(0.5));
                assert!(matches!(g.nodes[r], Op::Recip(_)));
            }
            ref other => panic!("{other:?}"),
        }
    }
}
