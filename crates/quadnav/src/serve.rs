//! `quadnav serve`: quadnav's planner and controller inside another simulator, over JSON Lines.
//!
//! One request per line on stdin, one reply per line on stdout (flushed), logs on stderr only.
//! Request: `{"t": s, "pos": [x,y,z], "quat": [x,y,z,w], "vel": [3] (world), "ang_vel": [3]
//! (world frame, as PyBullet reports it)}`, optionally `"target_pos"` and `"target_vel"` (world,
//! m and m/s), which replace the planned reference from then on: the horizon extrapolates them at
//! constant velocity. Unknown fields are ignored. Reply: `{"rpm": [4], "cmd": {"roll", "pitch",
//! "yaw", "thrust_n"}, "solve_us": µs, "status": "...", "ref_pos": [3], "ref_vel": [3]}` with the motor order of SPEC §3 (the reference
//! tracked at `t`, so that the client can compute the same metrics as `quadnav run`). A line
//! that cannot be used gets `{"error": "..."}` and the server keeps serving; EOF ends it (exit 0).
//!
//! Limits and semantics (docs/serve.md): a line longer than [`MAX_LINE_BYTES`] gets an error
//! reply and is skipped; a request with a number out of range (|coordinate| ≤ 1e4 m, |velocity|
//! ≤ 100 m/s, |ang_vel| ≤ 1e3 rad/s, |t| ≤ 1e7 s) is rejected and changes nothing in the session;
//! replies never hold `null` for a number. Every reply says which reference is tracked
//! (`"reference": "scenario"` or `"client"`): the first `target_pos`/`target_vel` switches the
//! session to the client's reference for good, which the reply and stderr say. A `t` below the
//! previous one or below 0 is served, with a `"warning"` in the reply and on stderr.
//!
//! Rates: the controller is updated once per request, so the attitude loop runs at the request
//! rate and the outer loop (MPC or DSLPIDControl) whenever its own period (1/48 s) has passed in
//! the client's `t`. Send a request every physics step (240 Hz), as `quadnav run` does. With
//! `--attitude-substeps N` each request advances the controller N times over the interval since
//! the previous request, with the same measured state (a crutch for clients that cannot call at
//! 240 Hz).

use std::io::{BufRead, Write};
use std::sync::Arc;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use quadnav_autonomy::client::MAX_SCENE_ADVANCE;
use quadnav_autonomy::{ClientLoop, ClientObservation};
use quadnav_control::ControllerKind;
use quadnav_core::{RefPoint, Reference, State};
use serde::{Deserialize, Serialize};

use quadnav_core::limits::{MAX_BODY_RATE, MAX_CLIENT_TIME, MAX_COORD, MAX_LINE_BYTES, MAX_SPEED};

use crate::scenario::Scenario;

/// One request line.
#[derive(Debug, Clone, Default, Deserialize)]
pub struct Request {
    /// Client time, s.
    pub t: f64,
    /// Position, world, m.
    pub pos: [f64; 3],
    /// Attitude quaternion [x, y, z, w] (PyBullet order), body to world.
    pub quat: [f64; 4],
    /// Velocity, world, m/s.
    pub vel: [f64; 3],
    /// Angular rate in the world frame, rad/s.
    pub ang_vel: [f64; 3],
    /// Optional target position, m.
    pub target_pos: Option<[f64; 3]>,
    /// Optional target velocity, m/s.
    pub target_vel: Option<[f64; 3]>,
    /// Optional obstacles the client observes: they replace the server's own simulation of the
    /// moving obstacles and people from then on.
    pub obstacles: Option<Vec<ObstacleJson>>,
}

/// One observed obstacle, in a request (what the client perceives) or a reply (where the
/// server's own simulation put it).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObstacleJson {
    /// The obstacle's name in the scenario (a moving, appearing or walking one).
    pub name: String,
    /// Centre, m, world frame.
    pub pos: [f64; 3],
    /// Velocity, m/s (optional in requests: estimated from successive positions when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vel: Option<[f64; 3]>,
}

