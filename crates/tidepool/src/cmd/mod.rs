//! One module per subcommand, plus what they share.

pub mod agents;
pub mod bench;
pub mod common;
pub mod evaluate;
pub mod export;
pub mod import;
pub mod loadtest;
pub mod mission;
pub mod pilot;
pub mod reconstruct;
pub mod report;
pub mod reproduce;
pub mod scenarios;
pub mod serve;
pub mod simulate;
pub mod study;
pub mod sweep;
pub mod vehicle;
