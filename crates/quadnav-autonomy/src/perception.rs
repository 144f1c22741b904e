//! Obstacle perception: what the drone's sensors report of the obstacles it cannot know
//! beforehand (moving, driven or appearing ones). At a sensor rate each present obstacle within
//! range is measured (true centre plus Gaussian noise), a measurement may be lost (dropout) and
//! reaches the controller after a latency; velocities are estimated from successive
//! measurements (least-squares slope over a window) and the acceleration's root mean square
//! from successive velocity estimates. Ideal by default: every plant step, exact positions, no
//! latency, no loss. Every random draw comes from the episode seed.

use std::collections::VecDeque;

use nalgebra::Vector3;
use quadnav_core::{CoreError, Observation, World};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Stream of the episode seed the perception draws from (0: planner, 1: phases, 2: people).
const PERCEPTION_STREAM: u64 = 3;
/// Tolerance on "the sensor period has elapsed", s.
const TIME_EPS: f64 = 1e-9;
/// Weight of the newest squared acceleration in its running mean.
const ACCEL_FORGET: f64 = 0.05;
/// Most measurements kept per obstacle for the velocity fit.
const MAX_WINDOW: usize = 64;
/// Measurement intervals without a measurement after which an obstacle's history restarts.
const GAP_PERIODS: f64 = 3.0;

/// `[perception]` of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Measurements per second (default 240: every plant step).
    pub rate_hz: f64,
    /// Standard deviation of the position noise on each axis, m (default 0).
    pub noise_std: f64,
    /// Time from measurement to the controller, s (default 0).
    pub latency: f64,
    /// Probability that a measurement is lost (default 0).
    pub dropout: f64,
    /// Obstacles farther than this from the drone are not seen, m (default 1000).
    pub range: f64,
    /// Velocity estimate: least-squares slope over the measurements of the last `window` s
    /// (at least the last two; default 0: the last two).
    pub velocity_window: f64,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            rate_hz: 240.0,
            noise_std: 0.0,
            latency: 0.0,
            dropout: 0.0,
            range: 1000.0,
            velocity_window: 0.0,
        }
    }
}

impl PerceptionConfig {
    /// Checks every value; errors name `perception.<key>`.
    pub fn validate(&self) -> Result<(), CoreError> {
        let check = |key: &str, v: f64, lo: f64, hi: f64| {
            quadnav_core::limits::in_range(&format!("perception.{key}"), v, lo, hi, "")
                .map(|_| ())
                .map_err(CoreError::from)
        };
        check("rate_hz", self.rate_hz, 0.1, 10_000.0)?;
        check("noise_std", self.noise_std, 0.0, 10.0)?;
        check("latency", self.latency, 0.0, 10.0)?;
        check("dropout", self.dropout, 0.0, 1.0)?;
        check("range", self.range, 0.0, 1e6)?;
        check("velocity_window", self.velocity_window, 0.0, 10.0)
    }

    /// True for the defaults' ideal sensing (no noise, latency or loss).
    pub fn is_ideal(&self) -> bool {
        self.noise_std == 0.0 && self.latency == 0.0 && self.dropout == 0.0
    }
}

#[derive(Debug, Clone, Default)]
struct Track {
    /// (stamp, position) of the delivered measurements in the velocity window.
    history: VecDeque<(f64, Vector3<f64>)>,
    last_vel: Option<(f64, Vector3<f64>)>,
    accel_ms: f64,
    accel_samples: u32,
}

/// The sensor model of one episode.
#[derive(Debug, Clone)]
pub struct Perception {
    cfg: PerceptionConfig,
    /// World index of tracked obstacle j.
    indices: Vec<usize>,
    rng: ChaCha8Rng,
    next: Option<f64>,
    /// (deliver at, observation) in delivery order.
    pending: VecDeque<(f64, usize, f64, Vector3<f64>)>,
    tracks: Vec<Track>,
    last: Vec<Option<Observation>>,
    delivered: Vec<Observation>,
    measurements: u64,
    dropped: u64,
    /// Time of the last measurement occasion (a due `sense`, or a client's new stamp), s.
    occasion: Option<f64>,
    /// Interval between the two measurement occasions before the latest, s: the sensor period,
    /// or longer when the sensor is read less often than its rate (a client calling at 48 Hz).
    /// One interval behind, so that the gap being judged does not judge itself; `None` until
    /// known.
    cadence: Option<f64>,
    /// Interval between the last two measurement occasions, s.
    last_interval: Option<f64>,
    /// Histories restarted because an obstacle went unseen for a gap.
    gap_restarts: u64,
}

