//! The build-script API (like prost-build's `Config`): which robot files, which grains, where the
//! generated files go; writing them (only when they change, through a temporary file); and the
//! freshness check of a committed output folder against git.
//!
//! Each robot gets a folder `<out_dir>/<robot>/` with `kernel.rs` (the fused `step`, `Law`),
//! `tasks_<grain>.rs` with their task graphs (`.json`, `.dot`), `EQUATIONS.md`, and `mod.rs`,
//! which includes them and embeds the robot's files, so that
//! `arcgen_controller::include_robot!(my_arm);` declares a module with `step`,
//! `Law`, `tasks_<grain>::GRAPH`, `GRAPHS`, `SOURCES`, `EQUATIONS` and `robot()`.

use std::path::{Component, Path, PathBuf};

use arcgen_controller::model::{Robot, read_file};

use crate::partition::{self, Grain};
use crate::{CodegenError, GeneratedFile, GeneratedRobot, emit, emit_tasks, equations, kernel, robot_files};

/// What to generate and where (see the [module documentation](self)).
#[derive(Clone, Debug, Default)]
pub struct Builder {
    robots: Vec<PathBuf>,
    dirs: Vec<PathBuf>,
    grains: Option<Vec<String>>,
    out_dir: Option<PathBuf>,
    root: Option<PathBuf>,
}

impl Builder {
    /// A builder with no robots, every grain preset, output to `$OUT_DIR/arcgen`, paths shown
    /// relative to `$CARGO_MANIFEST_DIR` (or the current folder).
    pub fn new() -> Builder {
        Builder::default()
    }

    /// Adds a robot file (`.toml`, which may point at a URDF, or a bare `.urdf`).
    pub fn robot(mut self, path: impl AsRef<Path>) -> Builder {
        self.robots.push(path.as_ref().to_path_buf());
        self
    }

    /// Adds every robot file (`*.toml`, `*.urdf`) directly in `dir`.
    pub fn robots_in(mut self, dir: impl AsRef<Path>) -> Builder {
        self.dirs.push(dir.as_ref().to_path_buf());
        self
    }

    /// The task-graph grains to generate, by preset name (`coarse`, `fine`); default: all.
    pub fn grains(mut self, grains: &[&str]) -> Builder {
        self.grains = Some(grains.iter().map(|g| g.to_string()).collect());
        self
    }

    /// The output folder (default `$OUT_DIR/arcgen`): a committed folder works too, checked by
    /// [`stale_files`].
    pub fn out_dir(mut self, dir: impl AsRef<Path>) -> Builder {
        self.out_dir = Some(dir.as_ref().to_path_buf());
        self
    }

    /// The folder robot-file paths are taken relative to (relative paths given to
    /// [`Builder::robot`] are relative to it) and shown relative to in headers, errors and
    /// `SOURCES`; default `$CARGO_MANIFEST_DIR`, or the current folder.
    pub fn root(mut self, dir: impl AsRef<Path>) -> Builder {
        self.root = Some(dir.as_ref().to_path_buf());
        self
    }

    fn root_dir(&self) -> PathBuf {
        self.root
            .clone()
            .or_else(|| std::env::var_os("CARGO_MANIFEST_DIR").map(PathBuf::from))
            .unwrap_or_else(|| PathBuf::from("."))
    }

    /// The output folder in use.
    pub fn output_dir(&self) -> Result<PathBuf, CodegenError> {
        match &self.out_dir {
            Some(d) => Ok(self.root_dir().join(d)),
            None => std::env::var_os("OUT_DIR").map(|d| PathBuf::from(d).join("arcgen")).ok_or(CodegenError::NoOutDir),
        }
    }

    fn selected_grains(&self) -> Result<Vec<Grain>, CodegenError> {
        let Some(names) = &self.grains else { return Ok(partition::PRESETS.to_vec()) };
        names
            .iter()
            .map(|name| {
                partition::PRESETS.iter().copied().find(|g| g.name == name).ok_or_else(|| {
                    let presets: Vec<&str> = partition::PRESETS.iter().map(|g| g.name).collect();
                    CodegenError::UnknownGrain(name.clone(), presets.join(", "))
                })
            })
            .collect()
    }

    /// The robot files, in order: those named, then each folder's (sorted).
    fn robot_paths(&self) -> Result<Vec<PathBuf>, CodegenError> {
        let root = self.root_dir();
        let mut paths: Vec<PathBuf> = self.robots.iter().map(|p| root.join(p)).collect();
        for dir in &self.dirs {
            paths.extend(robot_files(&root.join(dir))?);
        }
        Ok(paths)
    }

