//! Fuzzes the depth PNG reader (`swerve::perception::io::depth::read_png_limited`) with
//! intrinsics of the size the header declares, so that mutations reach the pixel decoding: any
//! bytes give a cloud or a clean error, within the pixel budget.

#![no_main]

use libfuzzer_sys::fuzz_target;
use swerve::perception::PinholeIntrinsics;
use swerve::perception::io::depth;

/// A small budget keeps each run fast; the budget check itself is what a large header meets.
const BUDGET: u64 = 1 << 20;

fuzz_target!(|data: &[u8]| {
    // The header's size, read as the reader reads it (failures are the reader's to report).
    let size = png::Decoder::new(std::io::Cursor::new(data))
        .read_info()
        .map(|r| (r.info().width as usize, r.info().height as usize));
    let (width, height) = size.unwrap_or((640, 480));
    let intrinsics = PinholeIntrinsics {
        width,
        height,
        cx: width as f64 / 2.0,
        cy: height as f64 / 2.0,
        ..PinholeIntrinsics::default()
    };
    let _ = depth::read_png_limited(data, &intrinsics, BUDGET);
});
