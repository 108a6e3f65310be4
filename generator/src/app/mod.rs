//! Layer 9, the application: what the command line offers, one function
//! per command, each returning a result type that prints through `Display`
//! (text) and `Serialize` (JSON); the pipeline they share ([`pipeline`]:
//! load → fit → plan → render, once) and the one place that writes files
//! ([`write`](mod@write)).

pub mod convert;
pub mod diagnose;
pub mod effects;
pub mod eval;
pub mod fit;
pub mod generate;
pub mod iso230;
pub mod pipeline;
pub mod predict;
pub mod report;
pub mod simulate;
pub mod write;
