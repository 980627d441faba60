//! A model as the core sees it: variables, constraint sets and trivial motions.
//!
//! Variables are numbered globally: the coordinates first (`0..n_coords`, in the model's order,
//! e.g. x0, y0, x1, y1, ...), then the global parameters (`n_coords..n_coords + n_params`, e.g. the
//! box shear gamma and a box dilation). Coordinates that are not pinned are the degrees of freedom
//! (dofs), numbered `0..n_dof` in the same order. The energy is E = sum_a f_a^2 / 2 over every
//! constraint of every set.
//!
//! [`assembly`] evaluates every constraint and assembles R, R^T R, P, H and the parameter blocks;
//! [`motions`] builds the trivial (Euclidean) motions a model declares; [`fd`] checks every
//! constraint's derivatives and the assembled ones against finite differences. The numbering of
//! variables and rows and the shared sparsity pattern are private to this module.

pub mod assembly;
pub mod fd;
mod layout;
pub mod motions;
mod pattern;

pub use crate::constraint::periodic::{LeesEdwards, PeriodicBox};
pub use pattern::MAX_STENCIL;

/// The parameters (indices into [`System::parameters`]) of a system's periodic box.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BoxParameters {
    lx: f64,
    ly: f64,
    lz: Option<f64>,
    shear: usize,
    dilation: usize,
}

use std::sync::{Arc, OnceLock};

use crate::constraint::{ConstraintSet, Order};
use crate::error::{Result, RigidityError};
use layout::Layout;
use pattern::{Pattern, MAX_STENCIL as MAX};

/// What stays fixed while the variables move: the constraint sets, the numbering of variables,
/// dofs and rows, the parameters' names and the sparsity pattern (built on first use). A
/// [`System`] and every [`Evaluation`](assembly::Evaluation) of it share one, so an evaluation
/// reads its own numbering and pattern and cannot be read with another system's.
pub(crate) struct Structure {
    sets: Vec<Box<dyn ConstraintSet>>,
    layout: Layout,
    param_names: Vec<String>,
    pattern: OnceLock<Pattern>,
}

impl Structure {
    /// The sparsity pattern of R and H, built on first use and kept (it depends on the
    /// stencils only).
    pub(crate) fn pattern(&self) -> &Pattern {
        self.pattern.get_or_init(|| Pattern::build(&self.layout, &self.sets))
    }
}

/// A named global parameter (the box shear `gamma`, the box dilation `dilation`).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Its name, for messages and reports.
    pub name: String,
    /// Its current value.
    pub value: f64,
}

/// Builds a [`System`]; see [`System::builder`].
pub struct SystemBuilder {
    coords: Vec<f64>,
    point_dim: usize,
    pinned: Vec<bool>,
    params: Vec<Parameter>,
    periodic: Option<BoxParameters>,
    sets: Vec<Box<dyn ConstraintSet>>,
    trivial: Option<Vec<Vec<f64>>>,
}

impl std::fmt::Debug for SystemBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SystemBuilder")
            .field("n_coords", &self.coords.len())
            .field("params", &self.params)
            .field("sets", &self.sets.len())
            .finish()
    }
}

impl SystemBuilder {
    /// Declare a global parameter and return its variable index (use it in stencils).
    pub fn add_parameter(&mut self, name: impl Into<String>, value: f64) -> usize {
        self.params.push(Parameter { name: name.into(), value });
        self.coords.len() + self.params.len() - 1
    }

    /// Declare the periodic box: its shear gamma (at `b.gamma`) and dilation eps (at 0) become
    /// global parameters, which the analysis differentiates for G and p. Returns the box as
    /// periodic constraints take it, with the two parameters' variable indices. A system has at
    /// most one box: a second call replaces the first one's role (its parameters remain).
    pub fn periodic_box(&mut self, b: PeriodicBox) -> LeesEdwards {
        let gamma_var = self.add_parameter("gamma", b.gamma);
        let dilation_var = self.add_parameter("dilation", 0.0);
        let first = self.coords.len();
        self.periodic = Some(BoxParameters {
            lx: b.lx,
            ly: b.ly,
            lz: b.lz,
            shear: gamma_var - first,
            dilation: dilation_var - first,
        });
        LeesEdwards { lx: b.lx, ly: b.ly, lz: b.lz, gamma_var, dilation_var }
    }

    /// Declare a global parameter (chaining form of [`add_parameter`](Self::add_parameter)).
    pub fn parameter(mut self, name: impl Into<String>, value: f64) -> Self {
        self.add_parameter(name, value);
        self
    }

