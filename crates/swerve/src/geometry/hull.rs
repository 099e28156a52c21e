//! The convex hull of points in a plane: the footprint of an object on the table
//! (segmentation) and the edge directions of a minimum-area rectangle (bounding boxes).

use nalgebra::Vector2;

/// The convex hull of `points` (Andrew's monotone chain), counter-clockwise, without
/// duplicate or collinear points; fewer than three distinct points are returned as they are
/// (sorted).
pub fn convex_hull(points: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    sorted.dedup();
    if sorted.len() < 3 {
        return sorted;
    }
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(sorted.len() + 1);
    // Pushes `p`, popping the points that would make a clockwise (or no) turn above `floor`.
    let push = |hull: &mut Vec<Vector2<f64>>, p: &Vector2<f64>, floor: usize| {
        while hull.len() >= floor + 2
            && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
        {
            hull.pop();
        }
        hull.push(*p);
    };
    for p in &sorted {
        push(&mut hull, p, 0);
    }
    // The upper chain back from the last point, kept above the lower chain.
    let floor = hull.len() - 1;
    for p in sorted.iter().rev().skip(1) {
        push(&mut hull, p, floor);
    }
    hull.pop();
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_duplicate_and_collinear_points() {
        let points = [
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(1.0, 1.0),
            Vector2::new(0.0, 1.0),
            Vector2::new(0.5, 0.5),
            Vector2::new(0.5, 0.0),
            Vector2::new(0.2, 0.7),
            Vector2::new(0.0, 0.0),
        ];
        let hull = convex_hull(&points);
        assert_eq!(hull.len(), 4, "{hull:?}");
        let area: f64 = (0..4)
            .map(|k| {
                let (a, b) = (hull[k], hull[(k + 1) % 4]);
                a.x * b.y - a.y * b.x
            })
            .sum::<f64>()
            / 2.0;
        assert!((area - 1.0).abs() < 1e-12, "counter-clockwise area {area}");
    }

    #[test]
    fn fewer_than_three_distinct_points_stay() {
        let p = Vector2::new(0.3, -0.2);
        assert_eq!(convex_hull(&[p, p, p]), vec![p]);
        assert_eq!(convex_hull(&[]), Vec::<Vector2<f64>>::new());
        assert_eq!(convex_hull(&[p, Vector2::zeros()]).len(), 2);
    }
}
