#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| facecast_protocol::fuzz_checks::data_frame_parse(data));
