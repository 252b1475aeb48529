//! The files of a ladder: `converge.json` (everything), `converge.csv` (long format: qoi,
//! unit, dx_m, value), `converge.md` (the table) and `converge.svg` (each QoI against dx, with
//! the estimate at dx = 0 and its uncertainty band). Every file is written atomically.

use super::{ConvergeReport, QoiResult, Verdict};
use crate::output::write_atomic;
use crate::study::RestraintMode;
use plotters::prelude::*;
use std::path::Path;

/// Writes the four files into `dir`.
pub fn write(dir: &Path, r: &ConvergeReport) -> std::io::Result<()> {
    let json = serde_json::to_string_pretty(r).map_err(std::io::Error::other)?;
    write_atomic(&dir.join("converge.json"), json.as_bytes())?;
    write_atomic(&dir.join("converge.csv"), &csv(r)?)?;
    write_atomic(&dir.join("converge.md"), markdown(r).as_bytes())?;
    write_atomic(&dir.join("converge.svg"), svg(r).as_bytes())
}

/// converge.csv: one row per QoI and spacing (missing values left out); with replicas the
/// value is their mean, followed by their standard deviation and the 95 % half width of the
/// mean.
pub fn csv(r: &ConvergeReport) -> std::io::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let ens = r.replicas > 1;
    if ens {
        w.write_record(["qoi", "unit", "dx_m", "value", "sd", "half_width_95"])?;
    } else {
        w.write_record(["qoi", "unit", "dx_m", "value"])?;
    }
    let opt = |x: Option<f64>| x.map_or_else(String::new, |x| x.to_string());
    for q in &r.qois {
        for v in &q.values {
            if let Some(x) = v.value {
                let mut rec = vec![
                    q.id.clone(),
                    q.unit.clone(),
                    v.dx_m.to_string(),
                    x.to_string(),
                ];
                if ens {
                    let e = v.ensemble.as_ref();
                    rec.push(opt(e.and_then(|e| e.sd)));
                    rec.push(opt(e.and_then(|e| e.half_width_95)));
                }
                w.write_record(&rec)?;
            }
        }
    }
    w.into_inner()
        .map_err(|e| std::io::Error::other(e.to_string()))
}

/// `v` with 4 significant digits (no exponent in the usual ranges).
pub fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..=6).contains(&mag) {
        return format!("{v:.3e}");
    }
    let d = (3 - mag).max(0) as usize;
    format!("{v:.d$}")
}

fn mm(dx_m: f64) -> String {
    let v = dx_m * 1000.0;
    if (v - v.round()).abs() < 1e-6 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

/// The summary table: a header row, then one row per QoI (value per spacing, order,
/// estimate +- uncertainty, spread, verdict). `markdown`, the console and the report use it.
pub fn table(r: &ConvergeReport) -> Vec<Vec<String>> {
    let mut head = vec!["quantity".to_string(), "unit".to_string()];
    for &dx in &r.ladder_m {
        head.push(format!("dx {} mm", mm(dx)));
    }
    for h in ["p", "estimate +- U", "spread", "verdict"] {
        head.push(h.into());
    }
    let mut rows = vec![head];
    for q in &r.qois {
        let a = &q.analysis;
        let mut row = vec![q.label.clone(), q.unit.clone()];
        for v in &q.values {
            row.push(value_cell(v));
        }
        row.push(a.order.map_or_else(|| "-".into(), |p| format!("{p:.2}")));
        row.push(match (a.estimate, a.uncertainty) {
            (Some(e), Some(u)) => format!("{} +- {}", sig(e), sig(u)),
            (Some(e), None) => sig(e),
            _ => "-".into(),
        });
        row.push(
            a.spread_rel
                .map_or_else(|| "-".into(), |s| format!("{:.1} %", 100.0 * s)),
        );
        row.push(a.verdict.label().into());
        rows.push(row);
    }
    rows
}

/// A value of the table: the run's; with replicas their mean and standard deviation, or
/// how many replicas have the quantity where not all do (no mean then).
fn value_cell(v: &super::DxValue) -> String {
    match (&v.ensemble, v.value) {
        (None, x) => x.map_or_else(|| "-".into(), sig),
        (Some(e), Some(x)) => match e.sd {
            Some(sd) => format!("{} (sd {})", sig(x), sig(sd)),
            None => sig(x),
        },
        (Some(e), None) => format!(
            "- ({} of {})",
            e.replicas.iter().flatten().count(),
            e.replicas.len()
        ),
    }
}

/// The table as Markdown.
pub fn markdown_table(r: &ConvergeReport) -> String {
    let rows = table(r);
    let mut s = String::new();
    for (k, row) in rows.iter().enumerate() {
        s += &format!("| {} |\n", row.join(" | "));
        if k == 0 {
            s += &format!("|{}\n", "---|".repeat(row.len()));
        }
    }
    s
}

/// The console summary of `r` (its files in `out`): the table and what ran.
pub fn summary(r: &ConvergeReport, out: &Path) -> String {
    format!(
        "{}{} simulations run, {} from the cache, {:.1} s wall -> {}\n",
        text_table(r),
        r.provenance.simulations_run,
        r.provenance.simulations_cached,
        r.provenance.wall_s,
        out.display()
    )
}

/// The table as aligned plain text (the console summary).
pub fn text_table(r: &ConvergeReport) -> String {
    let rows = table(r);
    let n = rows.first().map_or(0, |r| r.len());
    let widths: Vec<usize> = (0..n)
        .map(|k| rows.iter().map(|r| r[k].chars().count()).max().unwrap_or(0))
        .collect();
    let mut s = String::new();
    for row in &rows {
        let cells: Vec<String> = row
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(k, (c, &w))| {
                if k < 2 || k + 1 == n {
                    format!("{c:<w$}")
                } else {
                    format!("{c:>w$}")
                }
            })
            .collect();
        s += cells.join("  ").trim_end();
        s.push('\n');
    }
    s
}

