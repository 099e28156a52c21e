//! The perception pipeline (Sec. V-D): a depth-camera cloud -> the table plane and one
//! unified system-obstacle ellipsoid per object (Sec. IV-B), in the world frame when the
//! camera pose is known.
//!
//! Per object: its voxels (the segmentation's down-sampled points; at most `max_fit_points`
//! of them, evenly strided), the ellipsoid of eq. (11) fitted to them (`raw`, the object
//! alone), the superquadric of eq. (10-11) fitted to them (the raw descriptor of Sec. IV-A,
//! which keeps a box's or a cylinder's extents), and the ellipsoid fitted to the dilation
//! by the end-effector's box ([`dilate`], Fig. 5) of the voxels and the superquadric's
//! surface, which stands for the side the camera did not see
//! ([`PerceptionOptions::complete_unseen`]), grown to contain that dilation: that last
//! ellipsoid is the descriptor every later step (P-plane section, regressor chain, cost
//! rings) uses.

use nalgebra::{Isometry3, Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::geometry::bounding_box::OrientedBox;
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::fit::{
    EllipsoidFit, FitCost, FitOptions, SuperquadricFit, bounding_ellipsoid, fit_ellipsoid,
    fit_superquadric, fit_superquadric_from,
};
use crate::geometry::superquadric::Superquadric;
use crate::perception::cloud::PointCloud;
use crate::perception::dilation::{EndEffectorBox, dilate};
use crate::perception::plane::TablePlane;
use crate::perception::segmentation::{FIRST_OBJECT, SegmentationOptions, segment};

/// Options of [`perceive`].
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct PerceptionOptions {
    /// Voxel size, table detection, plane threshold and RANSAC seed, cluster tolerance and
    /// min/max cluster sizes (in voxels), footprint rules.
    pub segmentation: SegmentationOptions,
    /// The end-effector's approximating box, its axes in the world frame (the cloud's frame
    /// without a camera pose).
    pub end_effector: EndEffectorBox,
    /// Camera frame -> world frame; `None` keeps the results in the cloud's frame.
    pub camera_pose: Option<Isometry3<f64>>,
    /// Options of the ellipsoid fits (eq. 11).
    pub fit: FitOptions,
    /// Each fit sees at most this many points (every k-th of the object's voxels, resp. of
    /// its dilation): the fit's cost grows with the points, its accuracy barely beyond a few
    /// hundred.
    pub max_fit_points: usize,
    /// Grow each unified ellipsoid about its centre until it contains every point of the
    /// dilated object ([`contain`]): a surface fit (eq. 11) leaves the parts of an object
    /// that an ellipsoid does not follow (the top of the tallest bottle in a pile, a box's
    /// corners) outside, where the avoidance would not keep them clear.
    pub contain_points: bool,
    /// Dilate each object together with its superquadric's surface
    /// ([`Superquadric::surface_samples`], as many as the object's points), not its points
    /// alone. A camera sees an object's near side only; the superquadric (a box's faces
    /// within millimetres, `swerve reproduce perception`) says where the far side is. On 24
    /// synthetic boxes (`tests/perception_pipeline.rs`) the corners of the true dilated box
    /// lie 11.5 mm outside the unified ellipsoid of the points alone at the median, 29.5 mm
    /// at worst; 9.3 / 18.8 mm with the superquadric, for 15 % less volume (the fit sees the
    /// whole object, not one side of it). Skipped without a superquadric, with one its points
    /// do not bear out (its centre or size beyond their bound), or one they are more than
    /// 1 cm away from on average (a cluster of several objects).
    pub complete_unseen: bool,
    /// Options of the superquadric fit (eq. 10-11 with free exponents) to each object's own
    /// points (the same voxels as `raw`): the raw descriptor of Sec. IV-A, which follows
    /// boxes and cylinders where an ellipsoid cannot; `None` skips it (about 1 ms per
    /// object).
    pub superquadric: Option<FitOptions>,
}

impl Default for PerceptionOptions {
    /// [`SegmentationOptions::default`], a 5 cm cube as the end-effector's box (half-extents
    /// of a parallel gripper's palm), no camera pose, [`FitOptions::default`] without the
    /// robust stages, fits on at most 150 points, objects completed by their superquadrics
    /// before the dilation, unified ellipsoids grown to contain their dilated points,
    /// superquadrics fitted by eq. (11) with the volume floor `3e-3`
    /// ([`FitOptions::volume_floor`]). The segmentation has already removed what
    /// is not the object: on the mOSD objects the robust fit leaves the RMS distance of all
    /// points to the surface unchanged (within 0.1 mm) at several times the cost, and 150
    /// points fit as well as all of them.
    fn default() -> Self {
        Self {
            segmentation: SegmentationOptions::default(),
            end_effector: EndEffectorBox::axis_aligned(Vector3::repeat(0.05)),
            camera_pose: None,
            fit: FitOptions {
                robust: false,
                ..FitOptions::default()
            },
            max_fit_points: 150,
            contain_points: true,
            complete_unseen: true,
            superquadric: Some(FitOptions {
                cost: FitCost::SolinaBajcsy,
                robust: false,
                volume_floor: 3e-3,
                ..FitOptions::default()
            }),
        }
    }
}

/// One perceived object.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct PerceivedObstacle {
    /// The unified system-obstacle ellipsoid: fitted to the object dilated by the
    /// end-effector's box (Sec. IV-B).
    pub ellipsoid: Ellipsoid,
    /// The fit to the object's own points (undilated).
    pub raw: EllipsoidFit,
    /// The superquadric fitted to the object's own points, if
    /// [`PerceptionOptions::superquadric`] asks for it and the points bound one.
    pub superquadric: Option<SuperquadricFit>,
    /// Input points of the object.
    pub points: usize,
    /// Residual of the dilated fit (eq. 11's cost).
    pub residual: f64,
    /// Whether the superquadric's surface stood for the side the camera did not see in the
    /// dilation ([`PerceptionOptions::complete_unseen`]); false when it was off, or the
    /// superquadric missing or not borne out by the points (a pile of several objects).
    pub completed: bool,
}

