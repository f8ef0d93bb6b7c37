//! Task-graph scheduling for the parallel controller: task graphs and the STG
//! format, makespan lower bounds, CP/MISF list scheduling and the DF/IHS
//! branch-and-bound search (Kasahara & Narita 1984), all under an optional
//! linear communication model.
//!
//! ```
//! use arcgen_controller::schedule::{Budget, CommModel, cp_misf, df_ihs, parse_stg};
//!
//! let graph = parse_stg("4\n0 0 0\n1 5 1 0\n2 7 1 0\n3 0 2 1 2\n", "example.stg")?;
//! let comm = CommModel::none();
//! let list = cp_misf(&graph, 2, &comm);
//! let best = df_ihs(&graph, 2, &comm, Budget::UNLIMITED);
//! assert!(best.optimal && best.schedule.length == 7 && list.length == 7);
//! best.schedule.validate(&graph, &comm)?;
//! # Ok::<(), arcgen_controller::schedule::ScheduleError>(())
//! ```

mod bounds;
mod comm;
mod dfihs;
mod error;
mod gantt;
mod graph;
mod list;
mod memo;
mod state;
mod stg;

pub use bounds::{
    critical_path, density_lower_bound, density_lower_bound_until, earliest_starts, levels, simple_lower_bound,
};
pub use comm::CommModel;
pub use dfihs::{Budget, SearchOptions, SearchResult, StopReason, df_ihs, df_ihs_with};
pub use error::ScheduleError;
pub use gantt::{Schedule, Slot};
pub use graph::{Edge, Task, TaskGraph};
pub use list::{cp_misf, cp_misf_until, from_lists, serial};
pub use stg::{MAX_STG_BYTES, parse_stg, read_stg, write_stg};
