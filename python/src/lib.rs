//! # rigidity-python
//!
//! The compiled half of the Python package `rigidity` (the module `rigidity._native`): a
//! [`Model`] holds one `rigidity/1` configuration and does on it what the `rigidity` command
//! does — minimise, assemble, analyse, check derivatives — through `rigidity_models::work`, so
//! that the CLI and Python give the same numbers and the same messages. Arrays cross as numpy
//! arrays, copied once each way; the GIL is released while the engine works.
//!
//! The Python half (`python/rigidity/__init__.py`) wraps these in the user's API: the model
//! constructors, `scipy.sparse` matrices and the typed `Report`.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rigidity_core::analysis::{AnalysisOptions, Stage};
use rigidity_core::faer::sparse::SparseColMat;
use rigidity_core::Method;
use rigidity_models::format::config::{Edge, Kind};
use rigidity_models::generate::Preparation;
use rigidity_models::model::minimize::Progress;
use rigidity_models::model::Model as BuiltModel;
use rigidity_models::work::{
    check_configuration, minimize_configuration, MinimizeSettings, PreparedAnalysis,
};
use rigidity_models::{build_system, Configuration, ModelError};

create_exception!(
    rigidity,
    RigidityError,
    PyValueError,
    "Bad input or a computation that cannot go on; the message names the key, item or index."
);

/// A model error as a Python exception: a file that cannot be read or written is an `OSError`,
/// everything else (bad input, named) a `RigidityError`, which is a `ValueError`.
fn to_py(e: ModelError) -> PyErr {
    match e {
        ModelError::Io { .. } => PyOSError::new_err(e.to_string()),
        ModelError::Interrupted => PyKeyboardInterrupt::new_err(e.to_string()),
        e => RigidityError::new_err(e.to_string()),
    }
}

/// One configuration (`rigidity/1`) and the work done on it.
#[pyclass(module = "rigidity._native", name = "Model")]
pub struct Model {
    cfg: Configuration,
    /// The system built from `cfg`, kept for the calls that read it (`size`, `dof_coordinates`,
    /// `assemble`, taken by `analyze`) until `cfg` changes (new positions, a minimisation).
    built: Mutex<Option<BuiltModel>>,
}

/// Run the engine's `f` with the GIL released and subnormals flushed to zero as the CLI runs
/// (on this thread only while `f` runs: numpy's arithmetic on it keeps its subnormals).
fn engine<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> T {
    py.detach(|| rigidity_core::linalg::subnormal::with_subnormals_flushed(f))
}

/// How often a long computation looks at Ctrl-C and shows its progress.
const TICK: Duration = Duration::from_millis(200);

/// A minimisation's progress line.
fn progress_line(p: &Progress) -> String {
    match *p {
        Progress::Fire { steps, max_force, target } => {
            format!("FIRE step {steps}: max |F| {max_force:.3e} (to {target:.1e})")
        }
        Progress::Newton { steps, max_force, energy, .. } => {
            format!("Newton step {steps}: max |F| {max_force:.3e}, E {energy:.12e}")
        }
        Progress::HandBack { max_force, .. } => {
            format!("Newton stopped at max |F| {max_force:.3e}: back to FIRE")
        }
    }
}

/// Write `text` to Python's `sys.stderr` (a notebook shows it under the cell).
fn to_stderr(py: Python<'_>, text: &str) {
    if let Ok(err) = py.import("sys").and_then(|s| s.getattr("stderr")) {
        let _ = err.call_method1("write", (text,));
        let _ = err.call_method0("flush");
    }
}

/// A numpy array of `rows` x `cols` from a column-major matrix.
fn mat_to_numpy<'py>(
    py: Python<'py>,
    m: &rigidity_core::faer::Mat<f64>,
) -> Bound<'py, PyArray2<f64>> {
    let (r, c) = (m.nrows(), m.ncols());
    let flat: Vec<f64> = (0..r).flat_map(|i| (0..c).map(move |j| m[(i, j)])).collect();
    flat.into_pyarray(py).reshape([r, c]).expect("the size is rows x cols")
}

