//! The seed's method as hotbed fixed it (see [`super::table4`]): the plateau windows of d_b and
//! U_b, and the decay fit of Table 4's primary figure and of the initial drop.

use crate::analysis::fit::{fit_decay, fit_decay_points, DecayFit, DecayMethod, DecaySeries};
use crate::seed::T0;

/// The seed's plateau window \[s\]: d_b (Fig. 8) and U_b (Table 3).
pub const PLATEAU: (f64, f64) = (0.25, 0.35);
/// The wider window of the sensitivity \[s\] (to the end of a 0.6 s run).
pub const PLATEAU_SENSITIVITY: (f64, f64) = (0.2, 0.6);
/// The primary fit: unweighted least squares on theta.
pub const METHOD: DecayMethod = DecayMethod::GaussNewton;

/// Table 4's primary figure: every series lumped, from T0 to its end, by [`METHOD`].
pub fn primary(series: &[DecaySeries]) -> Option<DecayFit> {
    fit_decay(series, T0, METHOD).ok()
}

/// Each series from `t0` until theta first falls below `theta_min`, lumped, by [`METHOD`].
pub fn window_fit(series: &[DecaySeries], t0: f64, theta_min: f64) -> Option<DecayFit> {
    let mut early = Vec::new();
    for s in series {
        if let Ok(p) = s.normalised(t0) {
            early.extend(p.into_iter().take_while(|x| x.1 >= theta_min));
        }
    }
    fit_decay_points(&early, METHOD).ok()
}