    /// Generates every robot's files in memory (paths relative to the output folder).
    pub fn generate(&self) -> Result<Vec<GeneratedRobot>, CodegenError> {
        let root = self.root_dir();
        let out_dir = self.output_dir()?;
        let grains = self.selected_grains()?;
        let mut out: Vec<GeneratedRobot> = Vec::new();
        for path in self.robot_paths()? {
            let relative = path.strip_prefix(&root).unwrap_or(&path).to_path_buf();
            let shown = relative.display().to_string();
            let mut sources = Vec::new();
            let robot = Robot::from_sources(&relative, &mut |p: &Path| {
                sources.push(p.to_path_buf());
                read_file(&root.join(p)).map_err(|e| e.in_file(&p.display().to_string()))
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
            let dir = out_dir.join(&robot.name);
            let embedded: Vec<(String, String)> =
                sources.iter().map(|s| (s.display().to_string(), include_path(&dir, &root.join(s)))).collect();
            let files = generate_robot(&robot, &shown, &grains, &embedded);
            out.push(GeneratedRobot {
                name: robot.name.clone(),
                dof: robot.dof(),
                source: PathBuf::from(shown),
                sources,
                presets: grains.iter().map(|g| g.name.to_string()).collect(),
                files,
            });
        }
        Ok(out)
    }

    /// Generates and writes every robot's files (a file is rewritten only when its contents
    /// change), removes generated folders of robots no longer listed, and, in a build script,
    /// tells cargo to re-run when a robot file or folder changes.
    pub fn compile(&self) -> Result<Vec<GeneratedRobot>, CodegenError> {
        let robots = self.generate()?;
        let out_dir = self.output_dir()?;
        write_robots(&out_dir, &robots)?;
        if std::env::var_os("OUT_DIR").is_some() {
            let root = self.root_dir();
            for dir in &self.dirs {
                println!("cargo::rerun-if-changed={}", root.join(dir).display());
            }
            for robot in &robots {
                for source in &robot.sources {
                    println!("cargo::rerun-if-changed={}", root.join(source).display());
                }
            }
        }
        Ok(robots)
    }
}

/// How `dir/mod.rs` names `target` in `include_str!`: relative when they share a folder above
/// the file system's root (so a committed folder reads the same on every machine), else absolute.
fn include_path(dir: &Path, target: &Path) -> String {
    // Lexically: `std::path::absolute` keeps `..`, which a relative CARGO_TARGET_DIR
    // (`../../target`) puts into OUT_DIR, and counting it as a folder to climb out of is wrong.
    let normal = |p: &Path| -> PathBuf {
        let mut out = PathBuf::new();
        for c in std::path::absolute(p).unwrap_or(p.into()).components() {
            match c {
                Component::ParentDir if matches!(out.components().next_back(), Some(Component::Normal(_))) => {
                    out.pop();
                }
                Component::CurDir => {}
                c => out.push(c),
            }
        }
        out
    };
    let (dir, target) = (normal(dir), normal(target));
    let (d, t): (Vec<Component>, Vec<Component>) = (dir.components().collect(), target.components().collect());
    let common = d.iter().zip(&t).take_while(|(a, b)| a == b).count();
    if common <= 1 {
        return target.display().to_string();
    }
    let mut parts: Vec<String> = vec!["..".to_string(); d.len() - common];
    parts.extend(t[common..].iter().map(|c| c.as_os_str().to_string_lossy().into_owned()));
    parts.join("/")
}

/// The files of one robot. `embedded` lists the robot's files as `(path as named, path for
/// include_str! from the robot's output folder)`.
pub fn generate_robot(
    robot: &Robot,
    source: &str,
    grains: &[Grain],
    embedded: &[(String, String)],
) -> Vec<GeneratedFile> {
    let law = kernel::SymbolicLaw::trace(robot);
    let dir = PathBuf::from(&robot.name);
    let mut files = vec![
        GeneratedFile { path: dir.join("kernel.rs"), contents: emit::kernel_file(&law, source) },
        GeneratedFile { path: dir.join("EQUATIONS.md"), contents: equations::equations_file(&law, source) },
    ];
    for &grain in grains {
        let part = partition::Partition::new(&law, grain);
        let file =
            |ext: &str| dir.join(format!("{}_{}.{ext}", if ext == "rs" { "tasks" } else { "taskgraph" }, grain.name));
        files.push(GeneratedFile { path: file("rs"), contents: emit_tasks::tasks_file(&law, &part, source) });
        files.push(GeneratedFile { path: file("json"), contents: emit_tasks::taskgraph_json(&law, &part) });
        files.push(GeneratedFile { path: file("dot"), contents: emit_tasks::taskgraph_dot(&law, &part, source) });
    }
    files
        .push(GeneratedFile { path: dir.join("mod.rs"), contents: emit::module_file(robot, source, grains, embedded) });
    files
}

/// The marker every generated file starts with (what `write_robots` may delete).
const MARKER: &str = "// generated by arcgen-codegen";

/// Writes every robot's files under `dir`, and removes generated folders of robots not listed.
fn write_robots(dir: &Path, robots: &[GeneratedRobot]) -> Result<(), CodegenError> {
    let fail = |file: &Path| {
        let file = file.display().to_string();
        move |source| CodegenError::Write { file, source }
    };
    for robot in robots {
        for file in &robot.files {
            let path = dir.join(&file.path);
            write_if_changed(&path, &file.contents).map_err(fail(&path))?;
        }
    }
    for entry in std::fs::read_dir(dir).map_err(fail(dir))? {
        let path = entry.map_err(fail(dir))?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        let ours = ["mod.rs", "kernel.rs"]
            .iter()
            .any(|f| std::fs::read_to_string(path.join(f)).is_ok_and(|k| k.starts_with(MARKER)));
        if path.is_dir() && ours && !robots.iter().any(|r| r.name == name) {
            std::fs::remove_dir_all(&path).map_err(fail(&path))?;
        }
    }
    Ok(())
}

/// Writes `contents` to `path` through a temporary file, unless the file already holds it.
fn write_if_changed(path: &Path, contents: &str) -> std::io::Result<()> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == contents) {
        return Ok(());
    }
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)?;
    }
    arcgen_controller::atomic_file::write_atomically(path, contents)
}

