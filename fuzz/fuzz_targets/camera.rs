//! A drone camera's handler under a stream cut from the input ([`hetpatrol_fuzz::handlers::camera`]).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| hetpatrol_fuzz::handlers::camera(data));