impl Perception {
    /// Perception of the obstacles `indices` (world indices, entry j is tracked id j), drawing
    /// from `seed`.
    pub fn new(cfg: &PerceptionConfig, indices: Vec<usize>, seed: u64) -> Result<Self, CoreError> {
        cfg.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(PERCEPTION_STREAM);
        let n = indices.len();
        Ok(Self {
            cfg: cfg.clone(),
            indices,
            rng,
            next: None,
            pending: VecDeque::new(),
            tracks: vec![Track::default(); n],
            last: vec![None; n],
            delivered: Vec::with_capacity(n),
            measurements: 0,
            dropped: 0,
            occasion: None,
            cadence: None,
            last_interval: None,
            gap_restarts: 0,
        })
    }

    /// Forgets every measurement, estimate and pending delivery (the random stream goes on).
    pub fn reset(&mut self) {
        self.next = None;
        self.pending.clear();
        self.tracks.iter_mut().for_each(|t| *t = Track::default());
        self.last.iter_mut().for_each(|o| *o = None);
        self.delivered.clear();
        self.occasion = None;
        self.cadence = None;
        self.last_interval = None;
    }

    /// Notes a measurement occasion at `t`: the cadence is the interval since the previous one.
    fn occasion_at(&mut self, t: f64) {
        if let Some(prev) = self.occasion {
            if t > prev {
                self.cadence = self.last_interval;
                self.last_interval = Some(t - prev);
            }
        }
        if self.occasion.is_none_or(|prev| t > prev) {
            self.occasion = Some(t);
        }
    }

    /// The settings.
    pub fn config(&self) -> &PerceptionConfig {
        &self.cfg
    }

    /// Measures at time `t` (s) if the sensor is due, from the drone at `drone` (m), in the
    /// true `world`; then delivers what has arrived by `t`. Returns the observations delivered
    /// now (possibly none).
    pub fn sense(&mut self, t: f64, drone: &Vector3<f64>, world: &World) -> &[Observation] {
        let due = match self.next {
            None => true,
            Some(next) => t + TIME_EPS >= next,
        };
        if due {
            self.occasion_at(t);
            let period = 1.0 / self.cfg.rate_hz;
            self.next = Some(match self.next {
                Some(next) if next + period > t + TIME_EPS => next + period,
                _ => t + period,
            });
            for (j, &i) in self.indices.iter().enumerate() {
                if !world.present(i, t) {
                    continue;
                }
                let truth = world.obstacle_position(i, t);
                if (truth - drone).norm() > self.cfg.range {
                    continue;
                }
                self.measurements += 1;
                if self.cfg.dropout > 0.0 && self.rng.gen::<f64>() < self.cfg.dropout {
                    self.dropped += 1;
                    continue;
                }
                let noise = if self.cfg.noise_std > 0.0 {
                    Vector3::new(
                        gaussian(&mut self.rng),
                        gaussian(&mut self.rng),
                        gaussian(&mut self.rng),
                    ) * self.cfg.noise_std
                } else {
                    Vector3::zeros()
                };
                self.pending
                    .push_back((t + self.cfg.latency, j, t, truth + noise));
            }
        }
        self.delivered.clear();
        while let Some(&(at, j, stamp, pos)) = self.pending.front() {
            if at > t + TIME_EPS {
                break;
            }
            self.pending.pop_front();
            let o = self.update_track(j, stamp, pos);
            self.last[j] = Some(o);
            self.delivered.push(o);
        }
        &self.delivered
    }

    /// Folds a client's observation of tracked obstacle `j` (position at `stamp`, velocity if
    /// it sent one) into the estimates, as if measured; returns the observation.
    pub fn ingest(
        &mut self,
        j: usize,
        stamp: f64,
        pos: Vector3<f64>,
        vel: Option<Vector3<f64>>,
    ) -> Option<Observation> {
        if j >= self.tracks.len() {
            return None;
        }
        self.occasion_at(stamp);
        let mut o = self.update_track(j, stamp, pos);
        if let Some(v) = vel {
            o.vel = v;
            o.velocity_known = true;
        }
        self.last[j] = Some(o);
        Some(o)
    }

