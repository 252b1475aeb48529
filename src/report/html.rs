//! index.html: one self-contained file (inline SVG and CSS, no scripts, no network).

use super::{band_cell, fmt_opt, Counts, HeatMap, Report, ReportInputs};
use crate::concrete::ensemble::EnsembleCurve;
use crate::output::plot::{band_chart, heat_map, line_chart, mass_time, BandLine, Heat, Line};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The whole page.
pub fn render(r: &Report) -> String {
    let inp = &r.inputs;
    let mut body = header(r);
    body += &checks_table(r);
    body += &vfunnel_figures(inp);
    if inp.vfunnel.iter().any(|s| s.fit.is_some()) {
        body += &fits_table(inp);
    }
    if !inp.lbox.is_empty() {
        body += &lbox_figures(inp);
    }
    if let Some(h) = &inp.heat_map {
        body += &heat_map_figure(h);
    }
    if !inp.convergence.is_empty() {
        body += &convergence_tables(inp);
    }
    if !inp.slump.is_empty() {
        body += &slump_figure(inp);
    }
    body += &stages_table(inp);
    page(&r.provenance.profile, &body)
}

/// The title, provenance line and score.
fn header(r: &Report) -> String {
    let p = &r.provenance;
    let inp = &r.inputs;
    format!(
        "<h1>calib reproduction report: Li et al. (2019)</h1>\n<p class=\"prov\">Profile <b>{}</b> \
         (dx = {} m) &#183; calib {} (commit {}) &#183; {} &#183; {} &#183; {} threads \
         &#183; {:.0} s in all</p>\n<p class=\"score\">{}.</p>\n<p class=\"prov\">{}</p>\n",
        esc(&p.profile),
        inp.dx_m,
        esc(&p.made.calib_version),
        esc(&p.made.git_commit),
        esc(&p.made.date_utc),
        esc(&p.made.machine),
        p.made.threads,
        p.total_wall_s,
        Counts::of(&r.checks).text(),
        esc(super::verdict::RULES)
    )
}

/// The checks, one row each.
fn checks_table(r: &Report) -> String {
    let mut body = String::new();
    body += "<h2>Checks</h2>\n<table><tr><th>claim</th><th>measured</th><th>band (95 %, of \
             the mean)</th><th>paper</th><th>tolerance</th><th>result</th></tr>\n";
    for c in &r.checks {
        body += &format!(
            "<tr class=\"{}\"><td>{}</td><td>{} {}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td></tr>\n",
            c.verdict.class(),
            esc(&c.claim),
            fmt_opt(c.measured),
            esc(&c.unit),
            esc(&band_cell(c)),
            esc(&c.paper),
            esc(&c.tolerance),
            c.verdict.label()
        );
    }
    body += "</table>\n";
    body
}

/// The mass-time figure of each V-funnel series (Fig. 9).
fn vfunnel_figures(inp: &ReportInputs) -> String {
    let mut body = String::new();
    body += "<h2>V-funnel: outflow mass against time (Fig. 9)</h2>\n<div class=\"row\">\n";
    for s in &inp.vfunnel {
        body += &format!(
            "<figure>{}<figcaption>{}: {}{}</figcaption></figure>\n",
            mass_time(
                &format!("V-funnel, {}", s.mix),
                &s.data.points(),
                ("b (with restraint, fitted a, b)", s.b.points()),
                ("nb (without restraint)", s.nb.points()),
            ),
            esc(&s.mix),
            esc(&s.data_source),
            if s.replicas.is_empty() {
                String::new()
            } else {
                format!(
                    "; the unperturbed run of {} replicas (the checks read them all)",
                    1 + s.replicas.len()
                )
            }
        );
    }
    body += "</div>\n";
    body
}

