//! `tiptoe._tiptoe`: the Python extension module (pyo3). The Python package `tiptoe` wraps it (numpy
//! arrays, pandas frames, `load_model` from a dict); this file only crosses the language boundary:
//! every computation is the Rust library's, so Python sees the numbers the CLI prints, and every
//! error of the library arrives as a `tiptoe.TiptoeError` (a `ValueError`) with the same message.
#![allow(non_snake_case)]

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::IntoPyObjectExt;
use serde_json::Value;

use tiptoe_core::command::CommandSpec;
use tiptoe_core::command::Derivs;
use tiptoe_core::controllers::featherstone::{
    Featherstone, FeatherstoneSettings, GainSchedule, Reference, Signals,
};
use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
use tiptoe_core::design_report::{DesignReport, DesignRequest};
use tiptoe_core::units::{loop_y2_unit, y2_unit, BalanceUnits};
use tiptoe_core::{
    balanced_q1, forward_dynamics, h_and_c, summary, Balance, BalanceMotion, Model, Workspace,
};
use tiptoe_core::{FilterKind, FilterSettings, Plan, PlanSpec, Sensed};
use tiptoe_core::{LoopModel, LoopWorkspace};
use tiptoe_sim::runner::{metrics_json, run_set};
use tiptoe_sim::scenario::ScenarioSource;
use tiptoe_sim::sweep::table::{typed_columns, Column};
use tiptoe_sim::sweep::{
    self as sweeps, Meta, RunSettings, Shard, Sweep, SweepDef, SweepOptions, SweepTable,
};

create_exception!(
    _tiptoe,
    TiptoeError,
    PyValueError,
    "An error of tiptoe: bad input (a model file, a scenario, a pole list) or a state where the balance model does not exist. The message names the cause and where it is."
);

fn err(e: impl std::fmt::Display) -> PyErr {
    TiptoeError::new_err(e.to_string())
}

/// A JSON value as the Python object `json.loads` would give.
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_bound_py_any(py)?,
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) if !n.is_f64() => i.into_bound_py_any(py)?,
            (_, Some(f)) => f.into_bound_py_any(py)?,
            _ => n.to_string().into_bound_py_any(py)?,
        },
        Value::String(s) => s.into_bound_py_any(py)?,
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A validated robot model (what a model file describes), immutable.
#[pyclass(name = "Model", module = "tiptoe", frozen)]
#[derive(Clone)]
struct PyModel {
    inner: Model,
}

/// A robot at a state, resolved as the CLI's `--q`, `--qd`, `--y2`, `--balanced` are.
struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    motion: BalanceMotion,
    balanced_q1: Option<f64>,
}

fn resolve_state(
    model: &Model,
    q: Option<Vec<f64>>,
    qd: Option<Vec<f64>>,
    y2: Option<Vec<f64>>,
    balanced: bool,
) -> PyResult<State> {
    let n = model.dof();
    let mut q = q.unwrap_or_else(|| vec![0.0; n]);
    let qd = qd.unwrap_or_else(|| vec![0.0; n]);
    model.check_vector("q", &q).map_err(err)?;
    model.check_vector("qd", &qd).map_err(err)?;
    let motion = match y2 {
        Some(w) => BalanceMotion::new(model, &w),
        None => BalanceMotion::default_for(model),
    }
    .map_err(err)?;
    let mut bq1 = None;
    if balanced {
        let q1 = balanced_q1(model, &mut Workspace::new(model), &q).map_err(err)?;
        q[0] = q1;
        bq1 = Some(q1);
    }
    Ok(State {
        q,
        qd,
        motion,
        balanced_q1: bq1,
    })
}

#[pymethods]
impl PyModel {
    /// Read a model file (TOML, or JSON with the same schema).
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<PyModel> {
        tiptoe_sim::bundled::load_model(&path)
            .map(|inner| PyModel { inner })
            .map_err(err)
    }

