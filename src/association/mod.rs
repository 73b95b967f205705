//! Association: the shared assignment solver, the cost builders feeding it, and DeepSORT's
//! gated stage and matching cascade.
pub mod assignment;
pub mod cascade;
pub mod cost;
pub mod limited;
pub mod sparse;
pub mod stage;
