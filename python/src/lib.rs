//! `quadnav._quadnav`: the Rust side of the Python package. Every function here is a thin layer
//! over the `quadnav` library: scenarios, planning, episodes and sweeps, the in-process
//! controller (`serve`'s session without the pipe) and the step-wise environments of
//! `quadnav::env`. The Python modules (`quadnav/__init__.py`, `quadnav/gym.py`) wrap it.
//!
//! Errors: every quadnav error becomes `quadnav.QuadnavError` (a `ValueError`) with the message
//! the CLI prints for it.
//!
//! One piece (about 720 lines of code): the extension module's classes and functions must be
//! registered in one `#[pymodule]`, and each is a thin wrapper over the `quadnav` library.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use numpy::{
    PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1,
    PyReadwriteArray2, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use quadnav::env::{EnvConfig, NavEnv, VecNavEnv, VecStep};
use quadnav::serve::{ObstacleJson, Reply, Request, Server};
use quadnav_autonomy::episode::Outcome;
use quadnav_control::ControllerKind;

create_exception!(
    _quadnav,
    QuadnavError,
    pyo3::exceptions::PyValueError,
    "A quadnav error: bad scenario or setting, planning failure, rejected request. The message is the one the CLI prints."
);

fn err(e: impl Into<anyhow::Error>) -> PyErr {
    QuadnavError::new_err(quadnav::cli::error_text(&e.into()))
}

fn msg(text: impl Into<String>) -> PyErr {
    QuadnavError::new_err(text.into())
}

fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

fn to_py<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| msg(format!("encoding: {e}")))?;
    json_to_py(py, &text)
}

fn controller_kind(name: &str) -> PyResult<ControllerKind> {
    name.parse::<ControllerKind>().map_err(err)
}

/// A scenario: the world, the vehicle, the mission, the planner and controller settings.
#[pyclass(module = "quadnav._quadnav", name = "Scenario", frozen)]
#[derive(Clone)]
struct PyScenario {
    inner: Arc<quadnav::Scenario>,
}

#[pymethods]
impl PyScenario {
    /// Loads a scenario file; `set` maps dotted keys to values applied first (as `--set`).
    #[staticmethod]
    #[pyo3(signature = (path, set=None))]
    fn load(path: PathBuf, set: Option<Bound<'_, PyDict>>) -> PyResult<Self> {
        let sets = match set {
            Some(d) => dotted_sets(&d)?,
            None => Vec::new(),
        };
        let scn = quadnav::cli::load_with(&path, &sets).map_err(err)?;
        Ok(Self {
            inner: Arc::new(scn),
        })
    }

    /// A scenario from TOML text; relative paths in it (URDF files, vehicle) resolve against
    /// `path`'s folder.
    #[staticmethod]
    #[pyo3(signature = (text, path="scenario.toml".into()))]
    fn from_toml(text: &str, path: PathBuf) -> PyResult<Self> {
        let scn = quadnav::Scenario::from_toml_str(&path, text).map_err(err)?;
        Ok(Self {
            inner: Arc::new(scn),
        })
    }

