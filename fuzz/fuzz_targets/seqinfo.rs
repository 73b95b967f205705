//! libFuzzer target `seqinfo`: feeds each input to `harness::seqinfo` (see `fuzz/harness.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::seqinfo(data));