/// A sparse matrix as (data, indices, indptr, shape) in compressed sparse column form.
fn csc<'py>(py: Python<'py>, m: &SparseColMat<usize, f64>) -> Bound<'py, PyDict> {
    let d = PyDict::new(py);
    let s = m.symbolic();
    let _ = d.set_item("data", m.val().to_vec().into_pyarray(py));
    let idx: Vec<i64> = s.row_idx().iter().map(|&i| i as i64).collect();
    let ptr: Vec<i64> = s.col_ptr().iter().map(|&i| i as i64).collect();
    let _ = d.set_item("indices", idx.into_pyarray(py));
    let _ = d.set_item("indptr", ptr.into_pyarray(py));
    let _ = d.set_item("shape", (m.nrows(), m.ncols()));
    d
}

impl Model {
    /// A model of `cfg` after the format's own checks (the messages name the key), as a file
    /// read by the CLI would be.
    fn checked(cfg: &Configuration) -> PyResult<Self> {
        let cfg = Configuration::from_value(&cfg.to_value()).map_err(to_py)?;
        Self::compiled(cfg)
    }

    /// A model of `cfg`, whose own constraints (kind `model`) are compiled now, so that an
    /// error in their source or stencils is raised where the model is made.
    fn compiled(cfg: Configuration) -> PyResult<Self> {
        let built =
            if cfg.kind == Kind::Model { Some(build_system(&cfg).map_err(to_py)?) } else { None };
        Ok(Self { cfg, built: Mutex::new(built) })
    }

    /// A model of `cfg`, its system built when first needed.
    fn new(cfg: Configuration) -> Self {
        Self { cfg, built: Mutex::new(None) }
    }

    /// Run `f` on the built system (built now if it is not yet), with the GIL released.
    fn with_built<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut BuiltModel) -> Result<T, ModelError> + Send,
    ) -> PyResult<T> {
        engine(py, || {
            // A call that panicked while holding it leaves a system of unknown state: dropped.
            let mut built = self.built.lock().unwrap_or_else(|poisoned| {
                let mut g = poisoned.into_inner();
                *g = None;
                g
            });
            if built.is_none() {
                *built = Some(build_system(&self.cfg)?);
            }
            f(built.as_mut().expect("built above"))
        })
        .map_err(to_py)
    }

    /// The built system taken out of the cache, or built now (for work that keeps it).
    fn take_built(&self) -> Result<BuiltModel, ModelError> {
        let cached = self.built.lock().map(|mut b| b.take()).unwrap_or(None);
        cached.map_or_else(|| build_system(&self.cfg), Ok)
    }

    /// `cfg` changed: the built system no longer describes it.
    fn forget_built(&mut self) {
        *self.built.get_mut().unwrap_or_else(|p| p.into_inner()) = None;
    }
}

