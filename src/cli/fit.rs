//! `calib fit DATA.csv [--mix NAME] [--fidelity coarse|paper] [--method nelder-mead|pso]
//! [--bounds a=LO:HI,b=LO:HI] [--out DIR]`: fits the restraint's a and b to a V-funnel curve.
//! With `--generate`, writes DATA.csv from a simulation instead (the shipped recovery data).

use super::Failure;
use crate::calibrate::data::GenerateJob;
use crate::calibrate::{self, Bounds, Fidelity, FitJob, Method, Series};
use crate::concrete::MixBook;
use anyhow::Context;
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum FidelityArg {
    /// dx = 0.015 m (default).
    Coarse,
    /// dx = 0.01 m, the paper's resolution.
    Paper,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum MethodArg {
    /// d_sigma = gamma_f b - gamma_f^2 a on coarse simulations, then space-mapped to the fit's
    /// spacing (default).
    Multilevel,
    NelderMead,
    Pso,
}

#[derive(Args, Debug)]
pub struct FitArgs {
    /// The data file: time_s,mass_kg (with `#` comment lines), or a WebPlotDigitizer export.
    pub data: PathBuf,
    /// Mix name in the mixes file (default: `# mix:` in the data file's header).
    #[arg(long)]
    pub mix: Option<String>,
    /// Mixes file (default: the shipped data/mixes.toml).
    #[arg(long)]
    pub mixes: Option<PathBuf>,
    /// Resolution of the simulations (default: the data file's `# dx_m`, else the paper's
    /// 10 mm).
    #[arg(long, value_enum)]
    pub fidelity: Option<FidelityArg>,
    /// Particle spacing, m (overrides the fidelity's and the data's).
    #[arg(long)]
    pub dx: Option<f64>,
    /// Optimiser.
    #[arg(long, value_enum, default_value = "multilevel")]
    pub method: MethodArg,
    /// Multilevel: the coarse level's spacing, m (at or above the fit's spacing: one level).
    #[arg(long, default_value_t = 0.02)]
    pub coarse_dx: f64,
    /// Multilevel: the start (and, unless the data tell, held) vertex b / (2 a gamma_f) of
    /// Eq. 12's parabola (> 0.5).
    #[arg(long, default_value_t = 1.0)]
    pub vertex: f64,
    /// Multilevel: adopt the vertex the coarse profile prefers (default: report it, hold
    /// --vertex).
    #[arg(long)]
    pub fit_vertex: bool,
    /// Multilevel: the coarse grid's number of d_sigma points (>= 3).
    #[arg(long, default_value_t = 7)]
    pub grid: usize,
    /// Multilevel: the most simulations at the fit's spacing.
    #[arg(long, default_value_t = 5)]
    pub max_fine: usize,
    /// Bounds of a and b, Pa.
    #[arg(long, default_value = "a=0:3000,b=0:3000")]
    pub bounds: String,
    /// Start a=A,b=B, Pa (default: the centre of the bounds).
    #[arg(long)]
    pub start: Option<String>,
    /// Iteration cap of the optimiser.
    #[arg(long, default_value_t = 20)]
    pub max_iters: u64,
    /// Nelder-Mead: stop when the simplex costs' standard deviation is below this, kg.
    #[arg(long, default_value_t = 0.01)]
    pub tolerance: f64,
    /// PSO: swarm size.
    #[arg(long, default_value_t = 8)]
    pub particles: usize,
    /// PSO: random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Simulated time after the opening, s (default: the data's last time + 0.2 s; with
    /// --generate, the geometry preset's).
    #[arg(long)]
    pub end_time: Option<f64>,
    /// Output folder (default: results/fit-NAME, NAME the data file's stem).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Simulation cache folder.
    #[arg(long, default_value = "results/cache")]
    pub cache: PathBuf,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Write DATA from a simulation (restraint on) instead of fitting it; refuses to overwrite.
    #[arg(long)]
    pub generate: bool,
    /// --generate: a, Pa (default: the mix's Table 2 value).
    #[arg(long)]
    pub a: Option<f64>,
    /// --generate: b, Pa (default: the mix's Table 2 value).
    #[arg(long)]
    pub b: Option<f64>,
    /// --generate: weighing interval, s.
    #[arg(long, default_value_t = 0.5)]
    pub sample: f64,
}

fn bad(m: impl Into<String>) -> anyhow::Error {
    Failure::BadInput(m.into()).into()
}

fn parse_start(s: &str) -> anyhow::Result<[f64; 2]> {
    let mut out = [f64::NAN; 2];
    for part in s.split(',') {
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| bad(format!("--start {s}: expected a=A,b=B (Pa)")))?;
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| bad(format!("--start {s}: \"{v}\" is not a number")))?;
        match k.trim() {
            "a" => out[0] = v,
            "b" => out[1] = v,
            _ => return Err(bad(format!("--start {s}: expected a=A,b=B (Pa)"))),
        }
    }
    if !out.iter().all(|x| x.is_finite()) {
        return Err(bad(format!("--start {s}: expected both a=A and b=B")));
    }
    Ok(out)
}

