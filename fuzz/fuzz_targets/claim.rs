//! Raw payloads as the `Inbound::Claim` topics receive them.
#![no_main]
use hetpatrol_shell::edge::Inbound;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|payload: &[u8]| hetpatrol_fuzz::edge(Inbound::Claim, payload));
