//! Gas-particle heat transfer: Gunn (1978), seed Eq. 12, and the exponential-exact particle
//! temperature update that conserves gas + particle enthalpy across the exchange (COMMON.md).

/// Gunn's Nusselt number at porosity `eps`, particle Reynolds number `re` = eps rho |u-v| d / mu
/// and Prandtl number `pr`.
pub fn gunn_nusselt(eps: f64, re: f64, pr: f64) -> f64 {
    gunn_nusselt_pr3(eps, re, pr.cbrt())
}

/// [`gunn_nusselt`] with Pr^(1/3) given (it is one number per gas), and Re^0.7 taken as
/// Re^0.2 Re^0.5: one power and one square root per particle instead of two powers.
#[inline]
pub fn gunn_nusselt_pr3(eps: f64, re: f64, pr3: f64) -> f64 {
    let re02 = re.powf(0.2);
    let re07 = re02 * re.sqrt();
    (7.0 - 10.0 * eps + 5.0 * eps * eps) * (1.0 + 0.7 * re02 * pr3)
        + (1.33 - 2.4 * eps + 1.2 * eps * eps) * re07 * pr3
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Re^0.2 Re^0.5 is Re^0.7 to round-off: the split form equals Gunn's written form to 1e-14.
    #[test]
    fn split_power_equals_gunn() {
        let pr: f64 = 0.7;
        for eps in [0.35f64, 0.5, 0.8, 1.0] {
            for re in [0.0f64, 1e-6, 0.3, 7.0, 150.0, 3000.0] {
                let written = (7.0 - 10.0 * eps + 5.0 * eps * eps)
                    * (1.0 + 0.7 * re.powf(0.2) * pr.cbrt())
                    + (1.33 - 2.4 * eps + 1.2 * eps * eps) * re.powf(0.7) * pr.cbrt();
                let nu = gunn_nusselt(eps, re, pr);
                assert!(
                    (nu - written).abs() <= 1e-14 * written,
                    "eps {eps} Re {re}: {nu} against {written}"
                );
            }
        }
    }
}
