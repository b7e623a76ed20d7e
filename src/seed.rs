//! The seed paper's published figures (Patil et al. 2014, Tables 3 and 4) and the analysis
//! choices of its Section 5 that `hotbed validate` and a run's report both use.

/// Seed Table 4: (d mm, flux) -> (A_b h_b / (rho V_b Cp) \[1/s\], its ± \[%\], h_b,sim, h_b,DH
/// \[W/(m2 K)\]). The seed has no 3 mm row at 11.7 kg/(m2 s).
pub const SEED_TABLE4: [(u32, f64, f64, f64, f64, f64); 5] = [
    (1, 17.55, 6.19, 3.4, 1.6e3, 1.6e3),
    (2, 17.55, 10.51, 2.5, 2.3e3, 3.0e3),
    (3, 17.55, 41.18, 6.8, 7.3e3, 3.8e3),
    (1, 11.7, 8.69, 5.4, 1.6e3, 1.6e3),
    (2, 11.7, 24.17, 15.9, 3.9e3, 3.1e3),
];
/// Seed Table 3: d mm -> (u0, U_b, u0/U_b).
pub const SEED_TABLE3: [(u32, f64, f64, f64); 3] =
    [(1, 1.16, 0.8, 1.45), (2, 2.2, 0.5, 4.4), (3, 2.8, 0.4, 7.0)];
/// Start of the decay fit \[s\] (seed: t0 = 0.2 s).
pub const T0: f64 = 0.2;
/// The initial quick drop (seed Section 5: "when the injection is stopped the temperature
/// initially drops very fast ... the cooling down after the initial quick drop is much
/// slower"): each series from t0 until theta first falls below this, fitted on its own.
pub const THETA_INITIAL: f64 = 0.2;
/// Smallest T_b(t0) - T_bg for a run to enter the decay fit \[K\].
pub const MIN_CONTRAST_K: f64 = 5.0;
/// Emulsion porosity for u0 = u_bg / eps_mf (seed: 0.5).
pub const EPS_MF: f64 = 0.5;
