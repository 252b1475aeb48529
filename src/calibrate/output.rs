//! The files of a fit: `fit.json`, `best.csv` and `fit.svg` (the data, the fitted curve and the
//! no-restraint curve, as [Li2019] Fig. 9). Every file is written atomically.

use super::{FitCurves, FitJob, FitReport};
use crate::output::write_atomic;
use std::path::Path;

/// Writes the three files into `dir`.
pub fn write(dir: &Path, report: &FitReport, curves: &FitCurves) -> std::io::Result<()> {
    let json = serde_json::to_string_pretty(report).map_err(std::io::Error::other)?;
    write_atomic(&dir.join("fit.json"), json.as_bytes())?;
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "time_s",
        "data_mass_kg",
        "fitted_mass_kg",
        "no_restraint_mass_kg",
    ])?;
    let (data, b, nb) = (
        &curves.data,
        &curves.fitted_at_data,
        &curves.no_restraint_at_data,
    );
    for k in 0..data.time_s.len() {
        w.write_record([
            data.time_s[k].to_string(),
            data.value[k].to_string(),
            b.value[k].to_string(),
            nb.value[k].to_string(),
        ])?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    write_atomic(&dir.join("best.csv"), &bytes)?;
    let svg = plot(report, curves).map_err(std::io::Error::other)?;
    write_atomic(&dir.join("fit.svg"), svg.as_bytes())
}

/// The SVG of the data points, the fitted curve and the no-restraint curve
/// ([`crate::output::plot::mass_time`], as the report's Fig. 9).
pub fn plot(report: &FitReport, c: &FitCurves) -> Result<String, String> {
    let mut title = format!(
        "V-funnel {}: a = {:.0} Pa, b = {:.0} Pa, RMS {:.3} kg",
        report.provenance.mix, report.a_pa, report.b_pa, report.cost_kg
    );
    if let Some(m) = &report.multilevel {
        title.push_str(&format!(
            "; d_sigma = {:.0} +- {:.0} Pa (stat.) {:+.0} Pa (resolution, {})",
            m.d_sigma_pa,
            m.d_sigma_se_pa,
            m.d_sigma_resolution_pa,
            m.levels
                .iter()
                .map(|l| format!("{:.0} mm", 1e3 * l.dx_m))
                .collect::<Vec<_>>()
                .join(" vs ")
        ));
    }
    let curve = |o: &crate::concrete::Outcome| o.curve(&o.outflow_mass_kg).points();
    Ok(crate::output::plot::mass_time(
        &title,
        &c.data.points(),
        ("SPH, restraint (fitted a, b)", curve(&c.fitted)),
        ("SPH, no restraint", curve(&c.no_restraint)),
    ))
}

/// The first line of `calib fit` on `name`: the spacing and where it came from.
pub fn spacing_line(name: &str, job: &FitJob) -> String {
    format!(
        "fit {name}: dx = {} mm from {}",
        1e3 * job.dx_m,
        job.dx_source
    )
}

/// What `calib fit` prints when done: the answer, the levels of a multilevel fit, the
/// uncertainty (or why there is none) and the output folder; `wall_s` is the fit's time.
pub fn summary(name: &str, report: &FitReport, wall_s: f64, out: &Path) -> String {
    let mut s = format!(
        "fit {}: a = {:.1} Pa, b = {:.1} Pa, RMS {:.4} kg; {} iterations, {} evaluations, \
         {} simulations run ({} from the cache), {:.1} s wall ({})\n",
        name,
        report.a_pa,
        report.b_pa,
        report.cost_kg,
        report.iterations,
        report.evaluations,
        report.simulations_run,
        report.simulations_cached,
        wall_s,
        report.termination
    );
    if let Some(m) = &report.multilevel {
        s += &format!("{}\n", m.verdict);
        for l in &m.levels {
            s += &format!(
                "  {}: {} points, {} simulations run, d_sigma {:.1} Pa, RMS {:.4} kg\n",
                l.name,
                l.points.len(),
                l.simulations_run,
                l.d_sigma_pa,
                l.cost_kg
            );
        }
        s += &format!(
            "  residual sd {:.4} kg; slope from {}\n",
            m.residual_sd_kg, m.slope_from
        );
    }
    match (&report.uncertainty, &report.uncertainty_error) {
        (Some(u), _) => {
            s += &format!("{}\n", u.verdict);
            s += &format!(
                "residual sd {:.4} kg, set by {} (the simulation's jitter: {})\n",
                u.residual_sd_kg,
                u.residual_sd_from,
                u.jitter_sd_kg
                    .map_or_else(|| "not measured".into(), |j| format!("{j:.4} kg"))
            );
        }
        (None, Some(m)) => s += &format!("no uncertainty: {m}\n"),
        _ => {}
    }
    s += &format!("-> {}\n", out.display());
    s
}
