//! # rigidity-models
//!
//! The paper's models on the rigidity engine: bar frameworks, spring networks, vertex models and
//! disk packings; the `rigidity/1` configuration format; the analysis report `rigidity-report/1`;
//! and the `rigidity` command.

pub mod baseline;
pub mod config;
pub mod constraints;
pub mod disks;
pub mod error;
pub mod framework;
pub mod generate;
pub mod huge_pages;
pub mod io;
pub mod jamming;
pub mod minimize;
pub mod model;
pub mod npy;
pub mod plot;
pub mod report;
pub mod reproduce;
pub mod spring;
pub mod sweep;
pub mod t1;
pub mod vertex;
pub mod voronoi;

pub use config::{Configuration, Kind};
pub use error::ModelError;
pub use model::{build_system, Model};
