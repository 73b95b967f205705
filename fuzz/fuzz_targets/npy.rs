//! libFuzzer target `npy`: feeds each input to `harness::npy` (see `fuzz/harness.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::npy(data));