/// The fitted a, b of each series that has a fit.
fn fits_table(inp: &ReportInputs) -> String {
    let mut body = String::new();
    body += "<h2>Fitted restraint parameters</h2>\n<table><tr><th>mix</th><th>a [Pa]</th>\
             <th>b [Pa]</th><th>corr(a, b)</th><th>Table 2 a, b [Pa]</th><th>d_sigma [Pa] \
             (statistical, resolution)</th><th>Table 2 d_sigma [Pa]</th><th>RMS residual \
             [kg]</th><th>evaluations</th><th>identifiability</th></tr>\n";
    for s in &inp.vfunnel {
        if let Some(f) = &s.fit {
            let pm = |v: f64, se: Option<f64>| match se {
                Some(e) => format!("{v:.0} &#177; {e:.0}"),
                None => format!("{v:.0} (no SE)"),
            };
            let (ds, ds_table) = match &f.d_sigma {
                Some(d) => (
                    format!(
                        "{:.1} &#177; {:.1}, {:+.1}",
                        d.d_sigma_pa, d.se_pa, d.resolution_pa
                    ),
                    format!("{:.1}", d.table_d_sigma_pa),
                ),
                None => ("-".to_string(), "-".to_string()),
            };
            body += &format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}, {}</td><td>{}</td>\
                 <td>{}</td><td>{:.4}</td><td>{}</td><td>{}</td></tr>\n",
                esc(&s.mix),
                pm(f.a_pa, f.se_a_pa),
                pm(f.b_pa, f.se_b_pa),
                fmt_opt(f.correlation),
                f.table_a_pa,
                f.table_b_pa,
                ds,
                ds_table,
                f.cost_kg,
                f.evaluations,
                esc(&f.identifiability)
            );
        }
    }
    body += "</table>\n";
    body
}

/// The Delta N figure of each L-box series (Figs. 14-15): the mean of the replicas with the
/// 95 % band of the mean (a single run's curve without replicas).
fn lbox_figures(inp: &ReportInputs) -> String {
    let mut body = String::new();
    body += "<h2>L-box: Delta N(t) = N<sub>pass,nb</sub> - N<sub>pass,b</sub> (Figs. 14-15)</h2>\n<div class=\"row\">\n";
    let mut mixes: Vec<&str> = inp.lbox.iter().map(|s| s.mix.as_str()).collect();
    mixes.dedup();
    for m in mixes {
        let series: Vec<_> = inp.lbox.iter().filter(|s| s.mix == m).collect();
        let lines: Vec<BandLine> = series
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let ens = EnsembleCurve::of(s.runs().into_iter().map(|r| r.delta_n).collect());
                BandLine {
                    label: format!("{} columns", s.columns),
                    points: ens.band_points(),
                    colour: 1 + k,
                }
            })
            .collect();
        let replicas = series.first().map_or(1, |s| 1 + s.replicas.len());
        let what = if replicas > 1 {
            format!("mean of {replicas} replicas, 95 % band of the mean; ")
        } else {
            String::new()
        };
        body += &format!(
            "<figure>{}<figcaption>{} ({what}{} particles; the paper used 12,980)</figcaption></figure>\n",
            band_chart(
                &format!("L-box Delta N, {m}"),
                "time since opening [s]",
                "Delta N [particles]",
                &lines
            ),
            esc(m),
            series.first().map_or(0, |s| s.fluid_particles)
        );
    }
    body += "</div>\n";
    body
}

/// The slump flows: the spread diameter of each series against time, Table 1's slump flows as
/// dashed lines over the same span.
fn slump_figure(inp: &ReportInputs) -> String {
    let mut lines = Vec::new();
    for (k, s) in inp.slump.iter().enumerate() {
        let mm: Vec<(f64, f64)> = s
            .spread_m
            .points()
            .into_iter()
            .map(|(t, d)| (t, 1000.0 * d))
            .collect();
        let end = mm.last().map_or(1.0, |p| p.0);
        if let Some(table) = s.table_slump_flow_m {
            lines.push(Line {
                label: if s.mix == "series1" {
                    "series 1, Table 1"
                } else {
                    "series 2, Table 1"
                },
                points: vec![(0.0, 1000.0 * table), (end, 1000.0 * table)],
                colour: 1 + k,
                markers: false,
                dashed: true,
            });
        }
        lines.push(Line {
            label: if s.mix == "series1" {
                "series 1"
            } else {
                "series 2"
            },
            points: mm,
            colour: 1 + k,
            markers: false,
            dashed: false,
        });
    }
    let caption: Vec<String> = inp
        .slump
        .iter()
        .map(|s| {
            format!(
                "{}: T500 {}, final {:.0} mm ({}, dx = {} m, {} particles)",
                esc(&s.mix),
                s.t500_s
                    .map_or_else(|| "not reached".into(), |t| format!("{t:.2} s")),
                1000.0 * s.final_spread_m,
                if s.at_rest { "at rest" } else { "still moving" },
                s.dx_m,
                s.fluid_particles
            )
        })
        .collect();
    format!(
        "<h2>Slump flow with the shipped parameters (Table 1)</h2>\n<div class=\"row\">\n\
         <figure>{}<figcaption>{}</figcaption></figure>\n</div>\n",
        line_chart(
            "Slump flow: spread diameter",
            "time since the cone's removal [s]",
            "spread diameter [mm]",
            &lines
        ),
        caption.join("; ")
    )
}

