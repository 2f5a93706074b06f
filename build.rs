//! Records the build's target triple and profile for `proprio_safe::BUILD_INFO`
//! (printed by `proprio-safe --version`).

fn main() {
    for (key, name) in [
        ("TARGET", "PROPRIO_SAFE_TARGET"),
        ("PROFILE", "PROPRIO_SAFE_PROFILE"),
    ] {
        let value = std::env::var(key).unwrap_or_else(|_| "unknown".into());
        println!("cargo:rustc-env={name}={value}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