    /// Parse a model from TOML text; `source` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_toml(text: &str, source: &str) -> PyResult<PyModel> {
        Model::from_toml_str(text, source)
            .map(|inner| PyModel { inner })
            .map_err(err)
    }

    /// Parse a model from JSON text (the model file's schema); `source` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<dict>"))]
    fn from_json(text: &str, source: &str) -> PyResult<PyModel> {
        Model::from_json_str(text, source)
            .map(|inner| PyModel { inner })
            .map_err(err)
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The number n of joints q1..qn (joint 1 is the passive joint on the support point).
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }

    /// Gravity, m/s², along -y.
    #[getter]
    fn gravity(&self) -> f64 {
        self.inner.gravity
    }

    /// The bodies' names, body 1 first.
    #[getter]
    fn bodies(&self) -> Vec<String> {
        self.inner.names[1..].to_vec()
    }

    /// The joint kinds of joints 1..n (`revolute`, `prismatic-x`, `prismatic-y`).
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.inner.joint[1..]
            .iter()
            .map(|j| j.name().to_string())
            .collect()
    }

    /// The model as model-file TOML.
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}, {} joints: {})",
            self.inner.name,
            self.inner.dof(),
            self.joints().join(", ")
        )
    }

    /// Joint accelerations q̈1..q̈n from H q̈ + C = τ (forward dynamics) for torques `tau` = τ1..τn
    /// (τ1 = 0 for the passive joint), as a numpy array: the "robot" of a Python robot loop.
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        qd: PyReadonlyArray1<'py, f64>,
        tau: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut ws = Workspace::new(&self.inner);
        let qdd = forward_dynamics(
            &self.inner,
            &mut ws,
            q.as_slice().map_err(err)?,
            qd.as_slice().map_err(err)?,
            tau.as_slice().map_err(err)?,
        )
        .map_err(err)?;
        Ok(PyArray1::from_slice(py, qdd))
    }

    /// The equation of motion and the balance model at a state (as `tiptoe inspect --json`).
    #[pyo3(signature = (q = None, qd = None, y2 = None, balanced = false))]
    fn inspect<'py>(
        &self,
        py: Python<'py>,
        q: Option<Vec<f64>>,
        qd: Option<Vec<f64>>,
        y2: Option<Vec<f64>>,
        balanced: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = &self.inner;
        let st = resolve_state(model, q, qd, y2, balanced)?;
        let mut ws = Workspace::new(model);
        h_and_c(model, &mut ws, &st.q, &st.qd);
        let sum = summary(model, &ws);
        let mut b = Balance::new(st.motion.n3());
        b.update(model, &ws, &st.motion, &st.qd).map_err(err)?;
        let nb = model.dof() + 1;
        let H: Vec<Vec<f64>> = (0..nb)
            .map(|i| (0..nb).map(|j| ws.H[(i, j)]).collect())
            .collect();
        let d = PyDict::new(py);
        d.set_item("model", &model.name)?;
        d.set_item("q", PyArray1::from_vec(py, st.q.clone()))?;
        d.set_item("qd", PyArray1::from_vec(py, st.qd.clone()))?;
        d.set_item("H", PyArray2::from_vec2(py, &H).map_err(err)?)?;
        d.set_item("C", PyArray1::from_vec(py, ws.C.iter().copied().collect()))?;
        balance_items(py, &d, &sum, &b)?;
        d.set_item("y2", st.motion.W.clone())?;
        d.set_item("y3_joints", st.motion.y3_joints.clone())?;
        let units = BalanceUnits::new(y2_unit(model, &st.motion));
        units_items(py, &d, &units, st.balanced_q1)?;
        Ok(d)
    }
}

