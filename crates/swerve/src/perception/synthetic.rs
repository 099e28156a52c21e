//! A synthetic depth camera: ray casting of boxes, ellipsoids, cylinders and a table (a finite
//! plane) through pinhole intrinsics from a camera pose, with occlusion (the nearest hit
//! wins) and seeded, Kinect-like depth noise. It renders partial views with a known ground
//! truth for tests and the demo.
//!
//! Output: an organised cloud in the camera frame ([`crate::perception::camera`]) with one
//! label per pixel: [`NO_HIT`], [`TABLE_LABEL`], or `FIRST_OBJECT_LABEL + k` for `objects[k]`.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::ensure_rotation;
use crate::perception::camera::PinholeIntrinsics;
use crate::perception::cloud::PointCloud;
use crate::perception::rng::SplitMix64;

/// Label of a pixel whose ray hits nothing (its point is NaN).
pub const NO_HIT: u32 = 0;
/// Label of a pixel that sees the table.
pub const TABLE_LABEL: u32 = 1;
/// Label of a pixel that sees `objects[k]`: `FIRST_OBJECT_LABEL + k`.
pub const FIRST_OBJECT_LABEL: u32 = 2;

/// A solid the camera can see, posed in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Solid {
    /// A box: centre, half-extents along the columns of `rotation`.
    Cuboid {
        /// Centre.
        center: Vector3<f64>,
        /// Half-extents along the box's axes.
        half_extents: Vector3<f64>,
        /// Columns are the box's axes.
        rotation: Matrix3<f64>,
    },
    /// An ellipsoid.
    Ellipsoid(Ellipsoid),
    /// A closed cylinder whose axis is the third column of `rotation`.
    Cylinder {
        /// Centre (half-way along the axis).
        center: Vector3<f64>,
        /// Radius.
        radius: f64,
        /// Half of the length along the axis.
        half_height: f64,
        /// The third column is the axis.
        rotation: Matrix3<f64>,
    },
}

/// The table: a rectangle of half-extents `half_extents` in the plane spanned by the first two
/// columns of `rotation` (the third is its normal), centred at `center`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TableTop {
    /// Centre of the table top.
    pub center: Vector3<f64>,
    /// Half-extents along the first two axes.
    pub half_extents: Vector2<f64>,
    /// Columns: the two in-plane axes and the normal.
    pub rotation: Matrix3<f64>,
}

impl TableTop {
    /// A level table top of 1.2 x 0.8 m centred at the origin, its surface the plane z = 0:
    /// the table of [`SyntheticScene::tabletop`], seen well from [`tabletop_view`].
    pub fn level() -> Self {
        Self {
            center: Vector3::zeros(),
            half_extents: Vector2::new(0.6, 0.4),
            rotation: Matrix3::identity(),
        }
    }
}

/// What the camera looks at.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SyntheticScene {
    /// The table, if any.
    pub table: Option<TableTop>,
    /// The objects, labelled `FIRST_OBJECT_LABEL + index`.
    pub objects: Vec<Solid>,
}

impl SyntheticScene {
    /// A table top (1.2 x 0.8 m, top at z = 0) with a box, an ellipsoid and a cylinder
    /// standing on it: the demo's and the benchmarks' scene, seen well from
    /// [`tabletop_view`].
    pub fn tabletop() -> Self {
        Self {
            table: Some(TableTop::level()),
            objects: vec![
                Solid::Cuboid {
                    center: Vector3::new(-0.2, 0.05, 0.06),
                    half_extents: Vector3::new(0.05, 0.08, 0.06),
                    rotation: Matrix3::identity(),
                },
                Solid::Ellipsoid(Ellipsoid {
                    center: Vector3::new(0.05, -0.05, 0.05),
                    semi_axes: Vector3::new(0.06, 0.04, 0.05),
                    rotation: Matrix3::identity(),
                }),
                Solid::Cylinder {
                    center: Vector3::new(0.25, 0.1, 0.08),
                    radius: 0.04,
                    half_height: 0.08,
                    rotation: Matrix3::identity(),
                },
            ],
        }
    }
}

/// A camera 0.8 m in front of and 0.7 m above the table's centre, looking at it: the view of
/// [`SyntheticScene::tabletop`].
pub fn tabletop_view() -> Result<Isometry3<f64>> {
    look_at(
        &Vector3::new(0.0, 0.8, 0.7),
        &Vector3::new(0.0, 0.0, 0.05),
        &Vector3::z(),
    )
}

