//! arcgen runtime: the robot model, the numeric reference (the oracle), scheduling, the
//! executor, the adaptive controller and the plant simulator.
//!
//! - [`model`]: robot files (`robots/*.toml`, URDF), parsed and validated into a [`model::Robot`].
//! - [`inertia`]: the ten inertial parameters per link and their spatial basis `R_i`.
//! - [`spatial`]: Featherstone spatial algebra and link transforms (DH and URDF joints).
//! - [`dynamics`]: RNEA, CRBA, ABA and gravity torque.
//! - [`law`]: the recursive Slotine–Li adaptive law, and the flat [`law::Layout`] kernels share.
//! - [`lane`]: the number types a generated kernel runs on (plain, fused, four lanes).
//! - [`trig`]: `sin`/`cos` of joint angles, one or four at once, the same bits.
//! - [`sample`]: reproducible random states for tests and benchmarks.
//! - [`schedule`]: task graphs, critical path, CP/MISF and DF/IHS scheduling.
//! - [`executor`]: runs a scheduled task graph on pinned worker threads every cycle.
//! - [`taskgraph`]: generated task graphs at run time (slot arena, task table).
//! - [`atomic_file`]: files written whole or not at all (temporary file, then rename).
//! - [`input_file`]: files read from users, whole and with a size cap.
//! - [`control`]: the adaptive controller a control loop calls each cycle, and the baselines.
//! - [`simulate`]: the plant (true robot + payload, RK4) in closed loop with the controllers.

pub mod atomic_file;
pub mod control;
pub mod dynamics;
pub mod executor;
pub mod inertia;
pub mod input_file;
pub mod lane;
pub mod law;
pub mod model;
pub mod sample;
pub mod schedule;
pub mod simulate;
pub mod spatial;
pub mod taskgraph;
pub mod trig;

/// Declares the module `arcgen_codegen::Builder` generated for robot `name` in this crate's
/// build script (`$OUT_DIR/arcgen/<name>/mod.rs`): `step`, `Law`, `tasks_<grain>`, `GRAPHS`,
/// `SOURCES`, `EQUATIONS`, `robot()`. `include_robot!(pub name)` makes it public.
///
/// ```ignore
/// arcgen_controller::include_robot!(my_arm);
/// let law = my_arm::Law; // an arcgen_controller::law::LawKernel
/// ```
#[macro_export]
macro_rules! include_robot {
    ($vis:vis $name:ident) => {
        #[allow(dead_code, non_snake_case, clippy::excessive_precision, clippy::approx_constant, clippy::unreadable_literal)]
        $vis mod $name {
            include!(concat!(env!("OUT_DIR"), "/arcgen/", stringify!($name), "/mod.rs"));
        }
    };
}
