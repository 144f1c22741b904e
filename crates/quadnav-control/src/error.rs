//! The one error type of `quadnav-control`: bad configuration and inputs a controller cannot act
//! on. A QP that fails to converge is not an error but an outcome (`SolveStatus`).

use quadnav_core::ConfigError;
use thiserror::Error;

/// What a controller cannot accept. Keys are dotted paths into the scenario file
/// (`controller.mpc.horizon`).
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ControlError {
    /// A configuration value is out of range or inconsistent.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The world the controller was given could not answer (its static view could not be made).
    #[error("world: {0}")]
    World(#[from] quadnav_core::CoreError),
    /// The measured state handed to `update` has a NaN or infinite component.
    #[error("non-finite state at t = {t} s")]
    NonFiniteState {
        /// Simulated time of the call, s.
        t: f64,
    },
    /// The reference returned a NaN or infinite sample.
    #[error("non-finite reference at t = {t} s")]
    NonFiniteReference {
        /// Time of the bad sample, s.
        t: f64,
    },
    /// The controller computed a non-finite command (it never hands out NaN RPMs).
    #[error("controller `{controller}` produced a non-finite command at t = {t} s")]
    NonFiniteCommand {
        /// Controller name.
        controller: String,
        /// Simulated time, s.
        t: f64,
    },
    /// The QP backend rejected the problem at set-up or on a data update.
    #[error("QP backend `{backend}`: {problem}")]
    Backend {
        /// Backend name.
        backend: &'static str,
        /// What went wrong.
        problem: String,
    },
}

impl ControlError {
    /// Shorthand for a [`ControlError::Config`] about `key`.
    pub fn invalid(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Self::Config(ConfigError::new(key, problem))
    }
}
