//! Fuzzes the demonstration CSV reader (`Demonstration::from_csv_str`) in 2-D (the LASA
//! shapes) and 3-D, and the DMP learned from what it accepts: any text gives a demonstration
//! or an error naming the line, never a panic.

#![no_main]

use libfuzzer_sys::fuzz_target;
use swerve::action::demonstration::Demonstration;
use swerve::action::dmp::{Dmp, DmpParams};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = Demonstration::<2>::from_csv_str(text, "fuzz.csv");
    if let Ok(demo) = Demonstration::<3>::from_csv_str(text, "fuzz.csv") {
        let _ = Dmp::learn(&demo, DmpParams::default());
    }
});
