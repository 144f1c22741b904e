//! The one error type of `quadnav-core`: malformed or impossible input, named precisely.

use thiserror::Error;

/// Input that `quadnav-core` cannot accept. Every variant names where the problem is (`key`, a
/// dotted path into the scenario or vehicle file, or the URDF file and link) and what is wrong.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A value is out of its allowed range, NaN, infinite or otherwise impossible.
    #[error("`{key}`: {problem}")]
    Invalid {
        /// Dotted path of the offending key, e.g. `world.obstacles[2].size`.
        key: String,
        /// What is wrong, in words.
        problem: String,
    },
    /// A URDF file could not be read or uses something quadnav does not support.
    #[error("URDF `{file}`{}: {problem}", link.as_ref().map(|l| format!(", link `{l}`")).unwrap_or_default())]
    Urdf {
        /// The URDF file.
        file: String,
        /// The link at fault, when there is one.
        link: Option<String>,
        /// What is wrong.
        problem: String,
    },
}

impl CoreError {
    /// Shorthand for [`CoreError::Invalid`].
    pub fn invalid(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Self::Invalid {
            key: key.into(),
            problem: problem.into(),
        }
    }
}

/// Checks that `value` is finite; the error names `key`.
pub fn finite(key: &str, value: f64) -> Result<f64, CoreError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(CoreError::invalid(
            key,
            format!("must be a finite number, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and strictly positive; the error names `key`.
pub fn positive(key: &str, value: f64) -> Result<f64, CoreError> {
    finite(key, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(CoreError::invalid(key, format!("must be > 0, got {value}")))
    }
}

/// Checks that `value` is finite and not negative; the error names `key`.
pub fn non_negative(key: &str, value: f64) -> Result<f64, CoreError> {
    finite(key, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(CoreError::invalid(
            key,
            format!("must be >= 0, got {value}"),
        ))
    }
}

/// Checks that every component of `v` is finite; the error names `key`.
pub fn finite3(key: &str, v: [f64; 3]) -> Result<[f64; 3], CoreError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(CoreError::invalid(
            key,
            format!("must be finite numbers, got {v:?}"),
        ))
    }
}
