//! The rigidity-core integration tests as one binary: each file below is a module,
//! so the engine is compiled and linked once for all of them.

mod assembly;
mod backends;
mod common;
mod dual;
mod factorisations;
mod localisation;
mod modes;
mod newton;
mod partial;
mod second_order;
mod shear;
mod spectrum;