    /// A scenario from JSON text of the same structure as the TOML file (what
    /// `Scenario.from_dict` sends).
    #[staticmethod]
    #[pyo3(signature = (text, path="scenario.toml".into()))]
    fn from_json(text: &str, path: PathBuf) -> PyResult<Self> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| msg(format!("{}: {e}", path.display())))?;
        let table = match toml::Value::try_from(without_nulls(value)) {
            Ok(toml::Value::Table(t)) => t,
            Ok(_) => return Err(msg(format!("{}: expected a table", path.display()))),
            Err(e) => return Err(msg(format!("{}: {e}", path.display()))),
        };
        let scn = quadnav::Scenario::from_table(&path, table).map_err(err)?;
        Ok(Self {
            inner: Arc::new(scn),
        })
    }

    /// A scenario from a dict of the scenario file's structure.
    #[staticmethod]
    #[pyo3(signature = (table, path="scenario.toml".into()))]
    fn from_dict(table: Bound<'_, PyDict>, path: PathBuf) -> PyResult<Self> {
        let text: String = table
            .py()
            .import("json")?
            .call_method1("dumps", (table,))?
            .extract()?;
        Self::from_json(&text, path)
    }

    /// The resolved scenario as a dict (defaults filled in).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.resolved_file())
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.file.name.clone()
    }

    /// The scenario's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.file.seed
    }

    /// Where it came from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.path.clone()
    }

    /// The plant's step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.file.sim.dt
    }

    /// Mission start, m.
    #[getter]
    fn start(&self) -> [f64; 3] {
        self.inner.file.mission.start
    }

    /// Mission goal, m.
    #[getter]
    fn goal(&self) -> [f64; 3] {
        self.inner.file.mission.goal
    }

    /// The resolved scenario as JSON text (defaults filled in).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.resolved_file()).map_err(|e| msg(e.to_string()))
    }

    /// What `quadnav check` prints.
    fn summary(&self) -> String {
        quadnav::cli::check_summary(&self.inner)
    }

    /// The world's obstacles as JSON text (what `world.json` of a run folder holds).
    fn world_json(&self) -> PyResult<String> {
        let w = quadnav::report::world_json(&self.inner, &self.inner.world);
        serde_json::to_string(&w).map_err(|e| msg(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, path={:?})",
            self.inner.file.name,
            self.inner.path.display().to_string()
        )
    }
}

/// TOML has no null: a `None` (an absent optional key) is left out.
fn without_nulls(v: serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    match v {
        Value::Object(m) => Value::Object(
            m.into_iter()
                .filter(|(_, v)| !v.is_null())
                .map(|(k, v)| (k, without_nulls(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.into_iter().map(without_nulls).collect()),
        v => v,
    }
}

fn dotted_sets(d: &Bound<'_, PyDict>) -> PyResult<Vec<String>> {
    let json = d.py().import("json")?;
    d.iter()
        .map(|(k, v)| {
            let key: String = k.extract()?;
            // JSON text of a number, boolean or string is also its TOML text.
            let value: String = json.call_method1("dumps", (v,))?.extract()?;
            Ok(format!("{key}={value}"))
        })
        .collect()
}

fn path_array<'py>(py: Python<'py>, p: &quadnav_core::Path) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = p.points.iter().flat_map(|q| [q.x, q.y, q.z]).collect();
    let n = p.points.len();
    Ok(PyArray1::from_vec(py, flat).reshape([n, 3])?.into_any())
}

/// Plans the scenario's mission on its static world: `planner` overrides the scenario's
/// algorithm (rrt, rrt_connect, rrt_star, prm, astar), `seed` its seed. Returns a dict with the
/// raw, shortcut and smoothed paths as (n, 3) arrays, lengths, timing and the planner's counts.
#[pyfunction]
#[pyo3(signature = (scenario, planner=None, seed=None))]
fn plan<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    planner: Option<&str>,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let scn = &scenario.inner;
    let mut cfg = scn.file.planner.clone();
    if let Some(name) = planner {
        let text = format!("\"{name}\"");
        cfg.algorithm = serde_json::from_str(&text).map_err(|_| {
            msg(format!(
                "planner: unknown planner `{name}` (expected rrt, rrt_connect, rrt_star, prm or astar)"
            ))
        })?;
    }
    let seed = seed.unwrap_or(scn.file.seed);
    let world = scn.world.static_view().map_err(err)?;
    let clock = std::time::Instant::now();
    let result = py
        .allow_threads(|| scn.plan(&world, &cfg, seed))
        .map_err(err)?;
    let wall = clock.elapsed().as_secs_f64();
    let d = PyDict::new(py);
    d.set_item("algorithm", result.algorithm.name())?;
    d.set_item("seed", seed)?;
    d.set_item("raw", path_array(py, &result.plan.path)?)?;
    d.set_item("shortcut", path_array(py, &result.shortcut)?)?;
    d.set_item("smoothed", path_array(py, &result.smoothed.path)?)?;
    d.set_item("raw_length_m", result.plan.path.length())?;
    d.set_item("shortcut_length_m", result.shortcut.length())?;
    d.set_item("length_m", result.smoothed.path.length())?;
    d.set_item("min_clearance_m", result.min_clearance)?;
    d.set_item("inflation_m", result.inflation)?;
    d.set_item(
        "reference_duration_s",
        quadnav_core::Reference::duration(&result.reference),
    )?;
    d.set_item("wall_time_s", wall)?;
    d.set_item("stats", to_py(py, &result.plan.stats)?)?;
    Ok(d)
}