    fn update_track(&mut self, j: usize, stamp: f64, pos: Vector3<f64>) -> Observation {
        let window = self.cfg.velocity_window;
        let tr = &mut self.tracks[j];
        // A measurement not newer than the last one restarts the history (time went back), and
        // so does a gap longer than the window and a few measurement intervals (dropouts, out of
        // range): a velocity across it would be an average over an unseen stretch. The interval
        // is the sensor period, or the cadence the sensor is actually read at when that is
        // slower (a client calling at 48 Hz, whose every observation would otherwise restart
        // the history and show every person standing still).
        let gap = match self.cadence {
            Some(c) if c * self.cfg.rate_hz > 1.0 + 1e-6 => GAP_PERIODS * c,
            Some(_) => GAP_PERIODS / self.cfg.rate_hz,
            // Two intervals are not known yet: no stretch has gone unseen.
            None => f64::INFINITY,
        } + window;
        if let Some(&(s, _)) = tr.history.back() {
            if s >= stamp || stamp - s > gap {
                self.gap_restarts += u64::from(s < stamp);
                tr.history.clear();
                tr.last_vel = None;
            }
        }
        tr.history.push_back((stamp, pos));
        while tr.history.len() > 2
            && (tr.history.len() > MAX_WINDOW
                || tr
                    .history
                    .front()
                    .is_some_and(|&(s, _)| stamp - s > window + TIME_EPS))
        {
            tr.history.pop_front();
        }
        let vel = slope(&tr.history);
        if tr.history.len() >= 2 {
            if let Some((s0, v0)) = tr.last_vel {
                let dt = stamp - s0;
                if dt > 0.0 {
                    let a2 = ((vel - v0) / dt).norm_squared();
                    tr.accel_samples += 1;
                    let w = ACCEL_FORGET.max(1.0 / f64::from(tr.accel_samples));
                    tr.accel_ms += w * (a2 - tr.accel_ms);
                }
            }
            tr.last_vel = Some((stamp, vel));
        }
        Observation {
            id: j,
            stamp,
            pos,
            vel,
            accel_rms: tr.accel_ms.sqrt(),
            pos_std: self.cfg.noise_std,
            velocity_known: tr.history.len() >= 2,
        }
    }

    /// The last observation of every tracked obstacle (`None`: never seen).
    pub fn last(&self) -> &[Option<Observation>] {
        &self.last
    }

    /// Measurements taken and lost so far.
    pub fn counts(&self) -> (u64, u64) {
        (self.measurements, self.dropped)
    }

    /// Velocity histories restarted so far because an obstacle went unseen for longer than a
    /// few measurement intervals.
    pub fn gap_restarts(&self) -> u64 {
        self.gap_restarts
    }

    /// World index of tracked obstacle `j`.
    pub fn world_index(&self, j: usize) -> Option<usize> {
        self.indices.get(j).copied()
    }
}

/// Least-squares slope of position over time (zero with fewer than two points).
fn slope(history: &VecDeque<(f64, Vector3<f64>)>) -> Vector3<f64> {
    let n = history.len();
    if n < 2 {
        return Vector3::zeros();
    }
    let mean_t = history.iter().map(|h| h.0).sum::<f64>() / n as f64;
    let mean_p = history.iter().map(|h| h.1).sum::<Vector3<f64>>() / n as f64;
    let (mut stt, mut stp) = (0.0, Vector3::zeros());
    for (t, p) in history {
        let dt = t - mean_t;
        stt += dt * dt;
        stp += (p - mean_p) * dt;
    }
    if stt > 0.0 {
        stp / stt
    } else {
        Vector3::zeros()
    }
}

