//! Fuzzes the JSON scene reader (`swerve::scene::Scene::parse_json`, with its validation):
//! any text gives a scene or an error naming the key, never a panic.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = swerve::scene::Scene::parse_json(text, "fuzz.json");
    }
});
