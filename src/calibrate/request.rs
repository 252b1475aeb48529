//! A fit (or `--generate`) as a person asks for it: plain values that [`FitRequest::job`] and
//! [`FitRequest::generate_job`] check and resolve (the spacing and its source, the mix, the
//! output folder) into the typed jobs. `calib fit` fills it from its arguments.

use super::data::GenerateJob;
use super::{Bounds, Fidelity, FitJob, Method, Series};
use crate::check;
use crate::concrete::MixBook;
use crate::sph::Real;
use std::path::PathBuf;

/// What the options of `calib fit` say; `None` is the default of each.
#[derive(Clone, Debug)]
pub struct FitRequest {
    /// The data file (with `generate`, the file to write).
    pub data: PathBuf,
    /// Mix name (default: the data's `# mix:`; with `generate`, series2).
    pub mix: Option<String>,
    /// Mixes file (default: the shipped data/mixes.toml).
    pub mixes: Option<PathBuf>,
    /// A named resolution (default: the data's `# dx_m`, else the paper's).
    pub fidelity: Option<Fidelity>,
    /// Particle spacing, m (overrides the fidelity's and the data's).
    pub dx_m: Option<Real>,
    pub method: Method,
    /// Multilevel: the coarse level's spacing, m.
    pub coarse_dx_m: Real,
    /// Multilevel: the start (and held) vertex b / (2 a gamma_f).
    pub vertex: Real,
    pub fit_vertex: bool,
    /// Multilevel: the coarse grid's number of points and the most fine simulations.
    pub grid: usize,
    pub max_fine: usize,
    /// `a=LO:HI,b=LO:HI`, Pa.
    pub bounds: String,
    /// `a=A,b=B`, Pa (default: the centre of the bounds).
    pub start: Option<String>,
    pub max_iters: u64,
    pub tolerance_kg: Real,
    pub particles: usize,
    pub seed: u64,
    /// Simulated time after the opening, s.
    pub end_time_s: Option<Real>,
    /// Output folder (default results/fit-NAME).
    pub out: Option<PathBuf>,
    pub cache: PathBuf,
    /// `--generate`: a and b, Pa (default: the mix's Table 2 values), the weighing interval, s,
    /// and the command line for the header.
    pub a_pa: Option<Real>,
    pub b_pa: Option<Real>,
    pub sample_s: Real,
    pub command: String,
}

/// A request that does not describe a fit; the message says which option or line is at fault.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct RequestError(pub String);

fn bad(m: impl Into<String>) -> RequestError {
    RequestError(m.into())
}

/// A fit's job with its name (the data file's stem) and output folder.
pub struct ResolvedFit {
    pub job: FitJob,
    pub name: String,
    pub out: PathBuf,
}