/// A standard normal draw (Box–Muller; `rand` without `rand_distr`).
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadnav_core::{Aabb, Motion, Obstacle, Shape};

    fn world() -> World {
        World::new(
            Aabb::new([-10.0; 3], [10.0; 3]),
            false,
            9.8,
            vec![
                Obstacle::fixed("wall", Shape::Box { size: [1.0; 3] }, [5.0, 5.0, 0.0]),
                Obstacle {
                    name: "walker".into(),
                    shape: Shape::Cylinder {
                        radius: 0.25,
                        height: 1.8,
                    },
                    rpy: [0.0; 3],
                    motion: Motion::PingPong {
                        from: [0.0, 0.0, 0.9],
                        to: [8.0, 0.0, 0.9],
                        speed: 1.0,
                        s0: 0.0,
                    },
                    spawn_at: None,
                },
                Obstacle {
                    spawn_at: Some(1.0),
                    ..Obstacle::fixed("dropped", Shape::Box { size: [0.5; 3] }, [2.0, 2.0, 0.25])
                },
            ],
        )
        .expect("valid")
    }

    fn run(cfg: &PerceptionConfig, seed: u64, until: f64) -> (Perception, Vec<Observation>) {
        let w = world();
        let mut p = Perception::new(cfg, w.tracked_indices().to_vec(), seed).expect("valid");
        let mut all = Vec::new();
        let mut k = 0;
        loop {
            let t = k as f64 / 240.0;
            if t > until {
                break;
            }
            all.extend_from_slice(p.sense(t, &Vector3::zeros(), &w));
            k += 1;
        }
        (p, all)
    }

    #[test]
    fn a_sensor_read_slower_than_its_rate_still_estimates_velocities() {
        // A client calling at 48, 100 or 240 Hz: the scene sensed at its requests (the server's
        // own people), or its observations sent without velocities. The walker moves at 1 m/s.
        let w = world();
        for hz in [48.0, 100.0, 240.0] {
            let mut sensed = Perception::new(
                &PerceptionConfig::default(),
                w.tracked_indices().to_vec(),
                1,
            )
            .expect("valid");
            let mut told = sensed.clone();
            for k in 0..(hz as usize) {
                let t = k as f64 / hz;
                sensed.sense(t, &Vector3::zeros(), &w);
                told.ingest(0, t, w.obstacle_position(1, t), None);
            }
            for (how, p) in [("sensed", &sensed), ("told", &told)] {
                let o = p.last()[0].expect("seen");
                assert!(o.velocity_known, "{hz} Hz {how}: no velocity");
                assert!((o.vel.x - 1.0).abs() < 1e-6, "{hz} Hz {how}: {:?}", o.vel);
                assert_eq!(p.gap_restarts(), 0, "{hz} Hz {how}");
            }
        }
        // A real gap still restarts the history: a client silent for 0.5 s at 48 Hz.
        let mut p = Perception::new(
            &PerceptionConfig::default(),
            w.tracked_indices().to_vec(),
            1,
        )
        .expect("valid");
        for t in [0.0, 1.0 / 48.0, 2.0 / 48.0, 0.6] {
            p.ingest(0, t, w.obstacle_position(1, t), None);
        }
        assert_eq!(p.gap_restarts(), 1);
        assert!(!p.last()[0].expect("seen").velocity_known);
    }

    #[test]
    fn ideal_sensing_sees_exact_positions_and_velocities() {
        let (p, all) = run(&PerceptionConfig::default(), 1, 2.0);
        let walker = p.last()[0].expect("seen");
        assert!((walker.pos.x - 2.0).abs() < 1e-9 && (walker.vel.x - 1.0).abs() < 1e-9);
        assert!(walker.accel_rms < 1e-6, "{}", walker.accel_rms);
        // The dropped box is seen from t = 1 s on, not before.
        let first = all.iter().find(|o| o.id == 1).expect("seen");
        assert!((first.stamp - 1.0).abs() < 1e-9, "{}", first.stamp);
        assert_eq!(p.counts().1, 0);
    }

    #[test]
    fn latency_delays_and_noise_perturbs_deterministically() {
        let cfg = PerceptionConfig {
            rate_hz: 30.0,
            noise_std: 0.02,
            latency: 0.1,
            dropout: 0.2,
            velocity_window: 0.3,
            ..PerceptionConfig::default()
        };
        let (p, all) = run(&cfg, 7, 3.0);
        let (_, again) = run(&cfg, 7, 3.0);
        let (_, other) = run(&cfg, 8, 3.0);
        assert_eq!(all, again);
        assert_ne!(all, other);
        let w = p.last()[0].expect("seen");
        // Delivered at t ≤ 3 s, measured ≥ 0.1 s earlier.
        assert!(w.stamp <= 2.9 + 1e-9, "{}", w.stamp);
        assert!((w.pos.x - w.stamp).abs() < 0.1, "noise is a few cm");
        assert!(w.pos.x != w.stamp);
        assert!((w.vel.x - 1.0).abs() < 0.3, "{}", w.vel.x);
        let (taken, lost) = p.counts();
        let share = lost as f64 / taken as f64;
        assert!((0.1..0.3).contains(&share), "{share}");
    }

    #[test]
    fn out_of_range_is_not_seen_and_bad_config_is_named() {
        let cfg = PerceptionConfig {
            range: 1.0,
            ..PerceptionConfig::default()
        };
        let (p, _) = run(&cfg, 1, 2.0);
        // The walker is 2 m away at t = 2 s: last seen when within 1 m (t ≤ 1 s).
        assert!(p.last()[0].expect("seen").stamp <= 1.0 + 1e-9);
        let bad = PerceptionConfig {
            dropout: 1.5,
            ..PerceptionConfig::default()
        };
        let e = Perception::new(&bad, vec![], 0).expect_err("rejected");
        assert!(e.to_string().contains("perception.dropout"), "{e}");
    }
}
