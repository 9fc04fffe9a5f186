//! Compiles `proto/vms/v1/*.proto` with the vendored `protoc` (no system protoc needed) and
//! writes the file descriptor set that server reflection serves.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let protoc = protoc_bin_vendored::protoc_bin_path()?;
    // SAFETY: build scripts are single-threaded; prost-build reads PROTOC.
    unsafe { std::env::set_var("PROTOC", protoc) };
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?);
    let files = [
        "proto/vms/v1/coordinator.proto",
        "proto/vms/v1/rollout.proto",
    ];
    tonic_prost_build::configure()
        .file_descriptor_set_path(out.join("vms_v1_descriptor.bin"))
        .compile_protos(&files, &["proto"])?;
    for f in files {
        println!("cargo:rerun-if-changed={f}");
    }
    Ok(())
}
