//! The solver settings of a scene: `[solver]` and `[stop]` with every default resolved, as the
//! solver's parameters and as the keys `scene.resolved.toml` shows.

use super::geometry::Domain;
use super::primitives::v3;
use super::schema::{
    IntegratorKind, SceneSpec, SlipWallStrainRate, SolverSpec, StopSpec, ViscosityOperatorKind,
    ViscosityPreconditionerKind, WallPressureKind,
};
use crate::sph::{
    DfsphParams, Integrator, Real, SolverParams, StopConditions, ViscosityOperator,
    ViscosityParams, ViscosityPreconditioner, WallLaw, WallPressure, WcsphParams,
};

/// Default delta-SPH coefficient [Molteni2009].
const DEFAULT_DELTA: Real = 0.1;
/// Default acoustic CFL number.
const DEFAULT_CFL_ACOUSTIC: Real = 0.25;
/// The default sound speed is this many times the largest expected flow speed.
const SOUND_SPEED_OVER_FLOW_SPEED: Real = 10.0;

impl SceneSpec {
    /// The DFSPH or WCSPH parameters, each key the file's or its default (the one place the
    /// defaults are applied); Err((key, message)).
    pub(super) fn solver_params(&self, domain: &Domain) -> Result<SolverParams, (String, String)> {
        let s = &self.solver;
        let d = SolverParams::default();
        let dfsph = DfsphParams::default();
        let visc = ViscosityParams::default();
        let integrator = match s.integrator {
            IntegratorKind::Dfsph => Integrator::Dfsph(DfsphParams {
                density_tolerance: s.density_tolerance.unwrap_or(dfsph.density_tolerance),
                divergence_tolerance: s.divergence_tolerance.unwrap_or(dfsph.divergence_tolerance),
                divergence_solver: s.divergence_solver.unwrap_or(dfsph.divergence_solver),
                density_tension: s.density_tension.unwrap_or(dfsph.density_tension),
                density_clamp: s.density_clamp.unwrap_or(dfsph.density_clamp),
                divergence_tension: s.divergence_tension.unwrap_or(dfsph.divergence_tension),
                divergence_tension_until_s: s
                    .divergence_tension_until_s
                    .or(dfsph.divergence_tension_until_s),
                wall_normal_projection: s
                    .wall_normal_projection
                    .unwrap_or(dfsph.wall_normal_projection),
                wall_projection_span: s.wall_projection_span.unwrap_or(dfsph.wall_projection_span),
                coupling_total_pressure: s
                    .coupling_total_pressure
                    .unwrap_or(dfsph.coupling_total_pressure),
                coupling_viscous_weight: s
                    .coupling_viscous_weight
                    .unwrap_or(dfsph.coupling_viscous_weight),
                min_iterations: s.min_iterations.unwrap_or(dfsph.min_iterations),
                max_iterations: s.max_iterations.unwrap_or(dfsph.max_iterations),
            }),
            IntegratorKind::Wcsph => Integrator::Wcsph(WcsphParams {
                sound_speed_m_s: match s.sound_speed_m_s {
                    Some(c) => c,
                    None => self.default_sound_speed(domain)?,
                },
                delta: s.delta.unwrap_or(DEFAULT_DELTA),
                cfl_acoustic: s.cfl_acoustic.unwrap_or(DEFAULT_CFL_ACOUSTIC),
            }),
        };
        Ok(SolverParams {
            integrator,
            viscosity: ViscosityParams {
                tolerance: s.viscosity_tolerance.unwrap_or(visc.tolerance),
                max_iterations: s.viscosity_max_iterations.unwrap_or(visc.max_iterations),
                boundary_factor: s.viscosity_boundary_factor.unwrap_or(visc.boundary_factor),
                preconditioner: match s.viscosity_preconditioner.unwrap_or_default() {
                    ViscosityPreconditionerKind::BlockJacobi => {
                        ViscosityPreconditioner::BlockJacobi
                    }
                    ViscosityPreconditionerKind::TwoLevel => ViscosityPreconditioner::TwoLevel {
                        min_stiffness: crate::sph::coarse::MIN_STIFFNESS,
                    },
                },
                operator: match s.viscosity_operator.unwrap_or_default() {
                    ViscosityOperatorKind::Laplacian => ViscosityOperator::Laplacian,
                    ViscosityOperatorKind::StressDivergence => {
                        ViscosityOperator::StressDivergence {
                            stabilisation: s.viscosity_stabilisation.unwrap_or(
                                crate::sph::viscosity::stress_divergence::DEFAULT_STABILISATION,
                            ),
                        }
                    }
                    ViscosityOperatorKind::StressDivergenceDeferred => {
                        ViscosityOperator::StressDivergenceDeferred {
                            stabilisation: s.viscosity_stabilisation.unwrap_or(
                                crate::sph::viscosity::deferred_stress::DEFAULT_STABILISATION,
                            ),
                        }
                    }
                },
                wall_law: match &self.wall_slip {
                    None => WallLaw::NoSlip,
                    Some(w) => WallLaw::YieldSlip {
                        yield_stress_pa: w.yield_stress_pa,
                        viscosity_pa_s_per_m: w.viscosity_pa_s_per_m,
                        creep_speed_m_s: w.creep_speed_m_s,
                        no_slip_strain_rate: w.strain_rate == SlipWallStrainRate::NoSlip,
                    },
                },
            },
            cfl: s.cfl.unwrap_or(d.cfl),
            max_dt_s: s.max_dt_s.unwrap_or(d.max_dt_s),
            min_dt_s: s.min_dt_s.unwrap_or(d.min_dt_s),
            max_density_error: s.max_density_error.unwrap_or(d.max_density_error),
            wall_projection: s.wall_projection.unwrap_or(d.wall_projection),
            coupling_iterations: s.coupling_iterations.unwrap_or(d.coupling_iterations),
            lagged_pressure: s.lagged_pressure.unwrap_or(d.lagged_pressure),
            rheology_iterations: s.rheology_iterations.unwrap_or(d.rheology_iterations),
            rheology_pressure_filter_s: s
                .rheology_pressure_filter_s
                .or(d.rheology_pressure_filter_s),
            slip_drag_from_start_velocity: s
                .slip_drag_from_start_velocity
                .unwrap_or(d.slip_drag_from_start_velocity),
            slip_drag_passes: s.slip_drag_passes.unwrap_or(d.slip_drag_passes),
            rheology_from_viscous_velocity: s
                .rheology_from_viscous_velocity
                .unwrap_or(d.rheology_from_viscous_velocity),
            wall_pressure: match s.wall_pressure {
                None => d.wall_pressure,
                Some(WallPressureKind::Mirror) => WallPressure::Mirror,
                Some(WallPressureKind::Hydrostatic) => WallPressure::Hydrostatic,
                Some(WallPressureKind::Relative) => WallPressure::Relative,
                Some(WallPressureKind::Pressure) => WallPressure::Pressure,
            },
            rheology_pressure_smoothing: s
                .rheology_pressure_smoothing
                .unwrap_or(d.rheology_pressure_smoothing),
            max_dt_growth: s.max_dt_growth.unwrap_or(d.max_dt_growth),
            cfl_outlet_margin_m: s.cfl_outlet_margin_m.or(d.cfl_outlet_margin_m),
            max_viscous_number: match (s.max_viscous_number, s.viscous_reference_pa_s) {
                (Some(n), Some(mu)) => Some((n, mu)),
                _ => d.max_viscous_number,
            },
            even_output_steps: s.even_output_steps.unwrap_or(d.even_output_steps),
        })
    }

