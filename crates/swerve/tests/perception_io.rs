//! Point-cloud files: every reader reads back what the writers write, real files parse, and
//! corrupted or truncated files are errors, never panics or absurd allocations.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Vector3;
use proptest::prelude::*;
use swerve::perception::io::pcd::{self, PcdEncoding};
use swerve::perception::io::ply::{self, PlyEncoding};
use swerve::perception::io::{self, CloudFormat, depth, xyz};
use swerve::perception::{PinholeIntrinsics, PointCloud};

/// Records the largest single allocation of this test binary, so the hostile-file tests can
/// check that no header claim was trusted with memory.
struct Watch;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Watch {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Watch = Watch;

/// No allocation of this process exceeded 64 MB (the largest real file needs about 10 MB).
fn assert_no_absurd_allocation() {
    let largest = LARGEST.load(Ordering::Relaxed);
    assert!(largest < 64 << 20, "an allocation of {largest} bytes");
}

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/");

/// A 3 x 2 organised cloud with a NaN pixel, colours and labels; coordinates are `f32` values.
fn sample_cloud() -> PointCloud {
    let pts = vec![
        Vector3::new(0.1f32 as f64, -0.25, 1.5),
        Vector3::new(-3.75, 2.0, 0.125),
        Vector3::repeat(f64::NAN),
        Vector3::new(1e-3f32 as f64, 7.0, -2.5),
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(123.456f32 as f64, -0.001f32 as f64, 9.0),
    ];
    PointCloud::organised(pts, 3, 2)
        .unwrap()
        .with_labels(vec![0, 1, 2, 30, 41, u32::MAX])
        .unwrap()
        .with_colors(vec![
            [255, 0, 0],
            [0, 255, 0],
            [0, 0, 255],
            [1, 2, 3],
            [200, 100, 50],
            [0, 0, 0],
        ])
        .unwrap()
}

/// Equal positions (NaN equal to NaN), labels and colours.
fn assert_same(a: &PointCloud, b: &PointCloud, organised: bool) {
    assert_eq!(a.len(), b.len());
    for (p, q) in a.points().iter().zip(b.points()) {
        for k in 0..3 {
            assert!(
                p[k] == q[k] || (p[k].is_nan() && q[k].is_nan()),
                "{p:?} vs {q:?}"
            );
        }
    }
    assert_eq!(a.labels(), b.labels());
    assert_eq!(a.colors(), b.colors());
    if organised {
        assert_eq!((a.width(), a.height()), (b.width(), b.height()));
    }
}

#[test]
fn pcd_round_trips_in_every_encoding() {
    let c = sample_cloud();
    for enc in [
        PcdEncoding::Ascii,
        PcdEncoding::Binary,
        PcdEncoding::BinaryCompressed,
    ] {
        let bytes = pcd::write(&c, enc);
        assert_eq!(CloudFormat::from_magic(&bytes), Some(CloudFormat::Pcd));
        assert_same(&c, &pcd::read(&bytes).unwrap(), true);
    }
    // Without labels and colours too.
    let bare = PointCloud::new(c.points().to_vec());
    let back = pcd::read(&pcd::write(&bare, PcdEncoding::BinaryCompressed)).unwrap();
    assert_same(&bare, &back, true);
    assert!(back.labels().is_none() && back.colors().is_none());
}

#[test]
fn ply_and_xyz_round_trip() {
    let c = sample_cloud().without_invalid();
    for enc in [
        PlyEncoding::Ascii,
        PlyEncoding::BinaryLittleEndian,
        PlyEncoding::BinaryBigEndian,
    ] {
        let bytes = ply::write(&c, enc);
        assert_eq!(CloudFormat::from_magic(&bytes), Some(CloudFormat::Ply));
        assert_same(&c, &ply::read(&bytes).unwrap(), false);
    }
    let text = xyz::write(&c);
    assert_eq!(
        CloudFormat::from_magic(text.as_bytes()),
        Some(CloudFormat::Xyz)
    );
    assert_same(&c, &xyz::read(text.as_bytes()).unwrap(), false);
}

#[test]
fn pcd_fields_types_and_counts_are_honoured() {
    // A double x, an int16 y, a float z, a skipped 3-float field and a uint8 label.
    let header = "VERSION .7\nFIELDS x y z extra label\nSIZE 8 2 4 4 1\nTYPE F I F F U\n\
                  COUNT 1 1 1 3 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary\n";
    let mut bytes = header.as_bytes().to_vec();
    for (x, y, z, label) in [(0.5f64, -7i16, 2.25f32, 9u8), (-1.0, 300, 0.0, 200)] {
        bytes.extend_from_slice(&x.to_le_bytes());
        bytes.extend_from_slice(&y.to_le_bytes());
        bytes.extend_from_slice(&z.to_le_bytes());
        bytes.extend_from_slice(&[0xAB; 12]);
        bytes.push(label);
    }
    let c = pcd::read(&bytes).unwrap();
    assert_eq!(
        c.points(),
        &[
            Vector3::new(0.5, -7.0, 2.25),
            Vector3::new(-1.0, 300.0, 0.0)
        ]
    );
    assert_eq!(c.labels(), Some(&[9, 200][..]));
    // The same as ascii, with a packed float rgb (PCL's convention) and a comment.
    let rgb = f32::from_bits(0x00FF8001);
    let text = format!(
        "# comment\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 nan 3 {rgb:e}\n"
    );
    let c = pcd::read(text.as_bytes()).unwrap();
    assert!(c.points()[0].y.is_nan());
    assert_eq!(c.colors(), Some(&[[255, 128, 1]][..]));
}

#[test]
fn ply_skips_other_elements_and_lists() {
    let text = "ply\nformat ascii 1.0\ncomment made by hand\nelement face 2\nproperty list uchar int vertex_indices\n\
                element vertex 2\nproperty double x\nproperty float nx\nproperty float y\nproperty float z\n\
                property list uchar float extra\nend_header\n3 0 1 2\n4 0 1 2 3\n1 9 2 3 2 0.5 0.5\n4 9 5 6 0\n";
    let c = ply::read(text.as_bytes()).unwrap();
    assert_eq!(
        c.points(),
        &[Vector3::new(1.0, 2.0, 3.0), Vector3::new(4.0, 5.0, 6.0)]
    );
}

#[test]
fn xyz_with_csv_header_and_default_columns() {
    let csv = "label,x,y,z\n3,1.0,2.0,3.0\n4,-1,-2,-3\n";
    let c = xyz::read(csv.as_bytes()).unwrap();
    assert_eq!(c.points()[1], Vector3::new(-1.0, -2.0, -3.0));
    assert_eq!(c.labels(), Some(&[3, 4][..]));
    let plain = "1 2 3 99\n\n4;5;6;7\n";
    let c = xyz::read(plain.as_bytes()).unwrap();
    assert_eq!(
        c.points(),
        &[Vector3::new(1.0, 2.0, 3.0), Vector3::new(4.0, 5.0, 6.0)]
    );
    assert!(xyz::read(b"1 2\n").is_err());
    assert!(xyz::read(b"1 2 3\nfoo bar baz\n").is_err());
}

#[test]
fn depth_png_back_projects_through_the_intrinsics() {
    let intr = PinholeIntrinsics {
        width: 4,
        height: 3,
        fx: 2.0,
        fy: 4.0,
        cx: 1.5,
        cy: 1.0,
    };
    let depth: Vec<u16> = vec![1000, 0, 2000, 500, 1500, 1500, 1500, 1500, 65535, 1, 2, 3];
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, 4, 3);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let mut w = enc.write_header().unwrap();
        let data: Vec<u8> = depth.iter().flat_map(|d| d.to_be_bytes()).collect();
        w.write_image_data(&data).unwrap();
    }
    assert_eq!(
        CloudFormat::from_magic(&png_bytes),
        Some(CloudFormat::DepthPng)
    );
    let c = depth::read_png(&png_bytes, &intr).unwrap();
    assert!(c.is_organised());
    assert!(c.points()[1].x.is_nan());
    // Pixel (u, v) = (0, 0) at 1 m: ((0 - 1.5) / 2, (0 - 1) / 4, 1).
    assert!((c.points()[0] - Vector3::new(-0.75, -0.25, 1.0)).norm() < 1e-12);
    // Pixel (0, 2) at 65.535 m.
    assert!((c.points()[8] - Vector3::new(-0.75, 0.25, 1.0) * 65.535).norm() < 1e-9);
    let wrong = PinholeIntrinsics { width: 5, ..intr };
    assert!(depth::read_png(&png_bytes, &wrong).is_err());
}