/// What the camera saw.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Perception {
    /// The table plane (normal towards the camera), if one was looked for.
    pub table: Option<TablePlane>,
    /// The objects, largest first.
    pub obstacles: Vec<PerceivedObstacle>,
    /// One label per input point: 0 none, 1 table, `2 + k` for `obstacles[k]`.
    pub labels: Vec<u32>,
}

impl Perception {
    /// The label of the points of `obstacles[k]`.
    pub fn obstacle_label(k: usize) -> u32 {
        FIRST_OBJECT + k as u32
    }

    /// The points of `obstacles[k]` among `points`, the cloud this perception labelled (in
    /// its frame, e.g. `cloud.points()`).
    pub fn points_of(&self, k: usize, points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let label = Self::obstacle_label(k);
        points
            .iter()
            .zip(&self.labels)
            .filter(|(_, l)| **l == label)
            .map(|(p, _)| *p)
            .collect()
    }
}

/// The fit of eq. (11), unless a partial view left it ill-conditioned: the ellipsoid
/// circumscribing the points' principal-axes bounding box ([`bounding_ellipsoid`]) contains
/// every point; a fitted ellipsoid whose centre lies outside that bound grown by half, or
/// whose largest semi-axis is more than twice the bound's ([`plausible`]), or a fit that
/// failed (its semi-axis ran away), is replaced by the bound (the obstacle stays covered).
/// The residual is then that of the replacement. Returns the fit and the bound. Points that
/// bound no shape at all (too few, coincident, collinear) are an error.
fn plausible_fit(
    points: &[Vector3<f64>],
    options: &FitOptions,
) -> Result<(EllipsoidFit, Ellipsoid)> {
    let fit = fit_ellipsoid(points, options);
    let bound = bounding_ellipsoid(points)?;
    if let Ok(fit) = &fit {
        let e = &fit.ellipsoid;
        if plausible(&bound, &e.center, &e.semi_axes) {
            return Ok((*fit, bound));
        }
    }
    let distances: Vec<f64> = points.iter().map(|p| bound.signed_distance(p)).collect();
    let residual = (distances.iter().map(|d| d * d).sum::<f64>() / points.len() as f64).sqrt();
    let fit = EllipsoidFit {
        ellipsoid: bound,
        residual,
        inliers: points.len(),
    };
    Ok((fit, bound))
}

