//! The validation of a scene ([`SceneSpec::validate`]): every key in range, every solid,
//! block, outlet and probe well formed, solver keys that apply to the integrator; each error
//! names the file and the key.

use super::error::{Reporter, SceneError};
use super::geometry::{polygon_crossing, polygon_signed_area};
use super::schema::*;
use crate::check::{self, BadValue};
use crate::sph::Real;
use solids::validate_solid;

#[path = "validate_solids.rs"]
mod solids;

/// Validation helpers: each returns an error naming the key.
struct Check<'a> {
    r: Reporter<'a>,
}

fn fmt_v3(v: &V3) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

impl Check<'_> {
    /// [`crate::check`]'s error with the file.
    fn wrap(&self, r: Result<Real, BadValue>) -> Result<(), SceneError> {
        r.map(|_| ())
            .map_err(|b| self.r.value(&b.key, &b.value, &b.expected))
    }
    fn positive(&self, key: &str, v: Real) -> Result<(), SceneError> {
        self.wrap(check::positive(key, v))
    }
    fn non_negative(&self, key: &str, v: Real) -> Result<(), SceneError> {
        self.wrap(check::non_negative(key, v))
    }
    fn finite(&self, key: &str, v: Real) -> Result<(), SceneError> {
        self.wrap(check::finite(key, v))
    }
    fn finite3(&self, key: &str, v: &V3) -> Result<(), SceneError> {
        if v.iter().all(|c| c.is_finite()) {
            Ok(())
        } else {
            Err(self.r.value(key, fmt_v3(v), "three finite numbers"))
        }
    }
    fn direction(&self, key: &str, v: &V3) -> Result<(), SceneError> {
        self.finite3(key, v)?;
        if v.iter().any(|c| *c != 0.0) {
            Ok(())
        } else {
            Err(self.r.value(
                key,
                fmt_v3(v),
                "a non-zero vector (its length does not matter)",
            ))
        }
    }
    fn corners(&self, key: &str, min: &V3, max: &V3) -> Result<(), SceneError> {
        self.finite3(&format!("{key}.min_m"), min)?;
        self.finite3(&format!("{key}.max_m"), max)?;
        for a in 0..3 {
            if max[a] <= min[a] {
                return Err(self.r.other(
                    &format!("{key}.max_m"),
                    format!(
                        "{key}.max_m = {}: expected each coordinate > {key}.min_m = {} (axis {})",
                        fmt_v3(max),
                        fmt_v3(min),
                        ["x", "y", "z"][a]
                    ),
                ));
            }
        }
        Ok(())
    }
    fn opt_positive(&self, key: &str, v: Option<Real>) -> Result<(), SceneError> {
        v.map_or(Ok(()), |v| self.positive(key, v))
    }
}

impl SceneSpec {
    /// Boundary particle spacing, m: `boundary_spacing_over_dx * dx_m`.
    pub fn boundary_spacing_m(&self) -> Real {
        self.boundary_spacing_over_dx * self.dx_m
    }

    /// Smoothing length h, m: `h_over_dx * dx_m`.
    pub fn smoothing_length_m(&self) -> Real {
        self.h_over_dx * self.dx_m
    }

    /// `boundary_layers`, or its default ceil(2h / boundary spacing), at least 1.
    pub fn boundary_layer_count(&self) -> usize {
        match self.boundary_layers {
            Some(n) => n as usize,
            None => {
                let ratio = 2.0 * self.smoothing_length_m() / self.boundary_spacing_m();
                ((ratio - 1e-9).ceil() as usize).max(1)
            }
        }
    }

    /// Checks every range and combination; the error names the file and the key.
    pub fn validate(&self) -> Result<(), SceneError> {
        let c = Check {
            r: Reporter { file: &self.origin },
        };
        self.validate_run(&c)?;
        self.validate_material(&c)?;
        self.validate_solver(&c)?;
        self.validate_domain(&c)?;
        self.validate_stop(&c)?;
        for (i, s) in self.solids.iter().enumerate() {
            validate_solid(&c, &format!("solid[{i}]"), s)?;
        }
        self.validate_fluid(&c)?;
        self.validate_probes(&c)
    }

