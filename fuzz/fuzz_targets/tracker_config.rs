//! libFuzzer target `tracker_config`: feeds each input to `harness::tracker_config` (see `fuzz/harness.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::tracker_config(data));
