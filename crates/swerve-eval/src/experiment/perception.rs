//! Perception of real depth scans (Sec. IV-A, IV-B, V-D): the raw descriptor of each object
//! (the superquadric of eq. 10-11, with its exponents free) against the ellipsoid of eq. (11),
//! on the four mOSD table-top scans and PCL's milk carton, on synthetic partial views of
//! boxes and cylinders with a known truth, and on the whole surface of a perfect box of the
//! carton's size (what each fit makes of a box when nothing is missing).
//!
//! The real scans have no true solids: each fit is measured against the extents of its
//! object's points along the fit's own axes, trimmed of 0.1 % of the points at either end
//! (the flying pixels along a silhouette; [`trimmed_extents`]). The synthetic views are
//! measured against the true extents. The scans are read from [`Context::scans`] (the
//! folder holding `mosd/` and `pcl/`); without it this experiment runs the synthetic part
//! only.

use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::geometry::bounding_box::trimmed_extents;
use swerve::geometry::fit::{FitCost, FitOptions, fit_ellipsoid, fit_superquadric};
use swerve::geometry::superquadric::Superquadric;
use swerve::perception::synthetic::{
    Solid, SyntheticCamera, SyntheticScene, TableTop, render, tabletop_view,
};
use swerve::perception::{
    Perception, PerceptionOptions, PinholeIntrinsics, PointCloud, io, perceive,
};

use super::{Context, Experiment, Outcome, max, median};
use crate::error::{Error, Result};
use crate::plot::cloud::draw_segmented_cloud;
use crate::report::Table;

/// The real scans: file (under [`Context::scans`]) and whether a table is in view.
pub const SCANS: [(&str, bool); 5] = [
    ("mosd/learn0.pcd", true),
    ("mosd/learn13.pcd", true),
    ("mosd/learn33.pcd", true),
    ("mosd/learn38.pcd", true),
    ("pcl/milk.pcd", false),
];

/// The fraction of points trimmed at either end of an extent.
pub const TRIM: f64 = 0.001;

/// Synthetic objects per shape.
pub const SYNTHETIC: usize = 12;

/// One perceived object of a real scan.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanObject {
    /// Scan and object index.
    pub name: String,
    /// Points of the object.
    pub points: usize,
    /// The superquadric's extents `2 lambda_1..3` (m) and exponents.
    pub superquadric: Vector3<f64>,
    /// `(eps1, eps2)`.
    pub exponents: (f64, f64),
    /// The object's trimmed extents along the superquadric's axes (m).
    pub superquadric_visible: Vector3<f64>,
    /// The raw ellipsoid's extents `2 lambda_1..3` (m).
    pub ellipsoid: Vector3<f64>,
    /// The object's trimmed extents along the ellipsoid's axes (m).
    pub ellipsoid_visible: Vector3<f64>,
}

impl ScanObject {
    /// The largest extent error of the superquadric (m).
    pub fn superquadric_error(&self) -> f64 {
        (self.superquadric - self.superquadric_visible).abs().max()
    }

    /// The largest extent error of the ellipsoid (m).
    pub fn ellipsoid_error(&self) -> f64 {
        (self.ellipsoid - self.ellipsoid_visible).abs().max()
    }
}

/// The objects `perception` found in `cloud`, measured.
pub fn scan_objects(name: &str, cloud: &PointCloud, perception: &Perception) -> Vec<ScanObject> {
    perception
        .obstacles
        .iter()
        .enumerate()
        .filter_map(|(k, o)| {
            let own = perception.points_of(k, cloud.points());
            let s = o.superquadric?.superquadric;
            let e = o.raw.ellipsoid;
            Some(ScanObject {
                name: format!("{name} #{k}"),
                points: own.len(),
                superquadric: 2.0 * s.semi_axes,
                exponents: (s.eps1, s.eps2),
                superquadric_visible: trimmed_extents(&own, &s.rotation, TRIM),
                ellipsoid: 2.0 * e.semi_axes,
                ellipsoid_visible: trimmed_extents(&own, &e.rotation, TRIM),
            })
        })
        .collect()
}