/// The max Delta N heat map over theta_f and phi (the mean of the replicas' maxima).
fn heat_map_figure(h: &HeatMap) -> String {
    let n = h.grids().len();
    let title = if n > 1 {
        format!("max Delta N [particles], mean of {n} replicas")
    } else {
        "max Delta N [particles]".to_string()
    };
    format!(
        "<h2>Max Delta N over theta_f and phi ({})</h2>\n<figure>{}</figure>\n",
        esc(&h.mix),
        heat_map(&Heat {
            title: &title,
            x_label: "theta_f [rad]",
            y_label: "phi [rad]",
            x: &h.theta_f_rad,
            y: &h.phi_rad,
            values: &h.mean_grid(),
        })
    )
}

/// The convergence table and figure of each V-funnel ladder.
fn convergence_tables(inp: &ReportInputs) -> String {
    let mut body = String::new();
    body += "<h2>V-funnel: convergence under refinement (restraint on)</h2>\n";
    for c in &inp.convergence {
        let rows = crate::converge::output::table(c);
        body += &format!(
            "<h3>{} (spacings {} m)</h3>\n<table>\n",
            esc(&c.mix),
            c.ladder_m
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        for (k, row) in rows.iter().enumerate() {
            let tag = if k == 0 { "th" } else { "td" };
            body += "<tr>";
            for cell in row {
                body += &format!("<{tag}>{}</{tag}>", esc(cell));
            }
            body += "</tr>\n";
        }
        body += &format!(
            "</table>\n<figure>{}</figure>\n",
            crate::converge::output::svg(c)
        );
    }
    body += &format!("<p class=\"prov\">{}</p>\n", esc(&crate::converge::rules()));
    body
}

/// The wall time and status of each stage.
fn stages_table(inp: &ReportInputs) -> String {
    let mut body = String::new();
    body += "<h2>Stages</h2>\n<table><tr><th>stage</th><th>wall [s]</th><th>status</th></tr>\n";
    for s in &inp.stages {
        body += &format!(
            "<tr><td>{}</td><td>{:.1}</td><td>{}</td></tr>\n",
            esc(&s.name),
            s.wall_s,
            esc(&s.status)
        );
    }
    body += "</table>\n";
    body
}

/// The page around `body`: head, style.
fn page(profile: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"/>\
         <title>calib report ({})</title>\n<style>\nbody{{font-family:sans-serif;margin:2em;\
         max-width:1400px;color:#111}}\ntable{{border-collapse:collapse;margin:1em 0}}\n\
         td,th{{border:1px solid #aaa;padding:4px 8px;text-align:left;font-size:14px}}\n\
         tr.pass td:last-child{{background:#d8f0d8}}\ntr.fail td:last-child{{background:#f6d0d0}}\n\
         tr.unresolved td:last-child{{background:#f4ecc4}}\n\
         .row{{display:flex;flex-wrap:wrap;gap:1em}}\nfigure{{margin:0}}\n\
         figcaption{{font-size:13px;max-width:640px}}\n.score{{font-size:18px}}\n\
         .prov{{color:#444}}\n</style></head>\n<body>\n{body}</body></html>\n",
        esc(profile)
    )
}
