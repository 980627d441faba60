//! The cross-crate integration tests as one binary: each file below is a module,
//! so the engine is compiled and linked once for all of them.

mod common;
mod dsl;
mod fibres;
mod frameworks;
mod inactive;
mod language;
mod pockets;
mod polygons;
mod space;
mod tape;
mod trivial_motions;
mod voronoi;
mod voronoi_model;
