//! esail: radial deployment of electric solar wind sail tethers from a spinning spacecraft
//! (Li, Zhu, Du, Nonlinear Dynamics 2021; equations in docs/model.md).
//!
//! What is integrated (`tether`, `hub`, `constraint`, `force`, `control`, assembled in
//! `system`) is kept apart from how (`integrate`), and both from the edges (`case`,
//! `output`). The command line and the study tools above the simulator (benchmarks, the
//! paper's report and its figures, parameter sweeps) are the `esail` binary's modules, under
//! `src/bin/esail/`.

// Index loops over DOFs read like the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod api;
pub mod case;
pub mod columns;
pub mod constraint;
pub mod control;
pub mod cpu;
pub mod force;
pub mod frame;
pub mod hub;
pub mod integrate;
pub mod interrupt;
pub mod observe;
pub mod output;
pub mod scalar;
pub mod setup;
pub mod sim;
pub mod system;
pub mod tether;
pub mod words;