/// One synthetic view of a single object on the table.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticView {
    /// The object.
    pub truth: Solid,
    /// Its superquadric as perceived (world frame), if one was fitted.
    pub superquadric: Option<Superquadric>,
    /// The largest extent errors against the truth (m) of the superquadric, of the
    /// superquadric without the volume floor, and of the raw ellipsoid (NaN where none).
    pub errors: [f64; 3],
}

/// [`SYNTHETIC`] views of random boxes (half-extents 3-12 cm) or upright cylinders (radius
/// 3-8 cm, half-height 3-12 cm) at random headings on the table, seen by the Kinect-like
/// camera of [`tabletop_view`] (noise included) and perceived with `options` (its camera
/// pose replaced by the view's), seeded by `seed`.
pub fn synthetic_views(
    cylinders: bool,
    seed: u64,
    options: &PerceptionOptions,
) -> Result<Vec<SyntheticView>> {
    let pose = tabletop_view()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ if cylinders { 0xC1 } else { 0xB0 });
    let mut with = options.clone();
    with.camera_pose = Some(pose);
    let mut without = with.clone();
    if let Some(fit) = without.superquadric.as_mut() {
        fit.volume_floor = 0.0;
    }
    (0..SYNTHETIC)
        .map(|k| {
            let rotation =
                *Rotation3::from_euler_angles(0.0, 0.0, rng.random_range(0.0..3.1)).matrix();
            let (half, truth) = if cylinders {
                let (r, h) = (rng.random_range(0.03..0.08), rng.random_range(0.03..0.12));
                let center = Vector3::new(
                    rng.random_range(-0.15..0.15),
                    rng.random_range(-0.1..0.1),
                    h,
                );
                let solid = Solid::Cylinder {
                    center,
                    radius: r,
                    half_height: h,
                    rotation,
                };
                (Vector3::new(r, r, h), solid)
            } else {
                let half = Vector3::from_fn(|_, _| rng.random_range(0.03..0.12));
                let center = Vector3::new(
                    rng.random_range(-0.15..0.15),
                    rng.random_range(-0.1..0.1),
                    half.z,
                );
                let solid = Solid::Cuboid {
                    center,
                    half_extents: half,
                    rotation,
                };
                (half, solid)
            };
            let scene = SyntheticScene {
                table: Some(TableTop::level()),
                objects: vec![truth],
            };
            let frame = render(&scene, &SyntheticCamera::kinect(pose, seed + k as u64))?;
            // The first obstacle's superquadric and raw ellipsoid under `options`.
            let fits = |options: &PerceptionOptions| -> Result<_> {
                let seen = perceive(&frame.cloud, options)?;
                Ok(seen
                    .obstacles
                    .first()
                    .map(|o| (o.superquadric.map(|f| f.superquadric), o.raw.ellipsoid)))
            };
            let error = |axes: &Matrix3<f64>, semi: &Vector3<f64>| {
                extent_error(&rotation, &half, axes, semi)
            };
            let (superquadric, ellipsoid) = fits(&with)?.unzip();
            let superquadric = superquadric.flatten();
            let unfloored = fits(&without)?.and_then(|(s, _)| s);
            let of =
                |s: Option<Superquadric>| s.map_or(f64::NAN, |s| error(&s.rotation, &s.semi_axes));
            Ok(SyntheticView {
                truth,
                superquadric,
                errors: [
                    of(superquadric),
                    of(unfloored),
                    ellipsoid.map_or(f64::NAN, |e| error(&e.rotation, &e.semi_axes)),
                ],
            })
        })
        .collect()
}

/// The size (m) of the milk carton as its points show it, for [`whole_box_fits`].
pub const CARTON: [f64; 3] = [0.109, 0.107, 0.245];

/// Spacing (m) of the grid [`whole_box_fits`] samples a box's faces on.
const FACE_SPACING: f64 = 0.0025;

