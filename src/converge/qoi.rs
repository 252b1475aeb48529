//! The quantities of interest of a ladder: for each test, the values at every spacing
//! (outflow time, fill mass, outflow mass, N_pass, Delta N, flow front at the output times).

use super::*;

pub(super) fn find(
    outcomes: &[RunOutcome],
    dx: Real,
    restraint: bool,
    replica: u32,
) -> Option<&Outcome> {
    outcomes
        .iter()
        .find(|o| o.dx_m == dx && o.restraint == restraint && o.replica == replica)
        .and_then(|o| o.outcome.as_ref())
}

/// The mass of one particle, kg.
pub(super) fn particle_mass(o: &Outcome) -> Real {
    o.fill_mass_kg / o.fluid_particles.max(1) as Real
}

/// Every [`EVERY_S`] from [`EVERY_S`] to the end of the shortest run, where a V-funnel that
/// emptied counts as running on (its outflow mass stays the fill mass): to the end of the
/// shortest run that did not empty, or of the longest if all did.
pub fn default_times<'a>(outcomes: impl Iterator<Item = &'a Outcome>) -> Vec<Real> {
    let (mut open_end, mut emptied_end) = (Real::INFINITY, Real::NEG_INFINITY);
    for o in outcomes {
        let last = o.time_s.last().copied().unwrap_or(0.0);
        if o.outflow_time_s.is_some() {
            emptied_end = emptied_end.max(last);
        } else {
            open_end = open_end.min(last);
        }
    }
    let end = if open_end.is_finite() {
        open_end
    } else {
        emptied_end
    };
    if !end.is_finite() {
        return vec![];
    }
    (1..)
        .map(|k| ((k as Real * EVERY_S) * 1e9).round() / 1e9)
        .take_while(|&t| t <= end + 1e-9)
        .collect()
}

/// The outcomes at one spacing.
pub struct Rung<'a> {
    pub dx_m: Real,
    pub b: Option<&'a Outcome>,
    pub nb: Option<&'a Outcome>,
}

impl Rung<'_> {
    fn get(&self, restraint: bool) -> Option<&Outcome> {
        if restraint {
            self.b
        } else {
            self.nb
        }
    }
}

/// "0.5", "1.0", "1.25": a time as QoI ids and labels print it.
pub(super) fn t_text(t: Real) -> String {
    let one = format!("{t:.1}");
    if one.parse::<Real>() == Ok(t) {
        one
    } else {
        t.to_string()
    }
}

/// The paper's particles per particle of a run (L-box counts).
pub(super) fn count_scale(o: &Outcome) -> Real {
    PAPER_LBOX_PARTICLES / o.fluid_particles.max(1) as Real
}