/// The largest RMS distance (m) of an object's points to its superquadric for the
/// superquadric to stand for the side the camera did not see
/// ([`PerceptionOptions::complete_unseen`]): single objects, real or synthetic, fit within
/// 1-5 mm; a cluster of several (a pile of bottles) about 2 cm.
const COMPLETION_RESIDUAL: f64 = 0.01;

/// Whether a shape of centre `center` and semi-axes `semi_axes` fitted to points is one they
/// bear out: its centre inside their `bound` ([`bounding_ellipsoid`]) grown by half, its
/// largest semi-axis at most twice the bound's.
fn plausible(bound: &Ellipsoid, center: &Vector3<f64>, semi_axes: &Vector3<f64>) -> bool {
    bound.inside_outside(center) <= 1.5 * 1.5 && semi_axes.max() <= 2.0 * bound.semi_axes.max()
}

/// Perceives the table and the obstacles in `cloud` (in the camera frame; NaN allowed).
/// Results are in the world frame when `options.camera_pose` is set.
///
/// Errors: invalid options (the end-effector's box, the fit options), a cloud the
/// segmentation cannot take, an object whose points bound no ellipsoid.
///
/// ```
/// use nalgebra::Vector3;
/// use swerve::geometry::ellipsoid::Ellipsoid;
/// use swerve::perception::synthetic::{
///     Solid, SyntheticCamera, SyntheticScene, TableTop, render, tabletop_view,
/// };
/// use swerve::perception::{PerceptionOptions, perceive};
///
/// // A ball of 6 cm radius on a table, seen by a simulated Kinect (seeded noise).
/// let ball = Ellipsoid::new(
///     Vector3::new(0.0, 0.0, 0.06),
///     Vector3::repeat(0.06),
///     nalgebra::Matrix3::identity(),
/// )?;
/// let scene = SyntheticScene {
///     table: Some(TableTop::level()),
///     objects: vec![Solid::Ellipsoid(ball)],
/// };
/// let frame = render(&scene, &SyntheticCamera::kinect(tabletop_view()?, 7))?;
/// let mut options = PerceptionOptions::default();
/// options.camera_pose = Some(frame.camera_pose);
/// let seen = perceive(&frame.cloud, &options)?;
/// assert!(seen.table.is_some());
/// assert_eq!(seen.obstacles.len(), 1);
/// // The unified ellipsoid contains the ball (dilated by the end-effector's box).
/// let unified = &seen.obstacles[0].ellipsoid;
/// assert!((unified.center - ball.center).norm() < 0.03);
/// assert!(unified.semi_axes.min() > ball.semi_axes.max());
/// # Ok::<(), swerve::Error>(())
/// ```
pub fn perceive(cloud: &PointCloud, options: &PerceptionOptions) -> Result<Perception> {
    perceive_points(cloud.points(), options)
}