/// The command part of a reply.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct CmdJson {
    /// Desired roll, rad.
    pub roll: f64,
    /// Desired pitch, rad.
    pub pitch: f64,
    /// Desired yaw, rad.
    pub yaw: f64,
    /// Collective thrust, N.
    pub thrust_n: f64,
}

/// One reply line.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct Reply {
    /// Rotor speeds, RPM, motor order of SPEC §3.
    pub rpm: [f64; 4],
    /// The attitude target behind them.
    pub cmd: CmdJson,
    /// Outer-loop wall time of this request, µs (0 when only the attitude loop ran).
    pub solve_us: f64,
    /// Solver status of the outer loop, or `attitude` when only the attitude loop ran.
    pub status: String,
    /// The reference position tracked at `t`, m (for the client's metrics).
    pub ref_pos: [f64; 3],
    /// The reference velocity at `t`, m/s.
    pub ref_vel: [f64; 3],
    /// Which reference is tracked: `scenario` (planned or analytic) or `client` (the last
    /// `target_pos`/`target_vel`, extrapolated at constant velocity).
    pub reference: String,
    /// Something the client should know (time going backwards, the reference switching).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
    /// Where the server's own simulation put the moving obstacles and people at `t` (absent
    /// once the client sends its own observations, and for worlds without them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub obstacles: Option<Vec<ObstacleJson>>,
}

impl Reply {
    fn all_finite(&self) -> bool {
        let c = &self.cmd;
        let obstacles_finite = self.obstacles.iter().flatten().all(|o| {
            o.pos
                .iter()
                .chain(o.vel.iter().flatten())
                .all(|x| x.is_finite())
        });
        obstacles_finite
            && self
                .rpm
                .iter()
                .chain(&self.ref_pos)
                .chain(&self.ref_vel)
                .chain(&[c.roll, c.pitch, c.yaw, c.thrust_n, self.solve_us])
                .all(|x| x.is_finite())
    }
}

/// Checks that every number of `v` is finite and at most `max` in magnitude.
fn bounded(name: &str, v: &[f64], max: f64, unit: &str) -> Result<(), String> {
    if v.iter().all(|x| x.is_finite() && x.abs() <= max) {
        Ok(())
    } else {
        Err(format!(
            "`{name}` must be finite numbers within ±{max:e} {unit}, got {v:?}"
        ))
    }
}

/// A client-given target, extrapolated at constant velocity.
#[derive(Debug, Clone, Copy)]
struct ClientTarget {
    t0: f64,
    pos: Vector3<f64>,
    vel: Vector3<f64>,
}