/// "a=A,b=B" -> [A, B], Pa.
pub fn parse_start(s: &str) -> Result<[Real; 2], RequestError> {
    let mut out = [Real::NAN; 2];
    for part in s.split(',') {
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| bad(format!("--start {s}: expected a=A,b=B (Pa)")))?;
        let v: Real = v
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

/// A range check of an option, in the option's words.
fn option(r: Result<Real, check::BadValue>, unit: &str) -> Result<Real, RequestError> {
    r.map_err(|e| bad(e.option().unit(unit).to_string()))
}

impl FitRequest {
    fn book(&self) -> Result<MixBook, RequestError> {
        match &self.mixes {
            Some(p) => MixBook::load(p).map_err(|e| bad(e.to_string())),
            None => Ok(MixBook::shipped()),
        }
    }

    /// `--dx`, checked.
    fn checked_dx(&self) -> Result<Option<Real>, RequestError> {
        self.dx_m
            .map(|dx| option(check::positive("--dx", dx), "m"))
            .transpose()
    }

    /// The spacing: `--dx`, else `--fidelity`, else the data's own, else the paper's; with
    /// where it came from, and the fidelity it names.
    fn spacing(&self, data: &Series) -> Result<(Real, String, Fidelity), RequestError> {
        let data_dx = data.dx_m().map_err(|e| bad(e.to_string()))?;
        let (dx, source) = match (self.dx_m, self.fidelity, data_dx) {
            (Some(dx), _, _) => (dx, "--dx".to_string()),
            (None, Some(f), _) => (f.dx_m(), format!("--fidelity {}", f.name())),
            (None, None, Some(dx)) => (
                dx,
                format!(
                    "the data's own spacing (`# dx_m: {dx}`, {}:{})",
                    self.data.display(),
                    data.header_line.get("dx_m").copied().unwrap_or(0)
                ),
            ),
            (None, None, None) => (
                Fidelity::Paper.dx_m(),
                "the paper's 10 mm (the data file does not say its spacing)".to_string(),
            ),
        };
        let fidelity = self
            .fidelity
            .unwrap_or(if (dx - Fidelity::Paper.dx_m()).abs() < 1e-12 {
                Fidelity::Paper
            } else if (dx - Fidelity::Test.dx_m()).abs() < 1e-12 {
                Fidelity::Test
            } else {
                Fidelity::Coarse
            });
        Ok((dx, source, fidelity))
    }

    /// The mix: `--mix`, else the data's `# mix:` line (an error names that line).
    fn mix(
        &self,
        book: &MixBook,
        data: &Series,
    ) -> Result<crate::concrete::NamedMix, RequestError> {
        let mix_name = match (&self.mix, data.mix()) {
            (Some(m), _) => m.clone(),
            (None, Some(m)) => m.to_string(),
            (None, None) => {
                return Err(bad(format!(
                    "{}: no `# mix: NAME` line in the header: give --mix NAME",
                    self.data.display()
                )))
            }
        };
        book.get(&mix_name).map_err(|e| match &self.mix {
            Some(_) => bad(format!("--mix {mix_name}: {e}")),
            // the name came from the data file: say where
            None => bad(format!(
                "{}:{}: `# mix: {mix_name}`: {e}",
                self.data.display(),
                data.header_line.get("mix").copied().unwrap_or(0)
            )),
        })
    }

    /// The fit's job, every option checked and the output folders found writable before the
    /// first simulation; `warn` hears the data's warnings as they come.
    pub fn job(&self, warn: &mut dyn FnMut(&str)) -> Result<ResolvedFit, RequestError> {
        let book = self.book()?;
        self.checked_dx()?;
        let data = Series::load(&self.data).map_err(|e| bad(e.to_string()))?;
        let (dx, dx_source, fidelity) = self.spacing(&data)?;
        for w in &data.warnings {
            warn(w);
        }
        let mix = self.mix(&book, &data)?;
        let bounds = Bounds::parse(&self.bounds).map_err(|e| bad(format!("--bounds: {e}")))?;
        let mut job = FitJob::new(data, mix, self.cache.clone());
        if let Some(note) = job.check_fill().map_err(|e| bad(e.to_string()))? {
            warn(&note);
        }
        job.fidelity = fidelity;
        job.dx_m = dx;
        job.dx_source = dx_source;
        job.end_time_s = self.end_time_s;
        self.multilevel(&mut job)?;
        job.method = self.method;
        job.bounds = bounds;
        job.start_pa = self.start.as_deref().map(parse_start).transpose()?;
        job.max_iters = self.max_iters;
        job.cost_tolerance_kg = self.tolerance_kg;
        job.particles = self.particles.max(2);
        job.seed = self.seed;
        let name = self
            .data
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "data".into());
        let out = self
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("results").join(format!("fit-{name}")));
        // fail before the first simulation, not after the last one
        for (flag, dir) in [("--out", &out), ("--cache", &self.cache)] {
            crate::output::check_writable(dir).map_err(|m| bad(format!("{flag} {m}")))?;
        }
        Ok(ResolvedFit { job, name, out })
    }

    /// The multilevel options onto `job`, checked.
    fn multilevel(&self, job: &mut FitJob) -> Result<(), RequestError> {
        job.multilevel.coarse_dx_m = self.coarse_dx_m;
        job.multilevel.vertex = self.vertex;
        job.multilevel.fit_vertex = self.fit_vertex;
        job.multilevel.grid_points = self.grid;
        job.multilevel.max_fine_simulations = self.max_fine;
        option(check::positive("--coarse-dx", self.coarse_dx_m), "m")?;
        option(
            check::greater_than("--vertex", self.vertex, 0.5),
            "b / (2 a gamma_f)",
        )?;
        if self.grid < 3 || self.max_fine < 1 {
            return Err(bad(format!(
                "--grid {} / --max-fine {}: expected at least 3 / 1",
                self.grid, self.max_fine
            )));
        }
        Ok(())
    }

    /// `--generate`'s job: the mix (with `--a`, `--b`) simulated with the restraint on into
    /// the data file, which must not exist yet; its case's scene built once.
    pub fn generate_job(&self) -> Result<GenerateJob, RequestError> {
        let book = self.book()?;
        self.checked_dx()?;
        let fidelity = self.fidelity.unwrap_or(Fidelity::Paper);
        let dx = self.dx_m.unwrap_or(fidelity.dx_m());
        if self.data.exists() {
            return Err(bad(format!(
                "{}: exists; --generate does not overwrite a data file (remove it first)",
                self.data.display()
            )));
        }
        check::positive("--sample", self.sample_s)
            .map_err(|e| bad(e.option().expecting("a value > 0 (s)").to_string()))?;
        let name = self.mix.as_deref().unwrap_or("series2");
        let mut mix = book.get(name).map_err(|e| bad(e.to_string()))?;
        let table = (mix.mix.restraint.a_pa, mix.mix.restraint.b_pa);
        mix.mix.restraint.a_pa = self.a_pa.unwrap_or(table.0);
        mix.mix.restraint.b_pa = self.b_pa.unwrap_or(table.1);
        let job = GenerateJob {
            path: self.data.clone(),
            mix,
            table_pa: table,
            dx_m: dx,
            fidelity: if self.dx_m.is_some() {
                "custom fidelity, --dx".into()
            } else {
                format!("{} fidelity", fidelity.name())
            },
            end_time_s: self.end_time_s,
            sample_s: self.sample_s,
            command: self.command.clone(),
            cache: self.cache.clone(),
        };
        job.case().scene().map_err(|e| bad(e.to_string()))?;
        Ok(job)
    }
}
