//! One module per command.

pub mod bench;
pub mod bridge;
pub mod chaos;
pub mod eval;
pub mod export;
pub mod export_mcap;
pub mod operator;
pub mod plan;
pub mod remote;
pub mod robot;
pub mod run;
pub mod snake;
pub mod workspace;