    /// Hold point `p` fixed: its coordinates are read by constraints but are not dofs.
    pub fn pin_point(mut self, p: usize) -> Result<Self> {
        let d = self.point_dim;
        if (p + 1) * d > self.coords.len() {
            return Err(RigidityError::Invalid(format!(
                "pinned point {p} does not exist (there are {} points)",
                self.coords.len() / d
            )));
        }
        for c in p * d..(p + 1) * d {
            self.pinned[c] = true;
        }
        Ok(self)
    }

    /// Add a set of constraints.
    pub fn constraints(mut self, set: impl ConstraintSet + 'static) -> Self {
        self.sets.push(Box::new(set));
        self
    }

    /// Add a boxed set of constraints.
    pub fn boxed_constraints(mut self, set: Box<dyn ConstraintSet>) -> Self {
        self.sets.push(set);
        self
    }

    /// Declare the trivial motions, each a vector over the dofs, in place of the ones
    /// [`build`](Self::build) infers (see [`crate::system::motions`]). The analysis checks that R
    /// annihilates each of them.
    pub fn trivial_motions(mut self, motions: Vec<Vec<f64>>) -> Self {
        self.trivial = Some(motions);
        self
    }

    /// Check every stencil and build the system. Unless declared by
    /// [`trivial_motions`](Self::trivial_motions), the trivial motions are inferred from the
    /// boundary ([`System::rigid_motions`]): the translations in a periodic box (none if a point is
    /// pinned); with a free boundary the translations and rotations that move no pinned point
    /// (fewer for points on a line).
    pub fn build(self) -> Result<System> {
        let n_coords = self.coords.len();
        let n_vars = n_coords + self.params.len();
        for set in &self.sets {
            for a in 0..set.len() {
                let st = set.stencil(a);
                if st.len() > MAX {
                    return Err(RigidityError::BadStencil {
                        set: set.name().to_string(),
                        constraint: a,
                        len: st.len(),
                        reason: format!("more than the supported {}", MAX),
                    });
                }
                if let Some((slot, &var)) = st.iter().enumerate().find(|(_, &v)| v >= n_vars) {
                    return Err(RigidityError::StencilOutOfRange {
                        set: set.name().to_string(),
                        constraint: a,
                        slot,
                        var,
                        n_vars,
                    });
                }
            }
        }
        if let Some(b) = self.periodic {
            let box_dim = if b.lz.is_some() { 3 } else { 2 };
            if box_dim != self.point_dim {
                return Err(RigidityError::Invalid(format!(
                    "the periodic box is {box_dim}D and the points have {} coordinates",
                    self.point_dim
                )));
            }
        }
        let layout = Layout::new(&self.pinned, self.params.len(), &self.sets);
        let n_dof = layout.n_dof();
        let rigid = rigid_motions(&self.coords, self.point_dim, &self.pinned, self.periodic)?;
        let declared = self.trivial.is_some();
        let trivial = self.trivial.unwrap_or_else(|| rigid.clone());
        for (k, m) in trivial.iter().enumerate() {
            if m.len() != n_dof {
                return Err(RigidityError::Invalid(format!(
                    "trivial motion {k} has {} components, the system has {n_dof} dofs",
                    m.len()
                )));
            }
        }
        let param_names = self.params.iter().map(|p| p.name.clone()).collect();
        let structure =
            Arc::new(Structure { sets: self.sets, layout, param_names, pattern: OnceLock::new() });
        Ok(System {
            coords: self.coords,
            point_dim: self.point_dim,
            params: self.params,
            periodic: self.periodic,
            structure,
            trivial,
            declared,
            rigid,
        })
    }
}

/// The rigid motions of points `coords` (of `point_dim` components) that a boundary allows,
/// over the unpinned coordinates: in a periodic box the translations, none if a coordinate is
/// pinned; free, the translations and rotations that keep every pinned coordinate fixed
/// ([`motions::euclidean_motions`]).
fn rigid_motions(
    coords: &[f64],
    point_dim: usize,
    pinned: &[bool],
    periodic: Option<BoxParameters>,
) -> Result<Vec<Vec<f64>>> {
    // (A coordinate that is not finite is named by the first evaluation.)
    if coords.len() % point_dim != 0
        || !pinned.contains(&false)
        || !coords.iter().all(|x| x.is_finite())
    {
        return Ok(Vec::new());
    }
    if periodic.is_some() {
        if pinned.contains(&true) {
            return Ok(Vec::new());
        }
        let dof: Vec<Option<usize>> = (0..coords.len()).map(Some).collect();
        let n = coords.len() / point_dim;
        return Ok(motions::translations(n, point_dim, &dof, coords.len()));
    }
    motions::euclidean_motions(coords, point_dim, pinned)
}

/// Variables, constraint sets and trivial motions: everything the analysis needs.
pub struct System {
    coords: Vec<f64>,
    point_dim: usize,
    params: Vec<Parameter>,
    periodic: Option<BoxParameters>,
    structure: Arc<Structure>,
    trivial: Vec<Vec<f64>>,
    declared: bool,
    rigid: Vec<Vec<f64>>,
}

