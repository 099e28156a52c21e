//! Fuzzes the XYZ reader (`swerve::perception::io::xyz::read`): any bytes give a cloud or a
//! clean error, never a panic, a hang or an unbounded allocation.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(cloud) = swerve::perception::io::xyz::read(data) {
        // Reading back what was read must not panic either.
        let _ = cloud.len();
    }
});