/// The fits to the whole surface of a box of extents `size` (every face, evenly sampled, no
/// noise), each with its extents `2 lambda` and its largest extent error (m): the ellipsoid
/// of the perception's raw fit (`options.fit`), the ellipsoid of eq. (11) as printed, and the
/// superquadric of `options.superquadric` (if any). What a fit makes of a box when nothing
/// is missing: the ellipsoids overshoot the faces to reach the corners.
pub fn whole_box_fits(
    size: &Vector3<f64>,
    options: &PerceptionOptions,
) -> Result<Vec<(&'static str, Vector3<f64>, f64)>> {
    let half = size / 2.0;
    let mut points = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let steps = |k: usize| (size[k] / FACE_SPACING).ceil().max(1.0) as usize;
        let (nu, nv) = (steps(u), steps(v));
        for i in 0..nu {
            for j in 0..nv {
                for side in [-1.0, 1.0] {
                    let mut p = Vector3::zeros();
                    p[axis] = side * half[axis];
                    p[u] = half[u] * (-1.0 + (2 * i + 1) as f64 / nu as f64);
                    p[v] = half[v] * (-1.0 + (2 * j + 1) as f64 / nv as f64);
                    points.push(p);
                }
            }
        }
    }
    let identity = Matrix3::identity();
    let row = |name, axes: &Matrix3<f64>, semi: &Vector3<f64>| {
        (name, 2.0 * semi, extent_error(&identity, &half, axes, semi))
    };
    let mut rows = Vec::new();
    let raw = fit_ellipsoid(&points, &options.fit)?.ellipsoid;
    rows.push(row(
        "ellipsoid (the raw fit)",
        &raw.rotation,
        &raw.semi_axes,
    ));
    let mut eq11 = FitOptions::default();
    eq11.cost = FitCost::SolinaBajcsy;
    eq11.robust = false;
    let printed = fit_ellipsoid(&points, &eq11)?.ellipsoid;
    rows.push(row(
        "ellipsoid (eq. 11 as printed)",
        &printed.rotation,
        &printed.semi_axes,
    ));
    if let Some(fit) = &options.superquadric {
        let s = fit_superquadric(&points, fit)?.superquadric;
        rows.push(row("superquadric", &s.rotation, &s.semi_axes));
    }
    Ok(rows)
}

/// The largest difference between the extents `2 half` along the columns of `truth` and the
/// extents `2 semi` along the columns of `axes`, each true axis matched to the most parallel.
fn extent_error(
    truth: &Matrix3<f64>,
    half: &Vector3<f64>,
    axes: &Matrix3<f64>,
    semi: &Vector3<f64>,
) -> f64 {
    (0..3)
        .map(|a| {
            let along = truth.column(a);
            let parallel = |k: usize| axes.column(k).dot(&along).abs();
            let b = (0..3)
                .max_by(|&i, &j| parallel(i).total_cmp(&parallel(j)))
                .unwrap_or(a);
            2.0 * (semi[b] - half[a]).abs()
        })
        .fold(0.0, f64::max)
}

fn extents(v: &Vector3<f64>) -> String {
    format!("{:.3} / {:.3} / {:.3}", v.x, v.y, v.z)
}

fn mm(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else {
        format!("{:.1}", v * 1e3)
    }
}

/// The synthetic views of one shape.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeViews {
    /// `"boxes"` or `"cylinders"`.
    pub shape: &'static str,
    /// Its [`SYNTHETIC`] views ([`synthetic_views`]).
    pub views: Vec<SyntheticView>,
}

impl ShapeViews {
    /// The errors of fit `i` (an index into [`SyntheticView::errors`]), NaNs included.
    pub fn errors(&self, i: usize) -> Vec<f64> {
        self.views.iter().map(|v| v.errors[i]).collect()
    }
}

/// One real scan perceived.
#[derive(Debug, Clone)]
pub struct Scan {
    /// The file under [`Context::scans`], e.g. `"mosd/learn0.pcd"`.
    pub file: String,
    /// Its points.
    pub cloud: PointCloud,
    /// What the default perception made of it.
    pub perception: Perception,
    /// Its objects measured ([`scan_objects`]).
    pub objects: Vec<ScanObject>,
}