/// The whole robot's and the balance model's entries of an `inspect` dict.
fn balance_items(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    sum: &tiptoe_core::Summary,
    b: &Balance,
) -> PyResult<()> {
    d.set_item("mass", sum.mass)?;
    d.set_item("com", sum.com.to_vec())?;
    d.set_item("L", b.L)?;
    d.set_item("Ld", b.Ld)?;
    d.set_item("Ldd", b.Ldd)?;
    d.set_item("D", b.D)?;
    d.set_item("Y1", b.Y1)?;
    d.set_item("Y2", b.Y2)?;
    d.set_item("Y3", PyArray1::from_vec(py, b.Y3.clone()))?;
    d.set_item("Tc", b.Tc)?;
    d.set_item("Gv", b.Gv)?;
    d.set_item("angular_velocity_gain", b.angular_velocity_gain)
}

/// The units and the q1 of `balanced` of an `inspect` dict.
fn units_items(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    units: &BalanceUnits,
    balanced_q1: Option<f64>,
) -> PyResult<()> {
    d.set_item(
        "units",
        to_py(py, &serde_json::to_value(units).map_err(err)?)?,
    )?;
    if let Some(q1) = balanced_q1 {
        d.set_item("balanced_q1", q1)?;
    }
    Ok(())
}

/// A mechanism with kinematic loops (a model file with `[[loop]]` joints), immutable.
#[pyclass(name = "LoopModel", module = "tiptoe", frozen)]
#[derive(Clone)]
struct PyLoopModel {
    inner: LoopModel,
}

/// A loop model closed at a state given in its independent coordinates, as the CLI's `--q`, `--qd`,
/// `--y2` and `--balanced` give it.
struct LoopState {
    lws: LoopWorkspace,
    y: Vec<f64>,
    yd: Vec<f64>,
    motion: BalanceMotion,
    balanced_q1: Option<f64>,
}

fn resolve_loop_state(
    lm: &LoopModel,
    y: Option<Vec<f64>>,
    yd: Option<Vec<f64>>,
    y2: Option<Vec<f64>>,
    balanced: bool,
) -> PyResult<LoopState> {
    let m = lm.dof();
    let y = y.unwrap_or_else(|| vec![0.0; m]);
    let yd = yd.unwrap_or_else(|| vec![0.0; m]);
    let motion = match y2 {
        Some(w) => lm.balance_motion(&w),
        None => lm.default_motion(),
    }
    .map_err(err)?;
    let (lws, y, bq1) = lm.closed_at(&y, &yd, balanced).map_err(err)?;
    Ok(LoopState {
        lws,
        y,
        yd,
        motion,
        balanced_q1: bq1,
    })
}

/// A matrix's rows (nalgebra stores by column).
macro_rules! rows {
    ($m:expr) => {
        $m.row_iter()
            .map(|r| r.iter().copied().collect::<Vec<f64>>())
            .collect::<Vec<_>>()
    };
}

#[pymethods]
impl PyLoopModel {
    /// Read a model file with `[[loop]]` joints (TOML, or JSON with the same schema).
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<PyLoopModel> {
        match tiptoe_sim::bundled::load_loop_model(&path) {
            Some(r) => r.map(|inner| PyLoopModel { inner }).map_err(err),
            // not a loop file: the tree's reader says what is wrong, or that it is a tree
            None => match tiptoe_sim::bundled::load_model(&path) {
                Err(e) => Err(err(e)),
                Ok(_) => Err(err(format!(
                    "{}: no [[loop]] joints: a mechanism without loops is a kinematic tree, which \
                     tiptoe.Model reads",
                    path.display()
                ))),
            },
        }
    }