impl Reference for ClientTarget {
    fn sample(&self, t: f64) -> RefPoint {
        RefPoint {
            pos: self.pos + self.vel * (t - self.t0),
            vel: self.vel,
            acc: Vector3::zeros(),
            yaw: 0.0,
        }
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
}

/// The server: the client loop (the drone's autonomy, and the scene it simulates itself until
/// the client sends observations), the scenario's reference and the last client target.
pub struct Server {
    client: ClientLoop,
    /// Tracked id of each obstacle name the client may send.
    names: std::collections::HashMap<String, usize>,
    /// World index of tracked obstacle j.
    tracked_world: Vec<usize>,
    reference: Arc<dyn Reference>,
    target: Option<ClientTarget>,
    substeps: usize,
}

/// What `Server::handle` made of a line.
pub type LineResult = Result<Reply, String>;

impl Server {
    /// Plans (or builds the analytic reference) and the autonomy, the plan, the people and the
    /// perception drawn from `seed` (`quadnav run --seed` draws them alike). Log lines go to
    /// `log`.
    pub fn new(
        scn: &Scenario,
        kind: ControllerKind,
        substeps: usize,
        seed: u64,
        log: &mut dyn Write,
    ) -> anyhow::Result<Self> {
        if substeps == 0 {
            return Err(
                crate::error::UsageError("--attitude-substeps must be at least 1".into()).into(),
            );
        }
        let (client, plan) = scn.with_resolved(|r| r.assemble_client(kind, seed))?;
        if let Some(plan) = &plan {
            let _ = writeln!(
                log,
                "quadnav serve: planned with {} ({:.2} m, reference {:.1} s)",
                plan.algorithm.name(),
                plan.smoothed.path.length(),
                plan.reference.duration()
            );
        }
        let autonomy = client.autonomy();
        let reference = autonomy.reference().clone();
        let tracked_world = client.scene().world().tracked_indices().to_vec();
        let names = autonomy
            .tracked()
            .iter()
            .enumerate()
            .map(|(j, t)| (t.silhouette.name.clone(), j))
            .collect();
        let _ = writeln!(
            log,
            "quadnav serve: {} on `{}` ({} observed obstacles, {} prediction), reading JSON Lines on stdin",
            autonomy.controller().name(),
            scn.file.name,
            tracked_world.len(),
            scn.file.controller.prediction.model.as_str()
        );
        Ok(Self {
            client,
            names,
            tracked_world,
            reference,
            target: None,
            substeps,
        })
    }

    /// The client's observations as tracked ones, all checked (a bad one rejects the request).
    fn client_observations(
        &self,
        t: f64,
        obstacles: &[ObstacleJson],
    ) -> Result<Vec<ClientObservation>, String> {
        if obstacles.len() > self.names.len().max(1) * 4 {
            return Err(format!(
                "`obstacles` lists {} entries; the scenario has {} observable obstacles",
                obstacles.len(),
                self.names.len()
            ));
        }
        let mut seen = std::collections::BTreeSet::new();
        obstacles
            .iter()
            .map(|o| {
                if !seen.insert(o.name.as_str()) {
                    return Err(format!("`obstacles` lists `{}` twice", o.name));
                }
                let id = *self.names.get(&o.name).ok_or_else(|| {
                    let mut known: Vec<&str> = self.names.keys().map(String::as_str).collect();
                    known.sort_unstable();
                    format!(
                        "`obstacles`: `{}` is not a moving, appearing or walking obstacle of the scenario (known: {})",
                        o.name,
                        if known.is_empty() { "none".to_string() } else { known.join(", ") }
                    )
                })?;
                bounded("obstacles.pos", &o.pos, MAX_COORD, "m")?;
                if let Some(v) = &o.vel {
                    bounded("obstacles.vel", v, MAX_SPEED, "m/s")?;
                }
                Ok(ClientObservation {
                    id,
                    stamp: t,
                    pos: Vector3::from(o.pos),
                    vel: o.vel.map(Vector3::from),
                })
            })
            .collect()
    }

    /// Where the server's simulation has the observable obstacles at `t`.
    fn simulated_obstacles(&self, t: f64) -> Vec<ObstacleJson> {
        let scene = self.client.scene();
        let world = scene.world();
        self.tracked_world
            .iter()
            .filter(|&&i| world.present(i, t))
            .map(|&i| {
                let o = &world.obstacles()[i];
                let pos = world.obstacle_position(i, t);
                let vel = scene.velocity(i, t).map(Into::into);
                ObstacleJson {
                    name: o.name.clone(),
                    pos: pos.into(),
                    vel,
                }
            })
            .collect()
    }

    /// Handles one request line. A rejected request leaves the session as it was.
    pub fn handle(&mut self, line: &str) -> LineResult {
        let req: Request = serde_json::from_str(line).map_err(|e| format!("bad request: {e}"))?;
        self.request(&req)
    }

