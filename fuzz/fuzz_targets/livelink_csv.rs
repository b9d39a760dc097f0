#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| face_capture::fuzz_checks::livelink_csv(data));
