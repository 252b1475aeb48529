//! Integration tests: one binary of modules. Physics tests assert numbers against analytical
//! values on coarse scenes.

mod bingham_dam_break;
mod bingham_film;
mod claims;
mod cli;
mod collapse;
mod concrete;
mod converge;
mod dam_break_front;
mod determinism;
mod ensemble;
mod fit;
mod free_slip_slide;
mod hydrostatic;
mod outlet;
mod poiseuille;
mod report;
mod slump;
mod slurm;
mod split_dt;
mod strain_rate;
mod stress_divergence;
mod sweep;
mod wall_slip;

use calib::scene::{self, SceneSpec};
use calib::sph::world::StopReason;
use calib::sph::{Real, World};

/// The least-squares line y = intercept + slope x through `pts` (x, y): (intercept, slope).
pub fn line_fit(pts: &[(Real, Real)]) -> (Real, Real) {
    let n = pts.len() as Real;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |s, p| (s.0 + p.0, s.1 + p.1));
    let (sxx, sxy) = pts
        .iter()
        .fold((0.0, 0.0), |s, p| (s.0 + p.0 * p.0, s.1 + p.0 * p.1));
    let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    ((sy - slope * sx) / n, slope)
}

/// Parses a scene from TOML text.
pub fn scene_of(text: &str) -> SceneSpec {
    scene::parse_str(text, "test scene").expect("test scene parses")
}

/// Builds the world of a scene.
pub fn world_of(spec: &SceneSpec) -> World {
    World::new(spec.build().expect("test scene builds")).expect("world")
}

/// Mean of values binned by coordinate `axis` into bins of width `dx` starting at `lo`.
pub fn bin_mean(points: &[(Real, Real)], lo: Real, dx: Real, nbins: usize) -> Vec<Option<Real>> {
    let mut s = vec![0.0; nbins];
    let mut c = vec![0usize; nbins];
    for &(z, v) in points {
        let k = ((z - lo) / dx).floor();
        if k >= 0.0 && (k as usize) < nbins {
            s[k as usize] += v;
            c[k as usize] += 1;
        }
    }
    s.iter()
        .zip(&c)
        .map(|(s, &c)| if c > 0 { Some(s / c as Real) } else { None })
        .collect()
}

/// Fluid particle centres behind a wall surface at the world's time: the deepest one's
/// distance to the nearest wall surface (m, the scene's exact geometry) and how many there are.
/// "Behind" is inside a solid body (behind a plane, inside a bar or a thick plate) or, when the
/// scene has a container, outside every container (so a particle above an open top counts:
/// keep such scenes' fluid below their rim).
pub fn wall_penetration(spec: &SceneSpec, w: &World) -> (Real, usize) {
    let geom = spec.geometry().expect("test scene geometry");
    let t = w.time();
    let container = geom.has_container_at(t);
    let mut deepest: Real = 0.0;
    let mut count = 0;
    for &x in &w.fluid.x {
        if geom.body_at(x, t).is_some() || (container && !geom.in_container(x, t)) {
            count += 1;
            deepest = deepest.max(geom.distance_at(x, t));
        }
    }
    (deepest, count)
}

/// The number after `word` in calib's summary line ("computed 3, skipped 1, ...").
pub fn summary_count(stdout: &str, word: &str) -> usize {
    let i = stdout
        .find(&format!("{word} "))
        .unwrap_or_else(|| panic!("no `{word}` in {stdout}"));
    stdout[i + word.len() + 1..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}