/// [`perceive`] of a cloud's points (row-major for an organised cloud; NaN allowed) held in
/// the caller's buffer, e.g. a numpy array the Python package reads in place: the pipeline
/// needs the points only. The labels follow `points`.
pub fn perceive_points(points: &[Vector3<f64>], options: &PerceptionOptions) -> Result<Perception> {
    options.end_effector.validate()?;
    options.fit.validate()?;
    if let Some(fit) = &options.superquadric {
        fit.validate()?;
    }
    let segmentation = segment(points, &Vector3::zeros(), &options.segmentation)?;
    let pose = options.camera_pose.unwrap_or_else(Isometry3::identity);
    let rotation = pose.rotation.to_rotation_matrix().into_inner();
    // The box's axes are given in the world frame; the dilation runs in the camera frame.
    let ee = options.end_effector.rotated(&rotation.transpose());
    let mut obstacles = Vec::with_capacity(segmentation.clusters.len());
    for (k, (members, voxels)) in segmentation
        .clusters
        .iter()
        .zip(&segmentation.cluster_voxels)
        .enumerate()
    {
        let object = Object {
            index: k,
            points: members.len(),
            voxels,
            table: segmentation.table.as_ref(),
        };
        obstacles.push(object.perceive(&ee, &pose, options)?);
    }
    let table = segmentation.table.map(|t| {
        let normal = pose.rotation * t.normal;
        TablePlane {
            normal,
            offset: t.offset - normal.dot(&pose.translation.vector),
            inliers: t.inliers,
        }
    });
    Ok(Perception {
        table,
        obstacles,
        labels: segmentation.labels,
    })
}

/// One segmented object, in the camera frame.
struct Object<'a> {
    /// Its index among the segmentation's clusters.
    index: usize,
    /// How many input points it holds.
    points: usize,
    /// Its voxel centroids.
    voxels: &'a [Vector3<f64>],
    /// The table it stands on, if one was looked for.
    table: Option<&'a TablePlane>,
}

impl Object<'_> {
    /// The obstacle this object is (results posed by `pose`): its raw ellipsoid, its
    /// superquadric if asked for and found, and the unified ellipsoid fitted to its
    /// dilation by the end-effector's box `ee` (camera frame).
    fn perceive(
        &self,
        ee: &EndEffectorBox,
        pose: &Isometry3<f64>,
        options: &PerceptionOptions,
    ) -> Result<PerceivedObstacle> {
        let k = self.index;
        let sampled = strided(self.voxels, options.max_fit_points);
        let (raw, bound) = plausible_fit(&sampled, &options.fit)
            .map_err(|e| Error::degenerate(format!("obstacle {k} fit"), e.to_string()))?;
        let found = self.superquadric(&sampled, options);
        // The object as the dilation takes it: its points and, where the camera did not look,
        // the surface of a superquadric its points bear out.
        let completion = found.as_ref().filter(|found| {
            let s = &found.superquadric;
            options.complete_unseen
                && found.residual <= COMPLETION_RESIDUAL
                && plausible(&bound, &s.center, &s.semi_axes)
        });
        let completed_points;
        let object = match completion {
            Some(found) => {
                let unseen = found.superquadric.surface_samples(sampled.len());
                completed_points = [sampled.as_slice(), &unseen].concat();
                &completed_points
            }
            None => &sampled,
        };
        let completed = completion.is_some();
        let voxel = options.segmentation.voxel_size;
        let dilated = strided(&dilate(object, ee, voxel)?, options.max_fit_points);
        let (mut unified, _) = plausible_fit(&dilated, &options.fit)
            .map_err(|e| Error::degenerate(format!("obstacle {k} dilated fit"), e.to_string()))?;
        if options.contain_points {
            unified.ellipsoid = contain(&unified.ellipsoid, &dilated)?;
        }
        let superquadric = found.map(|found| posed_fit(found, pose)).transpose()?;
        Ok(PerceivedObstacle {
            ellipsoid: to_world(&unified.ellipsoid, pose)?,
            raw: EllipsoidFit {
                ellipsoid: to_world(&raw.ellipsoid, pose)?,
                ..raw
            },
            superquadric,
            points: self.points,
            residual: unified.residual,
            completed,
        })
    }

    /// The superquadric of the `sampled` voxels, if asked for. An object on the table rests
    /// on it: its box starts upright. Points that bound no superquadric (a flat patch, too
    /// few) leave the object without one; its ellipsoids stand.
    fn superquadric(
        &self,
        sampled: &[Vector3<f64>],
        options: &PerceptionOptions,
    ) -> Option<SuperquadricFit> {
        options.superquadric.as_ref().and_then(|fit| {
            match self.table {
                Some(table) => OrientedBox::upright(sampled, &table.normal)
                    .and_then(|start| fit_superquadric_from(sampled, &start, fit)),
                None => fit_superquadric(sampled, fit),
            }
            .ok()
        })
    }
}

