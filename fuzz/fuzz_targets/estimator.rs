//! The estimator's handler behind its edge under a stream cut from the input ([`hetpatrol_fuzz::handlers::estimator`]).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| hetpatrol_fuzz::handlers::estimator(data));
