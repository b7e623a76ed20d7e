//! How the iterative scheme ([`super::Iterative`]) picks the next interface values of a macro
//! step from the last ones and the residual they left: one small type per rule behind
//! [`Update`] — [`Constant`] and [`Aitken`] relaxation, [`IqnIls`] quasi-Newton.

mod aitken;
mod constant;
pub mod iqn_ils;

pub use aitken::Aitken;
pub use constant::Constant;
pub use iqn_ils::IqnIls;

/// The update of the interface values of the iterative scheme. All vectors are flat over the
/// Real links, link after link: `x` the inputs of the last iteration, `r` the scaled residual
/// `(x~ - x) / scale` of the outputs `x~` they produced, `scale` each element's link scale.
pub trait Update: Send {
    /// The rule and its parameters, as the scheme's name shows them (`aitken 0.5`).
    fn name(&self) -> String;
    /// A macro step begins: forget what belongs to the last step's iterations.
    fn reset(&mut self);
    /// The inputs of the next iteration.
    fn next(&mut self, x: &[f64], r: &[f64], scale: &[f64]) -> Vec<f64>;
}

/// `x + omega (x~ - x)`, written as `x + omega r scale` with the scaled residual.
fn relax(x: &[f64], r: &[f64], scale: &[f64], omega: f64) -> Vec<f64> {
    x.iter()
        .zip(r)
        .zip(scale)
        .map(|((xi, ri), sc)| xi + omega * ri * sc)
        .collect()
}
