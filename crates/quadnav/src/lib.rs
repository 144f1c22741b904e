//! quadnav's top level: scenario files, the closed-loop runner, metrics, reports and plots,
//! comparisons and sweeps. The `quadnav` binary is a thin layer over this library.
//!
//! The project README follows; its Rust example runs as a doc test.
#![doc = include_str!("../../../README.md")]

pub mod anim;
pub mod cli;
pub mod env;
pub mod error;
pub mod metrics;
pub mod overrides;
pub mod plot;
#[cfg(feature = "rerun")]
pub mod record;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod serve;
pub mod shard;
pub mod sweep;

pub use metrics::{Metrics, Sample};
pub use quadnav_autonomy::Assembled;
pub use runner::{assemble, episode_seed, run_episode, Episode, Outcome, RunOptions};
pub use scenario::{Scenario, ScenarioError};