    /// Parse a TOML loop model; `source` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_toml(text: &str, source: &str) -> PyResult<PyLoopModel> {
        LoopModel::from_toml_str(text, source)
            .map(|inner| PyLoopModel { inner })
            .map_err(err)
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.tree.name.clone()
    }

    /// Number m of independent coordinates y1..ym (joint 1 and the motors).
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }

    /// Tree joint numbers of the independent coordinates y1..ym.
    #[getter]
    fn independent(&self) -> Vec<usize> {
        self.inner.independent.clone()
    }

    /// Tree joint numbers of the joints the loops move.
    #[getter]
    fn dependent(&self) -> Vec<usize> {
        self.inner.dependent.clone()
    }

    /// The loop joints' names.
    #[getter]
    fn loops(&self) -> Vec<String> {
        self.inner.loops.iter().map(|l| l.name.clone()).collect()
    }

    /// The model as a model file (TOML).
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    fn __repr__(&self) -> String {
        format!(
            "LoopModel({:?}, {} tree joints, {} loop joint(s), independent {:?})",
            self.inner.tree.name,
            self.inner.tree.dof(),
            self.inner.loops.len(),
            self.inner.independent_names()
        )
    }

    /// ÿ1..ÿm from H_y ÿ + C_y = τ_y for the motors' torques `tau` on y2..ym, as a numpy array. The
    /// loops are closed from q = 0 at each call (walking there, as `inspect` does).
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        y: PyReadonlyArray1<'py, f64>,
        yd: PyReadonlyArray1<'py, f64>,
        tau: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let lm = &self.inner;
        let mut lws = LoopWorkspace::new(lm);
        lm.assemble(
            &mut lws,
            y.as_slice().map_err(err)?,
            yd.as_slice().map_err(err)?,
        )
        .map_err(err)?;
        let ydd = lm
            .forward_dynamics(&lws, tau.as_slice().map_err(err)?)
            .map_err(err)?;
        Ok(PyArray1::from_slice(py, ydd.as_slice()))
    }

    /// The paper's balance torques on the loop-closed dynamics (Eq 49) at (y, ẏ) for the balance
    /// law's `Lddd` (L⃛, N m/s²) and the motion law's `y3dd` (ÿ3): a dict with `tau` (the motors'
    /// torques on y2..ym) and `ydd` (the accelerations they give), as numpy arrays, and `q1dd`,
    /// `y2dd`. With the gains of `tiptoe.design(model, ...)`, the four-term law
    /// L⃛ = kdd L̈ + kd L̇ + kL L + kq (y2 - u) on `inspect`'s L, Ld, Ldd balances the mechanism in a
    /// robot loop written in Python.
    #[pyo3(signature = (y, yd, Lddd, y3dd = None, y2 = None))]
    fn eq49<'py>(
        &self,
        py: Python<'py>,
        y: Vec<f64>,
        yd: Vec<f64>,
        Lddd: f64,
        y3dd: Option<Vec<f64>>,
        y2: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let lm = &self.inner;
        let st = resolve_loop_state(lm, Some(y), Some(yd), y2, false)?;
        let mut b = Balance::new(st.motion.n3());
        // Eq 49 needs D ≠ 0, not a real Tc: a robot below its support has torques too
        match b.update_loops(lm, &st.lws, &st.motion, &st.yd) {
            Ok(())
            | Err(tiptoe_core::Error::Unbalanceable {
                cause: tiptoe_core::Unbalanceable::CoMNotAbove { .. },
            }) => {}
            Err(e) => return Err(err(e)),
        }
        let y3dd = y3dd.unwrap_or_else(|| vec![0.0; st.motion.n3()]);
        let demand = tiptoe_core::Demand { Lddd, y3dd: &y3dd };
        let (mut ydd, mut tau) = (vec![0.0; lm.dof()], vec![0.0; lm.dof() - 1]);
        let s = lm
            .eq49(&st.lws, &st.motion, &b, &demand, &mut ydd, &mut tau)
            .map_err(err)?;
        let d = PyDict::new(py);
        d.set_item("tau", PyArray1::from_vec(py, tau))?;
        d.set_item("ydd", PyArray1::from_vec(py, ydd))?;
        d.set_item("q1dd", s.q1dd)?;
        d.set_item("y2dd", s.y2dd)?;
        Ok(d)
    }

    /// The loop-closed equation of motion and the balance model at a state (as `tiptoe inspect
    /// --json` on a loop model): y, yd, q, qd, H, C, G, g as numpy arrays, and the balance model.
    #[pyo3(signature = (y = None, yd = None, y2 = None, balanced = false))]
    fn inspect<'py>(
        &self,
        py: Python<'py>,
        y: Option<Vec<f64>>,
        yd: Option<Vec<f64>>,
        y2: Option<Vec<f64>>,
        balanced: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let lm = &self.inner;
        let st = resolve_loop_state(lm, y, yd, y2, balanced)?;
        let lws = &st.lws;
        let sum = lm.summary(lws);
        let mut b = Balance::new(st.motion.n3());
        b.update_loops(lm, lws, &st.motion, &st.yd).map_err(err)?;
        let d = PyDict::new(py);
        d.set_item("model", &lm.tree.name)?;
        d.set_item("independent", lm.independent.clone())?;
        d.set_item("dependent", lm.dependent.clone())?;
        d.set_item("y", PyArray1::from_vec(py, st.y.clone()))?;
        d.set_item("yd", PyArray1::from_vec(py, st.yd.clone()))?;
        d.set_item("q", PyArray1::from_vec(py, lws.q.clone()))?;
        d.set_item("qd", PyArray1::from_vec(py, lws.qd.clone()))?;
        d.set_item("H", PyArray2::from_vec2(py, &rows!(lws.H)).map_err(err)?)?;
        d.set_item("C", PyArray1::from_slice(py, lws.C.as_slice()))?;
        d.set_item("G", PyArray2::from_vec2(py, &rows!(lws.G)).map_err(err)?)?;
        d.set_item("g", PyArray1::from_slice(py, lws.g.as_slice()))?;
        balance_items(py, &d, &sum, &b)?;
        d.set_item("y2", st.motion.W.clone())?;
        d.set_item("y3_coordinates", st.motion.y3_joints.clone())?;
        let units = BalanceUnits::new(loop_y2_unit(lm, &st.motion));
        units_items(py, &d, &units, st.balanced_q1)?;
        Ok(d)
    }
}

