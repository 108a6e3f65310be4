//! Layer 4, the compensation plan: the intermediate representation
//! ([`ir`], `plan.json`) and its builder ([`build_plan`]), which samples the
//! fitted curves into tables ([`table`]; own-axis errors as inverse tables,
//! [`inverse`]) with a proven interpolation bound each ([`bounds`]); and
//! the resampling of the same curves onto other controllers' table grids
//! ([`resample`]).

pub mod bounds;
mod build;
mod effects;
pub mod inverse;
pub mod ir;
pub mod resample;
pub mod table;

pub use crate::core::error::PlanError;
pub use build::{build_plan, build_plan_with, EffectSet};
pub use ir::*;
