//! `connect` (the arm behind a link, as `--link` names it) and `Workstation` (the emulated
//! firmware, world and HTTP camera in-process).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};
use std::time::Duration;

use hephaestus_arm::{ArmError, MoveReport};
use hephaestus_bench::{Arrival, BenchError, arrival, open_arm};
use hephaestus_kinematics::units::{deg, radians};
use hephaestus_link::{ArmLink, GripperOpening, JointState, LinkSpec};
use hephaestus_workstation::WorkstationOptions;
use nalgebra::Vector3;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::points::one;
use crate::{Kind, error, ik_error};

type RealArm = hephaestus_arm::Arm<Box<dyn ArmLink>>;

/// An arm error as its exception: a refused move says why (reach, limits), a link fault is a
/// `LinkError`, a stop an `Error`.
fn arm_error(e: ArmError) -> PyErr {
    match e {
        ArmError::Ik(e) => ik_error(e),
        ArmError::OutsideLimits(_) => error(Kind::Limits, e),
        ArmError::Link(_) => error(Kind::Link, e),
        e => error(Kind::General, e),
    }
}

fn bench_error(e: BenchError) -> PyErr {
    match e {
        BenchError::Link(_) | BenchError::CannotGrasp { .. } => error(Kind::Link, e),
        BenchError::Arm(e) => arm_error(e),
        e => error(Kind::Config, e),
    }
}

/// The arm behind a link.
#[pyclass(module = "hephaestus")]
pub struct Arm {
    arm: Mutex<RealArm>,
    stop: Arc<AtomicBool>,
}

/// The arm behind `link` (`udp://HOST:PORT`, `hid`, `hid:/dev/hidrawN`, `lx224:/dev/ttyUSB0`),
/// as `config` (a configuration file; the built-in arm by default) describes it. The arm must
/// answer here: a port nobody answers, port 0, a file or device that is no arm, is a
/// `LinkError` now, not an `Arm` that fails later.
#[pyfunction]
#[pyo3(signature = (link, config = None))]
pub fn connect(py: Python<'_>, link: &str, config: Option<PathBuf>) -> PyResult<Arm> {
    let spec: LinkSpec = link.parse().map_err(|e| error(Kind::Link, e))?;
    let config = crate::config(config.as_deref())?;
    let stop = Arc::new(AtomicBool::new(false));
    let arm = py
        .detach(|| open_arm(&config, &spec, Some(stop.clone())))
        .map_err(bench_error)?;
    Ok(Arm {
        arm: Mutex::new(arm),
        stop,
    })
}

fn state<'py>(py: Python<'py>, js: &JointState, arm: &RealArm) -> PyResult<Bound<'py, PyDict>> {
    let model = arm.model();
    let out = PyDict::new(py);
    out.set_item("position_deg", one(py, deg(model.from_actuator(&js.position))))?;
    out.set_item("velocity_deg_s", one(py, deg(js.velocity)))?;
    Ok(out)
}

impl Arm {
    /// The arm, for one call. Never waited for: a thread that waited holding the GIL would
    /// deadlock with the call that holds the arm and needs the GIL back.
    fn lock(&self) -> PyResult<MutexGuard<'_, RealArm>> {
        self.arm.try_lock().map_err(|e| match e {
            TryLockError::WouldBlock => PyRuntimeError::new_err("the arm is busy with another thread's call"),
            TryLockError::Poisoned(_) => {
                PyRuntimeError::new_err("the arm's last call panicked; connect again")
            }
        })
    }

    /// Run `job` on the arm on a thread of its own while this one watches for Ctrl-C: a
    /// `KeyboardInterrupt` stops the arm where it is (it stays stopped) and is raised.
    fn run<T: Send>(
        &self,
        py: Python<'_>,
        job: impl FnOnce(&mut RealArm) -> Result<T, ArmError> + Send,
    ) -> PyResult<T> {
        let mut arm = self.lock()?;
        let arm: &mut RealArm = &mut arm;
        let stop = &self.stop;
        std::thread::scope(|s| {
            let worker = s.spawn(move || job(arm));
            loop {
                if worker.is_finished() {
                    return match worker.join() {
                        Ok(done) => done.map_err(arm_error),
                        Err(_) => Err(PyRuntimeError::new_err("the arm's job panicked")),
                    };
                }
                if let Err(interrupt) = py.check_signals() {
                    stop.store(true, Ordering::SeqCst);
                    let _ = worker.join();
                    return Err(interrupt);
                }
                py.detach(|| std::thread::sleep(Duration::from_millis(5)));
            }
        })
    }

    fn arrived<'py>(
        &self,
        py: Python<'py>,
        job: impl FnOnce(&mut RealArm) -> Result<MoveReport, ArmError> + Send,
    ) -> PyResult<Bound<'py, PyAny>> {
        let done: Arrival = self.run(py, |arm| {
            let report = job(arm)?;
            arrival(arm, &report)
        })?;
        pythonize::pythonize(py, &done).map_err(|e| error(Kind::General, e))
    }
}