/// converge.md: what was run, the table, the rules and the runs.
pub fn markdown(r: &ConvergeReport) -> String {
    let p = &r.provenance;
    let mut s = format!(
        "# calib converge {}\n\n{} ({}), restraint {}, spacings {} mm{}; calib {} (commit {}), \
         {}, {} on {} threads, {:.1} s wall ({} simulations run, {} from the cache).\n\n",
        r.name,
        r.test,
        r.mix,
        match r.restraint {
            RestraintMode::On => "on",
            RestraintMode::Off => "off",
            RestraintMode::Both => "on and off",
        },
        r.ladder_m
            .iter()
            .map(|&d| mm(d))
            .collect::<Vec<_>>()
            .join(" / "),
        if r.replicas > 1 {
            format!(
                ", {} replicas each (values: their mean, with their standard deviation)",
                r.replicas
            )
        } else {
            String::new()
        },
        p.made.calib_version,
        p.made.git_commit,
        p.made.date_utc,
        p.made.machine,
        p.made.threads,
        p.wall_s,
        p.simulations_run,
        p.simulations_cached
    );
    s += &markdown_table(r);
    s += &format!("\n{}\n\n## Runs\n\n| dx [mm] | restraint | replica | status | particles | steps | stop | simulation wall [s] |\n|---|---|---|---|---|---|---|---|\n", r.rules);
    for run in &r.runs {
        s += &format!(
            "| {} | {} | {} | {:?} | {} | {} | {} | {} |\n",
            mm(run.dx_m),
            if run.restraint { "on" } else { "off" },
            run.replica,
            run.status,
            run.fluid_particles
                .map_or_else(|| "-".into(), |n| n.to_string()),
            run.steps.map_or_else(|| "-".into(), |n| n.to_string()),
            run.stop
                .as_deref()
                .or(run.message.as_deref())
                .unwrap_or("-"),
            run.simulation_wall_s
                .map_or_else(|| "-".into(), |w| format!("{w:.1}"))
        );
    }
    s
}

const DOT: RGBColor = RGBColor(0, 114, 178);
const EST: RGBColor = RGBColor(213, 94, 0);

