//! Sets `cfg(uamkit_avx512)` when the compiler has the `avx512f` target feature stable
//! (Rust 1.89); older compilers (the MSRV is 1.85) build the lanes without the AVX-512
//! path (8 lanes then run as AVX2 halves).

use std::process::Command;

fn main() {
    println!("cargo:rustc-check-cfg=cfg(uamkit_avx512)");
    println!("cargo:rerun-if-env-changed=RUSTC");
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let minor = Command::new(rustc)
        .arg("--version")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .and_then(|v| v.split('.').nth(1).and_then(|m| m.parse::<u32>().ok()));
    if minor.is_some_and(|m| m >= 89) {
        println!("cargo:rustc-cfg=uamkit_avx512");
    }
}