/// A design request from `design`'s pole, zero and motion-pole strings.
fn request(
    poles: &str,
    zeros: &str,
    motion_poles: &str,
    filtered: bool,
) -> PyResult<DesignRequest> {
    Ok(DesignRequest {
        poles: PoleSet::parse(poles).map_err(err)?,
        zeros: if zeros.trim().is_empty() {
            ZeroSet::none()
        } else {
            ZeroSet::parse(zeros).map_err(err)?
        },
        motion_gains: MotionGains::parse(motion_poles).map_err(err)?,
        filtered,
    })
}

/// The balance controller's design for a loop model at one configuration of its independent
/// coordinates: `tiptoe design --json`'s object on a loop model file.
#[pyfunction]
#[pyo3(signature = (model, poles, zeros = "", y = None, yd = None, y2 = None, balanced = false, filtered = true, motion_poles = "-20,-20"))]
#[allow(clippy::too_many_arguments)]
fn design_loops<'py>(
    py: Python<'py>,
    model: &PyLoopModel,
    poles: &str,
    zeros: &str,
    y: Option<Vec<f64>>,
    yd: Option<Vec<f64>>,
    y2: Option<Vec<f64>>,
    balanced: bool,
    filtered: bool,
    motion_poles: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let lm = &model.inner;
    let st = resolve_loop_state(lm, y, yd, y2, balanced)?;
    let req = request(poles, zeros, motion_poles, filtered)?;
    let mut b = Balance::new(st.motion.n3());
    b.update_loops(lm, &st.lws, &st.motion, &st.yd)
        .map_err(err)?;
    let unit = loop_y2_unit(lm, &st.motion);
    let rep = DesignReport::from_balance(&lm.tree.name, &st.y, b, unit, &req).map_err(err)?;
    to_py(py, &rep.to_json())
}