pub fn run(a: FitArgs) -> anyhow::Result<ExitCode> {
    let book = match &a.mixes {
        Some(p) => MixBook::load(p).map_err(|e| bad(e.to_string()))?,
        None => MixBook::shipped(),
    };
    let named = a.fidelity.map(|f| match f {
        FidelityArg::Coarse => Fidelity::Coarse,
        FidelityArg::Paper => Fidelity::Paper,
    });
    if let Some(dx) = a.dx {
        if !(dx.is_finite() && dx > 0.0) {
            return Err(bad(format!("--dx {dx}: expected a finite value > 0 (m)")));
        }
    }
    if a.generate {
        let fidelity = named.unwrap_or(Fidelity::Paper);
        return generate(&a, &book, a.dx.unwrap_or(fidelity.dx_m()), fidelity);
    }
    let data = Series::load(&a.data).map_err(|e| bad(e.to_string()))?;
    // the spacing: --dx, else --fidelity, else the data's own, else the paper's
    let data_dx = data.dx_m().map_err(|e| bad(e.to_string()))?;
    let (dx, dx_source) = match (a.dx, named, data_dx) {
        (Some(dx), _, _) => (dx, "--dx".to_string()),
        (None, Some(f), _) => (f.dx_m(), format!("--fidelity {}", f.name())),
        (None, None, Some(dx)) => (
            dx,
            format!(
                "the data's own spacing (`# dx_m: {dx}`, {}:{})",
                a.data.display(),
                data.header_line.get("dx_m").copied().unwrap_or(0)
            ),
        ),
        (None, None, None) => (
            Fidelity::Paper.dx_m(),
            "the paper's 10 mm (the data file does not say its spacing)".to_string(),
        ),
    };
    let fidelity = named.unwrap_or(if (dx - Fidelity::Paper.dx_m()).abs() < 1e-12 {
        Fidelity::Paper
    } else if (dx - Fidelity::Test.dx_m()).abs() < 1e-12 {
        Fidelity::Test
    } else {
        Fidelity::Coarse
    });
    for w in &data.warnings {
        eprintln!("warning: {w}");
    }
    let mix_name = match (&a.mix, data.mix()) {
        (Some(m), _) => m.clone(),
        (None, Some(m)) => m.to_string(),
        (None, None) => {
            return Err(bad(format!(
                "{}: no `# mix: NAME` line in the header: give --mix NAME",
                a.data.display()
            )))
        }
    };
    let mix = book.get(&mix_name).map_err(|e| match &a.mix {
        Some(_) => bad(format!("--mix {mix_name}: {e}")),
        // the name came from the data file: say where
        None => bad(format!(
            "{}:{}: `# mix: {mix_name}`: {e}",
            a.data.display(),
            data.header_line.get("mix").copied().unwrap_or(0)
        )),
    })?;
    let bounds = Bounds::parse(&a.bounds).map_err(|e| bad(format!("--bounds: {e}")))?;
    let mut job = FitJob::new(data, mix, a.cache.clone());
    if let Some(note) = job.check_fill().map_err(|e| bad(e.to_string()))? {
        eprintln!("warning: {note}");
    }
    job.fidelity = fidelity;
    job.dx_m = dx;
    job.dx_source = dx_source;
    job.end_time_s = a.end_time;
    job.multilevel.coarse_dx_m = a.coarse_dx;
    job.multilevel.vertex = a.vertex;
    job.multilevel.fit_vertex = a.fit_vertex;
    job.multilevel.grid_points = a.grid;
    job.multilevel.max_fine_simulations = a.max_fine;
    if !(a.coarse_dx.is_finite() && a.coarse_dx > 0.0) {
        return Err(bad(format!(
            "--coarse-dx {}: expected a finite value > 0 (m)",
            a.coarse_dx
        )));
    }
    if !(a.vertex.is_finite() && a.vertex > 0.5) {
        return Err(bad(format!(
            "--vertex {}: expected a finite value > 0.5 (b / (2 a gamma_f))",
            a.vertex
        )));
    }
    if a.grid < 3 || a.max_fine < 1 {
        return Err(bad(format!(
            "--grid {} / --max-fine {}: expected at least 3 / 1",
            a.grid, a.max_fine
        )));
    }
    job.method = match a.method {
        MethodArg::Multilevel => Method::Multilevel,
        MethodArg::NelderMead => Method::NelderMead,
        MethodArg::Pso => Method::Pso,
    };
    job.bounds = bounds;
    job.start_pa = a.start.as_deref().map(parse_start).transpose()?;
    job.max_iters = a.max_iters;
    job.cost_tolerance_kg = a.tolerance;
    job.particles = a.particles.max(2);
    job.seed = a.seed;
    let name = a
        .data
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "data".into());
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("fit-{name}")));

    // fail before the first simulation, not after the last one
    for (flag, dir) in [("--out", &out), ("--cache", &a.cache)] {
        crate::output::check_writable(dir).map_err(|m| bad(format!("{flag} {m}")))?;
    }
    let pb = super::progress(super::Bar::Spinner, 0, a.quiet);
    let lines = !a.quiet && pb.is_hidden();
    let pb2 = pb.clone();
    let t0 = Instant::now();
    if !a.quiet {
        eprintln!(
            "fit {name}: dx = {} mm from {}",
            1e3 * job.dx_m,
            job.dx_source
        );
    }
    let (report, curves) = calibrate::fit(&job, move |p| {
        let msg = format!(
            "{}: {} simulations, best d_sigma {:.1} Pa (a = {:.1} Pa, b = {:.1} Pa), RMS {:.4} kg",
            p.level, p.simulations, p.best_d_sigma_pa, p.best_pa[0], p.best_pa[1], p.best_cost_kg
        );
        if lines {
            eprintln!("{msg}");
        } else {
            pb2.set_message(msg);
        }
    })
    .map_err(|e| match e {
        calibrate::FitError::Data(_) | calibrate::FitError::BadJob(_) => bad(e.to_string()),
        calibrate::FitError::Case(crate::concrete::ConcreteError::Geometry(_))
        | calibrate::FitError::Case(crate::concrete::ConcreteError::Case(
            crate::case::CaseError::Scene(_),
        )) => bad(e.to_string()),
        e => anyhow::Error::new(e),
    })?;
    pb.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    calibrate::output::write(&out, &report, &curves)
        .with_context(|| format!("writing {}", out.display()))?;
    if !a.quiet {
        eprintln!(
            "fit {}: a = {:.1} Pa, b = {:.1} Pa, RMS {:.4} kg; {} iterations, {} evaluations, \
             {} simulations run ({} from the cache), {:.1} s wall ({})",
            name,
            report.a_pa,
            report.b_pa,
            report.cost_kg,
            report.iterations,
            report.evaluations,
            report.simulations_run,
            report.simulations_cached,
            wall,
            report.termination
        );
        if let Some(m) = &report.multilevel {
            eprintln!("{}", m.verdict);
            for l in &m.levels {
                eprintln!(
                    "  {}: {} points, {} simulations run, d_sigma {:.1} Pa, RMS {:.4} kg",
                    l.name,
                    l.points.len(),
                    l.simulations_run,
                    l.d_sigma_pa,
                    l.cost_kg
                );
            }
            eprintln!(
                "  residual sd {:.4} kg; slope from {}",
                m.residual_sd_kg, m.slope_from
            );
        }
        match (&report.uncertainty, &report.uncertainty_error) {
            (Some(u), _) => {
                eprintln!("{}", u.verdict);
                eprintln!(
                    "residual sd {:.4} kg, set by {} (the simulation's jitter: {})",
                    u.residual_sd_kg,
                    u.residual_sd_from,
                    u.jitter_sd_kg
                        .map_or_else(|| "not measured".into(), |j| format!("{j:.4} kg"))
                );
            }
            (None, Some(m)) => eprintln!("no uncertainty: {m}"),
            _ => {}
        }
        eprintln!("-> {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `--generate`: simulates the mix with the restraint on and writes DATA (0.5 s weighings).
fn generate(a: &FitArgs, book: &MixBook, dx: f64, fidelity: Fidelity) -> anyhow::Result<ExitCode> {
    if a.data.exists() {
        return Err(bad(format!(
            "{}: exists; --generate does not overwrite a data file (remove it first)",
            a.data.display()
        )));
    }
    if !(a.sample.is_finite() && a.sample > 0.0) {
        return Err(bad(format!(
            "--sample {}: expected a value > 0 (s)",
            a.sample
        )));
    }
    let name = a.mix.as_deref().unwrap_or("series2");
    let mut mix = book.get(name).map_err(|e| bad(e.to_string()))?;
    let table = (mix.mix.restraint.a_pa, mix.mix.restraint.b_pa);
    mix.mix.restraint.a_pa = a.a.unwrap_or(table.0);
    mix.mix.restraint.b_pa = a.b.unwrap_or(table.1);
    let job = GenerateJob {
        path: a.data.clone(),
        mix,
        table_pa: table,
        dx_m: dx,
        fidelity: if a.dx.is_some() {
            "custom fidelity, --dx".into()
        } else {
            format!("{} fidelity", fidelity.name())
        },
        end_time_s: a.end_time,
        sample_s: a.sample,
        command: format!(
            "calib {}",
            std::env::args().skip(1).collect::<Vec<_>>().join(" ")
        ),
        cache: a.cache.clone(),
    };
    job.case().scene().map_err(|e| bad(e.to_string()))?;
    let t0 = Instant::now();
    calibrate::data::generate(&job)?;
    if !a.quiet {
        eprintln!(
            "wrote {} ({:.1} s wall)",
            a.data.display(),
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(ExitCode::SUCCESS)
}