#[pymethods]
impl Model {
    /// Read a configuration (`rigidity/1`) from `path`.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let cfg = engine(py, || Configuration::read(&path)).map_err(to_py)?;
        Self::compiled(cfg)
    }

    /// A configuration from its JSON text.
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<Self> {
        let cfg = engine(py, || Configuration::parse(text)).map_err(to_py)?;
        Self::compiled(cfg)
    }

    /// Write the configuration to `path` (atomically, as the CLI's `-o`).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        engine(py, || self.cfg.write(&path)).map_err(to_py)
    }

    /// The configuration as JSON text, as `save` writes it.
    fn to_json(&self) -> String {
        format!("{}\n", serde_json::to_string_pretty(&self.cfg.to_value()).unwrap_or_default())
    }

    /// A bar framework: f_a = |x_j - x_i| - L_a over `edges` (pairs of point indices),
    /// `positions` an (n, 2) or (n, 3) array, `lengths` the rest lengths (the current ones if
    /// not given), `pinned` point indices that are not degrees of freedom.
    #[staticmethod]
    #[pyo3(signature = (positions, edges, pinned=None, lengths=None))]
    fn framework(
        positions: PyReadonlyArray2<'_, f64>,
        edges: PyReadonlyArray2<'_, i64>,
        pinned: Option<Vec<i64>>,
        lengths: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let x = positions.as_array();
        let dim = x.ncols();
        if x.nrows() > 0 && !(dim == 2 || dim == 3) {
            return Err(RigidityError::new_err(format!(
                "positions: points have 2 or 3 coordinates, got an array of shape ({}, {dim})",
                x.nrows()
            )));
        }
        let e = edges.as_array();
        if e.nrows() > 0 && e.ncols() != 2 {
            return Err(RigidityError::new_err(format!(
                "edges: an (m, 2) array of point indices, got shape ({}, {})",
                e.nrows(),
                e.ncols()
            )));
        }
        let index = |what: &str, k: usize, v: i64| -> PyResult<usize> {
            usize::try_from(v)
                .map_err(|_| RigidityError::new_err(format!("{what}[{k}]: a point index, got {v}")))
        };
        let mut list = Vec::with_capacity(e.nrows());
        for (k, row) in e.rows().into_iter().enumerate() {
            let (i, j) = (index("edges", k, row[0])?, index("edges", k, row[1])?);
            list.push(Edge { i, j, shift: [0, 0] });
        }
        let pinned = pinned
            .unwrap_or_default()
            .into_iter()
            .enumerate()
            .map(|(k, p)| index("pinned", k, p))
            .collect::<PyResult<Vec<_>>>()?;
        let mut params = serde_json::Map::new();
        if let Some(l) = lengths {
            params.insert("lengths".into(), serde_json::json!(l.as_array().to_vec()));
        }
        let cfg = Configuration {
            kind: Kind::Framework,
            periodic_box: None,
            dim: dim.max(2),
            positions: x.iter().copied().collect(),
            params,
            edges: list,
            cells: Vec::new(),
            radii: Vec::new(),
            pinned,
            model: None,
            metadata: serde_json::Map::new(),
        };
        Self::checked(&cfg)
    }

    /// A spring network on the edges of a periodic Voronoi tessellation of `cells` random
    /// points (2 cells vertices, 3 cells springs), unminimised: E = k_l sum (L - l0)^2.
    #[staticmethod]
    #[pyo3(signature = (cells, seed, l0=0.61, k_l=2.0, relax=5))]
    fn spring_network(
        py: Python<'_>,
        cells: usize,
        seed: u64,
        l0: f64,
        k_l: f64,
        relax: usize,
    ) -> PyResult<Self> {
        let prep = Preparation { cells, seed, lloyd: relax, spv: None };
        let cfg = engine(py, || rigidity_models::generate::spring_network(&prep, k_l, l0))
            .map_err(to_py)?;
        Ok(Self::new(cfg))
    }

    /// A vertex model on the cells of a periodic Voronoi tessellation, unminimised:
    /// E = sum_i [k_a (A_i - a0)^2 + k_p (P_i - p0)^2].
    #[staticmethod]
    #[pyo3(signature = (cells, seed, p0, k_a=1.0, k_p=1.0, a0=1.0, relax=5))]
    fn vertex_model(
        py: Python<'_>,
        cells: usize,
        seed: u64,
        p0: f64,
        k_a: f64,
        k_p: f64,
        a0: f64,
        relax: usize,
    ) -> PyResult<Self> {
        let prep = Preparation { cells, seed, lloyd: relax, spv: None };
        let cfg = engine(py, || rigidity_models::generate::vertex_model(&prep, k_a, k_p, a0, p0))
            .map_err(to_py)?;
        Ok(Self::new(cfg))
    }

    /// A Voronoi (SPV) model: `cells` random centres relaxed by `relax` Lloyd steps and then
    /// `spv_steps` steps of SPV dynamics (cellGPU's defaults), the energy of their Voronoi cells
    /// E = sum_i [k_a (A_i - a0)^2 + k_p (P_i - p0)^2], unminimised.
    #[staticmethod]
    #[pyo3(signature = (cells, seed, p0, k_a=1.0, k_p=1.0, a0=1.0, relax=5, spv_steps=0))]
    #[allow(clippy::too_many_arguments)]
    fn voronoi_model(
        py: Python<'_>,
        cells: usize,
        seed: u64,
        p0: f64,
        k_a: f64,
        k_p: f64,
        a0: f64,
        relax: usize,
        spv_steps: usize,
    ) -> PyResult<Self> {
        use rigidity_models::model::voronoi::spv::SpvOptions;
        let spv =
            (spv_steps > 0).then(|| SpvOptions { steps: spv_steps, seed, ..Default::default() });
        let prep = Preparation { cells, seed, lloyd: relax, spv };
        let cfg = engine(py, || rigidity_models::generate::voronoi_model(&prep, k_a, k_p, a0, p0))
            .map_err(to_py)?;
        Ok(Self::new(cfg))
    }

    /// A jammed packing of `n` soft disks (the paper's protocol: compress until the pressure
    /// is positive, then bisect the packing fraction to the jamming point).
    #[staticmethod]
    #[pyo3(signature = (n, seed, polydispersity=0.2))]
    fn jammed_disks(py: Python<'_>, n: usize, seed: u64, polydispersity: f64) -> PyResult<Self> {
        use rigidity_models::model::jamming::{jam, JammingOptions};
        let opts = JammingOptions { n, seed, polydispersity, ..Default::default() };
        let j = engine(py, || jam(&opts, |_| {})).map_err(to_py)?;
        Ok(Self::new(j.config))
    }

    /// The kind: "framework", "spring", "vertex", "voronoi", "disks" or "model".
    #[getter]
    fn kind(&self) -> &'static str {
        self.cfg.kind.as_str()
    }

    /// The dimension of a point (2 or 3).
    #[getter]
    fn dim(&self) -> usize {
        self.cfg.dim
    }

    /// The number of points (vertices, disks).
    #[getter]
    fn n_points(&self) -> usize {
        self.cfg.n_points()
    }

    /// The positions, an (n_points, dim) array (a copy).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let (n, d) = (self.cfg.n_points(), self.cfg.dim);
        self.cfg.positions.clone().into_pyarray(py).reshape([n, d]).expect("n x d")
    }

    /// Replace the positions by an (n_points, dim) array.
    #[setter]
    fn set_positions(&mut self, x: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let x = x.as_array();
        let (n, d) = (self.cfg.n_points(), self.cfg.dim);
        if x.nrows() != n || x.ncols() != d {
            return Err(RigidityError::new_err(format!(
                "positions: expected an array of shape ({n}, {d}), got ({}, {})",
                x.nrows(),
                x.ncols()
            )));
        }
        let mut cfg = self.cfg.clone();
        cfg.positions = x.iter().copied().collect();
        *self = Self::checked(&cfg)?;
        Ok(())
    }

    /// The model's parameters (`params`) as JSON text.
    fn params_json(&self) -> String {
        serde_json::Value::Object(self.cfg.params.clone()).to_string()
    }

    /// The metadata as JSON text.
    fn metadata_json(&self) -> String {
        serde_json::Value::Object(self.cfg.metadata.clone()).to_string()
    }

    /// The number of degrees of freedom and of constraints of the built system.
    fn size(&self, py: Python<'_>) -> PyResult<(usize, usize)> {
        self.with_built(py, |m| Ok((m.system.n_dof(), m.system.n_constraints())))
    }

    /// Minimise the energy in place: FIRE, then Newton with the exact Hessian (a vertex model
    /// with T1 transitions, disks with a neighbour list). Returns a dict of what it did.
    #[pyo3(signature = (fire_only=false, handover=None, fire_steps=None, progress=true))]
    fn minimize<'py>(
        &mut self,
        py: Python<'py>,
        fire_only: bool,
        handover: Option<f64>,
        fire_steps: Option<usize>,
        progress: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = MinimizeSettings { fire_only, handover, fire_steps };
        // The positions move (also when interrupted): a system built before no longer fits.
        self.forget_built();
        let cfg = &mut self.cfg;
        let start = Instant::now();
        let mut interrupt: Option<PyErr> = None;
        let mut last = Instant::now();
        let mut shown = false;
        let done = engine(py, || {
            let mut observe = |p: Progress| {
                if last.elapsed() < TICK {
                    return ControlFlow::Continue(());
                }
                last = Instant::now();
                Python::attach(|py| {
                    if progress {
                        let t = start.elapsed().as_secs_f64();
                        to_stderr(py, &format!("\r[{t:7.1} s] {:<72}", progress_line(&p)));
                        shown = true;
                    }
                    match py.check_signals() {
                        Ok(()) => ControlFlow::Continue(()),
                        Err(e) => {
                            interrupt = Some(e);
                            ControlFlow::Break(())
                        }
                    }
                })
            };
            minimize_configuration(cfg, &settings, &mut observe)
        });
        if shown {
            to_stderr(py, "\n");
        }
        let r = match done {
            Err(ModelError::Interrupted) => {
                return Err(interrupt.unwrap_or_else(|| to_py(ModelError::Interrupted)))
            }
            r => r.map_err(to_py)?,
        };
        let d = PyDict::new(py);
        d.set_item("energy", r.energy)?;
        d.set_item("max_force", r.max_force)?;
        d.set_item("fire_steps", r.fire_steps)?;
        d.set_item("newton_steps", r.newton_steps)?;
        d.set_item("converged", r.converged)?;
        d.set_item("precision_limited", r.schedule.is_some_and(|s| s.precision_limited))?;
        d.set_item("seconds", start.elapsed().as_secs_f64())?;
        if let Some(t1) = r.t1 {
            d.set_item("t1_transitions", t1.transitions)?;
        }
        Ok(d)
    }

    /// The energy, residuals f, gradient dE/dx, R, R^T R, P and H at the current positions:
    /// vectors as numpy arrays, matrices as CSC parts (data, indices, indptr, shape).
    fn assemble<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let asm = self.with_built(py, |m| Ok(m.system.assemble()?))?;
        let d = PyDict::new(py);
        d.set_item("energy", asm.energy)?;
        d.set_item("residuals", asm.residuals.clone().into_pyarray(py))?;
        d.set_item("gradient", asm.gradient.clone().into_pyarray(py))?;
        d.set_item("rigidity", csc(py, &asm.rigidity))?;
        d.set_item("gram", csc(py, &asm.gram))?;
        d.set_item("prestress", csc(py, &asm.prestress))?;
        d.set_item("hessian", csc(py, &asm.hessian))?;
        Ok(d)
    }

    /// The dof -> coordinate map: entry d is the index into the flattened positions of dof d
    /// (pinned coordinates are not dofs).
    fn dof_coordinates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let v: Vec<i64> = self.with_built(py, |m| {
            let s = &m.system;
            Ok((0..s.n_dof()).map(|d| s.var_of_dof(d) as i64).collect())
        })?;
        Ok(v.into_pyarray(py))
    }

    /// The page of `rigidity view` as HTML text: the analysis run here (`report_json` None), or
    /// the given report shown (`rigidity analyze --json`'s text).
    #[pyo3(signature = (method="auto", report_json=None, modes=8, stresses=4, title="rigidity", progress=true))]
    #[allow(clippy::too_many_arguments)]
    fn view(
        &self,
        py: Python<'_>,
        method: &str,
        report_json: Option<&str>,
        modes: usize,
        stresses: usize,
        title: &str,
        progress: bool,
    ) -> PyResult<String> {
        let limits = rigidity_models::view::Limits { modes, stresses };
        if let Some(text) = report_json {
            let report: rigidity_models::format::report::Report = serde_json::from_str(text)
                .map_err(|e| {
                    RigidityError::new_err(format!("report: not a rigidity-report/1 report: {e}"))
                })?;
            return engine(py, || {
                rigidity_models::view::report_page(&self.cfg, &report, title, limits)
            })
            .map_err(to_py);
        }
        let opts = AnalysisOptions {
            method: parse_method(method)?,
            memory: rigidity_core::analysis::method::machine_memory(),
            ..Default::default()
        };
        // The analysis's slow stages, as `rigidity view` shows them.
        let mut observe = |st: &Stage| {
            if progress && st.seconds >= 0.5 {
                let line = format!("analysis: {} in {:.2} s\n", st.name, st.seconds);
                Python::attach(|py| to_stderr(py, &line));
            }
        };
        engine(py, || {
            rigidity_models::view::view_page(&self.cfg, &opts, title, limits, &mut observe)
        })
        .map_err(to_py)
    }

    /// Analyse: the report (rigidity-report/1) as JSON text, as `rigidity analyze --json`
    /// prints it, the summary, and the arrays behind it (the dense method's zero modes and self
    /// stresses, the spectra).
    #[pyo3(signature = (method="auto", zero_tol=1e-10, lowest=None, lowest_prestress=None, progress=true, zero_tol_relative=None))]
    #[allow(clippy::too_many_arguments)]
    fn analyze<'py>(
        &self,
        py: Python<'py>,
        method: &str,
        zero_tol: f64,
        lowest: Option<usize>,
        lowest_prestress: Option<usize>,
        progress: bool,
        zero_tol_relative: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let opts = AnalysisOptions {
            method: parse_method(method)?,
            memory: rigidity_core::analysis::method::machine_memory(),
            zero_tol,
            relative_zero_tol: zero_tol_relative,
            lowest_prestress,
            keep_self_stresses: true,
            ..Default::default()
        };
        let prepared =
            engine(py, || PreparedAnalysis::with_model(|| self.take_built(), &opts, lowest))
                .map_err(to_py)?;
        let sparse = prepared.method() == Method::Sparse;
        let done = engine(py, || {
            prepared.run(&mut |st: &Stage| {
                if progress && (sparse || st.seconds >= 0.5) {
                    let detail = if st.detail.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", st.detail)
                    };
                    let m = if sparse { "sparse" } else { "dense" };
                    let line =
                        format!("{m} analysis: {}{detail} in {:.2} s\n", st.name, st.seconds);
                    Python::attach(|py| to_stderr(py, &line));
                }
            })
        })
        .map_err(to_py)?;
        let a = &done.analysis;
        let d = PyDict::new(py);
        d.set_item("report_json", done.report().to_json())?;
        d.set_item("summary", done.summary())?;
        d.set_item("warnings", done.model.warnings.clone())?;
        d.set_item("residuals", a.residuals.clone().into_pyarray(py))?;
        d.set_item("hessian_spectrum", a.hessian.values.clone().into_pyarray(py))?;
        d.set_item("prestress_spectrum", a.prestress.values.clone().into_pyarray(py))?;
        if let Some(g) = &a.gram {
            d.set_item("gram_spectrum", g.values.clone().into_pyarray(py))?;
        }
        if let Some(b) = &a.bases {
            d.set_item("zero_modes", mat_to_numpy(py, &b.nontrivial))?;
            d.set_item("self_stresses", mat_to_numpy(py, &b.self_stresses))?;
            d.set_item("trivial_motions", mat_to_numpy(py, &b.trivial_basis))?;
        }
        Ok(d)
    }

    /// The finite-difference check of every constraint family (every `stride`-th constraint)
    /// and of the assembled energy (up to 600 dofs): one dict per family with the worst
    /// normwise relative error of the gradient and of the Hessian.
    #[pyo3(signature = (stride=1))]
    fn check_derivatives<'py>(
        &self,
        py: Python<'py>,
        stride: usize,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let rows = engine(py, || check_configuration(&self.cfg, stride)).map_err(to_py)?;
        rows.into_iter()
            .map(|(name, r)| {
                let d = PyDict::new(py);
                d.set_item("family", name)?;
                d.set_item("checked", r.checked)?;
                d.set_item("gradient", r.gradient.as_ref().map(|w| w.error))?;
                d.set_item("hessian", r.hessian.as_ref().map(|w| w.error))?;
                d.set_item("worst", r.worst_error())?;
                d.set_item("detail", r.to_string())?;
                Ok(d)
            })
            .collect()
    }
}

/// The module `rigidity._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // The same bits for any number of threads, as the CLI.
    rigidity_core::linalg::parallelism::use_deterministic_parallelism();
    m.add_class::<Model>()?;
    m.add("RigidityError", m.py().get_type::<RigidityError>())?;
    Ok(())
}

/// The analysis method named in Python.
fn parse_method(method: &str) -> PyResult<Method> {
    match method {
        "auto" => Ok(Method::Auto),
        "dense" => Ok(Method::Dense),
        "sparse" => Ok(Method::Sparse),
        m => Err(RigidityError::new_err(format!(
            "method: \"auto\", \"dense\" or \"sparse\", got {m:?}"
        ))),
    }
}
