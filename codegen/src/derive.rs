//! Symbolic first and second derivatives of a graph's value with respect to its variables.
//!
//! For a value node F and variables v_0..v_{n-1}, the gradient dF/dv_i is one node per variable
//! and the Hessian d2F/dv_i dv_j one node per pair i <= j (the upper triangle; the matrix is
//! symmetric). Both are new nodes of the same graph, built by the chain rule of
//! [`Graph::derivative`], so hash-consing shares every subexpression between the value, the
//! gradient and the Hessian.

use std::collections::HashMap;

use crate::graph::{Graph, Id, Op};

/// The gradient and upper-triangle Hessian nodes of one value.
#[derive(Debug, Clone)]
pub struct Derivs {
    /// dF/dv_i.
    pub grad: Vec<Id>,
    /// hess[i][j - i] = d2F/dv_i dv_j for j >= i.
    pub hess: Vec<Vec<Id>>,
}

impl Derivs {
    /// d2F/dv_i dv_j from the stored upper triangle.
    pub fn h(&self, i: usize, j: usize) -> Id {
        if i <= j {
            self.hess[i][j - i]
        } else {
            self.hess[j][i - j]
        }
    }
}

/// Differentiate `value` with respect to variables `0..nvars`, twice.
pub fn derivatives(g: &mut Graph, value: Id, nvars: usize) -> Derivs {
    let mut memo = HashMap::new();
    let grad: Vec<Id> = (0..nvars).map(|v| g.derivative(value, v, &mut memo)).collect();
    let hess = (0..nvars)
        .map(|i| (i..nvars).map(|j| g.derivative(grad[i], j, &mut memo)).collect())
        .collect();
    Derivs { grad, hess }
}

/// Whether node `id` depends on a variable for which `pred` holds.
pub fn depends_on(g: &Graph, id: Id, pred: &dyn Fn(usize) -> bool) -> bool {
    let mut seen = vec![false; g.nodes.len()];
    let mut stack = vec![id];
    while let Some(n) = stack.pop() {
        if seen[n] {
            continue;
        }
        seen[n] = true;
        match g.nodes[n] {
            Op::Var(v) if pred(v) => return true,
            op => stack.extend(op.operands()),
        }
    }
    false
}
