//! What this build of the core is: crate version, target triple, cargo profile and features.
//! Printed by `proprio-safe --version`, so a wheel on a robot can be identified from a log.

/// Facts fixed at compile time (target and profile come from `build.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BuildInfo {
    /// Crate version, the one version of the package (Cargo.toml).
    pub version: &'static str,
    /// Target triple, e.g. `x86_64-unknown-linux-gnu` or `aarch64-unknown-linux-gnu`.
    pub target: &'static str,
    /// Cargo profile: `release` for wheels, `debug` for test builds.
    pub profile: &'static str,
    /// Enabled cargo features, comma-separated (`python` inside the extension module).
    pub features: &'static str,
}

/// The build of this binary.
pub const BUILD_INFO: BuildInfo = BuildInfo {
    version: env!("CARGO_PKG_VERSION"),
    target: env!("PROPRIO_SAFE_TARGET"),
    profile: env!("PROPRIO_SAFE_PROFILE"),
    features: if cfg!(feature = "python") {
        "python"
    } else {
        ""
    },
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn build_info_names_the_crate_version_and_a_known_profile() {
        assert_eq!(BUILD_INFO.version, env!("CARGO_PKG_VERSION"));
        assert!(
            ["debug", "release"].contains(&BUILD_INFO.profile),
            "{BUILD_INFO:?}"
        );
        assert!(BUILD_INFO.target.contains('-'), "{BUILD_INFO:?}");
    }
}