/// The generated files under `dir` (a folder of the git work tree at `repo`, e.g. `generated`)
/// that differ from what git has committed at HEAD, and committed ones the generator no longer
/// writes. A build script rewrites the folder on every build, so only git can tell whether the
/// committed copy is stale; an empty list means it is fresh.
pub fn stale_files(repo: &Path, dir: &str, robots: &[GeneratedRobot]) -> Result<Vec<String>, String> {
    let git = |args: &[&str]| -> Result<String, String> {
        let out = std::process::Command::new("git")
            .arg("-C")
            .arg(repo)
            .args(args)
            .output()
            .map_err(|e| format!("cannot run git: {e}"))?;
        if out.status.success() {
            Ok(String::from_utf8_lossy(&out.stdout).into_owned())
        } else {
            Err(format!("git {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
        }
    };
    let tracked = git(&["ls-tree", "-r", "--name-only", "HEAD", &format!("{dir}/")])?;
    let expected: Vec<String> =
        robots.iter().flat_map(|r| r.files.iter().map(|f| format!("{dir}/{}", f.path.display()))).collect();
    let mut stale: Vec<String> =
        tracked.lines().filter(|l| !expected.iter().any(|e| e == l)).map(String::from).collect();
    for robot in robots {
        for file in &robot.files {
            let path = format!("{dir}/{}", file.path.display());
            if git(&["show", &format!("HEAD:{path}")]).ok().as_deref() != Some(file.contents.as_str()) {
                stale.push(path);
            }
        }
    }
    stale.sort();
    Ok(stale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn include_paths_are_relative_within_a_tree() {
        assert_eq!(
            include_path(Path::new("/w/generated/arm"), Path::new("/w/robots/arm.toml")),
            "../../robots/arm.toml"
        );
        assert_eq!(include_path(Path::new("/w/x"), Path::new("/w/x/a.toml")), "a.toml");
        assert_eq!(include_path(Path::new("/tmp/out/arm"), Path::new("/home/u/arm.toml")), "/home/u/arm.toml");
        // A relative CARGO_TARGET_DIR leaves `..` in OUT_DIR.
        assert_eq!(
            include_path(Path::new("/w/ex/crate/../../target/out/arm"), Path::new("/w/ex/crate/robots/arm.toml")),
            "../../../ex/crate/robots/arm.toml"
        );
    }
}