#[test]
fn hostile_headers_are_errors() {
    let huge =
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000\nHEIGHT 4000000000\nDATA binary\n";
    assert!(pcd::read(huge.as_bytes()).is_err());
    let claims = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1000000000\nDATA binary\n\0\0\0\0";
    assert!(pcd::read(claims.as_bytes()).is_err());
    let mut lzf =
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 300000000\nDATA binary_compressed\n".to_vec();
    lzf.extend_from_slice(&4u32.to_le_bytes());
    lzf.extend_from_slice(&3_600_000_000u32.to_le_bytes());
    lzf.extend_from_slice(&[0, 0, 0, 0]);
    assert!(pcd::read(&lzf).is_err());
    let ply = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000000\nproperty float x\n\
               property float y\nproperty float z\nend_header\n";
    assert!(ply::read(ply.as_bytes()).is_err());
    let list = "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uint float x\nend_header\n4000000000 1\n";
    assert!(ply::read(list.as_bytes()).is_err());
    assert_no_absurd_allocation();
}

#[test]
fn real_pcd_files_parse() {
    let intr = PinholeIntrinsics::default();
    let milk = io::read_path(format!("{DATA}pcl/milk.pcd"), &intr).unwrap();
    assert_eq!(milk.len(), 13_704);
    assert!((0..milk.len()).all(|i| milk.is_valid(i)));
    let mug = io::read_path(
        format!("{DATA}pcl/table_scene_mug_stereo_textured.pcd"),
        &intr,
    )
    .unwrap();
    assert_eq!((mug.width(), mug.height()), (640, 480));
    assert!(mug.colors().is_some());
    let valid = (0..mug.len()).filter(|&i| mug.is_valid(i)).count();
    assert!(valid > 100_000 && valid < mug.len(), "{valid}");
    let scene = io::read_path(format!("{DATA}mosd/learn0.pcd"), &intr).unwrap();
    let labels = scene.labels().unwrap();
    // Invalid pixels carry label 0; every valid point is labelled table (1-9) or object.
    for (i, &label) in labels.iter().enumerate() {
        assert_eq!(scene.is_valid(i), label != 0, "pixel {i}");
    }
    // The writers reproduce the real files exactly.
    for enc in [
        PcdEncoding::Ascii,
        PcdEncoding::Binary,
        PcdEncoding::BinaryCompressed,
    ] {
        assert_same(&scene, &pcd::read(&pcd::write(&scene, enc)).unwrap(), true);
    }
}

