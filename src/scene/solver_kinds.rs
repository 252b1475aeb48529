//! The method choices of a scene's `[solver]` table (re-exported by [`super::schema`]).

use serde::{Deserialize, Serialize};

/// The pressure integrator, `solver.integrator`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// Divergence-free SPH [BK17] (the default).
    #[default]
    Dfsph,
    /// Weakly compressible SPH with delta-SPH, the independent reference.
    Wcsph,
}

/// `[solver] viscosity_operator`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ViscosityOperatorKind {
    /// The [Weiler2018] Laplacian.
    Laplacian,
    /// The divergence of the rheology's stress through the corrected strain-rate operator.
    StressDivergence,
    /// The symmetric SPH divergence of the rheology's stress, by deferred correction on the
    /// [Weiler2018] Laplacian solve (`sph::viscosity::deferred_stress`): the default, because
    /// where the viscosity varies by orders of magnitude (a yield-stress fluid near its yield
    /// surface) the Laplacian's force is not the divergence of the rheology's stress, and its
    /// answers move with the spacing (issue 12: the V-funnel outflow time of series 1 at 20 /
    /// 15 / 10 mm 4.50 / 4.86 / 4.93 s with the Laplacian, 6.27 / 6.21 / 6.25 s with this).
    #[default]
    StressDivergenceDeferred,
}

/// `[solver] wall_pressure` (see `sph::setup::WallPressure`).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum WallPressureKind {
    /// p_b = p_i (the default).
    #[default]
    Mirror,
    /// p_b = p_i + rho0 g . (x_b - x_i) [Adami2012].
    Hydrostatic,
    /// p_b = p_i + rho0 (g - a_i) . (x_b - x_i), a_i the particle's last-step acceleration.
    Relative,
    /// p_b = p_i - rho0 a_p,i . (x_b - x_i), a_p,i the particle's last-step pressure
    /// acceleration.
    Pressure,
}

/// `[solver] viscosity_preconditioner`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ViscosityPreconditionerKind {
    /// The 3x3 diagonal block of each particle (the default).
    #[default]
    BlockJacobi,
    /// Block Jacobi plus an aggregate coarse-grid correction on stiff steps
    /// (`sph::coarse`; the Laplacian operator only).
    TwoLevel,
}

impl crate::choice::Choice for ViscosityOperatorKind {
    fn choices() -> Vec<(ViscosityOperatorKind, &'static str, &'static str)> {
        vec![
            (
                ViscosityOperatorKind::Laplacian,
                "laplacian",
                "The Weiler 2018 Laplacian",
            ),
            (
                ViscosityOperatorKind::StressDivergence,
                "stress-divergence",
                "The divergence of the rheology's stress (`[solver] viscosity_operator`)",
            ),
            (
                ViscosityOperatorKind::StressDivergenceDeferred,
                "stress-divergence-deferred",
                "The rheology's stress divergence by deferred correction on the Laplacian solve (the solver's default)",
            ),
        ]
    }
}

impl crate::choice::Choice for ViscosityPreconditionerKind {
    fn choices() -> Vec<(ViscosityPreconditionerKind, &'static str, &'static str)> {
        vec![
            (
                ViscosityPreconditionerKind::BlockJacobi,
                "block-jacobi",
                "The 3x3 diagonal block of each particle (the solver's default)",
            ),
            (
                ViscosityPreconditionerKind::TwoLevel,
                "two-level",
                "Block Jacobi plus an aggregate coarse-grid correction \
                 (`[solver] viscosity_preconditioner`)",
            ),
        ]
    }
}

impl crate::choice::Choice for WallPressureKind {
    fn choices() -> Vec<(WallPressureKind, &'static str, &'static str)> {
        vec![
            (
                WallPressureKind::Mirror,
                "mirror",
                "The fluid particle's own pressure (the solver's default)",
            ),
            (
                WallPressureKind::Hydrostatic,
                "hydrostatic",
                "Extrapolated into the wall with rho0 g (Adami et al. 2012)",
            ),
            (
                WallPressureKind::Relative,
                "relative",
                "Extrapolated with rho0 (g - a), a the particle's last-step acceleration",
            ),
            (
                WallPressureKind::Pressure,
                "pressure",
                "Extrapolated with the particle's last-step pressure acceleration",
            ),
        ]
    }
}

impl ViscosityOperatorKind {
    /// Whether `[solver] viscosity_stabilisation` applies.
    pub fn takes_stabilisation(self) -> bool {
        matches!(
            self,
            ViscosityOperatorKind::StressDivergence
                | ViscosityOperatorKind::StressDivergenceDeferred
        )
    }
}
