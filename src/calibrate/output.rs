//! The files of a fit: `fit.json`, `best.csv` and `fit.svg` (the data, the fitted curve and the
//! no-restraint curve, as [Li2019] Fig. 9). Every file is written atomically.

use super::{FitCurves, FitReport};
use crate::output::write_atomic;
use plotters::prelude::*;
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

/// The SVG of the data points, the fitted curve and the no-restraint curve.
pub fn plot(report: &FitReport, c: &FitCurves) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let t_max = c
            .time_s
            .iter()
            .chain(&c.fitted.time_s)
            .chain(&c.no_restraint.time_s)
            .copied()
            .fold(0.0, f64::max)
            .max(1e-3);
        let m_max = c
            .data_kg
            .iter()
            .chain(&c.fitted.outflow_mass_kg)
            .chain(&c.no_restraint.outflow_mass_kg)
            .copied()
            .fold(0.0, f64::max)
            .max(1e-3)
            * 1.05;
        let title = format!(
            "V-funnel {}: a = {:.0} Pa, b = {:.0} Pa, RMS {:.3} kg",
            report.provenance.mix, report.a_pa, report.b_pa, report.cost_kg
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..t_max * 1.02, 0.0..m_max)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc("outflow mass [kg]")
            .draw()
            .map_err(|e| e.to_string())?;
        let curve = |o: &crate::concrete::Outcome| -> Vec<(f64, f64)> {
            o.time_s
                .iter()
                .copied()
                .zip(o.outflow_mass_kg.iter().copied())
                .collect()
        };
        chart
            .draw_series(LineSeries::new(curve(&c.fitted), BLUE.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label("SPH, restraint (fitted a, b)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(curve(&c.no_restraint), RED.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label("SPH, no restraint")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        chart
            .draw_series(
                c.time_s
                    .iter()
                    .zip(&c.data_kg)
                    .map(|(&t, &m)| Circle::new((t, m), 3, BLACK.filled())),
            )
            .map_err(|e| e.to_string())?
            .label("data")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}
