//! Euclidean clustering: the connected components of the graph linking points closer than a
//! tolerance, found by breadth-first search over k-d tree radius queries (kiddo's
//! `ImmutableKdTree`).

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Vector3;

use crate::error::{Error, Result};

/// Options of [`euclidean_clusters`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ClusterOptions {
    /// Two points closer than this are in the same cluster (m).
    pub tolerance: f64,
    /// Smaller components are dropped.
    pub min_size: usize,
    /// Larger components are dropped.
    pub max_size: usize,
}

impl ClusterOptions {
    /// Options linking points closer than `tolerance` (m) and keeping the components of
    /// `min_size..=max_size` points (checked by [`euclidean_clusters`]).
    pub fn new(tolerance: f64, min_size: usize, max_size: usize) -> Self {
        Self {
            tolerance,
            min_size,
            max_size,
        }
    }
}

/// The clusters of `points` (finite), as point indices in increasing order, largest cluster
/// first (ties: the one holding the smaller index first).
pub fn euclidean_clusters(
    points: &[Vector3<f64>],
    options: &ClusterOptions,
) -> Result<Vec<Vec<u32>>> {
    if !(options.tolerance > 0.0 && options.tolerance.is_finite()) {
        return Err(Error::invalid(
            "cluster tolerance",
            format!("must be positive and finite, got {}", options.tolerance),
        ));
    }
    if options.min_size > options.max_size {
        return Err(Error::invalid(
            "cluster sizes",
            format!("min {} > max {}", options.min_size, options.max_size),
        ));
    }
    if points.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(Error::invalid(
            "cluster points",
            "contain non-finite coordinates",
        ));
    }
    if points.is_empty() {
        return Ok(Vec::new());
    }
    if points.len() > u32::MAX as usize {
        return Err(Error::invalid("cluster points", "more than 2^32 points"));
    }
    let coords: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&coords)
        .map_err(|e| Error::degenerate("k-d tree", format!("{e:?}")))?;
    let r2 = options.tolerance * options.tolerance;
    let mut visited = vec![false; points.len()];
    let mut clusters = Vec::new();
    let mut queue: Vec<u32> = Vec::new();
    for seed in 0..points.len() {
        if visited[seed] {
            continue;
        }
        visited[seed] = true;
        queue.clear();
        queue.push(seed as u32);
        let mut head = 0;
        while head < queue.len() {
            let q = coords[queue[head] as usize];
            head += 1;
            tree.query(&q)
                .within::<SquaredEuclidean<f64>>(r2)
                .unsorted()
                .visit(|found| {
                    let i = found.item as usize;
                    if !visited[i] {
                        visited[i] = true;
                        queue.push(i as u32);
                    }
                });
        }
        if (options.min_size..=options.max_size).contains(&queue.len()) {
            let mut members = queue.clone();
            members.sort_unstable();
            clusters.push(members);
        }
    }
    clusters.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    Ok(clusters)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separates_blobs_and_applies_sizes() {
        // Two lines of points 1 cm apart, 10 cm from each other, and an isolated point.
        let mut pts: Vec<Vector3<f64>> = (0..30)
            .map(|i| Vector3::new(i as f64 * 0.01, 0.0, 0.0))
            .collect();
        pts.extend((0..20).map(|i| Vector3::new(i as f64 * 0.01, 0.1, 0.0)));
        pts.push(Vector3::new(5.0, 5.0, 5.0));
        let opts = ClusterOptions {
            tolerance: 0.015,
            min_size: 2,
            max_size: 1000,
        };
        let c = euclidean_clusters(&pts, &opts).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[0], (0..30).collect::<Vec<u32>>());
        assert_eq!(c[1], (30..50).collect::<Vec<u32>>());
        let tight = ClusterOptions {
            tolerance: 0.009,
            ..opts
        };
        assert!(euclidean_clusters(&pts, &tight).unwrap().is_empty());
        let capped = ClusterOptions {
            max_size: 25,
            ..opts
        };
        assert_eq!(euclidean_clusters(&pts, &capped).unwrap().len(), 1);
        let joined = ClusterOptions {
            tolerance: 0.2,
            ..opts
        };
        assert_eq!(euclidean_clusters(&pts, &joined).unwrap()[0].len(), 50);
        assert!(euclidean_clusters(&[Vector3::repeat(f64::NAN)], &opts).is_err());
    }
}