/// The balance controller's design at one configuration: exactly `tiptoe design --json`'s object.
#[pyfunction]
#[pyo3(signature = (model, poles, zeros = "", q = None, qd = None, y2 = None, balanced = false, filtered = true, motion_poles = "-20,-20"))]
#[allow(clippy::too_many_arguments)]
fn design<'py>(
    py: Python<'py>,
    model: &PyModel,
    poles: &str,
    zeros: &str,
    q: Option<Vec<f64>>,
    qd: Option<Vec<f64>>,
    y2: Option<Vec<f64>>,
    balanced: bool,
    filtered: bool,
    motion_poles: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let m = &model.inner;
    let st = resolve_state(m, q, qd, y2, balanced)?;
    let req = request(poles, zeros, motion_poles, filtered)?;
    let rep = DesignReport::new(m, &st.motion, &st.q, &st.qd, &req).map_err(err)?;
    to_py(py, &rep.to_json())
}

/// Run a scenario (every variant, or the one labelled `variant`). With `text`, the scenario is that
/// TOML text and `path` is where it is taken to live (model files are relative to it).
#[pyfunction]
#[pyo3(signature = (path, text = None, variant = None))]
fn simulate<'py>(
    py: Python<'py>,
    path: PathBuf,
    text: Option<&str>,
    variant: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let src = match text {
        Some(t) => ScenarioSource::from_text(&path, t),
        None => ScenarioSource::read(&path),
    }
    .map_err(err)?;
    let mut set = src.resolve(&[]).map_err(err)?;
    if let Some(label) = variant {
        let labels: Vec<String> = set.variants.iter().map(|v| v.label.clone()).collect();
        set.variants.retain(|v| v.label == label);
        if set.variants.is_empty() {
            return Err(err(format!(
                "{}: no variant is labelled {label:?}; the labels are {labels:?}",
                path.display()
            )));
        }
        set.base
            .paper
            .retain(|c| c.variant.as_deref().is_none_or(|l| l == label));
        // a metric for other variants only has nothing left to measure
        set.base
            .metric
            .retain(|m| m.variants.is_empty() || m.variants.iter().any(|l| l == label));
    }
    let run = run_set(&set, false).map_err(err)?;
    let out = PyDict::new(py);
    out.set_item("scenario", &run.set.base.name)?;
    out.set_item("metrics", to_py(py, &metrics_json(&run))?)?;
    let variants = PyList::empty(py);
    for (v, sc) in run.variants.iter().zip(&run.set.variants) {
        let tr = &v.result.trajectory;
        let (rows, cols) = (tr.len(), tr.columns.len());
        let mut flat = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            flat.extend(tr.data.iter().map(|c| c[i]));
        }
        let data = PyArray1::from_vec(py, flat).reshape([rows, cols])?;
        let info = tiptoe_sim::columns::describe(&tr.columns, &sc.robot);
        let d = PyDict::new(py);
        d.set_item("label", &v.label)?;
        d.set_item("columns", tr.columns.clone())?;
        d.set_item("data", data)?;
        d.set_item(
            "column_info",
            to_py(py, &serde_json::to_value(&info).map_err(err)?)?,
        )?;
        d.set_item(
            "outcome",
            to_py(py, &serde_json::to_value(&v.result.outcome).map_err(err)?)?,
        )?;
        variants.append(d)?;
    }
    out.set_item("variants", variants)?;
    Ok(out)
}