/// Flies one episode as `quadnav run` does (`randomize_phases=True`: as one episode of
/// `quadnav sweep`). Returns a dict: `outcome`, `metrics` (metrics.json's), `trajectory` (one
/// row per control step, NumPy arrays handed over without a copy) and the plan's paths.
#[pyfunction]
#[pyo3(signature = (scenario, controller="mpc", seed=None, randomize_phases=false))]
fn run_episode<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    controller: &str,
    seed: Option<u64>,
    randomize_phases: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let scn = scenario.inner.clone();
    let seed = seed.unwrap_or(scn.file.seed);
    let opts = quadnav::RunOptions {
        controller: controller_kind(controller)?,
        seed,
        randomize_phases,
        keep_samples: true,
    };
    let ep = py
        .allow_threads(|| quadnav::run_episode(&scn, &opts))
        .map_err(|e| {
            err(anyhow::Error::new(e).context(format!("running {}", scn.path.display())))
        })?;
    let d = PyDict::new(py);
    d.set_item("outcome", to_py(py, &ep.outcome)?)?;
    d.set_item(
        "metrics",
        to_py(py, &quadnav::report::metrics_json(&scn, &ep, seed))?,
    )?;
    let s = &ep.samples;
    let n = s.len();
    let col = |f: &dyn Fn(&quadnav::Sample) -> f64| -> Bound<'py, PyAny> {
        PyArray1::from_vec(py, s.iter().map(f).collect()).into_any()
    };
    let col3 = |f: &dyn Fn(&quadnav::Sample) -> [f64; 3]| -> PyResult<Bound<'py, PyAny>> {
        Ok(PyArray1::from_vec(py, s.iter().flat_map(f).collect())
            .reshape([n, 3])?
            .into_any())
    };
    let traj = PyDict::new(py);
    traj.set_item("t", col(&|x| x.t))?;
    traj.set_item("pos", col3(&|x| x.pos)?)?;
    traj.set_item("vel", col3(&|x| x.vel)?)?;
    traj.set_item("ref_pos", col3(&|x| x.ref_pos)?)?;
    traj.set_item("ref_vel", col3(&|x| x.ref_vel)?)?;
    traj.set_item("rpy", col3(&|x| x.rpy)?)?;
    traj.set_item(
        "rpm",
        PyArray1::from_vec(py, s.iter().flat_map(|x| x.rpm).collect())
            .reshape([n, 4])?
            .into_any(),
    )?;
    traj.set_item("cmd_thrust", col(&|x| x.cmd_thrust))?;
    traj.set_item("solve_time_s", col(&|x| x.solve_time))?;
    traj.set_item("clearance_m", col(&|x| x.clearance))?;
    d.set_item("trajectory", traj)?;
    d.set_item("controller", ep.controller.clone())?;
    d.set_item("seed", seed)?;
    d.set_item("flight_wall_s", ep.flight_wall_s)?;
    d.set_item("sim_time_s", ep.sim_time_s)?;
    if let Some(p) = &ep.plan {
        d.set_item("raw_path", path_array(py, &p.plan.path)?)?;
        d.set_item("smoothed_path", path_array(py, &p.smoothed.path)?)?;
    }
    Ok(d)
}

