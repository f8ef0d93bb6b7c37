//! arcgen: the built-in robots with their generated kernels, and what the CLI shares.

pub mod equations;
pub mod robots;

use std::str::FromStr;

use arcgen_controller::model::{ModelError, Robot};

/// A `--robot` argument: a built-in robot's name or a path to a robot file.
#[derive(Clone, Debug)]
pub struct RobotArg(pub String);

impl FromStr for RobotArg {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(RobotArg(s.to_string()))
    }
}

/// Why a `--robot` argument could not be resolved.
#[derive(Debug, thiserror::Error)]
pub enum RobotArgError {
    /// The robot file is invalid or unreadable.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// No built-in robot has that name.
    #[error(
        "no built-in robot `{0}` (built-in: {1}); give a path to a robot file, or add robots/{0}.toml (with name = \"{0}\") or robots/{0}.urdf and rebuild"
    )]
    Unknown(String, String),
    /// A generated kernel was asked for a robot that is not built in.
    #[error(
        "`{0}` is not a built-in robot (or differs from the built-in robot of its name), so it has no generated kernel; copy it into robots/ as robots/<name>.toml with its `name` changed to match, and rebuild"
    )]
    NotBuilt(String),
}

impl RobotArg {
    /// Whether the argument names a file rather than a built-in robot.
    fn is_path(&self) -> bool {
        self.0.contains('/') || self.0.ends_with(".toml") || self.0.ends_with(".urdf")
    }

    /// Loads the robot model: a built-in robot's embedded file, or the file at the path.
    pub fn load(&self) -> Result<Robot, RobotArgError> {
        if self.is_path() {
            return Ok(Robot::from_file(&self.0)?);
        }
        Ok(self.built()?.robot()?)
    }

    /// The built-in robot with its generated kernel. A path is accepted when its file parses
    /// to exactly a built-in robot's model.
    pub fn built(&self) -> Result<&'static robots::BuiltRobot, RobotArgError> {
        if self.is_path() {
            let robot = Robot::from_file(&self.0)?;
            return robots::by_name(&robot.name)
                .filter(|b| b.robot().is_ok_and(|r| r == robot))
                .ok_or_else(|| RobotArgError::NotBuilt(self.0.clone()));
        }
        robots::by_name(&self.0).ok_or_else(|| RobotArgError::Unknown(self.0.clone(), robots::names().join(", ")))
    }
}
