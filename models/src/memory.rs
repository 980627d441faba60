//! What a size of network needs of the machine's memory, checked before any allocation: a size
//! that would not fit is refused with the memory it would take.

use crate::error::ModelError;

/// Bytes per cell that generating a network takes at most (0.74 GB for the 5 x 10^5 cells of a
/// 10^6-vertex network, docs/benchmarks.md).
pub const GENERATE_BYTES_PER_CELL: f64 = 2e3;

/// Bytes per cell that generating, minimising and analysing a network take at most (7.6 GB for
/// 5 x 10^5 cells).
pub const PIPELINE_BYTES_PER_CELL: f64 = 16e3;

/// Refuse a size whose work (`bytes_per_cell` each, for `what`) would not fit in this machine's
/// memory (Linux: `MemTotal` of `/proc/meminfo`; elsewhere nothing is checked), before any
/// allocation.
pub fn check_memory(cells: usize, bytes_per_cell: f64, what: &str) -> Result<(), ModelError> {
    let Some(total) = rigidity_core::analysis::method::machine_memory() else { return Ok(()) };
    let need = bytes_per_cell * cells as f64;
    if need > total {
        return Err(ModelError::Invalid(format!(
            "{cells} cells would need about {:.0} GB to {what}; this machine has {:.0} GB",
            need / 1e9,
            total / 1e9
        )));
    }
    Ok(())
}
