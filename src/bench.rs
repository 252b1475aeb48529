//! `calib bench`'s scenes and figures: fixed scenes, medians of several runs.
//!
//! The scenes (issue #2, and `scripts/peer/` runs the same one in SPlisHSPlasH): a closed box
//! 0.60 m long (x), 0.22 m deep (y), 0.40 m high (z); a fluid block 0.21 x 0.21 m in plan and
//! 0.26 m high in one corner; dx = 10 mm; rho = 2300 kg/m^3; g = 9.81; 2.0 s simulated.
//! (1) viscous collapse, mu = 460 Pa s; (2) mu = 4600 Pa s; (3) water-like, mu = 1e-3 Pa s.
//! The concrete workloads (issue #13): (4) the V-funnel, series 2, 10 mm, restraint on, to
//! empty (the JSCE preset, as `calib sim vfunnel --mix series2 --restraint on --dx 0.01`);
//! (5) the L-box, series 2, 2 bar columns, 10 mm, restraint on, 3 s. No peer runs 4 and 5.

use crate::case::{self, CaseError, Curves, Hooks};
use crate::concrete::ConcreteError;
use crate::rheology::RheologyConfig;
use crate::scene::{self, SceneError, SceneSpec};
use crate::sph::Real;

/// The benchmark scene file, embedded (also at studies/scenes/dam_break.toml).
pub const DAM_BREAK: &str = include_str!("../studies/scenes/dam_break.toml");

/// The scenes `calib bench` knows.
pub const SCENES: [u8; 5] = [1, 2, 3, 4, 5];

/// Scene `k` with the overrides (scenes 4 and 5: `end_time_s` is the time after the gate
/// opens, default to empty and 3 s; `dx_m` default 10 mm), and its Newtonian viscosity
/// (NaN for the concrete scenes). None for an unknown scene.
pub fn scene_of(k: u8, o: Overrides) -> Option<Result<(Real, SceneSpec), ConcreteError>> {
    match k {
        1..=3 => {
            let mu = viscosity_pa_s(k)?;
            Some(
                scene(mu, o)
                    .map(|s| (mu, s))
                    .map_err(|e| ConcreteError::Case(CaseError::from(e))),
            )
        }
        4 | 5 => Some(concrete_scene(k, o).map(|s| (Real::NAN, s))),
        _ => None,
    }
}

/// Benchmark scenes 4 and 5 (see the module doc).
fn concrete_scene(k: u8, o: Overrides) -> Result<SceneSpec, ConcreteError> {
    use crate::concrete::{ConcreteCase, MixBook, TestSpec};
    let mix = MixBook::shipped()
        .get("series2")
        .expect("the shipped mixes have series2");
    let mut test = TestSpec::preset(if k == 4 { "jsce" } else { "lbox" }).expect("shipped preset");
    match &mut test {
        TestSpec::Vfunnel(v) => {
            if let Some(t) = o.end_time_s {
                v.end_time_s = t;
            }
        }
        TestSpec::Lbox(l) => {
            l.bars.columns = Some(2);
            l.bars.gap_m = None;
            l.end_time_s = o.end_time_s.unwrap_or(3.0);
        }
        TestSpec::Slump(_) => unreachable!("bench scenes 4 and 5 are the V-funnel and L-box"),
    }
    let mut case = ConcreteCase::new(test, mix, true, o.dx_m.unwrap_or(0.01));
    if let Some(h) = o.h_over_dx {
        case.h_over_dx = h;
    }
    case.viscosity_preconditioner = o.viscosity_preconditioner;
    case.density_clamp = o.density_clamp;
    case.scene()
}

/// The viscosity of scene `k` (1, 2, 3), Pa s.
pub fn viscosity_pa_s(k: u8) -> Option<Real> {
    match k {
        1 => Some(460.0),
        2 => Some(4600.0),
        3 => Some(1e-3),
        _ => None,
    }
}

/// Overrides of the scene's values.
#[derive(Clone, Copy, Debug, Default)]
pub struct Overrides {
    pub h_over_dx: Option<Real>,
    pub end_time_s: Option<Real>,
    pub dx_m: Option<Real>,
    pub viscosity_preconditioner: Option<crate::scene::schema::ViscosityPreconditionerKind>,
    /// `[solver] density_clamp` (default: the solver's, true), to time the rule of stops 20-24
    /// in the same run.
    pub density_clamp: Option<bool>,
}

