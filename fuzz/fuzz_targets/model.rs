//! Fuzzes the model file reader (`RegressorChain::from_json`, with its validation) and a
//! prediction of what it accepts: any text gives a chain or a clean error, never a panic.

#![no_main]

use libfuzzer_sys::fuzz_target;
use swerve::decision::Section;
use swerve::decision::regressor_chain::RegressorChain;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(chain) = RegressorChain::from_json(text, "fuzz.json") {
        let _ = chain.predict(Section::new(0.1, 0.08), Some(0.15));
        let _ = chain.predict(Section::new(0.1, 0.08), None);
    }
});