impl std::fmt::Debug for System {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("System")
            .field("n_coords", &self.coords.len())
            .field("n_dof", &self.n_dof())
            .field("params", &self.params)
            .field(
                "sets",
                &self.sets().iter().map(|s| (s.name().to_string(), s.len())).collect::<Vec<_>>(),
            )
            .finish()
    }
}

impl System {
    /// Start a system from its coordinates, grouped in points of `point_dim` components (the
    /// grouping names variables in messages and lets [`SystemBuilder::pin_point`] pin points).
    pub fn builder(coords: Vec<f64>, point_dim: usize) -> SystemBuilder {
        let point_dim = point_dim.max(1);
        let pinned = vec![false; coords.len()];
        SystemBuilder {
            coords,
            point_dim,
            pinned,
            params: Vec::new(),
            periodic: None,
            sets: Vec::new(),
            trivial: None,
        }
    }

    /// Number of coordinates (pinned ones included).
    pub fn n_coords(&self) -> usize {
        self.coords.len()
    }

    /// Number of global variables (coordinates and parameters).
    pub fn n_vars(&self) -> usize {
        self.coords.len() + self.params.len()
    }

    /// Number of degrees of freedom N_dof (unpinned coordinates).
    pub fn n_dof(&self) -> usize {
        self.layout().n_dof()
    }

    /// Number of constraints M over all sets.
    pub fn n_constraints(&self) -> usize {
        self.layout().n_constraints()
    }

    /// Components per point.
    pub fn point_dim(&self) -> usize {
        self.point_dim
    }

    /// Number of points (pinned ones included), the coordinates over the point dimension.
    pub fn n_points(&self) -> usize {
        self.coords.len() / self.point_dim.max(1)
    }

    /// A vector over the dofs (a zero mode, a witness, a column of the zero-mode basis) laid out
    /// per point: one row of `point_dim` entries per point, zero at the pinned coordinates. An
    /// error, naming both lengths, unless `v` has one entry per dof.
    pub fn per_point(&self, v: &[f64]) -> Result<Vec<Vec<f64>>> {
        if v.len() != self.n_dof() {
            return Err(RigidityError::Invalid(format!(
                "a vector over the dofs needs {} entries (one per dof), got {}",
                self.n_dof(),
                v.len()
            )));
        }
        let dim = self.point_dim.max(1);
        let mut out = vec![vec![0.0; dim]; self.n_points()];
        for (d, &x) in v.iter().enumerate() {
            let c = self.var_of_dof(d);
            out[c / dim][c % dim] = x;
        }
        Ok(out)
    }

    /// The constraint sets, in the order added; rows of R follow this order.
    pub fn sets(&self) -> &[Box<dyn ConstraintSet>] {
        &self.structure.sets
    }

    /// Global row of constraint `a` of set `s`.
    pub fn row(&self, s: usize, a: usize) -> usize {
        self.layout().row(s, a)
    }

    /// Set index and index within the set of global row `r`.
    pub fn locate_row(&self, r: usize) -> (usize, usize) {
        self.layout().locate_row(r)
    }

    /// All coordinates (pinned included).
    pub fn coordinates(&self) -> &[f64] {
        &self.coords
    }

    /// Replace all coordinates.
    pub fn set_coordinates(&mut self, coords: &[f64]) -> Result<()> {
        if coords.len() != self.coords.len() {
            return Err(RigidityError::Invalid(format!(
                "{} coordinates given, the system has {}",
                coords.len(),
                self.coords.len()
            )));
        }
        self.coords.copy_from_slice(coords);
        Ok(())
    }

    /// The dof values, in dof order.
    pub fn dofs(&self) -> Vec<f64> {
        self.layout().var_of_dof().iter().map(|&v| self.coords[v]).collect()
    }

    /// Replace the dof values.
    pub fn set_dofs(&mut self, x: &[f64]) -> Result<()> {
        if x.len() != self.n_dof() {
            return Err(RigidityError::Invalid(format!(
                "{} dof values given, the system has {}",
                x.len(),
                self.n_dof()
            )));
        }
        for (d, &v) in self.structure.layout.var_of_dof().iter().enumerate() {
            self.coords[v] = x[d];
        }
        Ok(())
    }

    /// Add `step * dx` to the dofs.
    pub fn displace(&mut self, dx: &[f64], step: f64) {
        for (d, &v) in self.structure.layout.var_of_dof().iter().enumerate() {
            self.coords[v] += step * dx[d];
        }
    }

    /// The global parameters.
    pub fn parameters(&self) -> &[Parameter] {
        &self.params
    }

