//! The bare-metal image's linker script, by target (the library needs none).
fn main() {
    let target = std::env::var("TARGET").unwrap_or_default();
    let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default();
    let script = match target.as_str() {
        "thumbv7em-none-eabihf" => Some("cortex-m7.ld"),
        "aarch64-unknown-none" => Some("cortex-a53.ld"),
        _ => None,
    };
    if let Some(s) = script {
        println!("cargo:rustc-link-arg-bins=-T{dir}/link/{s}");
        println!("cargo:rerun-if-changed=link/{s}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
