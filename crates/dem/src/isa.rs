//! Which instruction set the force pass is compiled for. The pass is compiled twice: for the
//! baseline x86-64 target that the FMUs ship for, and for x86-64-v3 (AVX2, FMA, BMI1/2, LZCNT,
//! MOVBE), taken at run time where the CPU has it. Both give the same bits: Rust never fuses a
//! multiply and an add on its own (no FMA contraction), and every other operation is IEEE
//! rounded the same in either encoding (`tests/dem_parallel.rs` compares the state hashes).

/// The force pass's instruction set ([`crate::solver::DemSolver::set_force_isa`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ForceIsa {
    /// x86-64-v3 where the CPU has it, else the baseline (the default).
    #[default]
    Auto,
    /// The baseline target everywhere.
    Baseline,
}

impl ForceIsa {
    /// Whether the force pass runs its x86-64-v3 copy on this CPU.
    pub fn v3(self) -> bool {
        match self {
            ForceIsa::Auto => has_v3(),
            ForceIsa::Baseline => false,
        }
    }

    /// Short name: `v3` or `base`.
    pub fn label(self) -> &'static str {
        if self.v3() {
            "v3"
        } else {
            "base"
        }
    }
}

/// Whether this CPU has the x86-64-v3 features that the force pass's second copy uses.
pub fn has_v3() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        has!("avx2")
            && has!("fma")
            && has!("bmi1")
            && has!("bmi2")
            && has!("lzcnt")
            && has!("movbe")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
