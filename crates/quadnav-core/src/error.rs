//! The errors of `quadnav-core`: [`ConfigError`], the one configuration error every crate of the
//! workspace shares (key path, value, allowed range, message), with the one set of range helpers
//! that build it; and [`CoreError`], malformed or impossible input of the core's own types.

use thiserror::Error;

/// A configuration value that cannot be accepted. Every crate of the workspace reports bad
/// settings with it (nested in its own error type), so a caller can always read which key, what
/// value and what would have been allowed. Displayed as `` `key`: message ``.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("`{key}`: {message}")]
#[non_exhaustive]
pub struct ConfigError {
    /// Dotted path of the offending key, e.g. `world.obstacles[2].size`.
    pub key: String,
    /// The value given, as printed in the message, when there is one.
    pub value: Option<String>,
    /// What would have been allowed (`[0, 10] m`, `> 0`), when it can be said.
    pub allowed: Option<String>,
    /// What is wrong, in words.
    pub message: String,
}

impl ConfigError {
    /// An error about `key` saying `message`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            value: None,
            allowed: None,
            message: message.into(),
        }
    }

    /// `value` of `key` is outside `allowed`.
    pub fn outside(key: &str, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        let (value, allowed) = (value.to_string(), allowed.into());
        Self {
            key: key.to_string(),
            message: format!("must be {allowed}, got {value}"),
            value: Some(value),
            allowed: Some(allowed),
        }
    }
}

/// Input that `quadnav-core` cannot accept. Every variant names where the problem is (`key`, a
/// dotted path into the scenario or vehicle file, or the URDF file and link) and what is wrong.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum CoreError {
    /// A value is out of its allowed range, NaN, infinite or otherwise impossible.
    #[error(transparent)]
    Config(#[from] ConfigError),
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
    /// Shorthand for a [`CoreError::Config`] about `key`.
    pub fn invalid(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Self::Config(ConfigError::new(key, problem))
    }

    /// The configuration error inside, if this is one.
    pub fn config(&self) -> Option<&ConfigError> {
        match self {
            Self::Config(c) => Some(c),
            _ => None,
        }
    }
}

/// `x` as a person writes it: plain for everyday magnitudes (`0.5`, `250`), in scientific
/// notation for the very large and the very small (`1e-300`, not 300 digits).
pub fn number(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || (1e-4..1e7).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Checks that `value` is finite; the error names `key`.
pub fn finite(key: &str, value: f64) -> Result<f64, ConfigError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ConfigError::outside(key, number(value), "a finite number"))
    }
}

/// Checks that `value` is finite and strictly positive; the error names `key`.
pub fn positive(key: &str, value: f64) -> Result<f64, ConfigError> {
    finite(key, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ConfigError::outside(key, number(value), "> 0"))
    }
}

/// Checks that `value` is finite and not negative; the error names `key`.
pub fn non_negative(key: &str, value: f64) -> Result<f64, ConfigError> {
    finite(key, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ConfigError::outside(key, number(value), ">= 0"))
    }
}

/// Checks that every component of `v` is finite; the error names `key`.
pub fn finite3(key: &str, v: [f64; 3]) -> Result<[f64; 3], ConfigError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(ConfigError::outside(
            key,
            format!("{v:?}"),
            "finite numbers",
        ))
    }
}

/// Checks that every component of `v` is finite; the error names `key`.
pub fn finite2(key: &str, v: [f64; 2]) -> Result<[f64; 2], ConfigError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(ConfigError::outside(
            key,
            format!("{v:?}"),
            "finite numbers",
        ))
    }
}
