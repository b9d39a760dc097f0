#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| facecast_protocol::fuzz_checks::control_message(data));