    /// Handles one request already parsed (the Python package's in-process controller calls
    /// this): the same checks, semantics and reply as a line. A rejected request leaves the
    /// session as it was.
    pub fn request(&mut self, req: &Request) -> LineResult {
        bounded("t", &[req.t], MAX_CLIENT_TIME, "s")?;
        bounded("pos", &req.pos, MAX_COORD, "m")?;
        bounded("vel", &req.vel, MAX_SPEED, "m/s")?;
        bounded("ang_vel", &req.ang_vel, MAX_BODY_RATE, "rad/s")?;
        bounded("quat", &req.quat, 1e6, "")?;
        let q = Quaternion::new(req.quat[3], req.quat[0], req.quat[1], req.quat[2]);
        if q.norm() < 1e-6 {
            return Err("`quat` has zero norm".into());
        }
        let world_from_body = UnitQuaternion::new_normalize(q);
        let state = State {
            pos_world: Vector3::from(req.pos),
            vel_world: Vector3::from(req.vel),
            world_from_body,
            omega_body: world_from_body.inverse() * Vector3::from(req.ang_vel),
        };
        let mut warnings = Vec::new();
        // The new target is only a candidate until the whole request has succeeded.
        let target = if req.target_pos.is_some() || req.target_vel.is_some() {
            if let Some(p) = &req.target_pos {
                bounded("target_pos", p, MAX_COORD, "m")?;
            }
            if let Some(v) = &req.target_vel {
                bounded("target_vel", v, MAX_SPEED, "m/s")?;
            }
            if self.target.is_none() {
                warnings.push(
                    "target_pos/target_vel given: from now on this session tracks the client's target extrapolated at constant velocity, not the scenario's reference"
                        .to_string(),
                );
            }
            Some(ClientTarget {
                t0: req.t,
                pos: req.target_pos.map(Vector3::from).unwrap_or(state.pos_world),
                vel: req
                    .target_vel
                    .map(Vector3::from)
                    .unwrap_or_else(Vector3::zeros),
            })
        } else {
            self.target
        };
        if req.t < 0.0 {
            warnings.push(format!("t = {} s is negative", req.t));
        }
        if let Some(t0) = self.client.last_time().filter(|&t0| req.t < t0) {
            warnings.push(format!(
                "t = {} s went backwards from {t0} s: the controller's rates and integrators assume increasing time",
                req.t
            ));
        }
        let client_obs = match &req.obstacles {
            Some(list) => {
                if !self.client.client_perception() {
                    // Only a session that has already flown on its own simulation restarts.
                    let restart = if self.client.last_time().is_some() {
                        " (the controller restarts without the simulated ones)"
                    } else {
                        ""
                    };
                    warnings.push(format!(
                        "obstacles given: from now on this session uses the client's observations, not its own simulation of the moving obstacles{restart}"
                    ));
                }
                Some(self.client_observations(req.t, list)?)
            }
            None => None,
        };
        let client_perception = self.client.client_perception() || client_obs.is_some();
        let reference: Arc<dyn Reference> = match &target {
            Some(t) => Arc::new(*t),
            None => self.reference.clone(),
        };
        let r = reference.sample(req.t);
        if !(r.pos.iter().chain(r.vel.iter()).all(|x| x.is_finite())) {
            return Err("the reference is not finite at this `t`".into());
        }
        if target.is_some() {
            self.client
                .autonomy_mut()
                .set_reference(reference.clone(), false);
        }
        let restarts = self.client.autonomy().perception().gap_restarts();
        let step = self
            .client
            .step(req.t, &state, client_obs.as_deref(), self.substeps)
            .map_err(|e| e.to_string())?;
        let restarted = self.client.autonomy().perception().gap_restarts() - restarts;
        if restarted > 0 {
            warnings.push(format!(
                "{restarted} observed obstacle(s) went unseen for more than three observation intervals: their velocity is estimated afresh (predicted standing still until observed again)"
            ));
        }
        if step.scene_skipped_s > 0.0 {
            warnings.push(format!(
                "t jumped by {} s: the people were walked {MAX_SCENE_ADVANCE} s only",
                step.scene_skipped_s + MAX_SCENE_ADVANCE
            ));
        }
        let (c, solve) = (step.command, step.solve);
        let r = self.client.autonomy().reference().sample(req.t);
        let obstacles = (!client_perception && !self.tracked_world.is_empty())
            .then(|| self.simulated_obstacles(req.t));
        let reply = Reply {
            rpm: c.rpm,
            cmd: CmdJson {
                roll: c.target.roll,
                pitch: c.target.pitch,
                yaw: c.target.yaw,
                thrust_n: c.target.thrust,
            },
            solve_us: solve.map_or(0.0, |s| s.wall_time * 1e6),
            status: solve.map_or("attitude".to_string(), |s| s.status.as_str().to_string()),
            ref_pos: r.pos.into(),
            ref_vel: r.vel.into(),
            reference: if target.is_some() {
                "client"
            } else {
                "scenario"
            }
            .to_string(),
            warning: (!warnings.is_empty()).then(|| warnings.join("; ")),
            obstacles,
        };
        if !reply.all_finite() {
            // Never `null` on the wire; the controller restarts from the next request's state.
            self.client.autonomy_mut().reset();
            return Err("the reply is not finite; the controller was reset".into());
        }
        self.target = target;
        Ok(reply)
    }
}

/// Reads one line of at most `max` bytes into `buf` (newline excluded from the limit). Returns
/// `Ok(None)` at EOF, `Ok(Some(true))` for a line that fits, `Ok(Some(false))` for one that was
/// too long: its remainder is read and dropped, never held in memory.
fn read_line_capped(
    input: &mut impl BufRead,
    buf: &mut Vec<u8>,
    max: usize,
) -> std::io::Result<Option<bool>> {
    buf.clear();
    let n = std::io::Read::take(&mut *input, max as u64 + 1).read_until(b'\n', buf)?;
    if n == 0 {
        return Ok(None);
    }
    if buf.last() == Some(&b'\n') || buf.len() <= max {
        return Ok(Some(true));
    }
    // Too long: skip to the end of the line.
    loop {
        let chunk = input.fill_buf()?;
        if chunk.is_empty() {
            break;
        }
        match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => {
                input.consume(i + 1);
                break;
            }
            None => {
                let len = chunk.len();
                input.consume(len);
            }
        }
    }
    buf.clear();
    Ok(Some(false))
}

