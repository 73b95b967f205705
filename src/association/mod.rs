//! Association: the shared assignment solver and the cost builders feeding it.
pub mod assignment;
pub mod cost;
