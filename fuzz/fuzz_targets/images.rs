//! libFuzzer target `images`: feeds each input to `harness::images` (see `fuzz/harness.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::images(data));
