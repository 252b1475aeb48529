//! Measured (or generated) V-funnel mass-time curves: the CSV reader and its checks.
//!
//! Accepted: `time_s,mass_kg` with a header line, calib's own `time [s],outflow mass [kg]`
//! (`outflow_0.5s.csv` of `calib sim vfunnel`), or the two-column, header-less CSV that
//! WebPlotDigitizer exports. Lines starting with `#` are comments; `# key: value` comments are
//! provenance kept in [`Series::header`] (`# mix: series2` names the mix to fit).

use super::cache::{Run, SimCache};
use super::FitError;
use crate::check;
use crate::concrete::{ConcreteCase, NamedMix, Outcome, TestSpec, TimeCurve};
use crate::sph::Real;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A decrease in mass up to this fraction of the largest mass so far is scale noise (a
/// warning); a larger one is an error (mass out of a funnel cannot fall).
pub const NOISE_FRACTION: Real = 0.05;

/// A curve whose largest mass exceeds the funnel's fill mass by more than this fraction cannot
/// come from that funnel (an error; issue 12).
pub const FILL_EXCESS_FRACTION: Real = 0.05;

/// A bad data file: the file, the line (1-based, 0 = the whole file) and what was expected.
#[derive(Debug, thiserror::Error)]
#[error("{}{}: {message}", file.display(), if *line > 0 { format!(":{line}") } else { String::new() })]
pub struct DataError {
    pub file: PathBuf,
    pub line: usize,
    pub message: String,
}

/// A mass-time curve.
#[derive(Clone, Debug)]
pub struct Series {
    pub path: PathBuf,
    /// Mass out of the funnel, kg (finite, >= 0), at each time since the gate opened, s
    /// (strictly increasing).
    pub mass: TimeCurve,
    /// The file's line (1-based) of each point.
    pub line: Vec<usize>,
    /// `# key: value` comment lines, keys lower-cased.
    pub header: BTreeMap<String, String>,
    /// The line (1-based) of each header key.
    pub header_line: BTreeMap<String, usize>,
    /// Non-fatal findings (small mass decreases), each naming the line.
    pub warnings: Vec<String>,
    /// blake3 hex of the file's bytes.
    pub hash: String,
}

impl Series {
    /// The mix named in the header (`# mix: NAME`), if any.
    pub fn mix(&self) -> Option<&str> {
        self.header.get("mix").map(String::as_str)
    }

    /// The fill mass the file says it assumes (`# fill_mass_kg: M`, written by
    /// `calib fit --generate`), if any; an unreadable value is an error naming the line.
    pub fn fill_mass_kg(&self) -> Result<Option<Real>, DataError> {
        self.positive_header("fill_mass_kg", "a finite mass > 0 (kg)")
    }

    /// The particle spacing the file says it was made at (`# dx_m: DX`, written by
    /// `calib fit --generate`), if any; an unreadable value is an error naming the line.
    pub fn dx_m(&self) -> Result<Option<Real>, DataError> {
        self.positive_header("dx_m", "a finite spacing > 0 (m)")
    }

    /// The header value of `key` as a number > 0, if there is one (`expected` says what it
    /// is in the error, which names the line).
    fn positive_header(&self, key: &str, expected: &str) -> Result<Option<Real>, DataError> {
        let Some(v) = self.header.get(key) else {
            return Ok(None);
        };
        let line = self.header_line.get(key).copied().unwrap_or(0);
        check::positive_text(&format!("# {key}"), v)
            .map(Some)
            .map_err(|e| self.err(line, e.expecting(expected).to_string()))
    }

    /// Checks the curve against the fill mass of the funnel it is fitted with: a mass more
    /// than [`FILL_EXCESS_FRACTION`] above it is an error naming the line.
    pub fn check_fill(&self, fill_kg: Real) -> Result<(), DataError> {
        let limit = (1.0 + FILL_EXCESS_FRACTION) * fill_kg;
        if let Some(k) = self.mass.value.iter().position(|&m| m > limit) {
            return Err(DataError {
                file: self.path.clone(),
                line: self.line[k],
                message: format!(
                    "mass {} kg: more than the funnel holds (its fill is {fill_kg:.3} kg; at most \
                     {:.0} % over it is accepted as scale error): expected the outflow mass in kg \
                     of a V-funnel filled as the geometry says",
                    self.mass.value[k],
                    100.0 * FILL_EXCESS_FRACTION
                ),
            });
        }
        Ok(())
    }

    /// Reads and checks a data file.
    pub fn load(path: &Path) -> Result<Series, DataError> {
        let bytes = std::fs::read(path).map_err(|e| DataError {
            file: path.to_path_buf(),
            line: 0,
            message: format!("cannot read the data file: {e}"),
        })?;
        let text = String::from_utf8(bytes.clone()).map_err(|_| DataError {
            file: path.to_path_buf(),
            line: 0,
            message: "not UTF-8 text: expected a CSV of time_s,mass_kg".into(),
        })?;
        let mut s = Series::parse(&text, path)?;
        s.hash = blake3::hash(&bytes).to_hex().to_string();
        Ok(s)
    }

    /// Parses CSV text (`path` for messages).
    pub fn parse(text: &str, path: &Path) -> Result<Series, DataError> {
        let mut s = Series {
            path: path.to_path_buf(),
            mass: TimeCurve::default(),
            line: vec![],
            header: BTreeMap::new(),
            header_line: BTreeMap::new(),
            warnings: vec![],
            hash: blake3::hash(text.as_bytes()).to_hex().to_string(),
        };
        let mut seen_row = false;
        let mut max_mass: Real = 0.0;
        for (i, raw) in text.lines().enumerate() {
            let n = i + 1;
            let line = raw.trim().trim_start_matches('\u{feff}');
            if line.is_empty() {
                continue;
            }
            if let Some(c) = line.strip_prefix('#') {
                s.header_comment(c, n);
                continue;
            }
            let Some((t, m)) = s.row(line, n, &mut seen_row)? else {
                continue;
            };
            s.check_point(t, m, n, max_mass)?;
            max_mass = max_mass.max(m);
            s.mass.time_s.push(t);
            s.mass.value.push(m);
            s.line.push(n);
        }
        if s.mass.time_s.len() < 3 {
            return Err(s.err(
                0,
                format!(
                    "{} data points: expected at least 3 lines of time_s,mass_kg",
                    s.mass.time_s.len()
                ),
            ));
        }
        Ok(s)
    }

    /// An error at line `line` (0: the whole file).
    fn err(&self, line: usize, message: String) -> DataError {
        DataError {
            file: self.path.clone(),
            line,
            message,
        }
    }

    /// A comment line `# key: value` (line `n`, without the `#`) into the header; other
    /// comments are ignored.
    fn header_comment(&mut self, c: &str, n: usize) {
        if let Some((k, v)) = c.split_once(':') {
            let k = k.trim().to_lowercase();
            if !k.is_empty() && !k.contains(' ') {
                self.header_line.insert(k.clone(), n);
                self.header.insert(k, v.trim().to_string());
            }
        }
    }

    /// Data line `n`'s time and mass; None for a header line (time_s,mass_kg) before the
    /// first row. `seen_row` is set once a row or the header has been read.
    fn row(
        &self,
        line: &str,
        n: usize,
        seen_row: &mut bool,
    ) -> Result<Option<(Real, Real)>, DataError> {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 2 {
            return Err(self.err(
                n,
                format!("{} fields: expected two, time_s,mass_kg", fields.len()),
            ));
        }
        let parsed = (fields[0].parse::<Real>(), fields[1].parse::<Real>());
        let (t, m) = match parsed {
            (Ok(t), Ok(m)) => (t, m),
            _ if !*seen_row && self.mass.time_s.is_empty() && is_header(&fields) => {
                *seen_row = true;
                return Ok(None);
            }
            _ => {
                return Err(self.err(
                    n,
                    format!(
                        "\"{line}\": expected two numbers, time [s] and mass [kg] (a header \
                         line time_s,mass_kg may come first)"
                    ),
                ))
            }
        };
        *seen_row = true;
        Ok(Some((t, m)))
    }

    /// The point (`t`, `m`) of line `n` against the series so far (largest mass `max_mass`):
    /// finite, times strictly increasing, the mass falling by scale noise at most (a warning).
    fn check_point(&mut self, t: Real, m: Real, n: usize, max_mass: Real) -> Result<(), DataError> {
        let bad = |e: check::BadValue, unit: &str| self.err(n, e.unit(unit).to_string());
        check::finite("time_s", t).map_err(|e| bad(e, "s"))?;
        check::non_negative("mass_kg", m).map_err(|e| bad(e, "kg"))?;
        if let Some(&prev) = self.mass.time_s.last() {
            if !(t > prev) {
                return Err(self.err(
                    n,
                    format!("time {t} after {prev}: times must be strictly increasing"),
                ));
            }
        }
        if let Some(&prev) = self.mass.value.last() {
            if m < prev {
                let drop = prev - m;
                if drop > NOISE_FRACTION * max_mass {
                    return Err(self.err(
                        n,
                        format!(
                            "mass falls from {prev} to {m} kg, more than {:.0} % of the \
                             largest mass so far: expected a non-decreasing outflow mass",
                            100.0 * NOISE_FRACTION
                        ),
                    ));
                }
                self.warnings.push(format!(
                    "{}:{n}: mass falls from {prev} to {m} kg (scale noise?)",
                    self.path.display()
                ));
            }
        }
        Ok(())
    }
}

fn is_header(fields: &[&str]) -> bool {
    let norm = |s: &str| s.to_lowercase().replace(['"', ' '], "");
    matches!(
        (norm(fields[0]).as_str(), norm(fields[1]).as_str()),
        ("time_s", "mass_kg") | ("time[s]", "outflowmass[kg]") | ("time[s]", "mass[kg]")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(t: &str) -> Result<Series, DataError> {
        Series::parse(t, Path::new("d.csv"))
    }

    #[test]
    fn header_comments_and_webplotdigitizer() {
        let s = parse("# mix: series2\n# source: Fig. 6\ntime_s,mass_kg\n0,0\n0.5,1.0\n1,2.5\n")
            .unwrap();
        assert_eq!(s.mix(), Some("series2"));
        assert_eq!(s.mass.time_s, vec![0.0, 0.5, 1.0]);
        let w = parse("0.01, 0.1\n0.52,1.2\n1.1,2.0\n").unwrap();
        assert_eq!(w.mass.value, vec![0.1, 1.2, 2.0]);
    }

    #[test]
    fn each_rule_names_the_line() {
        let cases = [
            (
                "time_s,mass_kg\n0,0\n0.5,1\n0.5,2\n",
                4,
                "strictly increasing",
            ),
            ("time_s,mass_kg\n0,0\n0.5,-1\n1,2\n", 3, ">= 0"),
            ("time_s,mass_kg\n0,0\n0.5,nan\n1,2\n", 3, "finite"),
            ("time_s,mass_kg\n0,0\n0.5,1,3\n1,2\n", 3, "two"),
            ("time_s,mass_kg\n0,0\nx,1\n1,2\n", 3, "two numbers"),
            ("time_s,mass_kg\n0,0\n0.5,10\n1,2\n", 4, "non-decreasing"),
            ("time_s,mass_kg\n0,0\n0.5,10\n", 0, "at least 3"),
        ];
        for (text, line, needle) in cases {
            let e = parse(text).unwrap_err();
            assert_eq!(e.line, line, "{text}: {e}");
            assert!(e.to_string().contains(needle), "{e}");
        }
    }

    #[test]
    fn masses_beyond_the_fill_are_errors_naming_the_line() {
        let s = parse("# fill_mass_kg: 22.4\n0,0\n0.5,10\n1,23.0\n1.5,23.4\n").unwrap();
        assert_eq!(s.fill_mass_kg().unwrap(), Some(22.4));
        assert!(s.check_fill(22.4).is_ok()); // 23.4 kg is within 5 % of 22.4 kg (23.52)
        let e = s.check_fill(22.0).unwrap_err();
        assert_eq!(e.line, 5, "{e}");
        let absurd = parse("0,0\n0.5,1e100\n1,1e100\n").unwrap();
        assert_eq!(absurd.check_fill(22.4).unwrap_err().line, 2);
        let bad = parse("# fill_mass_kg: heavy\n0,0\n0.5,1\n1,2\n").unwrap();
        assert!(bad.fill_mass_kg().is_err());
    }

    #[test]
    fn small_decrease_is_a_warning() {
        let s = parse("0,0\n0.5,10\n1,9.8\n1.5,12\n").unwrap();
        assert_eq!(s.warnings.len(), 1);
        assert!(s.warnings[0].contains(":3:"), "{:?}", s.warnings);
    }
}

/// `calib fit --generate`: a V-funnel curve simulated with the restraint on, written as a data
/// file like the shipped ones (provenance in `#` lines, then `time_s,mass_kg`).
#[derive(Clone, Debug)]
pub struct GenerateJob {
    /// The data file to write.
    pub path: PathBuf,
    /// The mix, its restraint's a and b the generating values.
    pub mix: NamedMix,
    /// The mix's own (Table 2) a and b, Pa: the header says whether the curve used them.
    pub table_pa: (Real, Real),
    /// Particle spacing, m, and how it was chosen (e.g. "coarse fidelity").
    pub dx_m: Real,
    pub fidelity: String,
    /// Simulated time after the opening, s (default: the JSCE preset's).
    pub end_time_s: Option<Real>,
    /// Weighing interval, s (> 0).
    pub sample_s: Real,
    /// The command line, for the header.
    pub command: String,
    /// The simulation cache folder.
    pub cache: PathBuf,
}

impl GenerateJob {
    /// The simulated case: the JSCE V-funnel, restraint on.
    pub fn case(&self) -> ConcreteCase {
        let mut test = TestSpec::preset("jsce").expect("shipped preset");
        if let (TestSpec::Vfunnel(v), Some(t)) = (&mut test, self.end_time_s) {
            v.end_time_s = t;
        }
        ConcreteCase::new(test, self.mix.clone(), true, self.dx_m)
    }
}

/// Simulates `job`'s case (through the cache) and writes its data file atomically: the outflow
/// mass every `sample_s` from the opening to the first weighing at or after the run's end.
pub fn generate(job: &GenerateJob) -> Result<Outcome, FitError> {
    let case = job.case();
    let run = SimCache::new(&job.cache).get_or_run(&case, || {
        case.run(crate::case::Hooks::default())
            .map(|o| Run::Finished { outcome: o })
            .map_err(FitError::from)
    })?;
    let o = match run {
        Run::Finished { outcome } => outcome,
        Run::Diverged { message } => return Err(FitError::Diverged(message)),
    };
    let (v, c) = crate::output::version();
    let (a, b) = (job.mix.mix.restraint.a_pa, job.mix.mix.restraint.b_pa);
    let dx = job.dx_m;
    let mut text = String::new();
    text.push_str(&format!("# mix: {}\n", job.mix.name));
    text.push_str(&format!(
        "# source: generated by calib {v} (git {c}), not measured: V-funnel (JSCE preset), \
         restraint on, a = {a} Pa, b = {b} Pa{}, dx = {dx} m ({}), outflow mass \
         sampled every {} s\n",
        if (a, b) == job.table_pa {
            " (Table 2 of Li et al. 2019)"
        } else {
            ""
        },
        job.fidelity,
        job.sample_s
    ));
    text.push_str(&format!("# command: {}\n", job.command));
    text.push_str(&format!("# generating_a_pa: {a}\n"));
    text.push_str(&format!("# generating_b_pa: {b}\n"));
    text.push_str(&format!("# dx_m: {dx}\n"));
    text.push_str(&format!("# fill_mass_kg: {}\n", o.fill_mass_kg));
    text.push_str(&format!(
        "# outcome: fill {:.4} kg, {}, simulation stopped by {} at {:.2} s\n",
        o.fill_mass_kg,
        match o.outflow_time_s {
            Some(t) => format!("emptied at {t:.2} s"),
            None => "did not empty".into(),
        },
        o.stop,
        o.time_s.last().copied().unwrap_or(0.0)
    ));
    text.push_str(
        "# units: time_s = seconds since the gate opened, mass_kg = outflow mass in kg\n",
    );
    text.push_str("time_s,mass_kg\n");
    let end = o.time_s.last().copied().unwrap_or(0.0);
    let mut k = 0u32;
    loop {
        let t = ((job.sample_s * k as Real) * 1e9).round() / 1e9;
        text.push_str(&format!("{t},{}\n", o.at(&o.outflow_mass_kg, t)));
        if t >= end - 1e-9 {
            break;
        }
        k += 1;
    }
    crate::output::write_atomic(&job.path, text.as_bytes()).map_err(|e| DataError {
        file: job.path.clone(),
        line: 0,
        message: format!("cannot write the data file: {e}"),
    })?;
    Ok(o)
}
