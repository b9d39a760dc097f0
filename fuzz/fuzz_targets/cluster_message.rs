#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| facecast_server::fuzz_checks::cluster_message(data));
