//! The exact closest point of an axis-aligned ellipse or ellipsoid to a query point: the robust
//! root finding on the Lagrange multiplier of D. Eberly, "Distance from a point to an ellipse,
//! an ellipsoid, or a hyperellipsoid" (docs/design.md §3).
//!
//! Everything here works in the shape's own frame, in the first quadrant / octant: semi-axes
//! `e` sorted in decreasing order, query `y` with non-negative components (the callers reflect
//! the query into that orthant and the result back; the closest point of a point in an orthant
//! lies in the same orthant).
//!
//! The closest point `x` satisfies `x_i = e_i^2 y_i / (t + e_i^2)` for the multiplier `t` of the
//! constraint `sum (x_i / e_i)^2 = 1`. With `z_i = y_i / e_i`, `r_i = (e_i / e_last)^2` and the
//! shifted, scaled multiplier `w = t / e_last^2 + 1`, `t` is the unique root with `w > 0` of
//!
//! `G(w) = sum_i (r_i z_i / (w + r_i - 1))^2 - 1`,
//!
//! which is convex and strictly decreasing for `w > 0` when `z_last > 0`. Eberly bisects on
//! `t + e_last^2`; the shifted variable `w` keeps full relative precision when the root is
//! tiny (queries near the longest axis, inside). The root is found by Newton's method on
//! `(G + 1)^(-1/2) = 1` (linear in `w` for a single term) safeguarded by bisection on the
//! bracket `[max(z_last, max_i r_i z_i - r_i + 1), 1]` (inside) or `[.., |r z|]` (outside),
//! from a nearby query's root or else the root of `G`'s tangent at `w = 1` (a lower bound,
//! close to the root near the surface: a third off the exact distances of a fitted cloud):
//! about 3 iterations on average (up to ~10 for 100:1 shapes) instead of Eberly's ~60
//! bisections. Valid for axis ratios up to ~1e150 (beyond, `r_i` overflows and the result is
//! NaN, never a panic).

/// Newton/bisection steps at most; Newton converges in well under 10 for any query, the cap
/// only bounds the loop for non-finite inputs.
const MAX_ITERATIONS: usize = 128;

/// Relative Newton step below which the iterate after that step is taken as the root: Newton
/// converges quadratically, so its error is then of the order of the square of the step,
/// far below the root's rounding error.
const NEWTON_TOLERANCE: f64 = 1e-8;

/// Relative bracket width at which the bisection stops (a few ulps).
const BRACKET_TOLERANCE: f64 = 4.0 * f64::EPSILON;

/// `|v|` without overflow or underflow for huge or tiny components.
#[inline]
fn robust_norm<const N: usize>(v: &[f64; N]) -> f64 {
    let scale = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    v.iter()
        .map(|x| (x / scale) * (x / scale))
        .sum::<f64>()
        .sqrt()
        * scale
}

/// The closest point on the axis-aligned ellipse/ellipsoid with semi-axes `e` (decreasing)
/// to the query `y = e * z` with `z >= 0`, `z_last > 0`, given `g = |z|^2 - 1`.
///
/// `root` is a warm start: a previous root `w` for a nearby query (used only if it lies in
/// the bracket; NaN for none); the root found is written back.
#[inline]
fn lagrange_closest<const N: usize>(
    e: &[f64; N],
    z: &[f64; N],
    g: f64,
    root: &mut f64,
) -> [f64; N] {
    let inverse_last = 1.0 / e[N - 1];
    let mut r_minus_1 = [0.0; N];
    let mut rz = [0.0; N];
    let mut rz_squared = 0.0;
    for i in 0..N {
        let ratio = e[i] * inverse_last;
        // (e_i^2 - e_last^2) / e_last^2 without the cancellation of r_i - 1.
        r_minus_1[i] = (ratio - 1.0) * (ratio + 1.0);
        rz[i] = ratio * ratio * z[i];
        rz_squared += rz[i] * rz[i];
    }
    // G(w) >= 0 where any one term reaches 1, i.e. at w = r_i z_i - (r_i - 1) (and at
    // w = z_last): the largest such w is the tightest cheap lower end of the bracket.
    let mut lo = z[N - 1];
    for i in 0..N {
        lo = lo.max(rz[i] - r_minus_1[i]);
    }
    let mut hi = if g < 0.0 {
        1.0
    } else if rz_squared.is_finite() {
        rz_squared.sqrt()
    } else {
        robust_norm(&rz)
    };
    // Without a usable warm start: the root of G's tangent at w = 1 (the query's own
    // multiplier were it on the surface), `1 + g / (2 sum z_i^2 / r_i)`, a lower bound of the
    // root since G is convex and decreasing, and close to it near the surface.
    let mut w = if *root > lo && *root < hi {
        *root
    } else {
        let mut curvature = 0.0;
        for i in 0..N {
            let inverse_ratio = e[N - 1] / e[i];
            curvature += (z[i] * inverse_ratio) * (z[i] * inverse_ratio);
        }
        let tangent_root = 1.0 + 0.5 * g / curvature;
        if tangent_root > lo && tangent_root < hi {
            tangent_root
        } else {
            lo
        }
    };
    for _ in 0..MAX_ITERATIONS {
        let mut sum = 0.0;
        let mut slope = 0.0;
        for i in 0..N {
            let inverse = 1.0 / (w + r_minus_1[i]);
            let ratio = rz[i] * inverse;
            let sq = ratio * ratio;
            sum += sq;
            slope -= 2.0 * sq * inverse;
        }
        if sum > 1.0 {
            lo = w;
        } else if sum < 1.0 {
            hi = w;
        } else {
            break;
        }
        // Newton on S(w)^(-1/2) = 1 with S = G + 1, which is exactly linear in w when one
        // term dominates (far queries), instead of on G itself.
        let newton = w + 2.0 * sum * (1.0 - sum.sqrt()) / slope;
        if (newton - w).abs() <= NEWTON_TOLERANCE * w {
            // (min/max, not clamp: rounding may leave lo an ulp above hi.)
            w = newton.max(lo).min(hi);
            break;
        }
        w = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo <= BRACKET_TOLERANCE * hi {
            break;
        }
    }
    *root = w;
    let mut x = [0.0; N];
    for i in 0..N {
        x[i] = e[i] * rz[i] / (w + r_minus_1[i]);
    }
    x
}

