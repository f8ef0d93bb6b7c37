//! arcgen-codegen: the build-time generator (what MAPLE did in the original work).
//!
//! A build script calls [`Builder`] (arcgen's own `build.rs` does, and so can a user's crate,
//! as with prost-build): for every robot file it traces the adaptive law over the symbolic
//! scalar ([`expr`]), with the robot's constants folded in, and emits the fused kernel, the
//! task functions and graphs, the equations listing and a `mod.rs` that ties them together,
//! into `<out_dir>/<robot>/` (`$OUT_DIR/arcgen` by default; arcgen commits its own in
//! `generated/`). `arcgen_controller::include_robot!(<robot>);` declares the module.
//!
//! ```no_run
//! // build.rs of a user's crate
//! arcgen_codegen::Builder::new().robot("robots/my_arm.toml").grains(&["coarse"]).compile().unwrap();
//! ```
//!
//! - [`expr`]: hash-consed expression DAG with folding (the symbolic engine).
//! - [`scalar`]: the `Scalar` trait over `f64`, symbols and operation counters.
//! - [`spatial`]: dense spatial algebra over any scalar.
//! - [`law`]: the law traced over any scalar, with named quantities.
//! - [`kernel`]: one robot's traced, named DAG with operation counts.
//! - [`partition`]: the law cut into tasks with a short critical path (and its generic [`partition::cluster`]).
//! - [`emit`], [`emit_tasks`], [`equations`]: the kernel, the task functions and graphs, the listing.
//! - [`builder`]: which robots and grains, where the files go, writing them, freshness against git.

#[cfg(feature = "emit")]
pub mod builder;
#[cfg(feature = "emit")]
pub mod emit;
#[cfg(feature = "emit")]
pub mod emit_tasks;
#[cfg(feature = "emit")]
pub mod equations;
pub mod expr;
pub mod kernel;
pub mod law;
pub mod partition;
pub mod scalar;
pub mod spatial;

use std::path::{Path, PathBuf};

use arcgen_controller::model::ModelError;

#[cfg(feature = "emit")]
pub use builder::{Builder, stale_files};

/// One generated file: its path relative to the output root, and its text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GeneratedFile {
    /// Relative path, e.g. `puma560/kernel.rs`.
    pub path: PathBuf,
    /// Full contents.
    pub contents: String,
}

/// Everything generated for one robot.
#[derive(Clone, Debug)]
pub struct GeneratedRobot {
    /// The robot's name (its module name).
    pub name: String,
    /// Degrees of freedom.
    pub dof: usize,
    /// Path of the robot file it came from.
    pub source: PathBuf,
    /// Every file the robot was read from: the robot file, then the URDF it names (if any).
    pub sources: Vec<PathBuf>,
    /// Task-graph presets generated (`coarse`, `fine`).
    pub presets: Vec<String>,
    /// The files, with paths relative to the output folder (`<robot>/kernel.rs`, …).
    pub files: Vec<GeneratedFile>,
}

/// Why generation failed.
#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    /// A robot file is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The robots folder could not be listed.
    #[error("{dir}: cannot list robot files: {source}")]
    ListRobots {
        /// The folder.
        dir: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A robot file's name differs from its file name.
    #[error(
        "{file}: name: the robot is called `{name}` but its file is `{stem}`; rename the file to `{name}.{ext}` or set name = \"{stem}\" (`--robot` finds built-in robots by file name)"
    )]
    NameMismatch {
        /// The robot file.
        file: String,
        /// The name inside it.
        name: String,
        /// The file's stem.
        stem: String,
        /// The file's extension.
        ext: String,
    },
    /// Two robot files declare the same name.
    #[error("{second}: robot name `{name}` is already used by {first}; names must be unique")]
    DuplicateName {
        /// The name.
        name: String,
        /// The first file with it.
        first: String,
        /// The second.
        second: String,
    },
    /// A grain name is not one of the presets.
    #[error("unknown grain `{0}`; the presets are {1}")]
    UnknownGrain(String, String),
    /// No output folder was given and `OUT_DIR` is not set (not running in a build script).
    #[error("no output folder: call `Builder::out_dir`, or run from a build script (which sets OUT_DIR)")]
    NoOutDir,
    /// A generated file could not be written.
    #[error("{file}: cannot write generated code: {source}")]
    Write {
        /// The file.
        file: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// The robot files in `dir` (`*.toml` and bare `*.urdf`), sorted by path (generation order is
/// deterministic).
pub fn robot_files(dir: &Path) -> Result<Vec<PathBuf>, CodegenError> {
    let list_err = |source| CodegenError::ListRobots { dir: dir.display().to_string(), source };
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(list_err)? {
        let path = entry.map_err(list_err)?.path();
        if path.extension().is_some_and(|e| e == "toml" || e == "urdf") {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

#[cfg(feature = "emit")]
/// Reads every robot file of `robots_dir` and generates its files for the output folder
/// `root/generated` (arcgen's own layout), with paths shown relative to `root`.
pub fn generate_all(robots_dir: &Path, root: &Path) -> Result<Vec<GeneratedRobot>, CodegenError> {
    Builder::new().robots_in(robots_dir).root(root).out_dir(root.join("generated")).generate()
}
