//! Studies over many configurations: parameter sweeps with resumable per-sample files
//! ([`sweep`]), the paper's reproduction as a claims table and figures ([`reproduce`]), and the
//! figures themselves ([`plot`]).

pub mod plot;
pub mod reproduce;
pub mod sweep;
