//! One module per command.

pub mod eval;
pub mod plan;
pub mod snake;
pub mod workspace;
pub mod run;