/// The perception experiment measured.
#[derive(Debug, Clone)]
pub struct Measured {
    /// Boxes, then cylinders.
    pub synthetic: Vec<ShapeViews>,
    /// [`whole_box_fits`] of a box of the carton's size ([`CARTON`]).
    pub whole_box: Vec<(&'static str, Vector3<f64>, f64)>,
    /// The [`SCANS`], when [`Context::scans`] is given.
    pub scans: Option<Vec<Scan>>,
}

impl Measured {
    /// The objects of every scan, in the order of [`SCANS`].
    pub fn objects(&self) -> Vec<&ScanObject> {
        self.scans
            .iter()
            .flatten()
            .flat_map(|s| &s.objects)
            .collect()
    }
}

/// Scan `file` of `folder` perceived with the default options (table detection on when
/// `table_in_view`), and its objects measured.
pub fn measure_scan(folder: &std::path::Path, file: &str, table_in_view: bool) -> Result<Scan> {
    let cloud = io::read_path(folder.join(file), &PinholeIntrinsics::default())?;
    let mut options = PerceptionOptions::default();
    options.segmentation.detect_table = table_in_view;
    let perception = perceive(&cloud, &options)?;
    let objects = scan_objects(file.trim_end_matches(".pcd"), &cloud, &perception);
    Ok(Scan {
        file: file.into(),
        cloud,
        perception,
        objects,
    })
}

/// The synthetic views, the whole box and (with [`Context::scans`]) the real scans.
pub fn measure(ctx: &Context) -> Result<Measured> {
    let synthetic = [(false, "boxes"), (true, "cylinders")]
        .into_iter()
        .map(|(cylinders, shape)| {
            Ok(ShapeViews {
                shape,
                views: synthetic_views(cylinders, ctx.seed, &PerceptionOptions::default())?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let whole_box = whole_box_fits(&Vector3::from(CARTON), &PerceptionOptions::default())?;
    let scans = match &ctx.scans {
        Some(folder) => Some(
            SCANS
                .into_iter()
                .map(|(file, table)| measure_scan(folder, file, table))
                .collect::<Result<Vec<_>>>()?,
        ),
        None => None,
    };
    Ok(Measured {
        synthetic,
        whole_box,
        scans,
    })
}

/// Runs the experiment: [`measure`], then [`report`].
pub fn run(ctx: &Context) -> Result<Outcome> {
    report(ctx, &measure(ctx)?)
}

/// The tables, figures and checks of `m`.
pub fn report(ctx: &Context, m: &Measured) -> Result<Outcome> {
    let mut outcome = Outcome::new(Experiment::Perception);
    report_synthetic(ctx, &mut outcome, &m.synthetic)?;
    let carton = Vector3::from(CARTON);
    let mut whole = Table::new(
        format!(
            "A whole box of the milk carton's size ({} m; every face, no noise): extents of each fit",
            extents(&carton)
        ),
        &["fit", "2 lambda", "largest extent error (mm)"],
    );
    for (name, fitted, error) in &m.whole_box {
        whole.push(vec![(*name).into(), extents(fitted), mm(*error)]);
    }
    outcome.table(ctx, "whole_box", whole)?;
    let Some(scans) = &m.scans else {
        outcome
            .notes
            .push("No scan folder given (`--scans DIR`): the real scans were skipped.".into());
        return Ok(outcome);
    };
    for scan in scans {
        draw_scan(ctx, &mut outcome, scan)?;
    }
    let objects = m.objects();
    outcome.table(ctx, "scans", scans_table(&objects))?;
    report_scan_checks(&mut outcome, &objects);
    outcome.notes.push(
        "Dashed in the figures: the superquadrics; solid: the unified (dilated, grown to \
         contain) ellipsoids every later step uses."
            .into(),
    );
    Ok(outcome)
}

/// The synthetic views' table and checks.
fn report_synthetic(ctx: &Context, outcome: &mut Outcome, shapes: &[ShapeViews]) -> Result<()> {
    let mut summary = Table::new(
        "Synthetic partial views: largest extent error against the truth (mm), median / worst",
        &[
            "shape",
            "objects",
            "superquadric",
            "superquadric, no volume floor",
            "ellipsoid (eq. 11)",
        ],
    );
    for s in shapes {
        let column = |i: usize| {
            let v: Vec<f64> = s.errors(i).into_iter().filter(|e| e.is_finite()).collect();
            format!("{} / {}", mm(median(&v)), mm(max(&v)))
        };
        let sq = s.errors(0);
        outcome.check(
            format!(
                "{}: superquadric extents within 5 mm of the truth (median), 15 mm at worst",
                s.shape
            ),
            format!("{} / {} mm", mm(median(&sq)), mm(max(&sq))),
            median(&sq) <= 0.005 && max(&sq) <= 0.015,
        );
        summary.push(vec![
            s.shape.into(),
            s.views.len().to_string(),
            column(0),
            column(1),
            column(2),
        ]);
    }
    outcome.table(ctx, "synthetic", summary)
}

/// The figure of one scan: its segmented points, unified ellipsoids and superquadrics.
fn draw_scan(ctx: &Context, outcome: &mut Outcome, scan: &Scan) -> Result<()> {
    let perception = &scan.perception;
    let stem = scan.file.trim_end_matches(".pcd").replace('/', "_");
    let up = match &perception.table {
        Some(t) => t.normal,
        None => -Vector3::y(),
    };
    let unified: Vec<_> = perception.obstacles.iter().map(|o| o.ellipsoid).collect();
    let superquadrics: Vec<_> = perception
        .obstacles
        .iter()
        .filter_map(|o| o.superquadric.map(|f| f.superquadric))
        .collect();
    let path = outcome.figure(ctx, &format!("{stem}.png"));
    draw_segmented_cloud(
        &path,
        scan.cloud.points(),
        &perception.labels,
        &unified,
        &superquadrics,
        &up,
        (1400, 700),
    )
    .map_err(|e| Error::Plot {
        path: path.display().to_string(),
        why: e.to_string(),
    })
}

/// The table of the scanned objects.
fn scans_table(objects: &[&ScanObject]) -> Table {
    let mut table = Table::new(
        "Real scans: extents (m) of each object's fits against its points' (trimmed 0.1 %)",
        &[
            "object",
            "points",
            "superquadric 2 lambda",
            "eps1 / eps2",
            "visible",
            "error (mm)",
            "ellipsoid 2 lambda",
            "visible",
            "error (mm)",
        ],
    );
    for o in objects {
        table.push(vec![
            o.name.clone(),
            o.points.to_string(),
            extents(&o.superquadric),
            format!("{:.2} / {:.2}", o.exponents.0, o.exponents.1),
            extents(&o.superquadric_visible),
            mm(o.superquadric_error()),
            extents(&o.ellipsoid),
            extents(&o.ellipsoid_visible),
            mm(o.ellipsoid_error()),
        ]);
    }
    table
}

/// The checks of the mOSD objects and of the milk carton.
fn report_scan_checks(outcome: &mut Outcome, objects: &[&ScanObject]) {
    let mosd: Vec<&&ScanObject> = objects
        .iter()
        .filter(|o| o.name.starts_with("mosd"))
        .collect();
    let sq: Vec<f64> = mosd.iter().map(|o| o.superquadric_error()).collect();
    let el: Vec<f64> = mosd.iter().map(|o| o.ellipsoid_error()).collect();
    outcome.check(
        "mOSD objects: superquadric extents within 1 cm of the visible ones (median)",
        format!(
            "{} mm (worst {} mm; the ellipsoid's {} mm)",
            mm(median(&sq)),
            mm(max(&sq)),
            mm(median(&el))
        ),
        median(&sq) <= 0.01,
    );
    if let Some(milk) = objects.iter().find(|o| o.name.starts_with("pcl/milk")) {
        outcome.check(
            "milk carton: every superquadric extent within 1 cm of the visible one (no fitted \
             ellipsoid can: it overshoots even a whole, perfect box of this size by 6 cm)",
            format!(
                "superquadric {} vs {} m; ellipsoid {} vs {} m",
                extents(&milk.superquadric),
                extents(&milk.superquadric_visible),
                extents(&milk.ellipsoid),
                extents(&milk.ellipsoid_visible)
            ),
            milk.superquadric_error() <= 0.01,
        );
    }
}
