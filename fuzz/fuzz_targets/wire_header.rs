#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| fap_codec::fuzz_checks::wire_header(data));
