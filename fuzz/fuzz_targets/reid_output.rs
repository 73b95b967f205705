//! libFuzzer target `reid_output`: feeds each input to `harness::reid_output` (see `fuzz/harness.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::reid_output(data));
