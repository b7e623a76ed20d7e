//! Post-processing: analytic references (Schumann packed bed, Davidson-Harrison, Wen-Yu), a fine
//! 1-D packed-bed solver, bubble detection on porosity fields and the fits of the paper's
//! Section 5 (rise velocity, bubble temperature decay -> bubble heat-transfer coefficient).
//!
//! Everything works on plain arrays plus [`crate::grid::Grid`] (cell order i fastest), so none of
//! it needs a solver.

pub mod bessel;
pub mod bubble;
pub mod davidson;
pub mod fit;
pub mod packed_bed_1d;
pub mod schumann;

use thiserror::Error;

/// What can go wrong in post-processing; each variant names the offending field or parameter.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AnalysisError {
    #[error("parameter `{name}` = {value} is invalid: {why}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("field `{name}` has {got} values, expected {expected}")]
    FieldLength {
        name: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("field `{name}` holds a non-finite value {value} at index {index}")]
    NonFinite {
        name: &'static str,
        index: usize,
        value: f64,
    },
    #[error("`{what}` needs at least {needed} usable points, got {got}")]
    TooFewPoints {
        what: &'static str,
        needed: usize,
        got: usize,
    },
    #[error("`{what}` is degenerate: {why}")]
    Degenerate {
        what: &'static str,
        why: &'static str,
    },
}

/// Check that a parameter is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, AnalysisError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(AnalysisError::InvalidParameter {
            name,
            value,
            why: "must be finite and > 0",
        })
    }
}

/// Check a field's length and that every value is finite.
pub(crate) fn check_field(
    name: &'static str,
    field: &[f64],
    expected: usize,
) -> Result<(), AnalysisError> {
    if field.len() != expected {
        return Err(AnalysisError::FieldLength {
            name,
            expected,
            got: field.len(),
        });
    }
    if let Some((index, &value)) = field.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(AnalysisError::NonFinite { name, index, value });
    }
    Ok(())
}
