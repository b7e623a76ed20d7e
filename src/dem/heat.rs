//! Gas-particle heat transfer: Gunn (1978), seed Eq. 12, and the exponential-exact particle
//! temperature update that conserves gas + particle enthalpy across the exchange (COMMON.md).

/// Gunn's Nusselt number at porosity `eps`, particle Reynolds number `re` = eps rho |u-v| d / mu
/// and Prandtl number `pr`.
pub fn gunn_nusselt(eps: f64, re: f64, pr: f64) -> f64 {
    let pr3 = pr.cbrt();
    (7.0 - 10.0 * eps + 5.0 * eps * eps) * (1.0 + 0.7 * re.powf(0.2) * pr3)
        + (1.33 - 2.4 * eps + 1.2 * eps * eps) * re.powf(0.7) * pr3
}

/// Effective heat-exchange rate h_eff A \[W/K\] of a particle of heat capacity `m_cp` \[J/K\]
/// and film rate `h_a` = h A \[W/K\] over a macro step `dt` \[s\]:
/// h_eff A = m Cp (1 - exp(-H))/dt, H = h A dt/(m Cp). Updating T_a += h_eff A dt/(m Cp)(T_f - T_a)
/// is then exact for a constant gas temperature and never overshoots.
pub fn effective_rate(h_a: f64, m_cp: f64, dt: f64) -> f64 {
    let big_h = h_a * dt / m_cp;
    if big_h < 1e-8 {
        // Series avoids cancellation: (1 - e^-H)/H = 1 - H/2.
        h_a * (1.0 - 0.5 * big_h)
    } else {
        m_cp * (-(-big_h).exp_m1()) / dt
    }
}
