//! The tables of a study, assembled from whatever case files exist: `delta_n.csv` (long
//! format), `summary.csv` and `summary.md` (a row a case, missing cases included as such).
//! Rows follow the expansion order and every number prints as Rust's shortest round-trip
//! form, so the same case files give the same bytes whichever run or shards made them. And
//! the lines a sweep and a merge print.

use super::{io, read_case, read_study, CaseRecord, Event, SweepError, SweepJob, SweepReport};
use crate::concrete::DeltaN;
use crate::output::write_atomic;
use crate::sph::Real;
use crate::study::{value_text, Study, StudyCase};
use serde::Serialize;
use std::path::Path;

/// What a merge found.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MergeReport {
    pub cases: usize,
    pub ok: usize,
    pub failed: usize,
    /// Cases without a file: (index, label, key).
    pub missing: Vec<(usize, String, String)>,
}

impl MergeReport {
    /// What a merge into `dir` says: the counts and the table, then a line a missing case.
    pub fn lines(&self, dir: &Path) -> Vec<String> {
        let mut out = vec![format!(
            "tables: {} cases, {} ok, {} failed, {} missing -> {}",
            self.cases,
            self.ok,
            self.failed,
            self.missing.len(),
            dir.join("summary.csv").display()
        )];
        for (i, label, key) in &self.missing {
            out.push(format!(
                "  missing: case {i} ({label}), key {}",
                &key[..12.min(key.len())]
            ));
        }
        out
    }

    /// `calib merge`'s machine-readable last line: the counts.
    pub fn counts_line(&self) -> String {
        format!(
            "merge: cases {}, ok {}, failed {}, missing {}",
            self.cases,
            self.ok,
            self.failed,
            self.missing.len()
        )
    }
}

impl SweepJob {
    /// What a sweep says of an event: where it starts and what is left, or a finished case.
    pub fn event_line(&self, e: &Event) -> String {
        match e {
            Event::Start {
                cases,
                in_shard,
                skipped,
                pending,
                threads,
            } => format!(
                "sweep {}: {cases} cases{}, {skipped} finished before, {pending} to run on \
                 {threads} threads -> {}",
                self.study.name,
                self.shard
                    .map(|(i, n)| format!(" (shard {i}/{n}: {in_shard})"))
                    .unwrap_or_default(),
                self.out.display()
            ),
            Event::CaseDone {
                index,
                label,
                error,
                done,
                pending,
                ..
            } => match error {
                None => format!("case {} done ({label}) [{done}/{pending}]", index + 1),
                Some(e) => format!(
                    "case {} FAILED ({label}): {e} [{done}/{pending}]",
                    index + 1
                ),
            },
        }
    }

    /// The machine-readable last line of `rep` (tests and scripts read it).
    pub fn report_line(&self, rep: &SweepReport) -> String {
        format!(
            "sweep {}: cases {}, in shard {}, computed {}, skipped {}, failed {}, threads {}, \
             wall {:.2} s",
            self.study.name,
            rep.cases,
            rep.in_shard,
            rep.computed,
            rep.skipped,
            rep.failed,
            rep.threads,
            rep.wall_s
        )
    }
}

/// Assembles the tables of the results folder `dir` from its study.json and case files.
pub fn merge(dir: &Path) -> Result<MergeReport, SweepError> {
    let study = read_study(dir)?;
    merge_study(dir, &study)
}

fn num(v: Real) -> String {
    if v.is_nan() {
        String::new()
    } else {
        v.to_string()
    }
}

fn opt(v: Option<Real>) -> String {
    v.map(num).unwrap_or_default()
}

/// A case of the study with its file, if there is one.
type Record<'a> = (&'a StudyCase, Option<CaseRecord>);

