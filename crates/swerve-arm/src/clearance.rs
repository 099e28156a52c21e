//! Whole-arm clearance: the distance between a link's capsule and an obstacle's ellipsoid
//! (the paper's unified ellipsoid, Sec. IV-B, or an object's own), and between a capsule and
//! the table plane; per link and overall minima (beyond the paper, which measures the
//! end-effector only).
//!
//! **Capsule to ellipsoid.** The capsule is the points within `r` of the segment
//! `p(s) = a + s (b - a)`, `s` in `[0, 1]`, so its signed distance to the ellipsoid is
//! `min_s f(s) - r` with `f` the exact signed point-ellipsoid distance (Eberly's root finding,
//! [`Ellipsoid::closest_in_own_frame`], the search of
//! [`Ellipsoid::closest_point_and_signed_distance`] run in the ellipsoid's own frame: the
//! segment is moved there once per query, and the root found at the last query's minimum
//! warm-starts the next query's first evaluation, see [`WarmStart`]). The signed
//! distance to a convex body is a convex function, so `f` is convex along the segment and its
//! derivative is `f'(s) = n(s) . (b - a)`, `n` the outward unit normal at the closest surface
//! point. The minimum is found on the bracket where `f'` changes sign by safeguarded secant
//! steps on `f'`, and bounded below by the intersection of the tangents at the bracket's
//! ends (convexity: `f` lies above every tangent). The search stops when the best value found
//! is within `tolerance` of that lower bound: [`Proximity::distance`] is the value at a point
//! of the segment, [`Proximity::lower_bound`] a certified bound, `distance - lower_bound <=
//! tolerance` (checked against dense sampling in `tests/clearance.rs`). A minimum at an end
//! of the segment (`f'(0) >= 0` or `f'(1) <= 0`) is exact after two evaluations.
//!
//! **Capsule to table.** The plane's signed distance is affine along the segment: its minimum
//! is at an end, exactly.
//!
//! **Culling.** [`bounding_distance`] bounds the distance below from the ellipsoid's
//! bounding sphere (centre, longest semi-axis) and from the unit sphere of its scaled frame in
//! a few flops, so a control tick computes the exact distance only for the pairs near enough
//! to matter; [`bounding_sphere_distance`] is its first half alone, cheaper (no rotation, no
//! division by the axes), enough to cull most far pairs.

use nalgebra::{Matrix3, Unit, Vector3};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::{Error, Result};

use crate::kinematics::Kinematics;
use crate::model::{JointKind, Robot};

/// Iterations of the segment search at most (each one exact point-ellipsoid distance); the
/// secant steps converge in a handful, the cap bounds the loop for non-finite inputs.
const MAX_ITERATIONS: usize = 60;

/// The table top: the plane `normal . p + offset = 0`, the normal pointing up into free space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table {
    /// Unit normal, up.
    pub normal: Unit<Vector3<f64>>,
    /// Offset.
    pub offset: f64,
}

impl Table {
    /// A validated table (the normal is normalised).
    pub fn new(normal: Vector3<f64>, offset: f64) -> Result<Self> {
        swerve::error::ensure_finite("table normal", normal.as_slice())?;
        swerve::error::ensure_finite("table offset", &[offset])?;
        let normal = Unit::try_new(normal, 1e-12)
            .ok_or_else(|| Error::invalid("table normal", "must be non-zero"))?;
        Ok(Self { normal, offset })
    }

    /// A level table whose top is at height `z`.
    pub fn level(z: f64) -> Self {
        Self {
            normal: Vector3::z_axis(),
            offset: -z,
        }
    }

    /// The signed height of `p` above the table.
    #[inline]
    pub fn height(&self, p: &Vector3<f64>) -> f64 {
        self.normal.dot(p) + self.offset
    }
}

/// Where a capsule comes closest to an obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proximity {
    /// The signed distance (m, negative: they overlap) at the best point found: within the
    /// search's tolerance above the true minimum.
    pub distance: f64,
    /// A lower bound of the true minimum (equal to `distance` when the minimum is exact).
    pub lower_bound: f64,
    /// The point of the capsule's axis segment where `distance` is attained.
    pub point: Vector3<f64>,
    /// Its parameter `s` in `[0, 1]` along the segment (a warm start for the next query).
    pub s: f64,
    /// The unit direction that moves the capsule away from the obstacle (the obstacle's
    /// outward normal at its closest point).
    pub normal: Vector3<f64>,
}

