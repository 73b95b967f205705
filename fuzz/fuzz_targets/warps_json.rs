//! libFuzzer target `warps_json`: feeds each input to `harness::warps_json` (see `fuzz/harness.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::warps_json(data));