    /// `[solver]` with every key that applies to its integrator filled in from
    /// [`SceneSpec::solver_params`]. The method kinds stay as given, and the stabilisation is
    /// written only for the operators that take it, so the resolved scenes (and manifests) of
    /// runs with the defaults stay as they were.
    pub(super) fn resolved_solver(&self, domain: &Domain) -> Result<SolverSpec, (String, String)> {
        let p = self.solver_params(domain)?;
        let mut s = self.solver.clone();
        s.cfl = Some(p.cfl);
        s.max_dt_s = Some(p.max_dt_s);
        s.max_dt_growth = Some(p.max_dt_growth);
        s.even_output_steps = Some(p.even_output_steps);
        s.min_dt_s = Some(p.min_dt_s);
        s.max_density_error = Some(p.max_density_error);
        s.wall_projection = Some(p.wall_projection);
        let v = &p.viscosity;
        s.viscosity_tolerance = Some(v.tolerance);
        s.viscosity_max_iterations = Some(v.max_iterations);
        s.viscosity_boundary_factor = Some(v.boundary_factor);
        match v.operator {
            ViscosityOperator::StressDivergence { stabilisation }
            | ViscosityOperator::StressDivergenceDeferred { stabilisation } => {
                s.viscosity_stabilisation = Some(stabilisation);
            }
            ViscosityOperator::Laplacian => {}
        }
        match p.integrator {
            Integrator::Dfsph(d) => {
                s.density_tolerance = Some(d.density_tolerance);
                s.divergence_tolerance = Some(d.divergence_tolerance);
                s.divergence_solver = Some(d.divergence_solver);
                s.density_tension = Some(d.density_tension);
                s.density_clamp = Some(d.density_clamp);
                s.divergence_tension = Some(d.divergence_tension);
                s.divergence_tension_until_s = d.divergence_tension_until_s;
                s.wall_normal_projection = Some(d.wall_normal_projection);
                s.wall_projection_span = Some(d.wall_projection_span);
                // written only when set, so resolved scenes (and the case keys read from
                // them) of stops before the key stay as they were
                s.coupling_viscous_weight =
                    (d.coupling_viscous_weight != 0.0).then_some(d.coupling_viscous_weight);
                // written only when set, as the weight
                s.coupling_total_pressure = d.coupling_total_pressure.then_some(true);
                s.min_iterations = Some(d.min_iterations);
                s.max_iterations = Some(d.max_iterations);
            }
            Integrator::Wcsph(w) => {
                s.sound_speed_m_s = Some(w.sound_speed_m_s);
                s.delta = Some(w.delta);
                s.cfl_acoustic = Some(w.cfl_acoustic);
            }
        }
        Ok(s)
    }

