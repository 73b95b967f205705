//! libFuzzer target `yolo_decode`: feeds each input to `harness::yolo_decode` (see `fuzz/harness.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::yolo_decode(data));
