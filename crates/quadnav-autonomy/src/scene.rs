//! The true world as it evolves during an episode: moving obstacles by their motion laws,
//! people by their walking model (`quadnav_sim::Crowd`), obstacles appearing at their
//! `spawn_at`. The drone's software never reads it directly: it senses it through
//! [`crate::perception`].

use std::sync::Arc;

use nalgebra::Vector3;
use quadnav_core::{CoreError, Sampled, State, Track, Tracked, World};
use quadnav_sim::{Crowd, DroneAgent};

/// Longest step the people are advanced by at once, s.
const MAX_CROWD_DT: f64 = 1.0 / 240.0;

/// The true world as it evolves.
pub struct Scene {
    world: World,
    crowd: Option<Crowd>,
    /// World index of crowd person k, and the height of its centre, m.
    people: Vec<(usize, f64)>,
}

impl Scene {
    /// A scene of `world` whose driven obstacles `people[k]` (world index) are person k of
    /// `crowd`, their centres at the heights the world gives them now.
    pub fn new(world: World, crowd: Option<Crowd>, people: Vec<usize>) -> Result<Self, CoreError> {
        let n = crowd.as_ref().map_or(0, |c| c.len());
        if people.len() != n {
            return Err(CoreError::invalid(
                "world.people",
                format!(
                    "{} people in the crowd, {} driven obstacles",
                    n,
                    people.len()
                ),
            ));
        }
        let people = people
            .into_iter()
            .map(|i| (i, world.obstacle_position(i, 0.0).z))
            .collect();
        let mut scene = Self {
            world,
            crowd,
            people,
        };
        scene.place()?;
        Ok(scene)
    }

    /// A scene without people.
    pub fn still(world: World) -> Self {
        Self {
            world,
            crowd: None,
            people: Vec::new(),
        }
    }

    fn place(&mut self) -> Result<(), CoreError> {
        if let Some(c) = &self.crowd {
            for (k, &(i, z)) in self.people.iter().enumerate() {
                let p = c.position(k);
                self.world.set_driven_position(i, [p.x, p.y, z])?;
            }
        }
        Ok(())
    }

    /// The true world now.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The true world, for the record.
    pub fn into_world(self) -> World {
        self.world
    }

    /// The people's model, if any.
    pub fn crowd(&self) -> Option<&Crowd> {
        self.crowd.as_ref()
    }

    /// The crowd person behind world obstacle `i`, if it is one.
    pub fn person_of(&self, i: usize) -> Option<usize> {
        self.people.iter().position(|&(j, _)| j == i)
    }

    /// The true velocity of obstacle `i` at `t`, m/s: the walking model's for a person, a
    /// central difference (±1 ms) of the motion law otherwise (0 for fixed obstacles); `None`
    /// for a driven obstacle the scene does not move.
    pub fn velocity(&self, i: usize, t: f64) -> Option<Vector3<f64>> {
        match &self.world.obstacles().get(i)?.motion {
            quadnav_core::Motion::Fixed { .. } => Some(Vector3::zeros()),
            quadnav_core::Motion::Driven { .. } => {
                let v = self.crowd.as_ref()?.velocity(self.person_of(i)?);
                Some(Vector3::new(v.x, v.y, 0.0))
            }
            m => {
                let h = 1e-3;
                Some((m.position(t + h) - m.position(t - h)) / (2.0 * h))
            }
        }
    }

    /// Advances the people by `dt` (s), reacting ones seeing the drone `state` with collision
    /// radius `radius` (m).
    pub fn advance(&mut self, dt: f64, state: &State, radius: f64) -> Result<(), CoreError> {
        let Some(c) = &mut self.crowd else {
            return Ok(());
        };
        let drone = DroneAgent {
            pos: [state.pos_world.x, state.pos_world.y],
            vel: [state.vel_world.x, state.vel_world.y],
            radius,
        };
        let mut left = dt;
        while left > 1e-12 {
            let h = left.min(MAX_CROWD_DT);
            c.step(h, Some(&drone));
            left -= h;
        }
        self.place()
    }

    /// The exact future of the people who ignore the drone for `duration` (s), simulated at
    /// step `dt` exactly as [`Scene::advance`] moves them and kept every `keep` steps (linear in
    /// between; `None` for people who react: nobody can know theirs). Entry k is person k.
    pub fn foresee(&self, dt: f64, keep: usize, duration: f64) -> Vec<Option<Arc<dyn Track>>> {
        let Some(c) = &self.crowd else {
            return Vec::new();
        };
        let keep = keep.max(1);
        let mut sim = c.clone();
        let steps = (duration / dt).ceil().max(0.0) as usize;
        let mut tracks: Vec<Vec<Vector3<f64>>> =
            vec![Vec::with_capacity(steps / keep + 2); c.len()];
        for step in 0..=steps {
            if step % keep == 0 {
                for (k, &(_, z)) in self.people.iter().enumerate() {
                    let p = sim.position(k);
                    tracks[k].push(Vector3::new(p.x, p.y, z));
                }
            }
            if step < steps {
                let mut left = dt;
                while left > 1e-12 {
                    let h = left.min(MAX_CROWD_DT);
                    sim.step(h, None);
                    left -= h;
                }
            }
        }
        let dt = dt * keep as f64;
        tracks
            .into_iter()
            .enumerate()
            .map(|(k, points)| {
                (!c.reacts(k)).then(|| {
                    Arc::new(Sampled {
                        t0: c.time(),
                        dt,
                        points,
                    }) as Arc<dyn Track>
                })
            })
            .collect()
    }

    /// The tracked obstacles of the world (moving, driven, appearing), with oracles: motion laws
    /// for scripted ones, the foreseen future for people who ignore the drone (`horizon` s,
    /// simulated at step `dt` and kept every `keep` steps), none for people who react.
    pub fn tracked_with_oracles(&self, dt: f64, keep: usize, horizon: f64) -> Vec<Tracked> {
        let mut tracked = self.world.tracked();
        let idx = self.world.tracked_indices();
        let futures = self.foresee(dt, keep, horizon);
        for (k, (i, _)) in self.people.iter().enumerate() {
            if let Some(j) = idx.iter().position(|x| x == i) {
                tracked[j].oracle = futures.get(k).cloned().flatten();
            }
        }
        tracked
    }
}