fn small_files() -> Vec<Vec<u8>> {
    let c = sample_cloud();
    let v = c.without_invalid();
    vec![
        pcd::write(&c, PcdEncoding::Ascii),
        pcd::write(&c, PcdEncoding::Binary),
        pcd::write(&c, PcdEncoding::BinaryCompressed),
        ply::write(&v, PlyEncoding::Ascii),
        ply::write(&v, PlyEncoding::BinaryLittleEndian),
        ply::write(&v, PlyEncoding::BinaryBigEndian),
        xyz::write(&v).into_bytes(),
    ]
}

/// Reads `bytes` with the format of its magic (or PCD), checking the result is consistent.
fn read_any(bytes: &[u8]) {
    let format = CloudFormat::from_magic(bytes).unwrap_or(CloudFormat::Pcd);
    if let Ok(c) = io::read_bytes(bytes, format, &PinholeIntrinsics::default()) {
        // Whatever parses is no larger than the bytes could describe.
        assert!(c.len() <= bytes.len());
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 400,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2019),
        ..ProptestConfig::default()
    })]

    #[test]
    fn corrupted_files_never_panic(file in 0usize..7, edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8)) {
        let mut bytes = small_files()[file].clone();
        for (at, value) in edits {
            let n = bytes.len();
            bytes[at % n] = value;
        }
        read_any(&bytes);
        assert_no_absurd_allocation();
    }

    #[test]
    fn truncated_files_never_panic(file in 0usize..7, cut in any::<usize>()) {
        let bytes = &small_files()[file];
        let keep = cut % bytes.len();
        let truncated = &bytes[..keep];
        let format = CloudFormat::from_magic(bytes).unwrap_or(CloudFormat::Pcd);
        read_any(truncated);
        assert_no_absurd_allocation();
        let result = io::read_bytes(truncated, format, &PinholeIntrinsics::default());
        // The binary encodings cannot lose bytes unnoticed.
        if file != 0 && file != 3 && file != 6 {
            prop_assert!(result.is_err(), "file {} cut at {} of {}", file, keep, bytes.len());
        }
    }

    #[test]
    fn pcd_round_trips_random_clouds(coords in proptest::collection::vec(proptest::array::uniform3(-1e4f32..1e4), 0..200), enc in 0usize..3) {
        let points: Vec<Vector3<f64>> = coords.iter().map(|c| Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64)).collect();
        let labels: Vec<u32> = (0..points.len() as u32).map(|i| i * 7919).collect();
        let c = PointCloud::new(points).with_labels(labels).unwrap();
        let enc = [PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed][enc];
        let back = pcd::read(&pcd::write(&c, enc)).unwrap();
        prop_assert_eq!(back.points(), c.points());
        prop_assert_eq!(back.labels(), c.labels());
    }
}
