//! Generates the Rust types of the ROS 1 messages in `msg/` (the few this crate speaks, as ROS
//! Noetic defines them) with roslibrust's code generator, which also computes their MD5 sums.

fn main() {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let msg = std::path::Path::new(&manifest).join("msg");
    let (source, dependencies) =
        roslibrust_codegen::find_and_generate_ros_messages_without_ros_package_path(vec![msg.clone()])
            .expect("the messages in msg/ generate");
    for path in dependencies {
        println!("cargo:rerun-if-changed={}", path.display());
    }
    println!("cargo:rerun-if-changed={}", msg.display());
    let out =
        std::path::Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("messages.rs");
    std::fs::write(&out, source.to_string()).expect("OUT_DIR is writable");
}