/// The QoIs of `test` over the rungs of each replica (`replicas[r]`: replica r's rungs,
/// coarsest first, every replica on the same spacings), analysed. With one replica each value
/// is that run's; with several, the replicas' mean where every replica has the quantity (see
/// [`DxValue`]), and the noise level of the analysis is at least the largest 95 % half width
/// of those means: spacings whose means differ by less cannot be told apart.
pub fn quantities(
    test: &str,
    restraint: RestraintMode,
    replicas: &[Vec<Rung<'_>>],
    times_s: &[Real],
) -> Vec<QoiResult> {
    // noise floors from the coarsest spacing that has a run (of replica 0)
    let coarsest = replicas
        .first()
        .into_iter()
        .flatten()
        .find_map(|r| r.b.or(r.nb))
        .map(|o| (particle_mass(o), count_scale(o)));
    let (mass_floor, count_floor) = coarsest.unwrap_or((0.0, 0.0));
    if test == "vfunnel" {
        vfunnel_quantities(restraint, replicas, times_s, mass_floor)
    } else {
        lbox_quantities(restraint, replicas, times_s, count_floor)
    }
}

/// One QoI: its value `f` at each rung of each replica (None where not finite), combined over
/// the replicas ([`DxValue::of`]) and analysed with noise `floor`, raised to the largest 95 %
/// half width of the means where there are replicas.
fn qoi(
    replicas: &[Vec<Rung<'_>>],
    id: String,
    label: String,
    unit: &str,
    floor: Real,
    f: &dyn Fn(&Rung<'_>) -> Option<Real>,
) -> QoiResult {
    let per: Vec<Vec<Option<Real>>> = replicas
        .iter()
        .map(|rungs| {
            rungs
                .iter()
                .map(|r| f(r).filter(|v| v.is_finite()))
                .collect()
        })
        .collect();
    let values: Vec<DxValue> = replicas
        .first()
        .map_or(&[][..], |r| &r[..])
        .iter()
        .enumerate()
        .map(|(j, r)| {
            let v: Vec<Option<Real>> = per.iter().map(|p| p.get(j).copied().flatten()).collect();
            DxValue::of(r.dx_m, &v)
        })
        .collect();
    let pts: Vec<(Real, Real)> = values
        .iter()
        .filter_map(|v| v.value.map(|x| (v.dx_m, x)))
        .collect();
    let scatter = values
        .iter()
        .filter_map(|v| v.ensemble.as_ref().and_then(|e| e.half_width_95))
        .fold(0.0, Real::max);
    QoiResult {
        id,
        label,
        unit: unit.into(),
        analysis: analyse(&pts, floor.max(scatter)),
        values,
    }
}

/// The V-funnel's QoIs, each run: outflow time, (once) the fill mass, the outflow mass at
/// each time.
fn vfunnel_quantities(
    restraint: RestraintMode,
    replicas: &[Vec<Rung<'_>>],
    times_s: &[Real],
    mass_floor: Real,
) -> Vec<QoiResult> {
    let mut out = Vec::new();
    for (k, &r) in restraint.runs().iter().enumerate() {
        let tag = if r { "b" } else { "nb" };
        out.push(qoi(
            replicas,
            format!("{tag}.outflow_time"),
            format!("outflow time ({tag})"),
            "s",
            0.0,
            &|g| g.get(r).and_then(|o| o.outflow_time_s),
        ));
        if k == 0 {
            // the same material at both restraint settings
            out.push(qoi(
                replicas,
                "fill_mass".into(),
                "fill mass".into(),
                "kg",
                mass_floor,
                &|g| g.get(r).map(|o| o.fill_mass_kg),
            ));
        }
        for &t in times_s {
            out.push(qoi(
                replicas,
                format!("{tag}.mass_at_{}s", t_text(t)),
                format!("outflow mass at {} s ({tag})", t_text(t)),
                "kg",
                mass_floor,
                &|g| g.get(r).map(|o| o.at(&o.outflow_mass_kg, t)),
            ));
        }
    }
    out
}

/// The L-box's QoIs: N_pass of each run at each time, Delta N (both runs), the flow front of
/// each run at each time.
fn lbox_quantities(
    restraint: RestraintMode,
    replicas: &[Vec<Rung<'_>>],
    times_s: &[Real],
    count_floor: Real,
) -> Vec<QoiResult> {
    let mut out = Vec::new();
    let runs = restraint.runs();
    for &r in runs {
        let tag = if r { "b" } else { "nb" };
        for &t in times_s {
            out.push(qoi(
                replicas,
                format!("{tag}.n_pass_at_{}s", t_text(t)),
                format!("N_pass at {} s ({tag}, per 12,980)", t_text(t)),
                "particles",
                count_floor,
                &|g| g.get(r).map(|o| o.at(&o.n_pass, t) * count_scale(o)),
            ));
        }
    }
    if restraint == RestraintMode::Both {
        for &t in times_s {
            out.push(qoi(
                replicas,
                format!("delta_n_at_{}s", t_text(t)),
                format!("Delta N at {} s (per 12,980)", t_text(t)),
                "particles",
                count_floor,
                &|g| {
                    let (b, nb) = (g.b?, g.nb?);
                    Some((nb.at(&nb.n_pass, t) - b.at(&b.n_pass, t)) * count_scale(b))
                },
            ));
        }
    }
    for &r in runs {
        let tag = if r { "b" } else { "nb" };
        for &t in times_s {
            out.push(qoi(
                replicas,
                format!("{tag}.front_at_{}s", t_text(t)),
                format!("flow front at {} s ({tag})", t_text(t)),
                "m",
                0.0,
                &|g| g.get(r).map(|o| o.at(&o.front_m, t)),
            ));
        }
    }
    out
}
