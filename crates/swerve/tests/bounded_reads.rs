//! Every reader refuses what would make it allocate without bound: devices and FIFOs (before
//! any byte is read), files over their kind's limit (the limit in the error), and a depth PNG
//! whose header declares 20000 x 20000 pixels (before any pixel is decoded).

use std::path::{Path, PathBuf};
use std::time::Instant;

use swerve::Error;
use swerve::action::demonstration::Demonstration;
use swerve::decision::regressor_chain::RegressorChain;
use swerve::io::{InputKind, ReadLimits, read_bounded};
use swerve::perception::PinholeIntrinsics;
use swerve::perception::io::{self, depth};
use swerve::scene::Scene;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swerve-bounded-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The message of an invalid-input error (panics on another kind).
fn invalid(e: Error) -> String {
    assert!(matches!(e, Error::InvalidInput { .. }), "{e:?}");
    e.to_string()
}

#[cfg(unix)]
#[test]
fn dev_zero_is_refused_by_every_reader() {
    let zero = Path::new("/dev/zero");
    let k = PinholeIntrinsics::default();
    for e in [
        Scene::from_path(zero).unwrap_err(),
        Demonstration::<3>::read_csv(zero).unwrap_err(),
        io::read_path(zero, &k).unwrap_err(),
        RegressorChain::load(zero).unwrap_err(),
    ] {
        let text = invalid(e);
        assert!(
            text.contains("/dev/zero") && text.contains("not a regular file"),
            "{text}"
        );
    }
}

