//! libFuzzer target `mot_lines`: feeds each input to `harness::mot_lines` (see `fuzz/harness.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::mot_lines(data));