/// One evaluation along the segment: `f(s)`, `f'(s)`, the point, the normal and the root of
/// the point-ellipsoid search (a warm start for a query near it).
#[derive(Debug, Clone, Copy)]
struct Sample {
    s: f64,
    f: f64,
    slope: f64,
    point: Vector3<f64>,
    normal: Vector3<f64>,
    root: f64,
}

/// An ellipsoid made ready for capsule queries ([`capsule_ellipsoid_warm`]): its shape
/// matrix's diagonal and its map to the unit ball formed once, for all the capsules of a
/// tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreparedEllipsoid {
    /// The ellipsoid.
    pub ellipsoid: Ellipsoid,
    /// `1 / lambda_i^2`, the diagonal of the shape matrix in the ellipsoid's frame.
    inverse_squares: Vector3<f64>,
    /// `diag(1 / lambda) R^T`: the map to the frame where the ellipsoid is the unit ball.
    to_unit: Matrix3<f64>,
    /// The longest and the shortest semi-axis.
    longest: f64,
    shortest: f64,
}

impl PreparedEllipsoid {
    /// `e` made ready.
    pub fn new(e: &Ellipsoid) -> Self {
        let l = e.semi_axes;
        Self {
            ellipsoid: *e,
            inverse_squares: l.map(|x| 1.0 / (x * x)),
            to_unit: {
                let mut m = e.rotation.transpose();
                for i in 0..3 {
                    m.row_mut(i).scale_mut(1.0 / l[i]);
                }
                m
            },
            longest: l.max(),
            shortest: l.min(),
        }
    }

    /// [`bounding_distance`] with the map to the unit ball formed once (equal to rounding).
    #[inline]
    pub fn bounding_distance(&self, a: &Vector3<f64>, b: &Vector3<f64>, radius: f64) -> f64 {
        let e = &self.ellipsoid;
        let (la, lb) = (a - e.center, b - e.center);
        let sphere = segment_origin_distance(&la, &lb) - self.longest;
        let m = segment_origin_distance(&(self.to_unit * la), &(self.to_unit * lb)) - 1.0;
        let scaled = if m >= 0.0 {
            self.shortest * m
        } else {
            self.longest * m
        };
        sphere.max(scaled) - radius
    }
}

/// The segment and the ellipsoid of one query, the segment also in the ellipsoid's frame.
struct Segment<'a> {
    e: &'a Ellipsoid,
    p: &'a PreparedEllipsoid,
    a: Vector3<f64>,
    ab: Vector3<f64>,
    /// `a` and `b - a` in the ellipsoid's frame.
    local_a: Vector3<f64>,
    local_ab: Vector3<f64>,
}

impl<'a> Segment<'a> {
    fn new(p: &'a PreparedEllipsoid, a: &Vector3<f64>, b: &Vector3<f64>) -> Self {
        let e = &p.ellipsoid;
        Self {
            e,
            p,
            a: *a,
            ab: b - a,
            local_a: e.to_local(a),
            local_ab: e.rotation.tr_mul(&(b - a)),
        }
    }

    /// `f(s)`, its slope and the outward unit normal at the closest point; `root` warm-starts
    /// the point-ellipsoid search (NaN for none).
    #[inline]
    fn sample(&self, s: f64, root: f64) -> Sample {
        let point = self.a + self.ab * s;
        let q = self.local_a + self.local_ab * s;
        let mut root = root;
        let (local, f) = self.e.closest_in_own_frame(&q, &mut root);
        let gradient = self.e.rotation * local.component_mul(&self.p.inverse_squares);
        let normal = gradient.try_normalize(1e-300).unwrap_or_else(|| {
            (point - self.e.center)
                .try_normalize(1e-300)
                .unwrap_or(Vector3::z())
        });
        Sample {
            s,
            f,
            slope: normal.dot(&self.ab),
            point,
            normal,
            root,
        }
    }
}

fn proximity(best: &Sample, lower: f64, radius: f64) -> Proximity {
    Proximity {
        distance: best.f - radius,
        lower_bound: lower.min(best.f) - radius,
        point: best.point,
        s: best.s,
        normal: best.normal,
    }
}

/// The signed distance between the capsule with axis `a`-`b` and radius `radius` and the
/// ellipsoid, to `tolerance` (m); `hint` is a parameter `s` where a nearby query found its
/// minimum (NaN for none), a warm start: inside the segment it splits the bracket, at an end
/// that end is tried first (one evaluation when the minimum stayed there).
pub fn capsule_ellipsoid(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    radius: f64,
    e: &Ellipsoid,
    tolerance: f64,
    hint: f64,
) -> Proximity {
    capsule_ellipsoid_within(a, b, radius, e, tolerance, hint, f64::INFINITY)
}

