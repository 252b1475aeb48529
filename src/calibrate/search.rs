//! The fit's searches: the multilevel search and the argmin optimisers (Nelder-Mead, PSO)
//! behind one objective, with their progress observer and start point.

use super::*;
use argmin::core::Solver;

pub(super) struct Problem<'o, 'a> {
    obj: &'o Objective<'a>,
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<Real>;
    type Output = Real;
    fn cost(&self, p: &Vec<Real>) -> Result<Real, argmin::core::Error> {
        self.obj
            .cost_unit([p[0], p[1]])
            .map_err(|e| argmin::core::Error::msg(e.to_string()))
    }
}

/// Where progress lines go (shared with argmin's observer, which must be 'static).
pub(super) type ProgressSink = Arc<Mutex<dyn FnMut(&Progress) + Send>>;

pub(super) struct Observer {
    bounds: Bounds,
    level: String,
    gamma_f: Real,
    evaluations: Arc<AtomicU64>,
    simulations: Arc<AtomicU64>,
    sink: ProgressSink,
}

/// The unit-coordinate point of a solver's parameter (a vector, or a PSO particle).
trait UnitPoint {
    fn unit(&self) -> [Real; 2];
}

impl UnitPoint for Vec<Real> {
    fn unit(&self) -> [Real; 2] {
        [self[0], self[1]]
    }
}

impl UnitPoint for argmin::solver::particleswarm::Particle<Vec<Real>, Real> {
    fn unit(&self) -> [Real; 2] {
        [self.position[0], self.position[1]]
    }
}

impl<I> Observe<I> for Observer
where
    I: State<Float = Real>,
    I::Param: UnitPoint,
{
    fn observe_iter(&mut self, state: &I, _kv: &KV) -> Result<(), argmin::core::Error> {
        let best = state
            .get_best_param()
            .map(|p| self.bounds.to_pa(p.unit()))
            .unwrap_or([Real::NAN; 2]);
        let p = Progress {
            level: self.level.clone(),
            best_d_sigma_pa: self.gamma_f * best[1] - self.gamma_f * self.gamma_f * best[0],
            iteration: state.get_iter(),
            evaluations: self.evaluations.load(Ordering::Relaxed),
            simulations: self.simulations.load(Ordering::Relaxed),
            best_cost_kg: state.get_best_cost(),
            best_pa: best,
        };
        if let Ok(mut f) = self.sink.lock() {
            f(&p);
        }
        Ok(())
    }
}

/// The search's start, Pa: `--start` or the middle of the bounds, which must hold it.
pub(super) fn start_point(job: &FitJob) -> Result<[Real; 2], FitError> {
    let b = job.bounds;
    let start = job
        .start_pa
        .unwrap_or([0.5 * (b.a_pa.0 + b.a_pa.1), 0.5 * (b.b_pa.0 + b.b_pa.1)]);
    if !b.contains(start) {
        return Err(FitError::BadJob(format!(
            "start a = {}, b = {} Pa lies outside the bounds a={}:{},b={}:{}",
            start[0], start[1], b.a_pa.0, b.a_pa.1, b.b_pa.0, b.b_pa.1
        )));
    }
    Ok(start)
}

/// The multilevel search (coarse levels, then space mapping at `job.dx_m`), with `run_nb`
/// beside it.
pub(super) fn multilevel_search(
    job: &FitJob,
    base: &ConcreteCase,
    obj: &Objective<'_>,
    cache: &SimCache,
    sink: ProgressSink,
    run_nb: impl FnOnce() -> Result<cache::Run, FitError> + Send,
) -> Result<(Search, Result<cache::Run, FitError>), FitError> {
    let spec = &job.multilevel;
    crate::check::positive("coarse dx", spec.coarse_dx_m)
        .map_err(|e| FitError::BadJob(format!("multilevel: {e}")))?;
    let one_level = spec.coarse_dx_m <= job.dx_m * (1.0 + 1e-9);
    let mut cbase = base.clone();
    cbase.dx_m = spec.coarse_dx_m;
    let cobj = Objective::new(&job.data, cbase, job.bounds, cache);
    let (r, nb) = rayon::join(
        || {
            let mut f = |s: &multilevel::Step<'_>| {
                if let Ok(mut g) = sink.lock() {
                    g(&Progress {
                        level: s.level.to_string(),
                        best_d_sigma_pa: s.best_d_sigma_pa,
                        iteration: 0,
                        evaluations: 0,
                        simulations: s.simulations,
                        best_cost_kg: s.best_cost_kg,
                        best_pa: s.best_pa,
                    })
                }
            };
            let coarse = if one_level { obj } else { &cobj };
            multilevel::run(coarse, obj, one_level, spec, &mut f)
        },
        run_nb,
    );
    let (m, best) = r?;
    let points: u64 = m.levels.iter().map(|l| l.points.len() as u64).sum();
    let termination = format!(
        "multilevel: {}",
        m.levels
            .iter()
            .map(|l| format!("{} points at {}", l.points.len(), l.name))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let search = Search {
        best,
        iterations: m.levels.last().map_or(0, |l| l.points.len() as u64),
        evaluations: points,
        termination,
        uncertainty: None,
        uncertainty_error: None,
        multilevel: Some(m),
    };
    Ok((search, nb))
}

