//! The exponentially scaled modified Bessel function `i0e(x) = exp(-|x|) I0(x)`.
//!
//! Chebyshev expansions of Cephes (S. L. Moshier, `i0.c`; the same tables as in numpy's `i0`):
//! `exp(-x) I0(x)` on `[0, 8]` in the variable `x/2 - 2`, and `exp(-x) sqrt(x) I0(x)` on
//! `(8, inf)` in the variable `32/x - 2`. Relative accuracy about 1e-16 over the whole range.

/// Chebyshev coefficients of `exp(-x) I0(x)` on `[0, 8]`.
#[allow(clippy::excessive_precision)]
const A: [f64; 30] = [
    -4.41534164647933937950E-18,
    3.33079451882223809783E-17,
    -2.43127984654795469359E-16,
    1.71539128555513303061E-15,
    -1.16853328779934516808E-14,
    7.67618549860493561688E-14,
    -4.85644678311192946090E-13,
    2.95505266312963983461E-12,
    -1.72682629144155570723E-11,
    9.67580903537323691224E-11,
    -5.18979560163526290666E-10,
    2.65982372468238665035E-9,
    -1.30002500998624804212E-8,
    6.04699502254191894932E-8,
    -2.67079385394061173391E-7,
    1.11738753912010371815E-6,
    -4.41673835845875056359E-6,
    1.64484480707288970893E-5,
    -5.75419501008210370398E-5,
    1.88502885095841655729E-4,
    -5.76375574538582365885E-4,
    1.63947561694133579842E-3,
    -4.32430999505057594430E-3,
    1.05464603945949983183E-2,
    -2.37374148058994688156E-2,
    4.93052842396707084878E-2,
    -9.49010970480476444210E-2,
    1.71620901522208775349E-1,
    -3.04682672343198398683E-1,
    6.76795274409476084995E-1,
];

/// Chebyshev coefficients of `exp(-x) sqrt(x) I0(x)` on `(8, inf)` in `32/x - 2`.
#[allow(clippy::excessive_precision)]
const B: [f64; 25] = [
    -7.23318048787475395456E-18,
    -4.83050448594418207126E-18,
    4.46562142029675999901E-17,
    3.46122286769746109310E-17,
    -2.82762398051658348494E-16,
    -3.42548561967721913462E-16,
    1.77256013305652638360E-15,
    3.81168066935262242075E-15,
    -9.55484669882830764870E-15,
    -4.15056934728722208663E-14,
    1.54008621752140982691E-14,
    3.85277838274214270114E-13,
    7.18012445138366623367E-13,
    -1.79417853150680611778E-12,
    -1.32158118404477131188E-11,
    -3.14991652796324136454E-11,
    1.18891471078464383424E-11,
    4.94060238822496958910E-10,
    3.39623202570838634515E-9,
    2.26666899049817806459E-8,
    2.04891858946906374183E-7,
    2.89137052083475648297E-6,
    6.88975834691682398426E-5,
    3.36911647825569408990E-3,
    8.04490411014108831608E-1,
];

/// Clenshaw evaluation of a Chebyshev series in Cephes' `chbevl` convention.
fn chbevl(x: f64, coeffs: &[f64]) -> f64 {
    let mut b0 = coeffs[0];
    let mut b1 = 0.0;
    let mut b2 = 0.0;
    for &c in &coeffs[1..] {
        b2 = b1;
        b1 = b0;
        b0 = x * b1 - b2 + c;
    }
    0.5 * (b0 - b2)
}

/// `exp(-|x|) I0(x)`, finite for every finite `x` (it decays like `1/sqrt(2 pi |x|)`).
pub fn i0e(x: f64) -> f64 {
    let x = x.abs();
    if x <= 8.0 {
        chbevl(0.5 * x - 2.0, &A)
    } else {
        chbevl(32.0 / x - 2.0, &B) / x.sqrt()
    }
}

/// `I0(x)`; overflows to infinity beyond |x| ~ 713, use [`i0e`] there.
pub fn i0(x: f64) -> f64 {
    x.abs().exp() * i0e(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Power series I0(x) = sum (x^2/4)^k / (k!)^2, exact to round-off for moderate x.
    fn i0_series(x: f64) -> f64 {
        let q = 0.25 * x * x;
        let (mut term, mut sum) = (1.0, 1.0);
        for k in 1..200 {
            term *= q / (k as f64 * k as f64);
            sum += term;
            if term < 1e-18 * sum {
                break;
            }
        }
        sum
    }

    #[test]
    fn matches_power_series_on_both_branches() {
        for &x in &[0.0, 0.1, 1.0, 3.7, 7.99, 8.01, 12.0, 25.0, 40.0] {
            let rel = (i0(x) / i0_series(x) - 1.0).abs();
            assert!(rel < 1e-14, "x = {x}: rel err {rel}");
        }
    }

    #[test]
    fn large_argument_asymptotics() {
        // i0e(x) = (1 + 1/(8x) + 9/(128 x^2) + 75/(1024 x^3) + ...) / sqrt(2 pi x); the next
        // term is 0.11/x^4 ~ 1e-13 at x = 1e3.
        for &x in &[1e3, 1e4, 1e6] {
            let asym =
                (1.0 + 1.0 / (8.0 * x) + 9.0 / (128.0 * x * x) + 75.0 / (1024.0 * x * x * x))
                    / (2.0 * std::f64::consts::PI * x).sqrt();
            assert!((i0e(x) / asym - 1.0).abs() < 1e-12);
        }
        assert_eq!(i0e(-2.5), i0e(2.5));
    }
}