/// [`capsule_ellipsoid`], stopping as soon as the lower bound reaches `enough` (m): a caller
/// that only acts on nearer pairs learns that this one is not, without the exact value.
pub fn capsule_ellipsoid_within(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    radius: f64,
    e: &Ellipsoid,
    tolerance: f64,
    hint: f64,
    enough: f64,
) -> Proximity {
    let mut warm = WarmStart {
        s: hint,
        root: f64::NAN,
    };
    capsule_ellipsoid_warm(
        a,
        b,
        radius,
        &PreparedEllipsoid::new(e),
        tolerance,
        &mut warm,
        enough,
    )
}

/// Where the last query of a capsule-ellipsoid pair found its minimum: a warm start for the
/// next one ([`capsule_ellipsoid_warm`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WarmStart {
    /// The parameter `s` of the minimum along the segment (NaN for none).
    pub s: f64,
    /// The point-ellipsoid search's root there (NaN for none).
    pub root: f64,
}

impl WarmStart {
    /// No warm start.
    pub const NONE: Self = Self {
        s: f64::NAN,
        root: f64::NAN,
    };
}

/// [`capsule_ellipsoid_within`] for a prepared ellipsoid, warm-started by `warm` (the
/// segment's parameter as `hint`, and the point-ellipsoid search's root at that parameter),
/// which receives this query's.
pub fn capsule_ellipsoid_warm(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    radius: f64,
    e: &PreparedEllipsoid,
    tolerance: f64,
    warm: &mut WarmStart,
    enough: f64,
) -> Proximity {
    let segment = Segment::new(e, a, b);
    let (hint, root) = (warm.s, warm.root);
    let best = search(&segment, radius, tolerance, hint, root, enough);
    *warm = WarmStart {
        s: best.0.s,
        root: best.0.root,
    };
    proximity(&best.0, best.1, radius)
}

/// The search of [`capsule_ellipsoid_within`]: the best sample and the lower bound.
fn search(
    segment: &Segment<'_>,
    radius: f64,
    tolerance: f64,
    hint: f64,
    root: f64,
    enough: f64,
) -> (Sample, f64) {
    if segment.ab.norm_squared() < 1e-24 {
        let at_a = segment.sample(0.0, root);
        return (at_a, at_a.f);
    }
    // The bracket [lo, hi] with f'(lo) < 0 < f'(hi), or an end that is the minimum.
    let (mut lo, mut hi) = if hint > 0.0 && hint < 1.0 {
        let h = segment.sample(hint, root);
        if h.slope < 0.0 {
            let end = segment.sample(1.0, f64::NAN);
            if end.slope <= 0.0 {
                return (end, end.f);
            }
            (h, end)
        } else {
            let start = segment.sample(0.0, f64::NAN);
            if start.slope >= 0.0 {
                return (start, start.f);
            }
            (start, h)
        }
    } else if hint >= 1.0 {
        // The last minimum was at the end: look there first.
        let end = segment.sample(1.0, root);
        if end.slope <= 0.0 {
            return (end, end.f);
        }
        let start = segment.sample(0.0, f64::NAN);
        if start.slope >= 0.0 {
            return (start, start.f);
        }
        (start, end)
    } else {
        let start = segment.sample(0.0, root);
        if start.slope >= 0.0 {
            return (start, start.f);
        }
        let end = segment.sample(1.0, f64::NAN);
        if end.slope <= 0.0 {
            return (end, end.f);
        }
        (start, end)
    };
    let mut best = if lo.f <= hi.f { lo } else { hi };
    let mut lower = f64::NEG_INFINITY;
    for iteration in 0..MAX_ITERATIONS {
        // Convexity: f lies above the tangents at lo and hi, which meet in the bracket.
        let denominator = lo.slope - hi.slope;
        if denominator < 0.0 {
            let s_meet = (hi.f - lo.f + lo.slope * lo.s - hi.slope * hi.s) / denominator;
            lower = lower.max(lo.f + lo.slope * (s_meet - lo.s));
        }
        if best.f - lower <= tolerance || lower - radius >= enough || hi.s - lo.s <= 1e-12 {
            break;
        }
        // A secant step on f' (the root of the line through the slopes), kept inside the
        // bracket's middle 90 %; every fourth step bisects, so the bracket always shrinks.
        let width = hi.s - lo.s;
        let secant = lo.s - lo.slope * width / (hi.slope - lo.slope);
        let s = if iteration % 4 == 3 || !secant.is_finite() {
            lo.s + 0.5 * width
        } else {
            secant.clamp(lo.s + 0.05 * width, hi.s - 0.05 * width)
        };
        let next = segment.sample(s, best.root);
        if next.f < best.f {
            best = next;
        }
        if next.slope < 0.0 {
            lo = next;
        } else if next.slope > 0.0 {
            hi = next;
        } else {
            lower = next.f;
            break;
        }
    }
    (best, lower)
}

