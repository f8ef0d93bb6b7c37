//! arcgen-codegen: the build-time generator (what MAPLE did in the original work).
//!
//! `build.rs` calls [`generate_all`]: for every `robots/*.toml` it traces the adaptive law over
//! the symbolic scalar ([`expr`]), with the robot's constants folded in, and emits the fused
//! kernel and the equations listing into `generated/<robot>/`.
//!
//! - [`expr`]: hash-consed expression DAG with folding (the symbolic engine).
//! - [`scalar`]: the `Scalar` trait over `f64`, symbols and operation counters.
//! - [`spatial`]: dense spatial algebra over any scalar.
//! - [`law`]: the law traced over any scalar, with named quantities.
//! - [`kernel`]: one robot's traced, named DAG with operation counts.
//! - [`partition`]: the law cut into grain-sized tasks.
//! - [`emit`], [`emit_tasks`], [`equations`]: the kernel, the task functions and graphs, the listing.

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
use arcgen_controller::model::{Robot, read_file};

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
    /// The files.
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
/// Generates the files of one robot; `source` is the path shown in headers.
pub fn generate_robot(robot: &Robot, source: &str) -> Vec<GeneratedFile> {
    let law = kernel::SymbolicLaw::trace(robot);
    let dir = PathBuf::from(&robot.name);
    let mut files = vec![
        GeneratedFile { path: dir.join("kernel.rs"), contents: emit::kernel_file(&law, source) },
        GeneratedFile { path: dir.join("EQUATIONS.md"), contents: equations::equations_file(&law, source) },
    ];
    for grain in partition::PRESETS {
        let part = partition::Partition::new(&law, grain);
        let file =
            |ext: &str| dir.join(format!("{}_{}.{ext}", if ext == "rs" { "tasks" } else { "taskgraph" }, grain.name));
        files.push(GeneratedFile { path: file("rs"), contents: emit_tasks::tasks_file(&law, &part, source) });
        files.push(GeneratedFile { path: file("json"), contents: emit_tasks::taskgraph_json(&law, &part) });
        files.push(GeneratedFile { path: file("dot"), contents: emit_tasks::taskgraph_dot(&law, &part, source) });
    }
    files
}

#[cfg(feature = "emit")]
/// Reads every robot file of `robots_dir` and generates its files. `display_root` is the
/// folder paths are shown relative to in headers (the workspace root).
pub fn generate_all(robots_dir: &Path, display_root: &Path) -> Result<Vec<GeneratedRobot>, CodegenError> {
    let mut out: Vec<GeneratedRobot> = Vec::new();
    for path in robot_files(robots_dir)? {
        let relative = path.strip_prefix(display_root).unwrap_or(&path).to_path_buf();
        let shown = relative.display().to_string();
        let mut sources = Vec::new();
        let robot = Robot::from_sources(&relative, &mut |p: &Path| {
            sources.push(p.to_path_buf());
            read_file(&display_root.join(p)).map_err(|e| e.in_file(&p.display().to_string()))
        })?;
        let stem = path.file_stem().map(|s| s.to_string_lossy().replace('-', "_")).unwrap_or_default();
        if stem != robot.name {
            return Err(CodegenError::NameMismatch {
                file: shown,
                name: robot.name,
                stem,
                ext: path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default(),
            });
        }
        if let Some(first) = out.iter().find(|g| g.name == robot.name) {
            return Err(CodegenError::DuplicateName {
                name: robot.name.clone(),
                first: first.source.display().to_string(),
                second: shown,
            });
        }
        let files = generate_robot(&robot, &shown);
        out.push(GeneratedRobot {
            name: robot.name.clone(),
            dof: robot.dof(),
            source: PathBuf::from(shown),
            sources,
            presets: partition::PRESETS.iter().map(|g| g.name.to_string()).collect(),
            files,
        });
    }
    Ok(out)
}
