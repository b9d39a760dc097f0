#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| peri_engine::fuzz_checks::basis_round_trip(data));
