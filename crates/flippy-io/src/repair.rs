//! Loading an egg with its neighbour rings repaired (see
//! [`flippy_core::mesh::repair`]): the explicit way to read hand-written eggs whose
//! rings are unordered or oriented inward.

use crate::checkpoint::{membrane_from_egg, CheckpointError};
use crate::egg::parse_egg;
use flippy_core::geometry::Membrane;
use flippy_core::mesh::repair::{repair_rings, RepairReport};
use flippy_core::mesh::Vec3;
use std::path::Path;

/// Read the egg at `path`, put each ring in cyclic order and orient the
/// closed surface outward, then validate it as [`crate::checkpoint::load_egg`] does.
pub fn load_egg_repaired(path: &Path) -> Result<(Membrane, RepairReport), CheckpointError> {
    let text = std::fs::read_to_string(path).map_err(|source| CheckpointError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut egg = parse_egg(&text).map_err(|e| CheckpointError::from(e).in_file(path))?;
    let pos: Vec<Vec3> = egg.nodes.iter().map(|n| Vec3::from(n.pos)).collect();
    let rings: Vec<Vec<u32>> = egg.nodes.iter().map(|n| n.nn_ids.clone()).collect();
    let (rings, report) =
        repair_rings(&pos, &rings).map_err(|e| CheckpointError::RingRepair(e).in_file(path))?;
    for (node, ring) in egg.nodes.iter_mut().zip(rings) {
        node.nn_ids = ring;
    }
    let m = membrane_from_egg(&egg, None).map_err(|e| e.in_file(path))?;
    Ok((m, report))
}

/// What a repair changed, in words.
pub fn describe(r: &RepairReport) -> String {
    format!(
        "repaired the neighbour rings: {} put in cyclic order, {} reversed to orient the surface outward",
        r.reordered, r.reversed
    )
}

/// A load error, with how to repair the egg when its rings are only out of
/// order or oriented inward (the repair refuses anything else).
pub fn with_hint(message: &str) -> String {
    if message.contains("is not seen with the same orientation")
        || message.contains("oriented inward")
    {
        format!(
            "{message}\n  if the rings only list the neighbours out of order or inward, repair them on load: \
             load_egg(path, #{{ repair: true }}) in a script, or `flippy render --repair`"
        )
    } else {
        message.to_string()
    }
}