/// An argmin search (Nelder-Mead, PSO) from `start`, then the uncertainty at its best point
/// with `run_nb` beside it.
pub(super) fn optimiser_search(
    job: &FitJob,
    base: &ConcreteCase,
    start: [Real; 2],
    obj: &Objective<'_>,
    cache: &SimCache,
    sink: ProgressSink,
    run_nb: impl FnOnce() -> Result<cache::Run, FitError> + Send,
) -> Result<(Search, Result<cache::Run, FitError>), FitError> {
    let b = job.bounds;
    let observer = Observer {
        bounds: b,
        level: format!("{:.1} mm", 1e3 * job.dx_m),
        gamma_f: base.mix.mix.restraint.strain_limit,
        evaluations: obj.evaluation_counter(),
        simulations: cache.miss_counter(),
        sink,
    };
    let (best_u, iterations, termination) = run_optimiser(job, obj, b.to_unit(start), observer)?;
    let best_u = [best_u[0].clamp(0.0, 1.0), best_u[1].clamp(0.0, 1.0)];
    let best = b.to_pa(best_u);
    let evaluations = obj.evaluations();
    // uncertainty and the no-restraint curve in parallel
    let (unc, nb) = rayon::join(|| uncertainty::analyse(obj, best), run_nb);
    let (uncertainty, uncertainty_error) = match unc {
        Ok(u) => (Some(u), None),
        Err(FitError::Uncertainty(m)) => (None, Some(m)),
        Err(e) => return Err(e),
    };
    let search = Search {
        best,
        iterations,
        evaluations,
        termination,
        uncertainty,
        uncertainty_error,
        multilevel: None,
    };
    Ok((search, nb))
}

/// What a search found.
pub(super) struct Search {
    pub(super) best: [Real; 2],
    pub(super) iterations: u64,
    pub(super) evaluations: u64,
    pub(super) termination: String,
    pub(super) uncertainty: Option<Uncertainty>,
    pub(super) uncertainty_error: Option<String>,
    pub(super) multilevel: Option<MultilevelReport>,
}

pub(super) fn run_optimiser(
    job: &FitJob,
    obj: &Objective<'_>,
    u0: [Real; 2],
    observer: Observer,
) -> Result<([Real; 2], u64, String), FitError> {
    match job.method {
        Method::Multilevel => Err(FitError::BadJob(
            "the multilevel method has no argmin optimiser loop".into(),
        )),
        Method::NelderMead => {
            let f = job.simplex_fraction;
            let mut simplex = vec![u0];
            for j in 0..2 {
                let mut v = u0;
                v[j] = if u0[j] + f <= 1.0 {
                    u0[j] + f
                } else {
                    u0[j] - f
                };
                simplex.push(v);
            }
            // argmin evaluates the initial simplex one by one: simulate it in parallel first
            obj.prefetch_unit(&simplex)?;
            let solver = NelderMead::new(simplex.iter().map(|v| v.to_vec()).collect())
                .with_sd_tolerance(job.cost_tolerance_kg)
                .map_err(optimiser_error)?;
            execute(
                obj,
                solver,
                |s| s.max_iters(job.max_iters),
                observer,
                "point",
            )
        }
        Method::Pso => {
            let solver = ParticleSwarm::new((vec![0.0, 0.0], vec![1.0, 1.0]), job.particles)
                .with_rng_generator(rand::rngs::StdRng::seed_from_u64(job.seed));
            execute(
                obj,
                solver,
                |s| s.max_iters(job.max_iters),
                observer,
                "particle",
            )
        }
    }
}

fn optimiser_error(e: argmin::core::Error) -> FitError {
    FitError::Optimiser(format!("{e:#}"))
}

/// Runs the argmin `solver` on the fit's cost, its state set up by `configure` (the iteration
/// cap), with the progress `observer`: the best point in unit coordinates (`what` names it where
/// there is none), the iterations and why it stopped.
fn execute<'o, 'a, S, I>(
    obj: &'o Objective<'a>,
    solver: S,
    configure: impl FnOnce(I) -> I,
    observer: Observer,
    what: &str,
) -> Result<([Real; 2], u64, String), FitError>
where
    S: Solver<Problem<'o, 'a>, I>,
    I: State<Float = Real>,
    I::Param: UnitPoint,
{
    let res = Executor::new(Problem { obj }, solver)
        .configure(configure)
        .add_observer(observer, ObserverMode::Always)
        .run()
        .map_err(optimiser_error)?;
    let st = res.state();
    let p = st
        .get_best_param()
        .map(UnitPoint::unit)
        .ok_or_else(|| FitError::Optimiser(format!("no best {what}")))?;
    Ok((p, st.get_iter(), format!("{}", st.get_termination_status())))
}
