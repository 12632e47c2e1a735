//! `ArmModel` (forward and inverse kinematics, the Jacobian; one point or a batch) and
//! `trajectory`.

use std::path::PathBuf;

use hephaestus_config::Config;
use hephaestus_kinematics::units::{deg, radians};
use hephaestus_kinematics::{IkSolver, JointVector, NumericOptions, SteppingOptions};
use hephaestus_motion::{MAX_SAMPLES, PolynomialKind, plan_joint_move};
use nalgebra::Vector3;
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::points::{NAN_ROW, Points, batch, one, points, rows};
use crate::{Kind, error, ik_error};

/// The arm's kinematic model: the built-in Hephaestus arm, or a configuration's `[arm]`.
#[pyclass(module = "hephaestus", frozen)]
pub struct ArmModel {
    pub(crate) model: hephaestus_kinematics::ArmModel,
}

fn joints_rad(q_deg: [f64; 3]) -> JointVector {
    JointVector::from(q_deg.map(radians))
}

fn solver(name: &str) -> PyResult<IkSolver> {
    match name {
        "analytic" => Ok(IkSolver::Analytic),
        "numeric" => Ok(IkSolver::Numeric(NumericOptions::default())),
        "stepping" => Ok(IkSolver::Stepping(SteppingOptions::default())),
        other => Err(PyValueError::new_err(format!(
            "solver: `{other}` is none of analytic, numeric, stepping"
        ))),
    }
}

#[pymethods]
impl ArmModel {
    /// The built-in arm (the real Hephaestus arm's DH chain and limits).
    #[new]
    fn new() -> Self {
        ArmModel {
            model: hephaestus_kinematics::ArmModel::hephaestus(),
        }
    }

    /// The arm of the configuration file at `path` (its `[arm]` section).
    #[staticmethod]
    fn from_config(path: PathBuf) -> PyResult<Self> {
        let config = Config::load(&path).map_err(|e| error(Kind::Config, e))?;
        let model = config.arm_model().map_err(|e| error(Kind::Config, e))?;
        Ok(ArmModel { model })
    }

    /// Each joint's limits, `[[min, max], …]` (degrees).
    #[getter]
    fn joint_limits_deg(&self) -> Vec<[f64; 2]> {
        self.model.limits().iter().map(|l| deg([l.min, l.max])).collect()
    }

    /// The tool's position (mm) at joint angles `q_deg` (degrees): three numbers give a `(3,)`
    /// array (outside the limits: `OutsideLimits`); an `(N, 3)` array gives `(N, 3)`, a row of
    /// NaN where the angles are outside the limits (the rule of every batch: see the module).
    fn fk<'py>(&self, py: Python<'py>, q_deg: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let model = &self.model;
        match points(q_deg, "q_deg")? {
            Points::One(q) => {
                let q = joints_rad(q);
                model.check_limits(&q).map_err(|e| error(Kind::Limits, e))?;
                Ok(one(py, model.forward(&q).into()).into_any())
            }
            Points::Many(qs) => {
                let out = batch(py, &qs, |&q| {
                    let q = joints_rad(q);
                    match model.check_limits(&q) {
                        Ok(()) => model.forward(&q).into(),
                        Err(_) => NAN_ROW,
                    }
                })?;
                Ok(rows(py, &out).into_any())
            }
        }
    }

    /// Joint angles (degrees) that put the tool at `tool_mm`, by `solver` (`analytic`,
    /// `numeric`, `stepping`) from `seed_deg`. Three numbers give a `(3,)` array, or raise
    /// `OutOfReach` (or `OutsideLimits`); an `(N, 3)` array gives `(N, 3)` angles, a row of NaN
    /// where there is no solution (`np.isnan(q).any(axis=1)` marks them).
    #[pyo3(signature = (tool_mm, seed_deg = None, solver = "analytic"))]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        tool_mm: &Bound<'py, PyAny>,
        seed_deg: Option<[f64; 3]>,
        solver: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let solver = self::solver(solver)?;
        let seed_deg = seed_deg.unwrap_or([0.0; 3]);
        if !seed_deg.iter().all(|v| v.is_finite()) {
            return Err(PyValueError::new_err("seed_deg: values must be finite numbers"));
        }
        let seed = joints_rad(seed_deg);
        let model = &self.model;
        match points(tool_mm, "tool_mm")? {
            Points::One(p) => {
                let sol = model
                    .solve_ik(&Vector3::from(p), &seed, &solver)
                    .map_err(ik_error)?;
                Ok(one(py, deg(sol.q)).into_any())
            }
            Points::Many(ps) => {
                let q = batch(py, &ps, |&p| {
                    model
                        .solve_ik(&Vector3::from(p), &seed, &solver)
                        .map_or(NAN_ROW, |s| deg(s.q))
                })?;
                Ok(rows(py, &q).into_any())
            }
        }
    }

    /// The position Jacobian (mm/rad) at `q_deg`: `(3, 3)` for one pose (outside the limits:
    /// `OutsideLimits`, as `fk`), `(N, 3, 3)` for `N`, NaN where outside the limits.
    fn jacobian<'py>(&self, py: Python<'py>, q_deg: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let model = &self.model;
        let matrix = |q: [f64; 3]| {
            let j = model.jacobian(&joints_rad(q));
            [0, 1, 2].map(|r| [j[(r, 0)], j[(r, 1)], j[(r, 2)]])
        };
        match points(q_deg, "q_deg")? {
            Points::One(q) => {
                model
                    .check_limits(&joints_rad(q))
                    .map_err(|e| error(Kind::Limits, e))?;
                Ok(rows(py, &matrix(q)).into_any())
            }
            Points::Many(qs) => {
                let all = batch(py, &qs, |&q| match model.check_limits(&joints_rad(q)) {
                    Ok(()) => matrix(q),
                    Err(_) => [NAN_ROW; 3],
                })?;
                let flat: Vec<f64> = all.iter().flatten().flatten().copied().collect();
                let array = Array3::from_shape_vec((all.len(), 3, 3), flat).expect("nine values a pose");
                Ok(array.into_pyarray(py).into_any())
            }
        }
    }

    fn __repr__(&self) -> String {
        let [a, b, c] = self.joint_limits_deg().try_into().unwrap_or([[0.0; 2]; 3]);
        format!("ArmModel(limits_deg={a:?}, {b:?}, {c:?})")
    }
}

