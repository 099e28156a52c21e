//! Writes the seed corpus of every fuzz target from the repository's real files: the PCL scans
//! (as they are, and a subsample of the milk carton in every PCD, PLY and XYZ encoding), a mOSD scan's depth as a 16-bit PNG (whole and down-sampled), the test and
//! report scenes (JSON, and TOML written from them), the LASA demonstrations and the shipped
//! model.
//!
//! Usage: `seeds CORPUS_DIR` (run from `fuzz/`), writing `CORPUS_DIR/<target>/<name>`.

use std::path::{Path, PathBuf};

use swerve::perception::PointCloud;
use swerve::perception::io::{pcd, ply, xyz};
use swerve::scene::Scene;

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Files of `dir` whose name ends with `ext`, sorted.
fn files(dir: &Path, ext: &str) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(ext))
        .collect();
    v.sort();
    Ok(v)
}

fn put(corpus: &Path, target: &str, name: &str, bytes: &[u8]) -> Result {
    let dir = corpus.join(target);
    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join(name), bytes)?;
    Ok(())
}

fn name_of(p: &Path) -> String {
    p.file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .into_owned()
}

/// Every `step`-th point of `cloud`.
fn subsample(cloud: &PointCloud, step: usize) -> PointCloud {
    PointCloud::new(cloud.points().iter().step_by(step).copied().collect())
}

fn clouds(corpus: &Path) -> Result {
    let data = repo().join("data");
    // The two smaller PCL scans whole (the organised 640 x 480 ones, a few MB each, would
    // only be cut at the fuzzer's length limit).
    for name in ["milk.pcd", "sac_plane_test.pcd"] {
        put(
            corpus,
            "pcd",
            name,
            &std::fs::read(data.join("pcl").join(name))?,
        )?;
    }
    let milk = pcd::read(&std::fs::read(data.join("pcl/milk.pcd"))?)?;
    let small = subsample(&milk, 100);
    for (name, e) in [
        ("milk_ascii.pcd", pcd::PcdEncoding::Ascii),
        ("milk_binary.pcd", pcd::PcdEncoding::Binary),
        ("milk_compressed.pcd", pcd::PcdEncoding::BinaryCompressed),
    ] {
        put(corpus, "pcd", name, &pcd::write(&small, e))?;
    }
    for (name, e) in [
        ("milk_ascii.ply", ply::PlyEncoding::Ascii),
        ("milk_le.ply", ply::PlyEncoding::BinaryLittleEndian),
        ("milk_be.ply", ply::PlyEncoding::BinaryBigEndian),
    ] {
        put(corpus, "ply", name, &ply::write(&small, e))?;
    }
    put(corpus, "xyz", "milk.xyz", xyz::write(&small).as_bytes())?;
    put(
        corpus,
        "xyz",
        "milk.csv",
        xyz::write(&small).replace(' ', ",").as_bytes(),
    )?;
    Ok(())
}

/// A 16-bit greyscale PNG of `depth_mm` (`w x h`).
fn png_bytes(depth_mm: &[u16], w: usize, h: usize) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w as u32, h as u32);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Sixteen);
    let bytes: Vec<u8> = depth_mm.iter().flat_map(|d| d.to_be_bytes()).collect();
    encoder.write_header()?.write_image_data(&bytes)?;
    Ok(out)
}

fn depth(corpus: &Path) -> Result {
    // The mOSD scans are organised clouds in the camera frame: z is the depth.
    let scan = pcd::read(&std::fs::read(repo().join("data/mosd/learn0.pcd"))?)?;
    let (w, h) = (640, 480);
    let mm: Vec<u16> = scan
        .points()
        .iter()
        .map(|p| {
            if p.z.is_finite() {
                (p.z * 1000.0).round().clamp(0.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect();
    if mm.len() == w * h {
        put(corpus, "depth_png", "learn0.png", &png_bytes(&mm, w, h)?)?;
        let small: Vec<u16> = (0..h / 8)
            .flat_map(|v| (0..w / 8).map(move |u| (u, v)))
            .map(|(u, v)| mm[8 * v * w + 8 * u])
            .collect();
        put(
            corpus,
            "depth_png",
            "learn0_80x60.png",
            &png_bytes(&small, w / 8, h / 8)?,
        )?;
    }
    Ok(())
}

fn scenes(corpus: &Path) -> Result {
    let root = repo();
    let mut paths = files(&root.join("crates/swerve/tests/data"), ".json")?;
    paths.extend(
        files(&root.join("reports/novel/collisions"), ".json")?
            .into_iter()
            .take(8),
    );
    for p in paths {
        let text = std::fs::read_to_string(&p)?;
        put(corpus, "scene_json", &name_of(&p), text.as_bytes())?;
        if let Ok(scene) = Scene::parse_json(&text, "seed") {
            let toml = toml::to_string(&scene)?;
            put(
                corpus,
                "scene_toml",
                &format!("{}.toml", name_of(&p)),
                toml.as_bytes(),
            )?;
        }
    }
    Ok(())
}

fn demonstrations_and_model(corpus: &Path) -> Result {
    let root = repo();
    for p in files(&root.join("data/lasa"), ".csv")?
        .into_iter()
        .step_by(3)
    {
        put(
            corpus,
            "demonstration_csv",
            &name_of(&p),
            &std::fs::read(&p)?,
        )?;
    }
    let model = std::fs::read(root.join("crates/swerve/models/regressor_chain.json"))?;
    put(corpus, "model", "regressor_chain.json", &model)?;
    Ok(())
}

fn main() -> Result {
    let corpus = PathBuf::from(std::env::args().nth(1).ok_or("usage: seeds CORPUS_DIR")?);
    clouds(&corpus)?;
    depth(&corpus)?;
    scenes(&corpus)?;
    demonstrations_and_model(&corpus)?;
    Ok(())
}