/// A scene naming `/dev/zero` as its demonstration, cloud or depth frame is refused by its
/// file check, the key in the error.
#[cfg(unix)]
#[test]
fn a_scene_naming_dev_zero_is_refused_with_the_key() {
    let depth = r#""depth": {"path": "/dev/zero", "intrinsics": {"width": 640, "height": 480,
        "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5}, "camera_pose": {"position": [0, 0, 1]}}"#;
    for (extra, key) in [
        (
            r#""demonstration": "/dev/zero""#.to_string(),
            "demonstration",
        ),
        (
            r#""obstacles": [{"type": "cloud", "path": "/dev/zero"}]"#.to_string(),
            "obstacles[0].path",
        ),
        (depth.to_string(), "depth.path"),
    ] {
        let text = format!(r#"{{"start": [0,0,0], "goal": [1,0,0], {extra}}}"#);
        let scene = Scene::parse_json(&text, "s.json").unwrap();
        let e = invalid(scene.check_files(&ReadLimits::default()).unwrap_err());
        assert!(e.starts_with(&format!("invalid {key}: ")), "{e}");
        assert!(
            e.contains("/dev/zero") && e.contains("character device"),
            "{e}"
        );
    }
}

#[cfg(unix)]
#[test]
fn a_fifo_is_refused_without_blocking() {
    let dir = scratch("fifo");
    let fifo = dir.join("scene.json");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("no mkfifo here: skipped");
        return;
    }
    let e = invalid(Scene::from_path(&fifo).unwrap_err());
    assert!(e.contains("FIFO"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_over_its_limit_names_the_limit_and_how_to_raise_it() {
    let dir = scratch("limit");
    let path = dir.join("demo.csv");
    let row = "0.0,0.0,0.0,0.0\n";
    std::fs::write(&path, row.repeat(70_000)).unwrap(); // 1.1 MB
    let e = invalid(Demonstration::<3>::read_csv_limited(&path, 1 << 20).unwrap_err());
    assert!(
        e.contains("1 MiB") && e.contains("--input-limit demonstration=SIZE"),
        "{e}"
    );
    let limits = ReadLimits::default();
    assert_eq!(
        read_bounded(&path, InputKind::Demonstration, limits.demonstration)
            .unwrap()
            .len(),
        row.len() * 70_000
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The CRC-32 of PNG chunks (ISO 3309), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut c = (data.len() as u32).to_be_bytes().to_vec();
    let body: Vec<u8> = kind.iter().chain(data).copied().collect();
    c.extend_from_slice(&body);
    c.extend_from_slice(&crc32(&body).to_be_bytes());
    c
}

/// A 16-bit greyscale PNG whose header declares `w x h` pixels, with one tiny data chunk.
fn png_header(w: u32, h: u32) -> Vec<u8> {
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[16, 0, 0, 0, 0]); // bit depth, greyscale, deflate, filter, no interlace
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    png.extend(chunk(b"IEND", &[]));
    png
}

/// 20000 x 20000 pixels would take 800 MB decoded and 9.6 GB as a cloud: refused on the
/// header, at once, even with intrinsics of that size.
#[test]
fn a_png_declaring_20000_by_20000_pixels_is_refused_before_decoding() {
    let bytes = png_header(20_000, 20_000);
    let k = PinholeIntrinsics {
        width: 20_000,
        height: 20_000,
        cx: 10_000.0,
        cy: 10_000.0,
        ..PinholeIntrinsics::default()
    };
    let started = Instant::now();
    let e = depth::read_png(&bytes, &k).unwrap_err();
    assert!(started.elapsed().as_secs_f64() < 1.0);
    assert!(matches!(e, Error::Format { .. }), "{e:?}");
    let text = e.to_string();
    assert!(
        text.contains("400000000 pixels") && text.contains("depth-pixels"),
        "{text}"
    );
    // A budget raised past it passes the check (and fails later on the missing pixels).
    let e = depth::read_png_limited(&bytes, &k, 1 << 30)
        .unwrap_err()
        .to_string();
    assert!(!e.contains("budget"), "{e}");

    // In a scene: the intrinsics alone are refused, then the file's header against them.
    let dir = scratch("png");
    std::fs::write(dir.join("big.png"), &bytes).unwrap();
    let scene = |w: u32, h: u32| {
        let text = format!(
            r#"{{"start": [0,0,0], "goal": [1,0,0], "depth": {{"path": "big.png",
            "intrinsics": {{"width": {w}, "height": {h}, "fx": 525, "fy": 525, "cx": 0, "cy": 0}},
            "camera_pose": {{"position": [0, 0, 1]}}}}}}"#
        );
        std::fs::write(dir.join("s.json"), text).unwrap();
        Scene::from_path(dir.join("s.json")).unwrap()
    };
    let e = invalid(
        scene(20_000, 20_000)
            .check_files(&ReadLimits::default())
            .unwrap_err(),
    );
    assert!(e.starts_with("invalid depth.intrinsics:"), "{e}");
    let e = scene(640, 480)
        .check_files(&ReadLimits::default())
        .unwrap_err();
    assert!(matches!(e, Error::Format { .. }), "{e:?}");
    let e = e.to_string();
    assert!(
        e.contains("depth.path") && e.contains("big.png") && e.contains("budget"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The readers of a scene's files read within the limits they are given (so raising one
/// works) and name the key and the file.
#[test]
fn a_scenes_files_are_read_within_its_limits() {
    let dir = scratch("scene-files");
    let milk = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pcl/milk.pcd");
    let rows: String = (0..50)
        .map(|i| format!("{},{},0,0\n", i as f64 * 0.02, i as f64 * 0.02))
        .collect();
    std::fs::write(dir.join("demo.csv"), format!("t,x,y,z\n{rows}")).unwrap();
    let mut png = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut png, 4, 3);
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(png::BitDepth::Sixteen);
        let pixels: Vec<u8> = (0..12u16).flat_map(|d| (1000 + d).to_be_bytes()).collect();
        encoder
            .write_header()
            .unwrap()
            .write_image_data(&pixels)
            .unwrap();
    }
    std::fs::write(dir.join("frame.png"), &png).unwrap();
    let text = format!(
        r#"{{"start": [0,0,0], "goal": [1,0,0], "demonstration": "demo.csv",
        "obstacles": [{{"type": "cloud", "path": "{milk}"}}, {{"type": "cloud", "path": "{milk}", "format": "ply"}}],
        "depth": {{"path": "frame.png", "intrinsics": {{"width": 4, "height": 3, "fx": 5, "fy": 5, "cx": 2, "cy": 1.5}},
                  "camera_pose": {{"position": [0, 0, 1]}}}}}}"#
    );
    std::fs::write(dir.join("s.json"), text).unwrap();
    let scene = Scene::from_path(dir.join("s.json")).unwrap();
    let limits = ReadLimits::default();
    scene.check_files(&limits).unwrap();

    assert_eq!(scene.read_demonstrations(&limits).unwrap()[0].len(), 50);
    assert_eq!(scene.read_cloud(0, &limits).unwrap().len(), 13_704);
    let e = scene.read_cloud(1, &limits).unwrap_err();
    assert!(matches!(e, Error::Format { .. }), "{e:?}");
    let e = e.to_string();
    assert!(
        e.contains("obstacles[1].path") && e.contains("milk.pcd"),
        "{e}"
    );
    let frame = scene.read_depth(&limits).unwrap().unwrap();
    assert_eq!(frame.len(), 12);
    assert!((frame.points()[0].z - 1.0).abs() < 1e-12);

    let mut small = ReadLimits::default();
    small.apply("demonstration=100").unwrap();
    small.apply("cloud=1K").unwrap();
    small.apply("depth-pixels=11").unwrap();
    let e = invalid(scene.read_demonstrations(&small).unwrap_err());
    assert!(
        e.starts_with("invalid demonstration: ") && e.contains("100 bytes"),
        "{e}"
    );
    let e = invalid(scene.read_cloud(0, &small).unwrap_err());
    assert!(
        e.starts_with("invalid obstacles[0].path: ") && e.contains("1 KiB"),
        "{e}"
    );
    let e = scene.read_depth(&small).unwrap_err().to_string();
    assert!(
        e.contains("depth.path") && e.contains("frame.png") && e.contains("budget"),
        "{e}"
    );
    assert!(scene.read_cloud(7, &limits).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
