//! Association: the shared assignment solver, DeepSORT's gated stage and matching cascade.
pub mod assignment;
pub mod cascade;
pub mod stage;
