//! The files of a fit: `fit.json`, `best.csv` and `fit.svg` (the data, the fitted curve and the
//! no-restraint curve, as [Li2019] Fig. 9). Every file is written atomically.

use super::{FitCurves, FitReport};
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
    for k in 0..curves.time_s.len() {
        w.write_record([
            curves.time_s[k].to_string(),
            curves.data_kg[k].to_string(),
            curves.fitted_kg[k].to_string(),
            curves.no_restraint_kg[k].to_string(),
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
    let curve = |o: &crate::concrete::Outcome| -> Vec<(f64, f64)> {
        o.time_s
            .iter()
            .copied()
            .zip(o.outflow_mass_kg.iter().copied())
            .collect()
    };
    let data: Vec<(f64, f64)> = c
        .time_s
        .iter()
        .copied()
        .zip(c.data_kg.iter().copied())
        .collect();
    Ok(crate::output::plot::mass_time(
        &title,
        &data,
        ("SPH, restraint (fitted a, b)", curve(&c.fitted)),
        ("SPH, no restraint", curve(&c.no_restraint)),
    ))
}
