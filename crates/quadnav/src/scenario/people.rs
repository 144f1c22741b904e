//! The people of a scenario: the walls they see, their listed and generated starts and goals,
//! and the crowd of an episode drawn from its seed.

use quadnav_core::limits::{coord3, in_range};
use quadnav_core::{CoreError, Motion, Obstacle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::schema::*;
use super::Scenario;

/// Most future positions the `oracle` prediction may keep for the people of one episode
/// (24 bytes each).
pub(crate) const MAX_ORACLE_SAMPLES: f64 = 5e6;

/// Static obstacles reaching below this height (m) are walls to the people.
pub(crate) const PEOPLE_WALL_TOP: f64 = 1.5;
/// Stream of the episode seed the generated people's starts and door orders are drawn from.
pub(crate) const CROWD_START_STREAM: u64 = 4;
/// Draws of a generated person's start before giving up.
pub(crate) const START_TRIES: usize = 1000;
/// Most people in one world, listed and generated together: every person feels every other at
/// every substep, so the crowd's cost grows with the square of this.
pub(crate) const MAX_PEOPLE: usize = 256;
/// Most doors a generated crowd walks between (each person keeps them all as goals).
pub(crate) const MAX_DOORS: usize = 64;

/// The key of person `i` of [`people_specs`]' list in the scenario file: a listed person's
/// `world.people[i]`, or the generator's table for a generated one.
pub(crate) fn person_key(file: &ScenarioFile, i: usize) -> String {
    let listed = file.world.people.len();
    if i < listed {
        format!("world.people[{i}]")
    } else {
        format!("world.crowd.generate (person_{})", i - listed)
    }
}

/// The people's walls: the x–y footprints of the static obstacles that reach below
/// [`PEOPLE_WALL_TOP`].
pub(crate) fn crowd_walls(obstacles: &[Obstacle]) -> Vec<quadnav_sim::Wall2> {
    obstacles
        .iter()
        .filter(|o| o.is_static())
        .filter_map(|o| {
            let Motion::Fixed { position } = o.motion else {
                return None;
            };
            let he = o.half_extents();
            (position[2] - he.z < PEOPLE_WALL_TOP).then(|| {
                quadnav_sim::Wall2::new(
                    [position[0] - he.x, position[1] - he.y],
                    [position[0] + he.x, position[1] + he.y],
                )
            })
        })
        .collect()
}

/// The scenario's people: the listed ones, then the generated ones with starts and door orders
/// drawn from `seed`.
pub(crate) fn people_specs(
    file: &ScenarioFile,
    seed: u64,
    walls: &[quadnav_sim::Wall2],
) -> Result<Vec<PersonToml>, CoreError> {
    let listed = file.world.people.len();
    if listed > MAX_PEOPLE {
        return Err(CoreError::invalid(
            "world.people",
            format!("at most {MAX_PEOPLE} people, got {listed}"),
        ));
    }
    let Some(g) = &file.world.crowd.generate else {
        return Ok(file.world.people.clone());
    };
    let key = "world.crowd.generate";
    if g.count > MAX_PEOPLE - listed {
        return Err(CoreError::invalid(
            format!("{key}.count"),
            format!(
                "at most {MAX_PEOPLE} people in all: {listed} listed leave room for {} generated, got {}",
                MAX_PEOPLE - listed,
                g.count
            ),
        ));
    }
    if g.doors.len() > MAX_DOORS {
        return Err(CoreError::invalid(
            format!("{key}.doors"),
            format!("at most {MAX_DOORS} doors, got {}", g.doors.len()),
        ));
    }
    let mut people = file.world.people.clone();
    if g.doors.len() < 2 {
        return Err(CoreError::invalid(
            format!("{key}.doors"),
            "needs at least two doors to walk between",
        ));
    }
    for (i, d) in g.doors.iter().enumerate() {
        coord3(&format!("{key}.doors[{i}]"), [d[0], d[1], 0.0])?;
    }
    coord3(
        &format!("{key}.region_min"),
        [g.region_min[0], g.region_min[1], 0.0],
    )?;
    coord3(
        &format!("{key}.region_max"),
        [g.region_max[0], g.region_max[1], 0.0],
    )?;
    if g.region_min[0] >= g.region_max[0] || g.region_min[1] >= g.region_max[1] {
        return Err(CoreError::invalid(
            format!("{key}.region_min"),
            "must be below region_max on both axes",
        ));
    }
    in_range(&format!("{key}.height_min"), g.height_min, 0.1, 3.0, "m")?;
    in_range(
        &format!("{key}.height_max"),
        g.height_max,
        g.height_min,
        3.0,
        "m",
    )?;
    in_range(&format!("{key}.radius"), g.radius, 0.05, 2.0, "m")?;
    in_range(&format!("{key}.speed_mean"), g.speed_mean, 0.1, 3.0, "m/s")?;
    in_range(&format!("{key}.speed_std"), g.speed_std, 0.0, 2.0, "m/s")?;
    in_range(&format!("{key}.keep_clear"), g.keep_clear, 0.0, 100.0, "m")?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(CROWD_START_STREAM);
    let mission = [file.mission.start, file.mission.goal];
    let golden = 0.618_033_988_749_894_9;
    for k in 0..g.count {
        let mut start = None;
        for _ in 0..START_TRIES {
            let p = [
                rng.gen_range(g.region_min[0]..g.region_max[0]),
                rng.gen_range(g.region_min[1]..g.region_max[1]),
            ];
            let clear_of_walls = walls.iter().all(|w| w.distance(p) > g.radius + 0.1);
            let clear_of_mission = mission
                .iter()
                .all(|m| (m[0] - p[0]).hypot(m[1] - p[1]) > g.keep_clear);
            let clear_of_people = people.iter().all(|q: &PersonToml| {
                (q.start[0] - p[0]).hypot(q.start[1] - p[1]) > q.radius + g.radius + 0.1
            });
            if clear_of_walls && clear_of_mission && clear_of_people {
                start = Some(p);
                break;
            }
        }
        let Some(start) = start else {
            return Err(CoreError::invalid(
                format!("{key}.count"),
                format!("found no free start for person {k} in {START_TRIES} draws: the region is too crowded"),
            ));
        };
        let first = rng.gen_range(0..g.doors.len());
        let goals: Vec<[f64; 2]> = (0..g.doors.len())
            .map(|d| g.doors[(first + d) % g.doors.len()])
            .collect();
        let frac = ((k as f64 + 0.5) * golden).fract();
        people.push(PersonToml {
            name: format!("person_{k}"),
            start,
            radius: g.radius,
            height: g.height_min + (g.height_max - g.height_min) * frac,
            reacts: g.reacts,
            model: quadnav_sim::WalkModel::SocialForce {
                goals,
                speed_mean: g.speed_mean,
                speed_std: g.speed_std,
            },
        });
    }
    Ok(people)
}

impl Scenario {
    /// The people of an episode drawn from `seed` (generated starts, walking noise), with the
    /// world index of each person's obstacle; `(None, [])` without people.
    pub fn crowd(&self, seed: u64) -> Result<(Option<quadnav_sim::Crowd>, Vec<usize>), CoreError> {
        let walls = crowd_walls(self.world.obstacles());
        let specs = people_specs(&self.file, seed, &walls)?;
        if specs.is_empty() {
            return Ok((None, Vec::new()));
        }
        let mut indices = Vec::with_capacity(specs.len());
        for p in &specs {
            let i = self
                .world
                .obstacles()
                .iter()
                .position(|o| o.name == p.name)
                .ok_or_else(|| {
                    CoreError::invalid("world.people", format!("`{}` is not in the world", p.name))
                })?;
            indices.push(i);
        }
        let b = self.world.bounds();
        let crowd = quadnav_sim::Crowd::new(
            specs
                .into_iter()
                .map(|p| quadnav_sim::PersonSpec {
                    start: p.start,
                    radius: p.radius,
                    model: p.model,
                    reacts: p.reacts,
                })
                .collect(),
            walls,
            [b.min[0], b.min[1]],
            [b.max[0], b.max[1]],
            self.file.world.crowd.params,
            seed,
        )
        .map_err(|mut e| {
            // The crowd names its own keys; in the scenario they sit under `world`, and a
            // generated person under the generator that made it.
            e.key = if e.key.starts_with("params") {
                format!("world.crowd.{}", e.key)
            } else if let Some(rest) = e.key.strip_prefix("people[") {
                match rest.split_once(']') {
                    Some((i, tail)) => match i.parse::<usize>() {
                        Ok(i) => format!("{}{tail}", person_key(&self.file, i)),
                        Err(_) => format!("world.{}", e.key),
                    },
                    None => format!("world.{}", e.key),
                }
            } else {
                format!("world.{}", e.key)
            };
            CoreError::Config(e)
        })?;
        Ok((Some(crowd), indices))
    }
}