/// Runs `quadnav sweep`'s episodes of the scenario file at `path` (`vary`: a list of
/// `"KEY=V1,V2"` strings) on `threads` threads (default: all cores) and returns its rows and
/// per-combination summaries as JSON text (`quadnav.sweep` decodes it).
#[pyfunction]
#[pyo3(signature = (path, seeds, vary=Vec::new(), controller="mpc", threads=None))]
fn sweep_json(
    py: Python<'_>,
    path: PathBuf,
    seeds: u64,
    vary: Vec<String>,
    controller: &str,
    threads: Option<usize>,
) -> PyResult<String> {
    let kind = controller_kind(controller)?;
    let vary = quadnav::cli::parse_varies(&vary).map_err(err)?;
    let pool = quadnav::cli::sweep_pool(threads).map_err(err)?;
    let clock = std::time::Instant::now();
    let (rows, labels) = py
        .allow_threads(|| {
            pool.install(|| quadnav::cli::sweep_rows(&path, seeds, &vary, kind, None))
        })
        .map_err(err)?;
    let wall = clock.elapsed().as_secs_f64();
    let summaries = quadnav::cli::sweep_summaries(&rows, &labels, seeds);
    serde_json::to_string(&serde_json::json!({
        "scenario": path.display().to_string(),
        "controller": kind.as_str(),
        "episodes_per_combination": seeds,
        "wall_time_s": wall,
        "combinations": summaries,
        "rows": rows,
    }))
    .map_err(|e| msg(e.to_string()))
}

/// Runs shard `index` of `count` of a sweep (as `quadnav sweep … --shard index/count`) and
/// returns its files' texts: (`manifest.json`, `rows.csv`, `episodes.csv`). The manifest names
/// this extension module as the binary.
#[pyfunction]
#[pyo3(signature = (path, seeds, index, count, vary=Vec::new(), controller="mpc", threads=None))]
#[allow(clippy::too_many_arguments)]
fn sweep_shard(
    py: Python<'_>,
    path: PathBuf,
    seeds: u64,
    index: usize,
    count: usize,
    vary: Vec<String>,
    controller: &str,
    threads: Option<usize>,
) -> PyResult<(String, String, String)> {
    let kind = controller_kind(controller)?;
    let vary = quadnav::cli::parse_varies(&vary).map_err(err)?;
    let shard = quadnav::sweep::Shard::parse(&format!("{index}/{count}")).map_err(err)?;
    let module: PathBuf = py
        .import("quadnav._quadnav")?
        .getattr("__file__")?
        .extract()?;
    let pool = quadnav::cli::sweep_pool(threads).map_err(err)?;
    let provenance = quadnav::cli::Provenance::capture(&path, &module).map_err(err)?;
    let clock = std::time::Instant::now();
    let (rows, labels) = py
        .allow_threads(|| {
            pool.install(|| quadnav::cli::sweep_shard_rows(&path, seeds, &vary, kind, shard, None))
        })
        .map_err(err)?;
    let wall = clock.elapsed().as_secs_f64();
    let manifest =
        quadnav::cli::shard_manifest(&path, seeds, &vary, kind, shard, &labels, &provenance, wall)
            .map_err(err)?;
    quadnav::shard::shard_texts(&rows, &manifest).map_err(err)
}

/// Merges shard folders into `out` (as `quadnav sweep-merge`, without printing) and returns
/// `summary.json`'s text.
#[pyfunction]
#[pyo3(signature = (dirs, out, force=false))]
fn sweep_merge(py: Python<'_>, dirs: Vec<PathBuf>, out: PathBuf, force: bool) -> PyResult<String> {
    let written = py
        .allow_threads(|| quadnav::cli::merge_command(&dirs, &out, force, true))
        .map_err(err)?;
    std::fs::read_to_string(written.join("summary.json")).map_err(|e| msg(e.to_string()))
}