/// Run a sweep (`tiptoe sweep`): the scenario many times over varied keys. The definition is the
/// sweep or scenario file `file`, or the `[sweep]` table `table` given as JSON (its `scenario`
/// resolved by the caller); `variant`, `samples`, `seeds`, `seed`, `vary` and `set` add to it as the
/// CLI's options do. With `out` the runs go through that sweep directory as the CLI's do (a rerun
/// skips what is on disk; the table, summary and plots are written there); without, they run in
/// memory. Returns the table as columns (name, kind, values), the summary and the metric columns.
#[pyfunction]
#[pyo3(signature = (file = None, table = None, vary = vec![], set = vec![], variant = None, samples = None, seeds = None, seed = None, threads = 0, out = None))]
#[allow(clippy::too_many_arguments)]
fn sweep<'py>(
    py: Python<'py>,
    file: Option<PathBuf>,
    table: Option<&str>,
    vary: Vec<String>,
    set: Vec<String>,
    variant: Option<String>,
    samples: Option<usize>,
    seeds: Option<usize>,
    seed: Option<u64>,
    threads: usize,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let table = match (table, &file) {
        (Some(json), _) => serde_json::from_str::<SweepTable>(json)
            .map_err(|e| err(format!("the sweep's table: {e}")))?,
        (None, Some(f)) => SweepTable::for_file(f).map_err(err)?,
        (None, None) => return Err(err("give a sweep or scenario file, or a sweep table")),
    };
    let options = SweepOptions {
        variant,
        samples,
        seeds,
        seed,
        vary,
        set,
    };
    let def = SweepDef::with_options(table, &options).map_err(err)?;
    // the runs without the interpreter's lock: Python threads go on meanwhile
    let (sw, rows) = py
        .detach(|| -> Result<_, sweeps::SweepError> {
            let sw = Sweep::prepare(def)?;
            let rows = match &out {
                None => sweeps::run_in_memory(&sw, threads)?,
                Some(dir) => {
                    let settings = RunSettings {
                        dir: dir.clone(),
                        shard: Shard::ALL,
                        threads,
                        progress: false,
                        finish: true,
                    };
                    sweeps::run(&sw, &settings)?;
                    sweeps::SweepDir::open(dir, &sw)?.rows()?
                }
            };
            Ok((sw, rows))
        })
        .map_err(err)?;
    let meta = Meta::of(&sw);
    let names = PyList::empty(py);
    let columns = PyDict::new(py);
    for (name, col) in typed_columns(&meta, &rows) {
        let values = match col {
            Column::Int(v) => PyArray1::from_vec(py, v).into_any(),
            Column::Float(v) => {
                PyArray1::from_vec(py, v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
                    .into_any()
            }
            Column::Bool(v) => PyArray1::from_vec(py, v).into_any(),
            // text stays a list of str (None where missing): numpy's object or str arrays are the
            // caller's choice
            Column::Text(v) => v.into_bound_py_any(py)?,
        };
        names.append(&name)?;
        columns.set_item(name, values)?;
    }
    let d = PyDict::new(py);
    d.set_item("scenario", &meta.scenario)?;
    d.set_item("hash", &meta.hash)?;
    d.set_item("runs", rows.len())?;
    d.set_item("names", names)?;
    d.set_item("columns", columns)?;
    let summary = sweeps::summary::summarize(&meta, &rows);
    d.set_item(
        "summary",
        to_py(py, &serde_json::to_value(&summary).map_err(err)?)?,
    )?;
    d.set_item(
        "metrics",
        to_py(py, &serde_json::to_value(&meta.metrics).map_err(err)?)?,
    )?;
    d.set_item(
        "definition",
        to_py(py, &serde_json::to_value(&meta.definition).map_err(err)?)?,
    )?;
    Ok(d)
}

/// The paper's controller (§4.1, §6) with its own copy of the robot model, for a robot loop written
/// in Python: `tick` takes the sensed state and the filtered command and returns τ2..τn.
#[pyclass(name = "Controller", module = "tiptoe", unsendable)]
struct PyController {
    inner: Featherstone,
    last: Signals,
    tau: Vec<f64>,
}

