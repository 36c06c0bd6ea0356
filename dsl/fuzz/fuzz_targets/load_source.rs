//! Any bytes through the front end: parse, include resolution (relative to `fuzz/`), validate,
//! and rendering of the diagnostics. The only acceptable outcomes are `Ok` or `Err` with at
//! least one error; a panic, an overflow or a hang is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match rail_dsl::load_source("fuzz.rail", &text) {
        Ok(_) => {}
        Err(rejected) => {
            assert!(rejected.errors().next().is_some());
            let _ = rejected.render();
        }
    }
});