/// quadnav's planner and controller for another simulator, in-process: the session of
/// `quadnav serve` without the pipe (same checks, semantics and reply fields).
/// `scenario` as a loaded Scenario: as given, or through `quadnav.load` (paths, shipped
/// names, dicts), so that every entry point takes what `quadnav.load` takes.
fn loaded<'py>(scenario: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyScenario>> {
    if let Ok(s) = scenario.downcast::<PyScenario>() {
        return Ok(s.clone());
    }
    let load = scenario.py().import("quadnav")?.getattr("load")?;
    Ok(load.call1((scenario,))?.downcast_into::<PyScenario>()?)
}

#[pyclass(module = "quadnav._quadnav", name = "Controller")]
struct PyController {
    server: Mutex<Server>,
    last: Mutex<Option<Reply>>,
    log: String,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic inside a previous call cannot leave the data half-written in a way that matters
    // here (every call replaces what it changes), so a poisoned lock is used as is.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn reply_dict<'py>(py: Python<'py>, r: &Reply) -> PyResult<Bound<'py, PyAny>> {
    // Built directly (not through JSON): the keys and values of serve's reply line.
    let d = PyDict::new(py);
    d.set_item("rpm", r.rpm.to_vec())?;
    let cmd = PyDict::new(py);
    cmd.set_item("roll", r.cmd.roll)?;
    cmd.set_item("pitch", r.cmd.pitch)?;
    cmd.set_item("yaw", r.cmd.yaw)?;
    cmd.set_item("thrust_n", r.cmd.thrust_n)?;
    d.set_item("cmd", cmd)?;
    d.set_item("solve_us", r.solve_us)?;
    d.set_item("status", &r.status)?;
    d.set_item("ref_pos", r.ref_pos.to_vec())?;
    d.set_item("ref_vel", r.ref_vel.to_vec())?;
    d.set_item("reference", &r.reference)?;
    if let Some(w) = &r.warning {
        d.set_item("warning", w)?;
    }
    if let Some(obs) = &r.obstacles {
        let list = PyList::empty(py);
        for o in obs {
            let e = PyDict::new(py);
            e.set_item("name", &o.name)?;
            e.set_item("pos", o.pos.to_vec())?;
            if let Some(v) = &o.vel {
                e.set_item("vel", v.to_vec())?;
            }
            list.append(e)?;
        }
        d.set_item("obstacles", list)?;
    }
    Ok(d.into_any())
}

#[pymethods]
impl PyController {
    /// Plans the scenario's reference (or builds its figure-8) and the controller `controller`
    /// (mpc, pid, pid-vel) with its perception and replanner, as `quadnav serve` does.
    /// `scenario`: whatever `quadnav.load` takes (a Scenario, a path, a shipped name, a dict);
    /// `seed`: of the plan, the people and the perception (default: the scenario's).
    #[new]
    #[pyo3(signature = (scenario, controller="mpc", attitude_substeps=1, seed=None))]
    fn new(
        scenario: &Bound<'_, PyAny>,
        controller: &str,
        attitude_substeps: usize,
        seed: Option<u64>,
    ) -> PyResult<Self> {
        let kind = controller_kind(controller)?;
        let scenario = loaded(scenario)?;
        let scn = &scenario.get().inner;
        let seed = seed.unwrap_or(scn.file.seed);
        let mut log = Vec::new();
        let server = Server::new(scn, kind, attitude_substeps, seed, &mut log).map_err(err)?;
        Ok(Self {
            server: Mutex::new(server),
            last: Mutex::new(None),
            log: String::from_utf8_lossy(&log).into_owned(),
        })
    }

