//! What the harness reads from its environment.

/// Whether `CI` is set (and not `false`/`0`): CI checks what a local run may
/// skip or write (goldens are never written, a missing tool is an error).
pub fn is_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
}
