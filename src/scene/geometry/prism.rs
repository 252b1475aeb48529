//! Polygons in the plane (area, crossing edges, inside, distances) and the prism: a polygon
//! extruded along an axis.

use super::*;

/// Signed area of a polygon (positive counter-clockwise), m^2.
pub(crate) fn polygon_signed_area(poly: &[[Real; 2]]) -> Real {
    let n = poly.len();
    0.5 * (0..n)
        .map(|i| {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<Real>()
}

pub(super) fn cross2(o: [Real; 2], a: [Real; 2], b: [Real; 2]) -> Real {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

pub(super) fn on_segment(p: [Real; 2], a: [Real; 2], b: [Real; 2]) -> bool {
    p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// Whether closed segments ab and cd share a point.
pub(super) fn segments_touch(a: [Real; 2], b: [Real; 2], c: [Real; 2], d: [Real; 2]) -> bool {
    let (d1, d2) = (cross2(c, d, a), cross2(c, d, b));
    let (d3, d4) = (cross2(a, b, c), cross2(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(a, c, d))
        || (d2 == 0.0 && on_segment(b, c, d))
        || (d3 == 0.0 && on_segment(c, a, b))
        || (d4 == 0.0 && on_segment(d, a, b))
}

/// The first pair of edges (i, j) that cross or overlap, or None for a simple polygon. Edge k
/// joins vertex k and k + 1 (mod n); adjacent edges may only share their common vertex.
pub(crate) fn polygon_crossing(poly: &[[Real; 2]]) -> Option<(usize, usize)> {
    let n = poly.len();
    let edge = |k: usize| (poly[k], poly[(k + 1) % n]);
    for i in 0..n {
        let (a, b) = edge(i);
        // Adjacent edge folding back over this one.
        let (_, c) = edge((i + 1) % n);
        if cross2(a, b, c) == 0.0 {
            let back = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1]);
            if back < 0.0 {
                return Some((i, (i + 1) % n));
            }
        }
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue; // adjacent through vertex 0
            }
            let (c, d) = edge(j);
            if segments_touch(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

/// Distance from p to segment ab.
pub(super) fn segment_distance(p: [Real; 2], a: [Real; 2], b: [Real; 2]) -> Real {
    let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (ap[0] - t * ab[0]).hypot(ap[1] - t * ab[1])
}

/// Even-odd point-in-polygon test.
pub(crate) fn point_in_polygon(p: [Real; 2], poly: &[[Real; 2]]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Below this value of 1 + n_a . n_b (the corner is sharper than about 41 degrees, or reflex
/// beyond about 319), outer layers end square at a corner instead of mitred.
const MITER_MIN: Real = 0.25;

/// A container: a simple polygon in the two other coordinates (in increasing order) extruded
/// along `axis` over [from, to]. Wall edges and, with `caps`, the end faces are walls.
#[derive(Clone, Debug, PartialEq)]
pub struct Prism {
    pub axis: usize,
    pub polygon: Vec<[Real; 2]>,
    pub from: Real,
    pub to: Real,
    /// Per edge: whether it is a wall (edge k joins vertex k and k + 1).
    pub wall: Vec<bool>,
    pub caps: bool,
    /// Outward unit normal of each edge.
    pub(crate) normals: Vec<[Real; 2]>,
}

impl Prism {
    pub fn new(
        axis: usize,
        polygon: Vec<[Real; 2]>,
        from: Real,
        to: Real,
        open_edges: &[usize],
        caps: bool,
    ) -> Prism {
        let n = polygon.len();
        let orientation = polygon_signed_area(&polygon).signum();
        let normals = (0..n)
            .map(|k| {
                let (a, b) = (polygon[k], polygon[(k + 1) % n]);
                let (du, dv) = (b[0] - a[0], b[1] - a[1]);
                let len = du.hypot(dv);
                [orientation * dv / len, -orientation * du / len]
            })
            .collect();
        let wall = (0..n).map(|k| !open_edges.contains(&k)).collect();
        Prism {
            axis,
            polygon,
            from,
            to,
            wall,
            caps,
            normals,
        }
    }

    pub(super) fn to_3d(&self, q: [Real; 2], a: Real) -> Vec3 {
        let [u, v] = other_axes(self.axis);
        let mut p = Vec3::ZERO;
        p[u] = q[0];
        p[v] = q[1];
        p[self.axis] = a;
        p
    }

    pub(crate) fn to_2d(&self, p: Vec3) -> ([Real; 2], Real) {
        let [u, v] = other_axes(self.axis);
        ([p[u], p[v]], p[self.axis])
    }

    pub(crate) fn edge(&self, k: usize) -> ([Real; 2], [Real; 2]) {
        (self.polygon[k], self.polygon[(k + 1) % self.polygon.len()])
    }

    /// Distance in the polygon's plane to the nearest edge (`walls_only`: wall edges only).
    pub(super) fn edge_distance_2d(&self, q: [Real; 2], walls_only: bool) -> Real {
        (0..self.polygon.len())
            .filter(|k| !walls_only || self.wall[*k])
            .map(|k| {
                let (a, b) = self.edge(k);
                segment_distance(q, a, b)
            })
            .fold(Real::INFINITY, Real::min)
    }

    /// Distance to the nearest wall: the wall edges' rectangles and the caps, m.
    pub fn distance(&self, p: Vec3) -> Real {
        let (q, a) = self.to_2d(p);
        let along = a - a.clamp(self.from, self.to);
        let mut d = self.edge_distance_2d(q, true).hypot(along);
        if self.caps {
            let in_plane = if point_in_polygon(q, &self.polygon) {
                0.0
            } else {
                self.edge_distance_2d(q, false)
            };
            d = d
                .min(in_plane.hypot(a - self.from))
                .min(in_plane.hypot(a - self.to));
        }
        d
    }

    /// Strictly inside the prism (edges, caps and the open parts are the border).
    pub fn contains(&self, p: Vec3) -> bool {
        let (q, a) = self.to_2d(p);
        a > self.from && a < self.to && point_in_polygon(q, &self.polygon)
    }

    /// The end of wall edge `k` offset outward by `d` at `vertex`, its end shared with edge
    /// `other`: the mitre point when that edge is a wall, else the offset vertex moved half a
    /// spacing back along the edge (`back`: unit vector from the vertex into the edge), the
    /// centre of the last cell.
    pub(super) fn offset_end(
        &self,
        vertex: [Real; 2],
        k: usize,
        other: usize,
        d: Real,
        back: [Real; 2],
        half: Real,
    ) -> [Real; 2] {
        let nk = self.normals[k];
        if self.wall[other] {
            let no = self.normals[other];
            let c = 1.0 + nk[0] * no[0] + nk[1] * no[1];
            if c > MITER_MIN {
                return [
                    vertex[0] + d * (nk[0] + no[0]) / c,
                    vertex[1] + d * (nk[1] + no[1]) / c,
                ];
            }
        }
        [
            vertex[0] + d * nk[0] + half * back[0],
            vertex[1] + d * nk[1] + half * back[1],
        ]
    }

    /// Layer k, at depth d = (k + 1/2) spacings: each wall edge offset outward by d, from mitre
    /// point to mitre point where it meets another wall edge (square, half a cell short of the
    /// vertex, next to an open edge), with the cells over [from - (k+1) s, to + (k+1) s] along
    /// the axis (over [from, to] without caps); then, with caps, the end faces at depth d
    /// beyond from and to: the centres of a lattice of cells aligned with the polygon's
    /// bounding box, kept inside the polygon or within d of a wall edge.
    pub(super) fn sample_layer(&self, k: usize, spacing: Real, out: &mut Vec<Vec3>) {
        let n = self.polygon.len();
        let d = (k as Real + 0.5) * spacing;
        let grow = (k + 1) as Real * spacing;
        let (a0, a1) = if self.caps {
            (self.from - grow, self.to + grow)
        } else {
            (self.from, self.to)
        };
        let n_axial = intervals(a1 - a0, spacing);
        for e in 0..n {
            if !self.wall[e] {
                continue;
            }
            let (p0, p1) = self.edge(e);
            let len = (p1[0] - p0[0]).hypot(p1[1] - p0[1]);
            let dir = [(p1[0] - p0[0]) / len, (p1[1] - p0[1]) / len];
            let half = 0.5 * spacing;
            let start = self.offset_end(p0, e, (e + n - 1) % n, d, dir, half);
            let end = self.offset_end(p1, e, (e + 1) % n, d, [-dir[0], -dir[1]], half);
            let (du, dv) = (end[0] - start[0], end[1] - start[1]);
            // A short edge can be trimmed away entirely at reflex corners.
            if du * dir[0] + dv * dir[1] < 0.0 {
                continue;
            }
            let n_len = intervals(du.hypot(dv), spacing);
            for s in split(0.0, 1.0, n_len) {
                let q = [lerp(start[0], end[0], s), lerp(start[1], end[1], s)];
                for a in cells(a0, a1, n_axial) {
                    out.push(self.to_3d(q, a));
                }
            }
        }
        if !self.caps {
            return;
        }
        let (mut lo, mut hi) = ([Real::INFINITY; 2], [Real::NEG_INFINITY; 2]);
        for v in &self.polygon {
            for c in 0..2 {
                lo[c] = lo[c].min(v[c]);
                hi[c] = hi[c].max(v[c]);
            }
        }
        let reach = k as i64 + 2;
        let count = |c: usize| ((hi[c] - lo[c]) / spacing).ceil() as i64 + reach;
        let eps = 1e-9 * spacing;
        for cap in [self.from - d, self.to + d] {
            for iv in -reach..=count(1) {
                for iu in -reach..=count(0) {
                    let q = [
                        lo[0] + (iu as Real + 0.5) * spacing,
                        lo[1] + (iv as Real + 0.5) * spacing,
                    ];
                    if point_in_polygon(q, &self.polygon)
                        || self.edge_distance_2d(q, true) <= d + eps
                    {
                        out.push(self.to_3d(q, cap));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::*;
    use super::*;

    #[test]
    fn prism_l_shape_inside_and_distance() {
        let l = l_prism(&[], true);
        // point order: (x, y, z); the polygon is in (x, z)
        assert!(l.contains(Vec3::new(0.5, 0.25, 1.5)));
        assert!(l.contains(Vec3::new(2.5, 0.25, 0.5)));
        assert!(
            !l.contains(Vec3::new(2.0, 0.25, 1.5)),
            "the notch of the L is outside"
        );
        assert!(!l.contains(Vec3::new(0.5, 0.6, 0.5)), "beyond the cap");
        // inside, next to the notch's vertical edge x = 1
        close(l.distance(Vec3::new(0.9, 0.25, 1.5)), 0.1);
        // inside, below the reflex corner (1, 1): to the corner
        close(l.distance(Vec3::new(0.9, 0.25, 0.8)), 0.1f64.hypot(0.2));
        // centre of the long leg: the caps are 0.25 away
        close(l.distance(Vec3::new(2.0, 0.25, 0.5)), 0.25);
        // in the notch, outside: to the notch's vertical edge x = 1
        close(l.distance(Vec3::new(1.3, 0.25, 1.4)), 0.3);
        // without caps, an open top edge (4: (1,2)->(0,2))
        let open = l_prism(&[4], false);
        close(open.distance(Vec3::new(0.5, 0.25, 1.9)), 0.5);
        // above the open edge: to its end vertices (1, 2) and (0, 2)
        close(open.distance(Vec3::new(0.5, 0.25, 2.5)), 0.5f64.hypot(0.5));
        // beyond the extent along the axis: to the rectangle of edge 0 (z = 0)
        close(open.distance(Vec3::new(2.0, -0.3, 0.4)), 0.4f64.hypot(0.3));
        // a clockwise polygon gives the same answers
        let ccw = l_prism(&[], true);
        let cw = Prism::new(
            1,
            ccw.polygon.iter().rev().copied().collect(),
            0.0,
            0.5,
            &[],
            true,
        );
        close(cw.distance(Vec3::new(0.9, 0.25, 1.5)), 0.1);
        assert!(cw.contains(Vec3::new(0.5, 0.25, 1.5)));
    }

    #[test]
    fn polygon_checks() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        close(polygon_signed_area(&square), 1.0);
        assert_eq!(polygon_crossing(&square), None);
        let bowtie = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(polygon_crossing(&bowtie), Some((0, 2)));
        let spike = [[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        assert!(polygon_crossing(&spike).is_some());
    }

    #[test]
    fn square_prism_samples_like_a_box() {
        let p = Prism::new(
            2,
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            0.0,
            1.0,
            &[],
            true,
        );
        let pts = Shape::Prism(p).sample_bounded(0.1, 2).unwrap();
        let b = Shape::Box(unit_box([true; 6]))
            .sample_bounded(0.1, 2)
            .unwrap();
        let (pd, bd) = (dedupe(&pts, 0.1), dedupe(&b, 0.1));
        assert_eq!(pd.len(), bd.len());
        // the same point set, up to order and rounding
        let mut set = PointSet::new(
            &Domain {
                min: Vec3::new(-5.0, -5.0, -5.0),
                max: Vec3::new(5.0, 5.0, 5.0),
                periodic: [false; 3],
            },
            1e-6,
        );
        bd.iter().for_each(|p| assert!(set.insert(*p)));
        pd.iter()
            .for_each(|p| assert!(!set.insert(*p), "{p:?} not on the box's lattice"));
    }
}