    /// One control update at client time `t` (s) with the measured state: position (m),
    /// attitude quaternion [x, y, z, w] (body to world), velocity (m/s, world), angular rate
    /// (rad/s, world frame, as PyBullet reports it). Optional `target_pos`/`target_vel` replace
    /// the reference from then on; `obstacles` (a list of dicts with `name`, `pos`, optional
    /// `vel`) replace the controller's own simulation of the moving obstacles. Returns the four
    /// rotor speeds as a tuple (RPM, motor order of SPEC §3); the rest of the reply is
    /// `last_reply`.
    #[pyo3(signature = (t, pos, quat_xyzw, vel, ang_vel, target_pos=None, target_vel=None, obstacles=None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        pos: [f64; 3],
        quat_xyzw: [f64; 4],
        vel: [f64; 3],
        ang_vel: [f64; 3],
        target_pos: Option<[f64; 3]>,
        target_vel: Option<[f64; 3]>,
        obstacles: Option<Bound<'py, PyList>>,
    ) -> PyResult<(f64, f64, f64, f64)> {
        let obstacles = match obstacles {
            Some(list) => {
                let json = py.import("json")?;
                let text: String = json.call_method1("dumps", (list,))?.extract()?;
                Some(
                    serde_json::from_str::<Vec<ObstacleJson>>(&text)
                        .map_err(|e| msg(format!("bad request: obstacles: {e}")))?,
                )
            }
            None => None,
        };
        let req = Request {
            t,
            pos,
            quat: quat_xyzw,
            vel,
            ang_vel,
            target_pos,
            target_vel,
            obstacles,
        };
        let reply = lock(&self.server).request(&req).map_err(msg)?;
        if let Some(w) = &reply.warning {
            let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
            PyErr::warn(
                py,
                &category,
                &std::ffi::CString::new(w.as_str()).unwrap_or_default(),
                1,
            )?;
        }
        let [a, b, c, d] = reply.rpm;
        *lock(&self.last) = Some(reply);
        Ok((a, b, c, d))
    }

    /// The whole reply of the last `step` as `quadnav serve` writes it (`rpm`, `cmd`,
    /// `solve_us`, `status`, `ref_pos`, `ref_vel`, `reference`, and `warning`, `obstacles` when
    /// present); `None` before the first step.
    #[getter]
    fn last_reply<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        lock(&self.last)
            .as_ref()
            .map(|r| reply_dict(py, r))
            .transpose()
    }

    /// Outer-loop wall time of the last step, µs (0 when only the attitude loop ran).
    #[getter]
    fn solve_us(&self) -> f64 {
        lock(&self.last).as_ref().map_or(0.0, |r| r.solve_us)
    }

    /// What the set-up logged (the planned path, the controller).
    #[getter]
    fn log(&self) -> String {
        self.log.clone()
    }
}

fn env_config(py: Python<'_>, config: Option<Bound<'_, PyDict>>) -> PyResult<EnvConfig> {
    let Some(d) = config else {
        return Ok(EnvConfig::default());
    };
    let text: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
    serde_json::from_str(&text).map_err(|e| msg(format!("env: {e}")))
}

fn action_slice<'a>(a: &'a PyReadonlyArray1<'_, f32>) -> PyResult<&'a [f32]> {
    a.as_slice().map_err(|e| msg(format!("env: action: {e}")))
}

fn info_dict<'py>(py: Python<'py>, env: &NavEnv) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(pyo3::intern!(py, "t"), env.time())?;
    d.set_item(pyo3::intern!(py, "goal_distance_m"), env.goal_distance())?;
    d.set_item(pyo3::intern!(py, "tracking_error_m"), env.tracking_error())?;
    if let Some(o) = env.outcome() {
        d.set_item(pyo3::intern!(py, "outcome"), o.label())?;
        if let Outcome::Collision {
            obstacle, at_fault, ..
        } = o
        {
            d.set_item(pyo3::intern!(py, "collision_with"), obstacle)?;
            d.set_item(pyo3::intern!(py, "at_fault"), *at_fault)?;
        }
        if let Outcome::Diverged { reason, .. } = o {
            d.set_item(pyo3::intern!(py, "reason"), reason.to_string())?;
        }
    }
    Ok(d)
}