/// `|x - y|`, falling back to the overflow-free norm only when the plain sum of squares
/// overflows (NaN stays NaN).
#[inline]
pub(crate) fn euclidean_distance<const N: usize>(x: &[f64; N], y: &[f64; N]) -> f64 {
    let mut d = [0.0; N];
    let mut sum = 0.0;
    for i in 0..N {
        d[i] = x[i] - y[i];
        sum += d[i] * d[i];
    }
    if sum != f64::INFINITY {
        sum.sqrt()
    } else {
        robust_norm(&d)
    }
}

/// The closest point to `y >= 0` on the ellipse with semi-axes `e[0] >= e[1] > 0`, and
/// `g = F(y) - 1` (negative inside).
#[inline]
pub(crate) fn closest_on_ellipse(e: [f64; 2], y: [f64; 2]) -> ([f64; 2], f64) {
    let z = [y[0] / e[0], y[1] / e[1]];
    let g = z[0] * z[0] + z[1] * z[1] - 1.0;
    if g == 0.0 {
        return (y, 0.0);
    }
    if y[1] > 0.0 {
        let mut no_warm_start = f64::NAN;
        return (lagrange_closest(&e, &z, g, &mut no_warm_start), g);
    }
    // On the major axis: inside and close to the centre the closest point leaves the axis
    // (the evolute's cusp is at (e0^2 - e1^2) / e0); elsewhere it is the vertex.
    let numerator = e[0] * y[0];
    let denominator = (e[0] - e[1]) * (e[0] + e[1]);
    if numerator < denominator {
        let x0_over_e0 = numerator / denominator;
        (
            [
                e[0] * x0_over_e0,
                e[1] * (1.0 - x0_over_e0 * x0_over_e0).sqrt(),
            ],
            g,
        )
    } else {
        ([e[0], 0.0], g)
    }
}

/// The closest point to `y >= 0` on the ellipsoid with semi-axes `e[0] >= e[1] >= e[2] > 0`,
/// and `g = F(y) - 1` (negative inside). `root`: the warm start of the root finding (see
/// `lagrange_closest`), set to NaN when the answer needs no root.
#[inline]
pub(crate) fn closest_on_ellipsoid(e: [f64; 3], y: [f64; 3], root: &mut f64) -> ([f64; 3], f64) {
    let z = [y[0] / e[0], y[1] / e[1], y[2] / e[2]];
    let g = z[0] * z[0] + z[1] * z[1] + z[2] * z[2] - 1.0;
    if y[2] > 0.0 && g != 0.0 {
        return (lagrange_closest(&e, &z, g, root), g);
    }
    *root = f64::NAN;
    if g == 0.0 {
        return (y, 0.0);
    }
    // In the plane of the two longest axes: the closest point leaves that plane only for
    // inside queries within the region bounded by the evolute (Eberly's case y2 = 0).
    let numerators = [e[0] * y[0], e[1] * y[1]];
    let denominators = [(e[0] - e[2]) * (e[0] + e[2]), (e[1] - e[2]) * (e[1] + e[2])];
    if numerators[0] < denominators[0] && numerators[1] < denominators[1] {
        let q = [
            numerators[0] / denominators[0],
            numerators[1] / denominators[1],
        ];
        let discriminant = 1.0 - q[0] * q[0] - q[1] * q[1];
        if discriminant > 0.0 {
            return ([e[0] * q[0], e[1] * q[1], e[2] * discriminant.sqrt()], g);
        }
    }
    let (x, _) = closest_on_ellipse([e[0], e[1]], [y[0], y[1]]);
    ([x[0], x[1], 0.0], g)
}
