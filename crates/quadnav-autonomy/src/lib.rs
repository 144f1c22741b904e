//! The drone's software around its controller, and the one loop that joins it to the simulated
//! world:
//!
//! - [`perception`]: what the drone sees of the obstacles it cannot know beforehand;
//! - [`estimation`] and [`ekf`]: the sensors' measurements fused into the state it flies on;
//! - [`pacing`]: a reference that waits for a drone held back;
//! - [`replan`]: the planner run again when the way is blocked or progress stalls;
//! - [`autonomy`]: all of it around the controller, one tick per plant step;
//! - [`scene`] and [`episode`]: the true world as it evolves, and the loop (`Episode::step`,
//!   `Episode::run`) that every client steps — `quadnav run`, sweeps, the Gym environments;
//! - [`client`]: the same tick for a client that is the plant itself (`quadnav serve`, the
//!   Python `Controller`);
//! - [`assemble`]: the one assembler from a scenario's resolved configurations.
//!
//! It sits above the simulator (`quadnav-sim`: the world's physics), the planners
//! (`quadnav-plan`) and the controllers (`quadnav-control`), and below the `quadnav` crate
//! (scenario files, metrics, the CLI).

pub mod assemble;
pub mod autonomy;
pub mod client;
pub mod ekf;
pub mod episode;
pub mod estimation;
pub mod pacing;
pub mod perception;
pub mod replan;
pub mod scene;

pub use assemble::{
    episode_seed, world_with_jitter, world_with_phases, Assembled, MissionSpec, PeopleBuilder,
    Resolved, RunError, RunOptions, Task,
};
pub use autonomy::{Autonomy, ClientObservation};
pub use client::{ClientError, ClientLoop, ClientStep};
pub use episode::{
    external_command, DivergenceReason, Episode, EpisodeError, EpisodeRules, Goal, Observer,
    Outcome, Pilot, Tick,
};
pub use estimation::{EstimationStats, Sensing};
pub use replan::{Known, Replan, ReplanConfig, ReplanEvent, Replanner};
pub use scene::Scene;
