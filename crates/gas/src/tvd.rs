//! Min-mod TVD face values for explicit convection (Roe 1986; seed Section 3.1).
//!
//! The value carried through a face is `phi_U + 1/2 minmod(phi_D - phi_U, phi_U - phi_UU)`,
//! `U` the upwind cell, `D` the downwind one, `UU` the cell upwind of `U`. Where `UU` does not
//! exist (next to the box faces) the face value is first-order upwind, which keeps the scheme
//! TVD there as well. `gas.convection = "upwind"` makes every face first-order upwind.

pub use hotbed_model::scene::Convection;

#[inline]
pub fn minmod(a: f64, b: f64) -> f64 {
    if a * b <= 0.0 {
        0.0
    } else if a.abs() < b.abs() {
        a
    } else {
        b
    }
}

/// Face value for a face with volume/mass flux `flux` between the low-side values
/// `lo2` (may be absent), `lo` and the high-side values `hi`, `hi2` (may be absent).
#[inline]
pub fn face_value(flux: f64, lo2: Option<f64>, lo: f64, hi: f64, hi2: Option<f64>) -> f64 {
    if flux >= 0.0 {
        match lo2 {
            Some(uu) => lo + 0.5 * minmod(hi - lo, lo - uu),
            None => lo,
        }
    } else {
        match hi2 {
            Some(uu) => hi + 0.5 * minmod(lo - hi, hi - uu),
            None => hi,
        }
    }
}

/// [`face_value`] under the scene's convection scheme: first-order upwind ignores the far values.
#[inline]
pub fn face(
    scheme: Convection,
    flux: f64,
    lo2: Option<f64>,
    lo: f64,
    hi: f64,
    hi2: Option<f64>,
) -> f64 {
    match scheme {
        Convection::Tvd => face_value(flux, lo2, lo, hi, hi2),
        Convection::Upwind => face_value(flux, None, lo, hi, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn limits() {
        // smooth monotone data: second-order (linear reconstruction)
        assert_eq!(face_value(1.0, Some(0.0), 1.0, 2.0, None), 1.5);
        // extremum at the upwind cell: first order
        assert_eq!(face_value(1.0, Some(2.0), 1.0, 2.0, None), 1.0);
        // negative flux mirrors
        assert_eq!(face_value(-1.0, None, 2.0, 1.0, Some(0.0)), 1.5);
        // first-order upwind takes the upwind cell
        assert_eq!(
            face(Convection::Upwind, 1.0, Some(0.0), 1.0, 2.0, None),
            1.0
        );
        assert_eq!(
            face(Convection::Upwind, -1.0, None, 2.0, 1.0, Some(0.0)),
            1.0
        );
        assert_eq!(face(Convection::Tvd, 1.0, Some(0.0), 1.0, 2.0, None), 1.5);
    }
}