/// The signed distance between the capsule and the table (exact: at an end of its axis).
pub fn capsule_table(a: &Vector3<f64>, b: &Vector3<f64>, radius: f64, table: &Table) -> Proximity {
    let (ha, hb) = (table.height(a), table.height(b));
    let (point, h, s) = if ha <= hb {
        (*a, ha, 0.0)
    } else {
        (*b, hb, 1.0)
    };
    Proximity {
        distance: h - radius,
        lower_bound: h - radius,
        point,
        s,
        normal: table.normal.into_inner(),
    }
}

/// The distance from the origin to the segment `a`-`b`.
#[inline]
fn segment_origin_distance(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let length_sq = ab.norm_squared();
    let s = if length_sq > 0.0 {
        (-a.dot(&ab) / length_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * s).norm()
}

/// The first of [`bounding_distance`]'s two bounds alone, from the ellipsoid's bounding
/// sphere: the distance from the centre to the axis segment, less the longest semi-axis and
/// the capsule's radius (never above [`bounding_distance`], bit for bit: a caller that culls
/// by it needs the second bound only for the pairs it does not cull).
#[inline]
pub fn bounding_sphere_distance(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    radius: f64,
    e: &Ellipsoid,
) -> f64 {
    let (la, lb) = (a - e.center, b - e.center);
    (segment_origin_distance(&la, &lb) - e.semi_axes.max()) - radius
}

/// A lower bound of the capsule-ellipsoid distance in a few flops, the larger of two:
/// - the bounding sphere's: the distance from the centre to the axis segment, less the longest
///   semi-axis;
/// - the unit sphere's in the ellipsoid's scaled frame (`u = diag(1 / lambda) R^T (p - c)`,
///   where the ellipsoid is the unit ball and the segment stays a segment): that map stretches
///   no distance by more than `1 / lambda_min`, so outside `lambda_min (|u|_segment - 1)`
///   bounds the distance below (inside, a point `1 - |u|` from the unit sphere is at most
///   `lambda_max (1 - |u|)` deep: `lambda_max (|u| - 1)`);
///
/// less the capsule's radius.
#[inline]
pub fn bounding_distance(a: &Vector3<f64>, b: &Vector3<f64>, radius: f64, e: &Ellipsoid) -> f64 {
    let (la, lb) = (a - e.center, b - e.center);
    let sphere = segment_origin_distance(&la, &lb) - e.semi_axes.max();
    let (ua, ub) = (
        e.rotation.tr_mul(&la).component_div(&e.semi_axes),
        e.rotation.tr_mul(&lb).component_div(&e.semi_axes),
    );
    let m = segment_origin_distance(&ua, &ub) - 1.0;
    let scaled = if m >= 0.0 {
        e.semi_axes.min() * m
    } else {
        e.semi_axes.max() * m
    };
    sphere.max(scaled) - radius
}

/// Per link, whether the table clearance leaves it out: the base link, and the link that
/// turns with the first joint when that joint is a rotation about the base link's z axis (the
/// robot stands on its base's x-y plane, so that column stands on the table by construction).
pub fn table_exempt(robot: &Robot) -> Vec<bool> {
    let column = robot.joints.first().is_some_and(|j| {
        let axis = j.origin.rotation * j.axis.into_inner();
        j.kind == JointKind::Revolute && axis.cross(&Vector3::z()).norm() < 1e-6
    });
    robot
        .links
        .iter()
        .map(|l| l.frame == 0 || (column && l.frame == 1))
        .collect()
}

/// Per link, its smallest clearance to the obstacles and to the table.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkClearances {
    /// Per link (in [`Robot::links`] order): the smallest signed distance of its capsules to
    /// any obstacle (m; +inf without obstacles).
    pub obstacles: Vec<f64>,
    /// Per link: the smallest signed distance to the table (m; +inf without a table or for
    /// an exempt link).
    pub table: Vec<f64>,
}

