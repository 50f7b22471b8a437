//! Loads that act on the model, kept apart from the elements they act on.

pub mod esail;
pub mod gravity;