    /// Index (into [`parameters`](Self::parameters)) of the parameter called `name`.
    pub fn parameter_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// The periodic box at the current shear, if the system has one.
    pub fn periodic_box(&self) -> Option<PeriodicBox> {
        self.periodic.map(|b| PeriodicBox {
            lx: b.lx,
            ly: b.ly,
            lz: b.lz,
            gamma: self.params[b.shear].value,
        })
    }

    /// Index (into [`parameters`](Self::parameters)) of the box shear gamma, if the system has
    /// a periodic box.
    pub fn shear_parameter(&self) -> Option<usize> {
        self.periodic.map(|b| b.shear)
    }

    /// Index (into [`parameters`](Self::parameters)) of the box dilation eps, if the system has
    /// a periodic box.
    pub fn dilation_parameter(&self) -> Option<usize> {
        self.periodic.map(|b| b.dilation)
    }

    /// The box volume V = lx ly (lx ly lz in 3D), if the system has a periodic box.
    pub fn volume(&self) -> Option<f64> {
        self.periodic.map(|b| b.lx * b.ly * b.lz.unwrap_or(1.0))
    }

    /// Set parameter `k` (index into [`parameters`](Self::parameters)).
    pub fn set_parameter(&mut self, k: usize, value: f64) {
        self.params[k].value = value;
    }

    /// Dof of global variable `var`, if it is one.
    pub fn dof_of_var(&self, var: usize) -> Option<usize> {
        self.layout().dof_of_var(var)
    }

    /// Global variable of dof `d`.
    pub fn var_of_dof(&self, d: usize) -> usize {
        self.layout().var_of_dof()[d]
    }

    /// Parameter index of global variable `var`, if it is a parameter.
    pub fn param_of_var(&self, var: usize) -> Option<usize> {
        self.layout().param_of_var(var)
    }

    /// The trivial motions the model supplied, over dofs.
    pub fn trivial_motions(&self) -> &[Vec<f64>] {
        &self.trivial
    }

    /// Whether the trivial motions were declared ([`SystemBuilder::trivial_motions`]) rather
    /// than inferred.
    pub fn trivial_motions_declared(&self) -> bool {
        self.declared
    }

    /// The rigid motions the boundary allows (the inferred trivial motions, also where others
    /// were declared): the analysis warns when R does not resist one that is not trivial.
    pub fn rigid_motions(&self) -> &[Vec<f64>] {
        &self.rigid
    }

    /// A readable name for global variable `var`: `point 17 y`, `gamma`.
    pub fn label(&self, var: usize) -> String {
        if let Some(k) = self.param_of_var(var) {
            return format!("parameter {}", self.params[k].name);
        }
        let d = self.point_dim;
        if d == 1 {
            return format!("coordinate {var}");
        }
        let axis = ["x", "y", "z"]
            .get(var % d)
            .map(|s| s.to_string())
            .unwrap_or_else(|| format!("{}", var % d));
        format!("point {} {axis}", var / d)
    }

    /// Current value of every global variable, coordinates then parameters; checks that all
    /// are finite.
    pub(crate) fn variable_values(&self) -> Result<Vec<f64>> {
        let mut v = Vec::with_capacity(self.n_vars());
        self.variable_values_into(&mut v)?;
        Ok(v)
    }

    /// As [`Self::variable_values`], into `v` (cleared first).
    pub(crate) fn variable_values_into(&self, v: &mut Vec<f64>) -> Result<()> {
        v.clear();
        v.extend_from_slice(&self.coords);
        v.extend(self.params.iter().map(|p| p.value));
        if let Some((var, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(RigidityError::NonFiniteVariable { var, label: self.label(var), value });
        }
        Ok(())
    }

    /// Value, gradient and Hessian of constraint `a` of set `s` alone, at the current variables.
    pub fn local_derivatives(
        &self,
        s: usize,
        a: usize,
        order: Order,
    ) -> Result<crate::constraint::LocalBuffers> {
        let vars = self.variable_values()?;
        let set = &self.sets()[s];
        let q: Vec<f64> = set.stencil(a).iter().map(|&v| vars[v]).collect();
        let mut out = crate::constraint::LocalBuffers::default();
        out.evaluate(&**set, a, &q, order).map_err(|e| RigidityError::Singular {
            set: set.name().to_string(),
            constraint: a,
            var: e.local_var.and_then(|k| set.stencil(a).get(k).copied()),
            label: e
                .local_var
                .and_then(|k| set.stencil(a).get(k).copied())
                .map(|v| self.label(v))
                .unwrap_or_default(),
            reason: e.reason,
        })?;
        Ok(out)
    }

    /// The numbering of variables, dofs and rows.
    pub(crate) fn layout(&self) -> &Layout {
        &self.structure.layout
    }

    /// The sets, numbering and pattern, shared with this system's evaluations.
    pub(crate) fn structure(&self) -> &Arc<Structure> {
        &self.structure
    }
}