#[pymethods]
impl PyController {
    /// `poles`, `zeros` and `motion_poles` as for `design`; `y2` the balance motion W over q2..qn;
    /// `fixed_q` holds the gains designed at that configuration instead of at every tick.
    #[new]
    #[pyo3(signature = (model, poles, zeros = "", motion_poles = "-20,-20", y2 = None, fixed_q = None))]
    fn new(
        model: &PyModel,
        poles: &str,
        zeros: &str,
        motion_poles: &str,
        y2: Option<Vec<f64>>,
        fixed_q: Option<Vec<f64>>,
    ) -> PyResult<PyController> {
        let settings = FeatherstoneSettings {
            poles: PoleSet::parse(poles).map_err(err)?,
            zeros: if zeros.trim().is_empty() {
                ZeroSet::none()
            } else {
                ZeroSet::parse(zeros).map_err(err)?
            },
            motion: MotionGains::parse(motion_poles).map_err(err)?,
            schedule: match fixed_q {
                Some(q) => GainSchedule::Fixed { q },
                None => GainSchedule::EveryTick,
            },
            drift: None,
            keep_y2_from: None,
        };
        let n = model.inner.dof();
        if n < 2 {
            return Err(err(format!(
                "the model {:?} has no actuated joint: nothing to control",
                model.inner.name
            )));
        }
        let W = y2.unwrap_or_else(|| {
            let mut w = vec![0.0; n - 1];
            w[0] = 1.0;
            w
        });
        // The robot loop gives the reference at every tick (`output_for`), so the law's own plan is a
        // constant placeholder over the coordinates: its commands are never read.
        let spec = PlanSpec {
            commands: (0..n - 1)
                .map(|_| CommandSpec {
                    initial: 0.0,
                    segments: vec![],
                })
                .collect(),
            W,
            redefinitions: vec![],
            start: 0.0,
            end: 0.0,
            filter: FilterSettings {
                kind: FilterKind::Exact,
                Tc: Some(1.0),
                Tc_scale: 1.0,
                horizon: None,
                dt: 1e-3,
            },
        };
        let plan = Plan::new(&model.inner, &spec).map_err(err)?;
        let inner = Featherstone::new(model.inner.clone(), plan, &settings).map_err(err)?;
        Ok(PyController {
            inner,
            last: Signals::default(),
            tau: vec![0.0; n.saturating_sub(1)],
        })
    }

    /// One control tick: sensed `q`, `qd` (q1..qn), the filtered balance command `y2f` as
    /// `(y2f, ẏ2f, ÿ2f)`, the y3 commands `y3c` as `(y, ẏ, ÿ)` per y3 coordinate and the filtered
    /// ẏ3c `y3d_f`; returns τ2..τn (N·m or N) as a numpy array.
    #[pyo3(signature = (q, qd, y2f, y3c = None, y3d_f = None))]
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        qd: PyReadonlyArray1<'py, f64>,
        y2f: (f64, f64, f64),
        y3c: Option<Vec<(f64, f64, f64)>>,
        y3d_f: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let d = |(q, qd, qdd): (f64, f64, f64)| Derivs {
            q,
            qd,
            qdd,
            qddd: 0.0,
        };
        let y3c: Vec<Derivs> = y3c.unwrap_or_default().into_iter().map(d).collect();
        let y3d_f = y3d_f.unwrap_or_default();
        let r = Reference {
            y2f: d(y2f),
            y3c: &y3c,
            y3d_f: &y3d_f,
        };
        let q = q.as_slice().map_err(err)?;
        let qd = qd.as_slice().map_err(err)?;
        let s = Sensed { t: 0.0, q, qd };
        self.last = self
            .inner
            .output_for(&s, &r, &mut self.tau)
            .map_err(|e| err(e.to_string()))?;
        Ok(PyArray1::from_slice(py, &self.tau))
    }

    /// What the last tick computed: L, L̇, L̈, L⃛, u, y2, Y1, Y2, Tc, Gv, the gains, q̈1, ÿ2.
    #[getter]
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &serde_json::to_value(self.last).map_err(err)?)
    }

    /// The feedforward gains (alpha1 s, alpha2 s²) of Eq 39.
    #[getter]
    fn feedforward(&self) -> (f64, f64) {
        let f = self.inner.feedforward();
        (f.alpha1, f.alpha2)
    }
}

/// The compiled part of the `tiptoe` package.
#[pymodule]
fn _tiptoe(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("TiptoeError", m.py().get_type::<TiptoeError>())?;
    m.add_class::<PyModel>()?;
    m.add_class::<PyLoopModel>()?;
    m.add_class::<PyController>()?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(design_loops, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
