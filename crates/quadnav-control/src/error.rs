//! The one error type of `quadnav-control`: bad configuration and inputs a controller cannot act
//! on. A QP that fails to converge is not an error but an outcome (`SolveStatus`).

use thiserror::Error;

/// What a controller cannot accept. Keys are dotted paths into the scenario file
/// (`controller.mpc.horizon`).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControlError {
    /// A configuration value is out of range or inconsistent.
    #[error("`{key}`: {problem}")]
    InvalidConfig {
        /// Dotted path of the offending key.
        key: String,
        /// What is wrong.
        problem: String,
    },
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
    /// Shorthand for [`ControlError::InvalidConfig`].
    pub fn invalid(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Self::InvalidConfig {
            key: key.into(),
            problem: problem.into(),
        }
    }
}