/// The dam break with viscosity `mu` (Pa s) and the overrides; one output at the end.
pub fn scene(mu: Real, o: Overrides) -> Result<SceneSpec, SceneError> {
    let mut spec = scene::parse_str(DAM_BREAK, "studies/scenes/dam_break.toml (embedded)")?;
    spec.rheology = RheologyConfig::Newtonian { viscosity_pa_s: mu };
    if let Some(h) = o.h_over_dx {
        spec.h_over_dx = h;
    }
    if let Some(t) = o.end_time_s {
        spec.end_time_s = t;
    }
    if let Some(dx) = o.dx_m {
        spec = spec.with_dx(dx);
        spec.validate()?;
    }
    spec.output_interval_s = spec.end_time_s - spec.start_time_s;
    spec.solver.viscosity_preconditioner = o.viscosity_preconditioner;
    spec.solver.density_clamp = o.density_clamp;
    Ok(spec)
}

/// The median (NaN of none).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The CPU's model name (/proc/cpuinfo), or "unknown".
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// One scene's runs: the last run's curves and every run's wall time, s.
pub struct Figures {
    pub scene: u8,
    pub viscosity_pa_s: Real,
    pub spec: SceneSpec,
    pub last: Curves,
    pub walls_s: Vec<f64>,
}

/// Runs `spec` `runs` times (at least once).
pub fn run(scene: u8, mu: Real, spec: SceneSpec, runs: usize) -> Result<Figures, CaseError> {
    let mut walls = Vec::new();
    let mut last = None;
    for _ in 0..runs.max(1) {
        let c = case::simulate(&spec, Hooks::default())?;
        walls.push(c.wall_s);
        last = Some(c);
    }
    Ok(Figures {
        scene,
        viscosity_pa_s: mu,
        spec,
        last: last.expect("at least one run"),
        walls_s: walls,
    })
}

/// The table's first line, `runs` runs per scene.
pub fn preamble(runs: usize) -> String {
    let (version, commit) = crate::output::version();
    format!(
        "calib {version} ({commit}) bench: {} threads, {} logical cpus, {}; {} runs per scene, median reported",
        rayon::current_num_threads(),
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        cpu_model(),
        runs
    )
}

/// The table's column heads.
pub fn header() -> String {
    format!(
        "{:<28} {:>8} {:>8} {:>6} {:>9} {:>6} {:>6} {:>6} {:>12} {:>9} {:>10}",
        "scene",
        "fluid",
        "bound.",
        "steps",
        "mean dt",
        "p it",
        "d it",
        "v it",
        "part-steps/s",
        "wall s",
        "wall/sim s"
    )
}

impl Figures {
    /// Simulated time to the stop (the V-funnel stops once it has emptied), s.
    fn simulated_s(&self) -> f64 {
        let end = self
            .last
            .samples
            .last()
            .map_or(self.spec.end_time_s, |s| s.time);
        end - self.spec.start_time_s
    }

    /// The scene's row, its stage times and (with `json`) its JSON object, one per line.
    pub fn lines(&self, json: bool) -> Vec<String> {
        let c = &self.last;
        let (k, mu) = (self.scene, self.viscosity_pa_s);
        let sim = self.simulated_s();
        let wall = median(self.walls_s.clone());
        let st = c.counters.steps.max(1) as f64;
        let h = self.spec.h_over_dx;
        let name = match k {
            4 => format!("(4) V-funnel s2, h/dx {h}"),
            5 => format!("(5) L-box s2 2 col, h/dx {h}"),
            _ => format!("({k}) mu {mu} Pa s, h/dx {h}"),
        };
        let mut out = vec![format!(
            "{:<28} {:>8} {:>8} {:>6} {:>9.2e} {:>6.1} {:>6.1} {:>6.1} {:>12.3e} {:>9.2} {:>10.2}",
            name,
            c.fluid_particles,
            c.boundary_particles,
            c.counters.steps,
            sim / st,
            c.counters.pressure_iterations as f64 / st,
            c.counters.divergence_iterations as f64 / st,
            c.counters.viscosity_iterations as f64 / st,
            c.counters.particle_steps as f64 / wall,
            wall,
            wall / sim
        )];
        let stages: Vec<String> = c
            .counters
            .stages()
            .iter()
            .map(|(n, t)| format!("{n} {t:.2}s"))
            .collect();
        out.push(format!(
            "    stages (last run): {}; runs: {:?}",
            stages.join(", "),
            self.walls_s
                .iter()
                .map(|w| format!("{w:.2}"))
                .collect::<Vec<_>>()
        ));
        if json {
            let front = c.samples.last().and_then(|s| s.probes.first().copied());
            out.push(
                serde_json::json!({"scene": k, "viscosity_pa_s": mu, "h_over_dx": self.spec.h_over_dx, "fluid_particles": c.fluid_particles,
                  "boundary_particles": c.boundary_particles, "steps": c.counters.steps, "mean_dt_s": sim / st,
                  "wall_s_median": wall, "wall_s_runs": self.walls_s, "wall_s_per_sim_s": wall / sim, "front_x_m": front,
                  "particle_steps_per_s": c.counters.particle_steps as f64 / wall})
                .to_string(),
            );
        }
        out
    }
}