impl LinkClearances {
    /// The smallest clearance to the obstacles over all links.
    pub fn min_obstacles(&self) -> f64 {
        self.obstacles.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The smallest clearance to the table over all links.
    pub fn min_table(&self) -> f64 {
        self.table.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// Every link's clearance at the configuration `kinematics` was last updated to, each pair
/// to `tolerance` (the lower bounds are reported: conservative). `exempt` (from
/// [`table_exempt`]) leaves links out of the table's clearance.
pub fn link_clearances(
    kinematics: &Kinematics,
    links: usize,
    obstacles: &[Ellipsoid],
    table: Option<&Table>,
    exempt: &[bool],
    tolerance: f64,
) -> LinkClearances {
    let mut out = LinkClearances {
        obstacles: vec![f64::INFINITY; links],
        table: vec![f64::INFINITY; links],
    };
    for (c, capsule) in kinematics.capsules().iter().enumerate() {
        let l = kinematics.capsule_link(c);
        for e in obstacles {
            let p = capsule_ellipsoid(
                &capsule.a,
                &capsule.b,
                capsule.radius,
                e,
                tolerance,
                f64::NAN,
            );
            out.obstacles[l] = out.obstacles[l].min(p.lower_bound);
        }
        if let Some(t) = table
            && !exempt.get(l).copied().unwrap_or(false)
        {
            let p = capsule_table(&capsule.a, &capsule.b, capsule.radius, t);
            out.table[l] = out.table[l].min(p.distance);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use nalgebra::{Rotation3, Vector3};
    use swerve::geometry::ellipsoid::Ellipsoid;

    use super::{PreparedEllipsoid, Segment};

    /// The frame-local samples, cold and warm-started by the last sample's root, agree with
    /// the general point-ellipsoid routine along segments through, beside and far from
    /// rotated ellipsoids of ratios up to 20:1 (inside and outside, on the principal planes):
    /// distances to 1e-12 m, normals to 1e-6 outside; and the prepared bound equals the
    /// general one.
    #[test]
    fn local_samples_match_the_general_distance() {
        let mut state = 0x2019_u64;
        let mut uniform = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut worst = 0.0f64;
        for case in 0..400 {
            let axes = Vector3::new(
                0.01 + 0.2 * uniform(),
                0.01 + 0.2 * uniform(),
                0.01 + 0.2 * uniform(),
            );
            let rotation =
                Rotation3::from_euler_angles(6.0 * uniform(), 6.0 * uniform(), 6.0 * uniform());
            let center = Vector3::new(uniform(), uniform(), uniform());
            let e = Ellipsoid::new(center, axes, rotation.into_inner()).unwrap();
            let spread = if case % 2 == 0 { 0.1 } else { 0.6 };
            let mut point = || {
                center + Vector3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5) * spread
            };
            let (a, mut b) = (point(), point());
            if case % 7 == 0 {
                // Along a principal plane of the ellipsoid: the shortest axis's coordinate 0.
                let shortest = axes.imin();
                let mut local = e.to_local(&b);
                local[shortest] = -e.to_local(&a)[shortest];
                b = e.center + e.rotation * local;
                let mid = 0.5 * (a + b);
                let prepared = PreparedEllipsoid::new(&e);
                let segment = Segment::new(&prepared, &a, &b);
                let at = segment.sample(0.5, f64::NAN);
                let (_, reference) = e.closest_point_and_signed_distance(&mid);
                worst = worst.max((at.f - reference).abs());
            }
            let prepared = PreparedEllipsoid::new(&e);
            let bound = super::bounding_distance(&a, &b, 0.01, &e);
            assert!((prepared.bounding_distance(&a, &b, 0.01) - bound).abs() < 1e-12);
            let segment = Segment::new(&prepared, &a, &b);
            let mut root = f64::NAN;
            for i in 0..=20 {
                let s = i as f64 / 20.0;
                for warm in [f64::NAN, root] {
                    let at = segment.sample(s, warm);
                    let (closest, reference) =
                        e.closest_point_and_signed_distance(&(a + (b - a) * s));
                    worst = worst.max((at.f - reference).abs());
                    // Outside, the closest point is unique and the normal points from it to
                    // the query (inside, near the plane of the longest axes, two mirrored
                    // closest points tie: the distances agree, the normals need not).
                    let outward = at.point - closest;
                    if reference > 1e-6 {
                        assert!(
                            (at.normal - outward.normalize()).norm() < 1e-6,
                            "case {case} s {s}: {at:?} vs {closest}"
                        );
                    }
                    root = at.root;
                }
            }
        }
        assert!(worst < 1e-12, "{worst}");
    }
}
