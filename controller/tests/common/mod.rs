//! Helpers shared by the controller's integration tests.
#![allow(dead_code, unused_imports)] // each test binary uses a different subset

use arcgen_controller::model::Robot;
pub use arcgen_controller::sample::{law_input, rel_err, rng, uniform as vec};

/// Loads `robots/<name>.toml` from the workspace root.
pub fn robot(name: &str) -> Robot {
    let path = format!("{}/../robots/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Robot::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The robots every property is checked on.
pub fn robots() -> Vec<Robot> {
    ["puma560", "planar2", "stanford"].iter().map(|n| robot(n)).collect()
}
