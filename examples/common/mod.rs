//! Helpers shared by the examples (not an example itself: Cargo only builds
//! `examples/*.rs` and `examples/*/main.rs`).

/// The environment variable `k` parsed as `T`, or `d` when it is unset or
/// does not parse: the examples take their settings from the environment.
pub fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(d)
}