/// converge.svg: small multiples, one panel per QoI with values: the values against dx [mm], the
/// estimate at dx = 0 with its uncertainty band, and where converged the fitted
/// q0 + C dx^p.
pub fn svg(r: &ConvergeReport) -> String {
    // a quantity with no value at any spacing (a funnel that never emptied) has no panel
    let qois: Vec<&QoiResult> = r
        .qois
        .iter()
        .filter(|q| q.values.iter().any(|v| v.value.is_some()))
        .collect();
    let n = qois.len().max(1);
    let cols = if n <= 3 {
        n
    } else if n <= 8 {
        4.min(n)
    } else {
        5
    };
    let rows = n.div_ceil(cols);
    let (pw, ph) = (300u32, 230u32);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (pw * cols as u32, ph * rows as u32 + 40))
            .into_drawing_area();
        let _ = root.fill(&WHITE);
        let title = format!(
            "calib converge {}: {} ({}), each quantity against dx; dots: the ladder, \
             bar at dx = 0: estimate +- uncertainty",
            r.name, r.test, r.mix
        );
        let body = root
            .titled(&title, ("sans-serif", 15))
            .unwrap_or_else(|_| root.clone());
        let panels = body.split_evenly((rows, cols));
        for (q, area) in qois.iter().zip(panels.iter()) {
            let _ = panel(area, q, r.ladder_m.first().copied().unwrap_or(0.02));
        }
        let _ = root.present();
    }
    buf
}

fn panel<'b>(
    area: &'b DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    q: &QoiResult,
    dx_max_m: f64,
) -> Result<(), Box<dyn std::error::Error + 'b>> {
    let a = &q.analysis;
    let pts: Vec<(f64, f64)> = q
        .values
        .iter()
        .filter_map(|v| v.value.map(|x| (v.dx_m * 1000.0, x)))
        .collect();
    let band = a.estimate.zip(a.uncertainty);
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in &q.values {
        if let Some(y) = v.value {
            let hw = v
                .ensemble
                .as_ref()
                .and_then(|e| e.half_width_95)
                .unwrap_or(0.0);
            lo = lo.min(y - hw);
            hi = hi.max(y + hw);
        }
    }
    if let Some((e, u)) = band {
        lo = lo.min(e - u);
        hi = hi.max(e + u);
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.08 * (hi - lo)
    } else {
        0.05 * lo.abs().max(1e-9)
    };
    let (y0, y1) = (lo - pad, hi + pad);
    let xmax = dx_max_m * 1000.0 * 1.1;
    let caption = format!("{} [{}]: {}", q.label, q.unit, a.verdict.label());
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 12))
        .margin(6)
        .x_label_area_size(28)
        .y_label_area_size(52)
        .build_cartesian_2d(-0.06 * xmax..xmax, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("dx [mm]")
        .x_labels(5)
        .y_labels(5)
        .y_label_formatter(&|v| sig(*v))
        .label_style(("sans-serif", 10))
        .draw()?;
    if let Some((e, u)) = band {
        let w = 0.035 * xmax;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(-w, e - u), (w, e + u)],
            EST.mix(0.25).filled(),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(-w, e), (w, e)],
            EST.stroke_width(2),
        )))?;
    }
    if let (Verdict::Converged, Some(p), Some(ext)) = (a.verdict, a.order, a.richardson) {
        // q(dx) = ext + C dx^p through the finest value
        if let Some(&(h1, phi1)) = pts.iter().min_by(|x, y| x.0.total_cmp(&y.0)) {
            let c = (phi1 - ext) / h1.powf(p);
            let hmax = pts.iter().fold(0.0f64, |m, x| m.max(x.0));
            let curve = (0..=40).map(|k| {
                let h = hmax * k as f64 / 40.0;
                (h, ext + c * h.powf(p))
            });
            chart.draw_series(DashedLineSeries::new(curve, 4, 3, EST.stroke_width(1)))?;
        }
    }
    // with replicas: the 95 % interval of each mean
    let bars = q.values.iter().filter_map(|v| {
        let hw = v.ensemble.as_ref()?.half_width_95?;
        let (x, y) = (v.dx_m * 1000.0, v.value?);
        Some(PathElement::new(
            vec![(x, y - hw), (x, y + hw)],
            DOT.stroke_width(1),
        ))
    });
    chart.draw_series(bars)?;
    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, DOT.filled())))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_four_significant_digits() {
        assert_eq!(sig(4.656018), "4.656");
        assert_eq!(sig(0.0), "0");
        assert_eq!(sig(12_980.4), "12980");
        assert_eq!(sig(0.018834), "0.01883");
        assert_eq!(sig(-0.5987), "-0.5987");
        assert_eq!(sig(1e-7), "1.000e-7");
        assert_eq!(mm(0.025), "25");
        assert_eq!(mm(0.0125), "12.5");
    }
}