    /// The name, spacing, times, gravity and the boundary's layout.
    fn validate_run(&self, c: &Check) -> Result<(), SceneError> {
        let r = c.r;
        if self.name.trim().is_empty() {
            return Err(r.value("name", "\"\"", "a non-empty scene name"));
        }
        c.positive("dx_m", self.dx_m)?;
        c.positive("h_over_dx", self.h_over_dx)?;
        c.finite("start_time_s", self.start_time_s)?;
        c.finite("end_time_s", self.end_time_s)?;
        if self.end_time_s <= self.start_time_s {
            return Err(r.value(
                "end_time_s",
                self.end_time_s,
                &format!("a time > start_time_s = {}", self.start_time_s),
            ));
        }
        c.positive("output_interval_s", self.output_interval_s)?;
        c.finite3("gravity_m_s2", &self.gravity_m_s2)?;
        c.positive("boundary_spacing_over_dx", self.boundary_spacing_over_dx)?;
        if self.boundary_layers == Some(0) {
            return Err(r.value(
                "boundary_layers",
                0,
                "an integer >= 1 (or no key for the default)",
            ));
        }
        c.non_negative("fluid_clearance_over_dx", self.fluid_clearance_over_dx)?;
        Ok(())
    }

    /// The fluid, the rheology, wall slip and settling.
    fn validate_material(&self, c: &Check) -> Result<(), SceneError> {
        let r = c.r;
        c.positive("fluid.density_kg_m3", self.fluid.density_kg_m3)?;
        if let Some(v) = &self.fluid.initial_velocity_m_s {
            c.finite3("fluid.initial_velocity_m_s", v)?;
        }
        if let Some(j) = &self.fluid.jitter {
            let a = j.amplitude_over_dx;
            if !(a.is_finite() && (0.0..=super::jitter::MAX_AMPLITUDE_OVER_DX).contains(&a)) {
                return Err(r.value(
                    "fluid.jitter.amplitude_over_dx",
                    a,
                    "a value from 0 to 0.1 (an offset of at most a tenth of dx)",
                ));
            }
        }
        self.rheology
            .validate()
            .map_err(|m| r.other("rheology", m))?;
        if let Some(w) = &self.wall_slip {
            c.non_negative("wall_slip.yield_stress_pa", w.yield_stress_pa)?;
            c.non_negative("wall_slip.viscosity_pa_s_per_m", w.viscosity_pa_s_per_m)?;
            c.positive("wall_slip.creep_speed_m_s", w.creep_speed_m_s)?;
        }
        if let Some(st) = &self.settling {
            c.finite("settling.until_s", st.until_s)?;
            c.positive("settling.viscosity_pa_s", st.viscosity_pa_s)?;
        }
        Ok(())
    }

    /// The fluid blocks (at least one) and the outlets.
    fn validate_fluid(&self, c: &Check) -> Result<(), SceneError> {
        if self.fluid_blocks.is_empty() {
            return Err(c.r.other(
                "fluid_block",
                "the scene has no fluid: add a [[fluid_block]] table with min_m and max_m".into(),
            ));
        }
        for (i, b) in self.fluid_blocks.iter().enumerate() {
            c.corners(&format!("fluid_block[{i}]"), &b.min_m, &b.max_m)?;
        }
        for (i, o) in self.outlets.iter().enumerate() {
            c.finite3(&format!("outlet[{i}].point_m"), &o.point_m)?;
            c.direction(&format!("outlet[{i}].normal"), &o.normal)?;
        }
        Ok(())
    }

    /// The probes: unique non-empty names, each well formed.
    fn validate_probes(&self, c: &Check) -> Result<(), SceneError> {
        let mut names: Vec<&str> = Vec::new();
        for (i, p) in self.probes.iter().enumerate() {
            let key = format!("probe[{i}]");
            let name = p.name();
            if name.trim().is_empty() {
                return Err(c
                    .r
                    .value(&format!("{key}.name"), "\"\"", "a non-empty probe name"));
            }
            if names.contains(&name) {
                return Err(c.r.value(
                    &format!("{key}.name"),
                    format!("{name:?}"),
                    "a name no other probe has",
                ));
            }
            names.push(name);
            validate_probe(c, &key, p)?;
        }
        Ok(())
    }