/// One environment, stepped from Python (`quadnav.gym.NavEnv` wraps it).
#[pyclass(module = "quadnav._quadnav", name = "NavEnvCore")]
struct PyNavEnv {
    env: Mutex<NavEnv>,
    obs: Mutex<Vec<f32>>,
}

#[pymethods]
impl PyNavEnv {
    /// An environment on `scenario`; `config` holds `quadnav::env::EnvConfig`'s fields.
    #[new]
    #[pyo3(signature = (scenario, config=None))]
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        config: Option<Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let cfg = env_config(py, config)?;
        let scn = scenario.inner.clone();
        let env = py.allow_threads(|| NavEnv::new(scn, cfg)).map_err(err)?;
        let obs = vec![0.0; env.obs_dim()];
        Ok(Self {
            env: Mutex::new(env),
            obs: Mutex::new(obs),
        })
    }

    /// Observation length.
    #[getter]
    fn obs_dim(&self) -> usize {
        lock(&self.env).obs_dim()
    }

    /// Plant substeps per env step.
    #[getter]
    fn substeps(&self) -> usize {
        lock(&self.env).substeps()
    }

    /// Seed of the current episode.
    #[getter]
    fn episode_seed(&self) -> u64 {
        lock(&self.env).seed()
    }

    /// The settings in force, as JSON text.
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(lock(&self.env).config()).map_err(|e| msg(e.to_string()))
    }

    /// Starts an episode; returns (observation, info).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        let mut env = lock(&self.env);
        let mut obs = lock(&self.obs);
        env.reset(seed, &mut obs).map_err(err)?;
        Ok((PyArray1::from_slice(py, &obs), info_dict(py, &env)?))
    }

    /// One step; returns (observation, reward, terminated, truncated, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f32>>,
        f64,
        bool,
        bool,
        Bound<'py, PyDict>,
    )> {
        let mut env = lock(&self.env);
        let mut obs = lock(&self.obs);
        let r = env.step(action_slice(&action)?, &mut obs).map_err(err)?;
        Ok((
            PyArray1::from_slice(py, &obs),
            r.reward,
            r.terminated,
            r.truncated,
            info_dict(py, &env)?,
        ))
    }

    /// The weighted terms of the last step's reward.
    fn reward_terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &lock(&self.env).last_terms())
    }

    /// The true state: position, velocity, quaternion [x, y, z, w], body rates.
    fn state(&self) -> ([f64; 3], [f64; 3], [f64; 4], [f64; 3]) {
        let s = lock(&self.env).state();
        let q = s.world_from_body.coords;
        (
            s.pos_world.into(),
            s.vel_world.into(),
            [q.x, q.y, q.z, q.w],
            s.omega_body.into(),
        )
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        lock(&self.env).time()
    }
}

/// N environments stepped together in Rust (`quadnav.gym.VecNavEnv` wraps it).
#[pyclass(module = "quadnav._quadnav", name = "VecNavEnvCore")]
struct PyVecNavEnv {
    envs: Mutex<VecNavEnv>,
    out: Mutex<VecStep>,
}

