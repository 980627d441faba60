//! # rigidity-models
//!
//! The paper's models on the rigidity engine: bar frameworks, spring networks, vertex models and
//! disk packings; the `rigidity/1` configuration format; the analysis report `rigidity-report/1`;
//! and the `rigidity` command.

pub mod delaunay;
pub mod error;
pub mod format;
pub mod generate;
pub mod huge_pages;
pub mod memory;
pub mod model;
pub mod study;
pub mod view;
pub mod work;

pub use error::ModelError;
pub use format::config::{Configuration, Kind};
pub use model::{build_system, Model};
