//! Spring networks (kind `spring`): E = k_l sum_a (L_a - l0_a)^2, f_a = sqrt(2 k_l) (L_a - l0_a), in a
//! periodic box with Lees-Edwards shear. The constraint is the DSL spring of
//! [`rigidity_core::constraint::spring::DslSpring`].

use rigidity_core::constraint::spring::{dsl_spring_set, Spring};
use rigidity_core::system::motions::translations;
use rigidity_core::System;

use crate::error::ModelError;
use crate::format::config::Configuration;

/// The system of a `spring` configuration: parameters `gamma` and `dilation`, two translations.
pub fn spring_system(cfg: &Configuration) -> Result<System, ModelError> {
    let bx = cfg
        .periodic_box
        .ok_or_else(|| ModelError::Invalid("a spring network needs a periodic box".into()))?;
    let k_l = cfg.param("k_l")?;
    if k_l < 0.0 {
        return Err(ModelError::Key {
            key: "params.k_l".into(),
            message: format!("stiffness must be non-negative, found {k_l}"),
        });
    }
    let rest = match cfg.param_array("rest_lengths")? {
        Some(r) => r,
        None => vec![cfg.param("l0")?; cfg.edges.len()],
    };
    let springs: Vec<Spring> = cfg
        .edges
        .iter()
        .zip(&rest)
        .map(|(e, &l0)| Spring { i: e.i, j: e.j, shift: e.shift, rest_length: l0 })
        .collect();
    let mut b = System::builder(cfg.positions.clone(), 2);
    let lattice = b.periodic_box(bx);
    let n = cfg.n_points();
    let dof: Vec<Option<usize>> = (0..2 * n).map(Some).collect();
    Ok(b.constraints(dsl_spring_set(&springs, lattice, k_l))
        .trivial_motions(translations(n, 2, &dof, 2 * n))
        .build()?)
}
