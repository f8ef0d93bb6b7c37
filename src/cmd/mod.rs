//! One module per subcommand; each exposes `Args` (clap) and `run`.

pub mod bench;
pub mod calibrate;
pub mod dynamics;
pub mod export;
pub mod inspect;
pub mod schedule;
pub mod simulate;
