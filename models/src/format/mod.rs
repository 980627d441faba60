//! The files the tool reads and writes: configurations in `rigidity/1` ([`config`], with the
//! user's own constraints in [`model`]), analysis
//! reports in `rigidity-report/1` and readable summaries ([`report`]), NPY arrays ([`npy`]), and
//! the atomic writes behind all of them ([`io`]). docs/FORMAT.md is the reference.

pub mod config;
pub mod io;
pub mod model;
pub mod npy;
pub mod report;
