//! Association: the shared assignment solver (and, later, cost builders and stages).
pub mod assignment;