/// A cubic or quintic joint move from `from_deg` to `to_deg` (degrees), as `traj` plans it:
/// `duration_s`, or by default the shortest within the joints' speed and acceleration limits;
/// `samples` (2–100 000) evenly spaced from start to end. A dict of numpy arrays: `t` (s),
/// `q_deg`, `qd_deg_s`, `qdd_deg_s2` (each `(samples, 3)`), with `duration_s` and `kind`.
#[pyfunction]
#[pyo3(signature = (from_deg, to_deg, duration_s = None, kind = "quintic", samples = 50, model = None))]
pub fn trajectory<'py>(
    py: Python<'py>,
    from_deg: [f64; 3],
    to_deg: [f64; 3],
    duration_s: Option<f64>,
    kind: &str,
    samples: usize,
    model: Option<&ArmModel>,
) -> PyResult<Bound<'py, PyDict>> {
    let kind = match kind {
        "cubic" => PolynomialKind::Cubic,
        "quintic" => PolynomialKind::Quintic,
        other => {
            return Err(PyValueError::new_err(format!(
                "kind: `{other}` is neither cubic nor quintic"
            )));
        }
    };
    if !(2..=MAX_SAMPLES).contains(&samples) {
        return Err(PyValueError::new_err(format!(
            "samples must be 2–{MAX_SAMPLES}, got {samples}"
        )));
    }
    let built_in;
    let model = match model {
        Some(m) => &m.model,
        None => {
            built_in = hephaestus_kinematics::ArmModel::hephaestus();
            &built_in
        }
    };
    let traj = plan_joint_move(
        model,
        kind,
        &joints_rad(from_deg),
        &joints_rad(to_deg),
        duration_s,
    )
    .map_err(|e| match e {
        hephaestus_motion::PlanError::Limits(v) => error(Kind::Limits, v),
        e => PyValueError::new_err(e.to_string()),
    })?;
    let s = traj.samples(samples);
    let table = |f: fn(&hephaestus_motion::MotionState<3>) -> [f64; 3]| {
        rows(py, &s.states.iter().map(|m| deg(f(m))).collect::<Vec<_>>())
    };
    let out = PyDict::new(py);
    out.set_item("t", PyArray1::from_vec(py, s.t.clone()))?;
    out.set_item("q_deg", table(|m| m.q))?;
    out.set_item("qd_deg_s", table(|m| m.qd))?;
    out.set_item("qdd_deg_s2", table(|m| m.qdd))?;
    out.set_item("duration_s", s.duration_s)?;
    out.set_item("kind", s.kind)?;
    Ok(out)
}