/// Serves `input` until EOF, one reply line per non-empty request line (a line that is not
/// UTF-8 or longer than [`MAX_LINE_BYTES`] gets an error reply too). Warnings also go to `log`.
pub fn serve(
    server: &mut Server,
    mut input: impl BufRead,
    mut output: impl Write,
    log: &mut dyn Write,
) -> std::io::Result<()> {
    let mut buf = Vec::new();
    loop {
        let Some(fits) = read_line_capped(&mut input, &mut buf, MAX_LINE_BYTES)? else {
            return Ok(());
        };
        let reply = if !fits {
            Err(format!(
                "bad request: line longer than {MAX_LINE_BYTES} bytes, skipped"
            ))
        } else {
            match std::str::from_utf8(&buf) {
                Ok(line) if line.trim().is_empty() => continue,
                Ok(line) => server.handle(line),
                Err(e) => Err(format!("bad request: not UTF-8 ({e})")),
            }
        };
        if let Ok(Reply {
            warning: Some(w), ..
        }) = &reply
        {
            let _ = writeln!(log, "quadnav serve: warning: {w}");
        }
        let text = match reply {
            Ok(r) => serde_json::to_string(&r),
            Err(e) => serde_json::to_string(&serde_json::json!({ "error": e })),
        }
        .unwrap_or_else(|e| format!("{{\"error\":\"cannot encode the reply: {e}\"}}"));
        writeln!(output, "{text}")?;
        output.flush()?;
    }
}