/// The superquadric fit `found` posed by `pose`.
fn posed_fit(found: SuperquadricFit, pose: &Isometry3<f64>) -> Result<SuperquadricFit> {
    let s = found.superquadric;
    let (center, rotation) = posed(&s.center, &s.rotation, pose);
    Ok(SuperquadricFit {
        superquadric: Superquadric::new(center, s.semi_axes, s.eps1, s.eps2, rotation)?,
        ..found
    })
}

/// `e` scaled about its centre by the smallest factor `s >= 1` that puts every point inside
/// or on it: `s = max(1, max_i sqrt(F(p_i)))` (eq. 10 with unit exponents, `F` scaling as
/// `1 / s^2`).
pub fn contain(e: &Ellipsoid, points: &[Vector3<f64>]) -> Result<Ellipsoid> {
    let s = points
        .iter()
        .map(|p| e.inside_outside(p))
        .fold(1.0, f64::max)
        .sqrt();
    Ellipsoid::new(e.center, e.semi_axes * s, e.rotation)
}

/// Every k-th point, the smallest k leaving at most `max` (all points when `max` is 0).
fn strided(points: &[Vector3<f64>], max: usize) -> Vec<Vector3<f64>> {
    let step = if max == 0 {
        1
    } else {
        points.len().div_ceil(max).max(1)
    };
    points.iter().step_by(step).copied().collect()
}

/// A centre and a rotation moved by `pose`.
fn posed(
    center: &Vector3<f64>,
    rotation: &Matrix3<f64>,
    pose: &Isometry3<f64>,
) -> (Vector3<f64>, Matrix3<f64>) {
    (
        pose.transform_point(&(*center).into()).coords,
        pose.rotation.to_rotation_matrix().into_inner() * rotation,
    )
}

/// An ellipsoid moved by `pose`.
fn to_world(e: &Ellipsoid, pose: &Isometry3<f64>) -> Result<Ellipsoid> {
    let (center, rotation) = posed(&e.center, &e.rotation, pose);
    Ellipsoid::new(center, e.semi_axes, rotation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn contain_grows_an_ellipsoid_just_enough() {
        let e = Ellipsoid::new(
            Vector3::new(0.1, -0.2, 0.3),
            Vector3::new(0.3, 0.2, 0.1),
            *Rotation3::from_euler_angles(0.3, -0.2, 0.9).matrix(),
        )
        .unwrap();
        // Points inside: unchanged.
        let inside = [
            e.center,
            e.center + e.rotation * Vector3::new(0.1, 0.05, 0.0),
        ];
        assert_eq!(contain(&e, &inside).unwrap(), e);
        // A point at twice the first semi-axis: the ellipsoid doubles, the point on it.
        let far = e.center + e.rotation * Vector3::new(0.6, 0.0, 0.0);
        let grown = contain(&e, &[inside[1], far]).unwrap();
        assert!((grown.semi_axes - 2.0 * e.semi_axes).norm() < 1e-12);
        assert!((grown.inside_outside(&far) - 1.0).abs() < 1e-12);
        assert_eq!((grown.center, grown.rotation), (e.center, e.rotation));
    }
}