    fn validate_solver(&self, c: &Check) -> Result<(), SceneError> {
        let s = &self.solver;
        c.opt_positive("solver.cfl", s.cfl)?;
        c.opt_positive("solver.max_dt_s", s.max_dt_s)?;
        if let Some(g) = s.max_dt_growth {
            // infinity allowed: no limit
            if !(g > 0.0) {
                return Err(c.r.value(
                    "solver.max_dt_growth",
                    g,
                    "a fraction > 0 (1e9 or inf: no limit)",
                ));
            }
        }
        c.opt_positive("solver.min_dt_s", s.min_dt_s)?;
        c.opt_positive("solver.max_viscous_number", s.max_viscous_number)?;
        c.opt_positive("solver.viscous_reference_pa_s", s.viscous_reference_pa_s)?;
        match (s.max_viscous_number, s.viscous_reference_pa_s) {
            (Some(n), None) => {
                return Err(c.r.value(
                    "solver.max_viscous_number",
                    n,
                    "viscous_reference_pa_s as well (the viscosity the number is taken at)",
                ))
            }
            (None, Some(mu)) => {
                return Err(c.r.value(
                    "solver.viscous_reference_pa_s",
                    mu,
                    "max_viscous_number as well",
                ))
            }
            _ => {}
        }
        let defaults = crate::sph::SolverParams::default();
        let (min_dt, max_dt) = (
            s.min_dt_s.unwrap_or(defaults.min_dt_s),
            s.max_dt_s.unwrap_or(defaults.max_dt_s),
        );
        if min_dt > max_dt {
            return Err(c.r.value(
                "solver.min_dt_s",
                min_dt,
                &format!("a step <= solver.max_dt_s = {max_dt}"),
            ));
        }
        c.opt_positive("solver.max_density_error", s.max_density_error)?;
        validate_viscosity_solver(c, s)?;
        validate_pressure_solver(c, s)
    }

    fn validate_domain(&self, c: &Check) -> Result<(), SceneError> {
        let Some(d) = &self.domain else { return Ok(()) };
        let axes: Vec<&str> = d.periodic.iter().map(|a| a.name()).collect();
        for (i, a) in d.periodic.iter().enumerate() {
            if d.periodic[..i].contains(a) {
                return Err(c.r.value(
                    "domain.periodic",
                    format!("{axes:?}"),
                    "each axis at most once",
                ));
            }
        }
        match (&d.min_m, &d.max_m) {
            (Some(min), Some(max)) => {
                c.corners("domain", min, max)?;
                let support = 2.0 * self.h_over_dx * self.dx_m;
                for a in &d.periodic {
                    let len = max[a.index()] - min[a.index()];
                    if len < 3.0 * support * (1.0 - 1e-12) {
                        return Err(c.r.other(
                            "domain.periodic",
                            format!(
                                "domain.periodic: the periodic length along {} is {len} m, \
                                 expected >= 3 support radii = {} m (6 h); enlarge the domain or \
                                 reduce dx_m",
                                a.name(),
                                3.0 * support
                            ),
                        ));
                    }
                }
                Ok(())
            }
            (None, None) if !d.periodic.is_empty() => Err(c.r.other(
                "domain.periodic",
                format!(
                    "domain.periodic = {axes:?} needs an explicit domain: set domain.min_m and \
                     domain.max_m"
                ),
            )),
            (None, None) => Ok(()),
            (Some(_), None) => Err(c.r.other(
                "domain.max_m",
                "domain.max_m is missing: give both domain.min_m and domain.max_m, or neither \
                 for the automatic box"
                    .into(),
            )),
            (None, Some(_)) => Err(c.r.other(
                "domain.min_m",
                "domain.min_m is missing: give both domain.min_m and domain.max_m, or neither \
                 for the automatic box"
                    .into(),
            )),
        }
    }

    fn validate_stop(&self, c: &Check) -> Result<(), SceneError> {
        let Some(s) = &self.stop else { return Ok(()) };
        if let Some(e) = s.kinetic_energy_below_j {
            c.non_negative("stop.kinetic_energy_below_j", e)?;
        }
        if let Some(f) = s.fluid_fraction_below {
            c.wrap(check::fraction("stop.fluid_fraction_below", f))?;
        }
        c.finite("stop.min_time_s", s.min_time_s)
    }
}

/// The viscosity solve's keys: tolerance, iterations, boundary factor, and the options that
/// apply to some operators only.
fn validate_viscosity_solver(c: &Check, s: &SolverSpec) -> Result<(), SceneError> {
    c.opt_positive("solver.viscosity_tolerance", s.viscosity_tolerance)?;
    if s.viscosity_max_iterations == Some(0) {
        return Err(c
            .r
            .value("solver.viscosity_max_iterations", 0, "an integer >= 1"));
    }
    if let Some(f) = s.viscosity_boundary_factor {
        c.non_negative("solver.viscosity_boundary_factor", f)?;
    }
    if let Some(f) = s.viscosity_stabilisation {
        if !s
            .viscosity_operator
            .unwrap_or_default()
            .takes_stabilisation()
        {
            return Err(c.r.other(
                "solver.viscosity_stabilisation",
                "solver.viscosity_stabilisation applies to viscosity_operator = \
                 \"stress_divergence\" or \"stress_divergence_deferred\" only: remove \
                 the key or set solver.viscosity_operator to one of them"
                    .to_string(),
            ));
        }
        c.non_negative("solver.viscosity_stabilisation", f)?;
    }
    if s.viscosity_preconditioner == Some(ViscosityPreconditionerKind::TwoLevel)
        && s.viscosity_operator == Some(ViscosityOperatorKind::StressDivergence)
    {
        return Err(c.r.other(
            "solver.viscosity_preconditioner",
            "solver.viscosity_preconditioner = \"two_level\" applies to the Laplacian \
             solve (viscosity_operator = \"laplacian\" or \"stress_divergence_deferred\"), \
             not to \"stress_divergence\""
                .to_string(),
        ));
    }
    Ok(())
}

