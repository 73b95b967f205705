//! Min-cost rectangular assignment.
