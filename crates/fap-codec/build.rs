//! Says, at build time, whether the real sample files the tests read are there: the tests that need
//! them skip silently under cargo's captured output otherwise.

fn main() {
    let samples = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/samples/fap");
    println!("cargo:rerun-if-changed={samples}");
    if !std::path::Path::new(samples).is_dir() {
        println!("cargo:warning=../shared/samples/fap is absent: the tests on real .fap files will be SKIPPED");
    }
}