    /// c0 = 10 max(sqrt(2 |g| H), |v0|): ten times the speed of a free fall over the domain's
    /// extent H along gravity, or of the initial velocity v0 if larger (so the Mach number stays
    /// below about 0.1 and density errors near 1 %).
    pub(super) fn default_sound_speed(&self, domain: &Domain) -> Result<Real, (String, String)> {
        let g = v3(&self.gravity_m_s2);
        let len = domain.length();
        let down = g.normalized();
        let extent: Real = (0..3).map(|a| down[a].abs() * len[a]).sum();
        let fall = (2.0 * g.norm() * extent).sqrt();
        let v0 = self
            .fluid
            .initial_velocity_m_s
            .as_ref()
            .map_or(0.0, |v| v3(v).norm());
        let c0 = SOUND_SPEED_OVER_FLOW_SPEED * fall.max(v0);
        if c0 > 0.0 && c0.is_finite() {
            Ok(c0)
        } else {
            Err((
                "solver.sound_speed_m_s".into(),
                "solver.sound_speed_m_s cannot be derived without gravity or an initial velocity: \
                 set it (about 10 times the largest expected speed, m/s)"
                    .into(),
            ))
        }
    }

    pub(super) fn stop_conditions(&self) -> StopConditions {
        let s = self.resolved_stop();
        StopConditions {
            when_fluid_gone: s.when_fluid_gone.unwrap_or(false),
            kinetic_energy_below_j: s.kinetic_energy_below_j,
            fluid_fraction_below: s.fluid_fraction_below,
            min_time_s: s.min_time_s,
        }
    }

    pub(super) fn resolved_stop(&self) -> StopSpec {
        let mut s = self.stop.clone().unwrap_or_default();
        s.when_fluid_gone.get_or_insert(!self.outlets.is_empty());
        s
    }
}