pub(super) fn merge_study(dir: &Path, study: &Study) -> Result<MergeReport, SweepError> {
    let records: Vec<Record<'_>> = study
        .cases
        .iter()
        .map(|c| (c, read_case(dir, &c.key)))
        .collect();
    let delta_csv = delta_n_csv(dir, study, &records)?;
    let head = summary_head(study);
    let (rows, rep) = summary_rows(study, &records);
    let summary_csv = csv_bytes(dir, &head, &rows)?;
    let md = summary_md(study, &head, &rows, &rep);
    for (name, bytes) in [
        ("delta_n.csv", delta_csv),
        ("summary.csv", summary_csv),
        ("summary.md", md.into_bytes()),
    ] {
        let p = dir.join(name);
        write_atomic(&p, &bytes).map_err(io(&p))?;
    }
    Ok(rep)
}

/// A CSV error as an error of the results folder `dir`.
fn csv_err(dir: &Path) -> impl Fn(csv::Error) -> SweepError + '_ {
    move |e| SweepError::BadFile {
        path: dir.display().to_string(),
        message: e.to_string(),
    }
}

/// delta_n.csv: the Delta N curve of each L-box case with both runs (a header only otherwise).
fn delta_n_csv(dir: &Path, study: &Study, records: &[Record<'_>]) -> Result<Vec<u8>, SweepError> {
    let lbox = study.test == "lbox";
    let csv_err = csv_err(dir);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec!["case".to_string()];
    head.extend(study.params.iter().cloned());
    head.extend(
        [
            "t [s]",
            "n_pass_nb [particles]",
            "n_pass_b [particles]",
            "delta_n [particles]",
        ]
        .map(String::from),
    );
    w.write_record(&head).map_err(&csv_err)?;
    for (c, r) in records {
        let Some(CaseRecord {
            b: Some(b),
            nb: Some(nb),
            ..
        }) = r
        else {
            continue;
        };
        if !lbox {
            continue;
        }
        let d = DeltaN::of(b, nb);
        for ((&t, &n_nb), &n_b) in d.time_s.iter().zip(&d.n_pass_nb).zip(&d.n_pass_b) {
            let mut row = vec![(c.index + 1).to_string()];
            row.extend(c.params.iter().map(|p| value_text(&p.value)));
            row.extend([num(t), num(n_nb), num(n_b), num(n_nb - n_b)]);
            w.write_record(&row).map_err(&csv_err)?;
        }
    }
    w.into_inner().map_err(|e| SweepError::BadFile {
        path: dir.display().to_string(),
        message: e.to_string(),
    })
}

/// The summary's columns: case, key, the parameters, status, the test's outputs, error.
fn summary_head(study: &Study) -> Vec<String> {
    let o = &study.outputs;
    let mut head = vec!["case".to_string(), "key".to_string()];
    head.extend(study.params.iter().cloned());
    head.push("status".into());
    if study.test == "lbox" {
        head.extend(
            [
                "max delta_n [particles]",
                "max delta_n time [s]",
                "final delta_n [particles]",
            ]
            .map(String::from),
        );
        for t in &o.delta_n_at_s {
            head.push(format!("delta_n at {t} s [particles]"));
        }
        if o.final_n_pass {
            head.push("final n_pass_b [particles]".into());
            head.push("final n_pass_nb [particles]".into());
        }
        for t in &o.front_at_s {
            head.push(format!("front_b at {t} s [m]"));
            head.push(format!("front_nb at {t} s [m]"));
        }
    } else if o.outflow_time {
        head.push("outflow time b [s]".into());
        head.push("outflow time nb [s]".into());
    }
    head.push("error".into());
    head
}

/// The summary's rows, one a case in expansion order, and the counts.
fn summary_rows(study: &Study, records: &[Record<'_>]) -> (Vec<Vec<String>>, MergeReport) {
    let mut rows: Vec<Vec<String>> = vec![];
    let mut rep = MergeReport {
        cases: study.cases.len(),
        ok: 0,
        failed: 0,
        missing: vec![],
    };
    for (c, r) in records {
        let mut row = vec![(c.index + 1).to_string(), c.key.clone()];
        row.extend(c.params.iter().map(|p| value_text(&p.value)));
        let (status, b, nb, error) = match r {
            None => {
                rep.missing.push((c.index + 1, c.label(), c.key.clone()));
                ("missing", None, None, String::new())
            }
            Some(r) => {
                if r.status == "ok" {
                    rep.ok += 1;
                } else {
                    rep.failed += 1;
                }
                (
                    r.status.as_str(),
                    r.b.as_ref(),
                    r.nb.as_ref(),
                    r.error.clone().unwrap_or_default(),
                )
            }
        };
        row.push(status.into());
        output_cells(study, b, nb, &mut row);
        row.push(error);
        rows.push(row);
    }
    (rows, rep)
}

/// A case's output cells (empty where a run is missing), in the order of [`summary_head`].
fn output_cells(
    study: &Study,
    b: Option<&crate::concrete::Outcome>,
    nb: Option<&crate::concrete::Outcome>,
    row: &mut Vec<String>,
) {
    let o = &study.outputs;
    if study.test == "lbox" {
        match (b, nb) {
            (Some(b), Some(nb)) => {
                let dn = DeltaN::of(b, nb);
                let (d, max) = (dn.curve(), dn.max());
                let last = d.value.last().copied().unwrap_or(Real::NAN);
                row.extend([num(max.0), num(max.1), num(last)]);
                for &t in &o.delta_n_at_s {
                    row.push(num(d.at(t)));
                }
            }
            _ => row.extend(std::iter::repeat_n(String::new(), 3 + o.delta_n_at_s.len())),
        }
        if o.final_n_pass {
            row.push(opt(b.and_then(|b| b.n_pass.last().copied())));
            row.push(opt(nb.and_then(|b| b.n_pass.last().copied())));
        }
        for &t in &o.front_at_s {
            row.push(opt(b.map(|b| b.at(&b.front_m, t))));
            row.push(opt(nb.map(|b| b.at(&b.front_m, t))));
        }
    } else if o.outflow_time {
        row.push(opt(b.and_then(|b| b.outflow_time_s)));
        row.push(opt(nb.and_then(|b| b.outflow_time_s)));
    }
}

/// summary.csv: `head` and `rows`.
fn csv_bytes(dir: &Path, head: &[String], rows: &[Vec<String>]) -> Result<Vec<u8>, SweepError> {
    let csv_err = csv_err(dir);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(head).map_err(&csv_err)?;
    for r in rows {
        w.write_record(r).map_err(&csv_err)?;
    }
    w.into_inner().map_err(|e| SweepError::BadFile {
        path: dir.display().to_string(),
        message: e.to_string(),
    })
}

/// summary.md: the same rows, the key shortened, and the missing cases.
fn summary_md(study: &Study, head: &[String], rows: &[Vec<String>], rep: &MergeReport) -> String {
    let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    let mut md = format!("# Study `{}`\n\n", study.name);
    if !study.description.is_empty() {
        md += &format!("{}\n\n", study.description);
    }
    md += &format!(
        "{} cases: {} ok, {} failed, {} missing. Delta N = N_pass,nb - N_pass,b (particles past \
         the first bar row without minus with the boundary restraint).\n\n",
        rep.cases,
        rep.ok,
        rep.failed,
        rep.missing.len()
    );
    md += &format!(
        "| {} |\n",
        head.iter().map(|h| cell(h)).collect::<Vec<_>>().join(" | ")
    );
    md += &format!("|{}\n", "---|".repeat(head.len()));
    for r in rows {
        let cells: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(k, s)| {
                if k == 1 {
                    s[..12.min(s.len())].to_string()
                } else {
                    cell(s)
                }
            })
            .collect();
        md += &format!("| {} |\n", cells.join(" | "));
    }
    if !rep.missing.is_empty() {
        md += "\nMissing cases (run `calib sweep` again, or the missing shards, then `calib merge`):\n\n";
        for (i, label, key) in &rep.missing {
            md += &format!("- case {i} ({label}), key {}\n", &key[..12.min(key.len())]);
        }
    }
    md
}