#[pymethods]
impl PyVecNavEnv {
    /// `num_envs` environments on `scenario` with `config` (as `NavEnvCore`).
    #[new]
    #[pyo3(signature = (scenario, num_envs, config=None))]
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        num_envs: usize,
        config: Option<Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let cfg = env_config(py, config)?;
        let scn = scenario.inner.clone();
        let envs = py
            .allow_threads(|| VecNavEnv::new(scn, cfg, num_envs))
            .map_err(err)?;
        Ok(Self {
            envs: Mutex::new(envs),
            out: Mutex::new(VecStep::default()),
        })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        lock(&self.envs).len()
    }

    /// Observation length of one environment.
    #[getter]
    fn obs_dim(&self) -> usize {
        lock(&self.envs).obs_dim()
    }

    /// Resets every environment, environment i with `seeds[i]` (`None`: its own next seed),
    /// writing the observations into `obs` (float32, shape (N, obs_dim), C-contiguous).
    fn reset(
        &self,
        py: Python<'_>,
        mut obs: PyReadwriteArray2<'_, f32>,
        seeds: Vec<Option<u64>>,
    ) -> PyResult<()> {
        let o = obs
            .as_slice_mut()
            .map_err(|e| msg(format!("env: observation buffer: {e}")))?;
        let mut envs = lock(&self.envs);
        let envs: &mut VecNavEnv = &mut envs;
        py.allow_threads(|| envs.reset_each(&seeds, o)).map_err(err)
    }

    /// Steps every environment with its row of `actions` (float32, (N, 4)), writing into the
    /// caller's buffers: `obs` (N, obs_dim), `rewards` (N, float64), `terminated` and
    /// `truncated` (N, bool). Returns the indices of the environments whose episode ended and
    /// their outcome labels.
    fn step(
        &self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
    ) -> PyResult<Vec<(usize, String)>> {
        let a = actions
            .as_slice()
            .map_err(|e| msg(format!("env: actions: {e}")))?;
        let o = obs
            .as_slice_mut()
            .map_err(|e| msg(format!("env: observation buffer: {e}")))?;
        let mut envs = lock(&self.envs);
        let mut out = lock(&self.out);
        let n = envs.len();
        for (name, len) in [
            ("rewards", rewards.len()),
            ("terminated", terminated.len()),
            ("truncated", truncated.len()),
        ] {
            if len != n {
                return Err(msg(format!("env: `{name}` holds {len} entries, not {n}")));
            }
        }
        {
            let envs: &mut VecNavEnv = &mut envs;
            let out: &mut VecStep = &mut out;
            py.allow_threads(|| envs.step(a, o, out)).map_err(err)?;
        }
        let slices = (
            rewards.as_slice_mut(),
            terminated.as_slice_mut(),
            truncated.as_slice_mut(),
        );
        let (Ok(r), Ok(te), Ok(tr)) = slices else {
            return Err(msg("env: the reward and flag buffers must be contiguous"));
        };
        r.copy_from_slice(&out.rewards);
        te.copy_from_slice(&out.terminated);
        tr.copy_from_slice(&out.truncated);
        Ok(out
            .outcomes
            .iter()
            .enumerate()
            .filter_map(|(i, o)| o.as_ref().map(|o| (i, o.label().to_string())))
            .collect())
    }

    /// Seed of each environment's current episode.
    fn episode_seeds(&self) -> Vec<u64> {
        lock(&self.envs).envs().iter().map(NavEnv::seed).collect()
    }
}

/// Where the scenarios of the clone this package was built from are (`QUADNAV_SCENARIOS`
/// overrides it).
#[pyfunction]
fn built_scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

/// The quadnav version.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _quadnav(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("QuadnavError", m.py().get_type::<QuadnavError>())?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PyController>()?;
    m.add_class::<PyNavEnv>()?;
    m.add_class::<PyVecNavEnv>()?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(run_episode, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_json, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_shard, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_merge, m)?)?;
    m.add_function(wrap_pyfunction!(built_scenarios_dir, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add("OBS_LAYOUT", obs_layout(m.py())?)?;
    Ok(())
}

fn obs_layout(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use quadnav::env::ObsLayout as L;
    let d = PyDict::new(py);
    for (k, r) in [
        ("pos", L::POS),
        ("vel", L::VEL),
        ("quat_xyzw", L::QUAT),
        ("ang_vel_body", L::ANG_VEL),
        ("ref_offset", L::REF_OFFSET),
        ("ref_vel", L::REF_VEL),
        ("goal_offset", L::GOAL_OFFSET),
    ] {
        d.set_item(k, (r.start, r.end))?;
    }
    d.set_item("obstacles", L::OBSTACLES)?;
    d.set_item("per_obstacle", L::PER_OBSTACLE)?;
    Ok(d)
}