/// The pressure solver's keys: those of the other integrator are errors; tolerances and
/// iteration bounds.
fn validate_pressure_solver(c: &Check, s: &SolverSpec) -> Result<(), SceneError> {
    let dfsph_keys = [
        ("density_tolerance", s.density_tolerance.is_some()),
        ("divergence_tolerance", s.divergence_tolerance.is_some()),
        ("divergence_solver", s.divergence_solver.is_some()),
        (
            "coupling_viscous_weight",
            s.coupling_viscous_weight.is_some(),
        ),
        (
            "coupling_total_pressure",
            s.coupling_total_pressure.is_some(),
        ),
        ("min_iterations", s.min_iterations.is_some()),
        ("max_iterations", s.max_iterations.is_some()),
    ];
    let wcsph_keys = [
        ("sound_speed_m_s", s.sound_speed_m_s.is_some()),
        ("delta", s.delta.is_some()),
        ("cfl_acoustic", s.cfl_acoustic.is_some()),
    ];
    let (foreign, own, other) = match s.integrator {
        IntegratorKind::Dfsph => (&wcsph_keys[..], "dfsph", "wcsph"),
        IntegratorKind::Wcsph => (&dfsph_keys[..], "wcsph", "dfsph"),
    };
    if let Some((k, _)) = foreign.iter().find(|(_, set)| *set) {
        return Err(c.r.other(
            &format!("solver.{k}"),
            format!(
                "solver.{k} applies to integrator = \"{other}\" only, but the integrator is \
                 \"{own}\": remove the key or set solver.integrator = \"{other}\""
            ),
        ));
    }
    c.opt_positive("solver.density_tolerance", s.density_tolerance)?;
    c.opt_positive("solver.divergence_tolerance", s.divergence_tolerance)?;
    if let Some(w) = s.coupling_viscous_weight {
        c.non_negative("solver.coupling_viscous_weight", w)?;
    }
    let d = crate::sph::DfsphParams::default();
    let (lo, hi) = (
        s.min_iterations.unwrap_or(d.min_iterations),
        s.max_iterations.unwrap_or(d.max_iterations),
    );
    if hi == 0 {
        return Err(c.r.value("solver.max_iterations", hi, "an integer >= 1"));
    }
    if lo > hi {
        return Err(c.r.value(
            "solver.min_iterations",
            lo,
            &format!("an integer <= solver.max_iterations = {hi}"),
        ));
    }
    c.opt_positive("solver.sound_speed_m_s", s.sound_speed_m_s)?;
    if let Some(v) = s.delta {
        c.non_negative("solver.delta", v)?;
    }
    c.opt_positive("solver.cfl_acoustic", s.cfl_acoustic)?;
    Ok(())
}

/// One probe's points and directions.
fn validate_probe(c: &Check, key: &str, p: &ProbeSpec) -> Result<(), SceneError> {
    match p {
        ProbeSpec::CountPast {
            point_m, normal, ..
        } => {
            c.finite3(&format!("{key}.point_m"), point_m)?;
            c.direction(&format!("{key}.normal"), normal)?;
        }
        ProbeSpec::CountSlow {
            min_m,
            max_m,
            max_speed_m_s,
            ..
        } => {
            c.corners(key, min_m, max_m)?;
            c.positive(&format!("{key}.max_speed_m_s"), *max_speed_m_s)?;
        }
        ProbeSpec::Front {
            origin_m,
            direction,
            within_point_m,
            within_normal,
            ..
        } => {
            c.finite3(&format!("{key}.origin_m"), origin_m)?;
            c.direction(&format!("{key}.direction"), direction)?;
            match (within_point_m, within_normal) {
                (Some(p), Some(n)) => {
                    c.finite3(&format!("{key}.within_point_m"), p)?;
                    c.direction(&format!("{key}.within_normal"), n)?;
                }
                (None, None) => {}
                (Some(_), None) | (None, Some(_)) => {
                    return Err(c.r.other(
                        &format!("{key}.within_normal"),
                        format!(
                            "{key}: within_point_m and within_normal go together: give \
                             both or neither"
                        ),
                    ))
                }
            }
        }
    }
    Ok(())
}
