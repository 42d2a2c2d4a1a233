//! File formats, on plain data (positions, triangles, per-node arrays), so that
//! nothing here depends on the engine's `Mesh`.
//!
//! - [`egg`]: the C++ flippy's egg JSON, read and written losslessly;
//! - [`vtk`], [`vtu`], [`ply`], [`obj`]: meshes for viewers (PLY, ASCII or binary, and
//!   OBJ can be read back); [`vtu`] also writes `.pvd` time series;
//! - [`csv`]: per-sweep traces;
//! - [`atomic`]: write-to-temp-then-rename, used by every writer that touches disk;
//! - [`json`]: the strict, exact JSON reader under [`egg`];
//! - [`checkpoint`]: the updater's whole state, for resuming bit for bit.
//!
//! Pictures are flippy-plot's.

#![warn(missing_docs)]

use std::fmt;

pub mod atomic;
pub mod checkpoint;
pub mod csv;
pub mod egg;
pub mod json;
pub mod obj;
pub mod ply;
pub mod repair;
pub mod vtk;
pub mod vtu;

/// A triangle mesh as plain data: vertex positions and 0-based triangles.
pub type TriMesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// A problem reading or writing a mesh or trace format, with the 1-based input
/// line when there is one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FormatError {
    /// The 1-based line of the input the problem is on, if reading.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl FormatError {
    /// An error about line `line` (1-based) of the input.
    pub fn at(line: usize, message: impl Into<String>) -> Self {
        FormatError {
            line: Some(line),
            message: message.into(),
        }
    }

    /// An error not tied to a line (bad writer arguments, missing sections).
    pub fn new(message: impl Into<String>) -> Self {
        FormatError {
            line: None,
            message: message.into(),
        }
    }
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "line {line}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for FormatError {}

/// Checks writer input: finite positions and triangle indices in range, so that
/// no writer emits a file that its reader (or a viewer) would refuse.
fn check_mesh(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<(), FormatError> {
    if let Some(i) = positions
        .iter()
        .position(|p| p.iter().any(|x| !x.is_finite()))
    {
        return Err(FormatError::new(format!(
            "position {i} is not finite: {:?}",
            positions[i]
        )));
    }
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&v) = tri.iter().find(|&&v| v as usize >= positions.len()) {
            return Err(FormatError::new(format!(
                "triangle {t} refers to vertex {v}, but there are only {} vertices",
                positions.len()
            )));
        }
    }
    Ok(())
}

/// A tetrahedron with awkward coordinates, shared by the format tests.
#[cfg(test)]
pub(crate) mod test_mesh {
    pub const POS: [[f64; 3]; 4] = [
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.1, 1e-300, -2.5e17],
    ];
    pub const TRI: [[u32; 3]; 4] = [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]];
}