#[pymethods]
impl Arm {
    /// Where the joints are and how fast they move: `position_deg` and `velocity_deg_s`.
    fn measured_js<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut arm = self.lock()?;
        let js = arm.link_mut().measured_js().map_err(|e| error(Kind::Link, e))?;
        state(py, &js, &arm)
    }

    /// The controller's current setpoint: `position_deg` and `velocity_deg_s`.
    fn setpoint_js<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut arm = self.lock()?;
        let js = arm.link_mut().setpoint_js().map_err(|e| error(Kind::Link, e))?;
        state(py, &js, &arm)
    }

    /// The tool's position (mm, robot frame).
    fn measured_cp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let p = self.run(py, |arm| arm.measured_cp())?;
        Ok(one(py, p.into()).into_any())
    }

    /// Move to joint angles `q_deg` (degrees) on a quintic, in `duration_s` or by default the
    /// shortest the joints' limits allow, and wait for arrival: a dict of where it arrived
    /// (`q_deg`, `position_mm`), the goal, planned and elapsed time and the final error.
    #[pyo3(signature = (q_deg, duration_s = None))]
    fn move_jp<'py>(
        &self,
        py: Python<'py>,
        q_deg: [f64; 3],
        duration_s: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if !q_deg.iter().all(|q| q.is_finite()) {
            return Err(PyValueError::new_err("q_deg: values must be finite numbers"));
        }
        let q = nalgebra::Vector3::from(q_deg.map(radians));
        self.arrived(py, move |arm| arm.move_jp_in(&q, duration_s))
    }

    /// Move the tool to `tool_mm` (x, y, z in the robot frame) and wait for arrival.
    fn move_to<'py>(&self, py: Python<'py>, tool_mm: [f64; 3]) -> PyResult<Bound<'py, PyAny>> {
        let target = Vector3::from(tool_mm);
        self.arrived(py, move |arm| arm.move_cp(&target))
    }

    /// Open (`True`) or close (`False`) the gripper, or set an opening 0–180.
    fn gripper(&self, py: Python<'_>, opening: &Bound<'_, PyAny>) -> PyResult<()> {
        let value = if let Ok(open) = opening.extract::<bool>() {
            if open {
                GripperOpening::OPEN
            } else {
                GripperOpening::CLOSED
            }
        } else {
            let n: u8 = opening
                .extract()
                .map_err(|_| PyValueError::new_err("opening: True, False or 0–180"))?;
            GripperOpening::new(n).map_err(|e| PyValueError::new_err(e.to_string()))?
        };
        self.run(py, move |arm| arm.set_gripper(value))
    }

    /// Stop: the arm holds where it is and refuses every move from now on (connect again).
    /// From any thread, at any time: while another thread's move holds the arm, that move
    /// stops at its next control tick and raises there.
    fn stop(&self) -> PyResult<()> {
        self.stop.store(true, Ordering::SeqCst);
        match self.arm.try_lock() {
            Ok(mut arm) => match arm.check_interrupt() {
                Ok(()) | Err(ArmError::Interrupted) => Ok(()),
                Err(e) => Err(arm_error(e)),
            },
            // A move under way has the arm: it sees the flag at its next tick.
            Err(TryLockError::WouldBlock) => Ok(()),
            // A call that panicked left it: the flag is set, nothing more to do.
            Err(TryLockError::Poisoned(_)) => Ok(()),
        }
    }
}

/// The emulated workstation in this process: the arm's firmware on UDP, the world it moves in
/// (board, bins, balls put down over HTTP) and its mounted camera on HTTP, on the wall clock.
/// A context manager; `link` and `camera_url` are what `connect` and a camera client take.
#[pyclass(module = "hephaestus", subclass)]
pub struct Workstation {
    running: Mutex<Option<hephaestus_workstation::Workstation>>,
    #[pyo3(get)]
    link: String,
    #[pyo3(get)]
    camera_url: String,
    /// The camera's HTTP root (`/frame.jpg`, `/board`, `/balls`, `/truth`).
    #[pyo3(get)]
    url: String,
}

#[pymethods]
impl Workstation {
    /// Start it: `seed` sets the balls' placement and the light's noise; `config` (a
    /// configuration file) the arm and the bins.
    #[new]
    #[pyo3(signature = (seed = 1, config = None))]
    fn new(py: Python<'_>, seed: u64, config: Option<PathBuf>) -> PyResult<Self> {
        let config = crate::config(config.as_deref())?;
        let options = WorkstationOptions {
            udp: "127.0.0.1:0".into(),
            http: "127.0.0.1:0".into(),
            seed,
            model: config.arm_model().map_err(|e| error(Kind::Config, e))?,
            faults: hephaestus_sim::FaultPlan::new(&[], seed),
            bins: config.sorter.bins_on_table(),
            board_to_robot: None,
            zero_error: Default::default(),
        };
        let station = py
            .detach(|| hephaestus_workstation::Workstation::spawn(options))
            .map_err(|e| error(Kind::General, e))?;
        let url = format!("http://{}", station.http_addr());
        Ok(Workstation {
            link: format!("udp://{}", station.udp_addr()),
            camera_url: format!("{url}/frame.jpg"),
            url,
            running: Mutex::new(Some(station)),
        })
    }

    /// Stop it (the firmware and the camera stop answering); anything asked of it afterwards
    /// raises `hephaestus.Error`.
    fn close(&self, py: Python<'_>) {
        let station = self.running.lock().map(|mut s| s.take()).unwrap_or(None);
        py.detach(|| drop(station));
    }

    /// Whether it has been closed.
    #[getter]
    fn closed(&self) -> bool {
        self.running.lock().map_or(true, |s| s.is_none())
    }

    /// Raise `hephaestus.Error` when it has been closed (what a method asks first).
    fn check_open(&self) -> PyResult<()> {
        if self.closed() {
            Err(error(Kind::General, "the workstation is closed: start a new one"))
        } else {
            Ok(())
        }
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&self, py: Python<'_>, _args: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.close(py);
        false
    }

    fn __repr__(&self) -> String {
        format!(
            "Workstation(link={:?}, camera_url={:?})",
            self.link, self.camera_url
        )
    }
}
