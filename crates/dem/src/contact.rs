//! Contact laws behind one small trait: a new law is one new file plus a variant of
//! [`ContactModel`].
//!
//! Conventions: `n` is the unit normal from particle i to its partner (a wall's partner point lies
//! behind the wall), `overlap` = r_i + r_j - |x_j - x_i| > 0, `v_n` = (v_i - v_j)_contact . n is the
//! approach speed (> 0 while approaching), `v_t` the tangential relative velocity of the contact
//! point of i with respect to its partner, `xi` the tangential spring (history) of the pair.

pub use super::contact_law::{ContactInput, ContactLaw};
use super::liggghts_history::LiggghtsHistory;
use super::linear_spring::LinearSpringDashpot;
use serde::{Deserialize, Serialize};

/// The contact laws available to a solver (enum dispatch keeps the force loop inlined).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ContactModel {
    LinearSpringDashpot(LinearSpringDashpot),
    /// Appended, so that the saved states of the first variant read as before.
    LiggghtsHistory(LiggghtsHistory),
}

impl ContactModel {
    /// The law with the spring-dashpot constants `l` and the scene's tangential model.
    pub fn new(
        tangential: hotbed_model::scene::Tangential,
        l: LinearSpringDashpot,
    ) -> ContactModel {
        match tangential {
            hotbed_model::scene::Tangential::Rescaled => ContactModel::LinearSpringDashpot(l),
            hotbed_model::scene::Tangential::LiggghtsHistory => {
                ContactModel::LiggghtsHistory(LiggghtsHistory(l))
            }
        }
    }

    /// The spring-dashpot constants (both laws share them).
    pub fn spring_dashpot(&self) -> &LinearSpringDashpot {
        match self {
            ContactModel::LinearSpringDashpot(l) => l,
            ContactModel::LiggghtsHistory(l) => &l.0,
        }
    }

    pub fn contact_time(&self, m_eff: f64) -> f64 {
        self.spring_dashpot().contact_time(m_eff)
    }
}