/// The camera: intrinsics, pose and noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticCamera {
    /// Image size and pinhole intrinsics.
    pub intrinsics: PinholeIntrinsics,
    /// Camera frame -> world frame (`p_world = pose * p_camera`).
    pub pose: Isometry3<f64>,
    /// Depth noise: a depth `z` is reported as `z + k z^2 N(0, 1)` with this `k` (1/m);
    /// 0 for exact depths. The Kinect's random depth error grows with the square of the depth;
    /// the default `1.5e-3` gives 1.5 mm at 1 m and 6 mm at 2 m.
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl SyntheticCamera {
    /// A Kinect-like camera ([`PinholeIntrinsics::default`], noise `1.5e-3`) at `pose`.
    pub fn kinect(pose: Isometry3<f64>, seed: u64) -> Self {
        Self {
            intrinsics: PinholeIntrinsics::default(),
            pose,
            noise: 1.5e-3,
            seed,
        }
    }
}

/// One rendered frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticFrame {
    /// Organised cloud in the camera frame, NaN where nothing is hit, with ground-truth labels.
    pub cloud: PointCloud,
    /// Camera frame -> world frame.
    pub camera_pose: Isometry3<f64>,
}

/// The pose of a camera at `eye` looking at `target`, image rows pointing as close to `-up`
/// as possible (camera z forward, y down). Fails when `eye = target` or the view is along `up`.
pub fn look_at(
    eye: &Vector3<f64>,
    target: &Vector3<f64>,
    up: &Vector3<f64>,
) -> Result<Isometry3<f64>> {
    ensure_finite("camera eye", eye.as_slice())?;
    ensure_finite("camera target", target.as_slice())?;
    ensure_finite("camera up", up.as_slice())?;
    let z = target - eye;
    let x = z.cross(&-up);
    if z.norm() < 1e-12 || x.norm() < 1e-9 * z.norm() * up.norm().max(1e-300) {
        return Err(Error::degenerate(
            "camera pose",
            "the eye is on the target or the view direction is along `up`",
        ));
    }
    let z = z.normalize();
    let x = x.normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Ok(Isometry3::from_parts(
        Translation3::from(*eye),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

/// Renders `scene` from `camera` (Sec. V-D test data): per pixel the nearest hit along the ray.
pub fn render(scene: &SyntheticScene, camera: &SyntheticCamera) -> Result<SyntheticFrame> {
    camera.intrinsics.validate()?;
    ensure_finite("camera noise", &[camera.noise])?;
    if camera.noise < 0.0 {
        return Err(Error::invalid(
            "camera noise",
            format!("must be >= 0, got {}", camera.noise),
        ));
    }
    validate(scene)?;
    let intr = &camera.intrinsics;
    let origin = camera.pose.translation.vector;
    let rotation = camera.pose.rotation.to_rotation_matrix();
    let mut rng = SplitMix64::new(camera.seed);
    let n = intr.width * intr.height;
    let mut points = Vec::with_capacity(n);
    let mut labels = Vec::with_capacity(n);
    for v in 0..intr.height {
        for u in 0..intr.width {
            let ray = intr.ray(u, v);
            let dir = rotation * ray;
            let mut best = (f64::INFINITY, NO_HIT);
            if let Some(table) = &scene.table
                && let Some(t) = hit_table(table, &origin, &dir)
                && t < best.0
            {
                best = (t, TABLE_LABEL);
            }
            for (k, solid) in scene.objects.iter().enumerate() {
                if let Some(t) = hit_solid(solid, &origin, &dir)
                    && t < best.0
                {
                    best = (t, FIRST_OBJECT_LABEL + k as u32);
                }
            }
            if best.1 == NO_HIT {
                points.push(Vector3::repeat(f64::NAN));
            } else {
                let z = best.0;
                let z = if camera.noise > 0.0 {
                    z + camera.noise * z * z * rng.gaussian()
                } else {
                    z
                };
                points.push(ray * z);
            }
            labels.push(best.1);
        }
    }
    Ok(SyntheticFrame {
        cloud: PointCloud::organised(points, intr.width, intr.height)?.with_labels(labels)?,
        camera_pose: camera.pose,
    })
}

fn validate(scene: &SyntheticScene) -> Result<()> {
    if let Some(t) = &scene.table {
        ensure_finite("table centre", t.center.as_slice())?;
        ensure_finite("table half-extents", t.half_extents.as_slice())?;
        ensure_rotation("table rotation", &t.rotation)?;
    }
    for (k, solid) in scene.objects.iter().enumerate() {
        let what = format!("objects[{k}]");
        match solid {
            Solid::Cuboid {
                center,
                half_extents,
                rotation,
            } => {
                ensure_finite(&what, center.as_slice())?;
                ensure_finite(&what, half_extents.as_slice())?;
                if half_extents.iter().any(|&h| h <= 0.0) {
                    return Err(Error::invalid(what, "box half-extents must be positive"));
                }
                ensure_rotation(&what, rotation)?;
            }
            Solid::Ellipsoid(e) => {
                Ellipsoid::new(e.center, e.semi_axes, e.rotation)?;
            }
            Solid::Cylinder {
                center,
                radius,
                half_height,
                rotation,
            } => {
                ensure_finite(&what, center.as_slice())?;
                ensure_finite(&what, &[*radius, *half_height])?;
                if *radius <= 0.0 || *half_height <= 0.0 {
                    return Err(Error::invalid(
                        what,
                        "cylinder radius and half-height must be positive",
                    ));
                }
                ensure_rotation(&what, rotation)?;
            }
        }
    }
    Ok(())
}

/// The smallest positive `t` with `o + t d` on the solid's surface.
fn hit_solid(solid: &Solid, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<f64> {
    match solid {
        Solid::Cuboid {
            center,
            half_extents,
            rotation,
        } => {
            let (lo, ld) = (rotation.tr_mul(&(o - center)), rotation.tr_mul(d));
            let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
            for k in 0..3 {
                if ld[k].abs() < 1e-300 {
                    if lo[k].abs() > half_extents[k] {
                        return None;
                    }
                } else {
                    let a = (-half_extents[k] - lo[k]) / ld[k];
                    let b = (half_extents[k] - lo[k]) / ld[k];
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                }
            }
            first_positive(t0, t1)
        }
        Solid::Ellipsoid(e) => {
            let lo = e.to_local(o).component_div(&e.semi_axes);
            let ld = e.rotation.tr_mul(d).component_div(&e.semi_axes);
            let (t0, t1) = quadratic(
                ld.norm_squared(),
                2.0 * lo.dot(&ld),
                lo.norm_squared() - 1.0,
            )?;
            first_positive(t0, t1)
        }
        Solid::Cylinder {
            center,
            radius,
            half_height,
            rotation,
        } => {
            let (lo, ld) = (rotation.tr_mul(&(o - center)), rotation.tr_mul(d));
            // Slab along the axis, intersected with the infinite cylinder.
            let (mut t0, mut t1) = if ld.z.abs() < 1e-300 {
                if lo.z.abs() > *half_height {
                    return None;
                }
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                let a = (-half_height - lo.z) / ld.z;
                let b = (half_height - lo.z) / ld.z;
                (a.min(b), a.max(b))
            };
            let a = ld.x * ld.x + ld.y * ld.y;
            let c = lo.x * lo.x + lo.y * lo.y - radius * radius;
            if a < 1e-300 {
                if c > 0.0 {
                    return None;
                }
            } else {
                let (s0, s1) = quadratic(a, 2.0 * (lo.x * ld.x + lo.y * ld.y), c)?;
                t0 = t0.max(s0);
                t1 = t1.min(s1);
            }
            first_positive(t0, t1)
        }
    }
}

fn hit_table(table: &TableTop, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<f64> {
    let (lo, ld) = (
        table.rotation.tr_mul(&(o - table.center)),
        table.rotation.tr_mul(d),
    );
    if ld.z.abs() < 1e-300 {
        return None;
    }
    let t = -lo.z / ld.z;
    let p = lo + ld * t;
    (t > 0.0 && p.x.abs() <= table.half_extents.x && p.y.abs() <= table.half_extents.y).then_some(t)
}

/// The entry point of the interval `[t0, t1]` if it is non-empty and in front of the camera
/// (the exit point when the camera is inside).
fn first_positive(t0: f64, t1: f64) -> Option<f64> {
    if t0 > t1 || t1 <= 0.0 {
        None
    } else if t0 > 0.0 {
        Some(t0)
    } else {
        Some(t1)
    }
}

/// Real roots `t0 <= t1` of `a t^2 + b t + c` (`a > 0`), in the cancellation-free form.
fn quadratic(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 || a <= 0.0 {
        return None;
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let (r0, r1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    Some((r0.min(r1), r0.max(r1)))
}
