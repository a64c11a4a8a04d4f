//! The value checks every spec shares: each refusal names the field's path and the reason.

use super::SceneError;

/// A refusal of the value at `path`.
pub(crate) fn invalid(path: impl Into<String>, reason: impl Into<String>) -> SceneError {
    SceneError::Invalid { path: path.into(), reason: reason.into() }
}

/// `v` a finite number.
pub(crate) fn finite(path: &str, v: f64) -> Result<(), SceneError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(path, "must be a finite number"))
    }
}

/// `v` finite and greater than zero.
pub(crate) fn positive(path: &str, v: f64) -> Result<(), SceneError> {
    finite(path, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(invalid(path, format!("must be greater than zero (got {v})")))
    }
}

/// `v` finite and zero or more.
pub(crate) fn non_negative(path: &str, v: f64) -> Result<(), SceneError> {
    finite(path, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(path, format!("must not be negative (got {v})")))
    }
}

/// `v` at most `max`: the bound names what no real tow reaches.
pub(crate) fn at_most(path: &str, v: f64, max: f64) -> Result<(), SceneError> {
    if v <= max {
        Ok(())
    } else {
        Err(invalid(path, format!("must be at most {max:e} (got {v:e}): more than any tow has")))
    }
}
