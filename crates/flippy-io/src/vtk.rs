//! Legacy VTK (ASCII) output, for ParaView, VisIt and meshio.
//!
//! One file holds the points, the triangles, and any number of per-node scalar and
//! vector arrays (curvature, area, energy, tags). The dataset is an
//! `UNSTRUCTURED_GRID` of triangle cells (VTK cell type 5) rather than `POLYDATA`:
//! every reader of the legacy format takes an unstructured grid, while some (meshio
//! among them) do not read polydata. The legacy format is kept beside the XML `.vtu`
//! ([`super::vtu`]) because it is plain text that a person can inspect; files are
//! small at membrane sizes. Doubles are written in their shortest round-trip form,
//! so nothing is lost.

use std::collections::HashSet;
use std::fmt::Write;

use super::{check_mesh, FormatError};

/// VTK's cell type number for a linear triangle.
pub(crate) const VTK_TRIANGLE: u8 = 5;

/// Builds a legacy VTK unstructured grid: `POINTS`, `CELLS` and `CELL_TYPES`
/// (one triangle per cell), then `POINT_DATA` with one `SCALARS` block per
/// `point_data` entry and one `VECTORS` block per `vector_data` entry.
///
/// Fails if an array name is empty, contains whitespace or non-ASCII characters
/// (VTK splits on whitespace), or repeats; if an array's length differs from the
/// number of points; if any value is not finite (VTK's ASCII reader cannot read
/// NaN back); or if a triangle refers to a missing point.
pub fn vtk_string(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    point_data: &[(&str, &[f64])],
    vector_data: &[(&str, &[[f64; 3]])],
) -> Result<String, FormatError> {
    check_mesh(positions, triangles)?;
    check_point_data(positions.len(), point_data, vector_data)?;
    let n = positions.len();
    let n_arrays = point_data.len() + vector_data.len();
    // Roughly 60 bytes per point and per triangle; avoids repeated reallocation.
    let mut s = String::with_capacity(64 * (n + triangles.len()) * (1 + n_arrays) + 256);
    s.push_str("# vtk DataFile Version 3.0\nflippy membrane\nASCII\nDATASET UNSTRUCTURED_GRID\n");
    // Writing to a String cannot fail, hence the ignored fmt::Results below.
    let _ = writeln!(s, "POINTS {n} double");
    for [x, y, z] in positions {
        let _ = writeln!(s, "{x:?} {y:?} {z:?}");
    }
    let _ = writeln!(s, "CELLS {} {}", triangles.len(), 4 * triangles.len());
    for [a, b, c] in triangles {
        let _ = writeln!(s, "3 {a} {b} {c}");
    }
    let _ = writeln!(s, "CELL_TYPES {}", triangles.len());
    for _ in triangles {
        let _ = writeln!(s, "{VTK_TRIANGLE}");
    }
    if n_arrays > 0 {
        let _ = writeln!(s, "POINT_DATA {n}");
    }
    for (name, values) in point_data {
        let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
        for x in values.iter() {
            let _ = writeln!(s, "{x:?}");
        }
    }
    for (name, values) in vector_data {
        let _ = writeln!(s, "VECTORS {name} double");
        for [x, y, z] in values.iter() {
            let _ = writeln!(s, "{x:?} {y:?} {z:?}");
        }
    }
    Ok(s)
}

/// Checks per-node arrays for any VTK writer: valid, distinct names, one value
/// per point, all finite.
pub(crate) fn check_point_data(
    n: usize,
    point_data: &[(&str, &[f64])],
    vector_data: &[(&str, &[[f64; 3]])],
) -> Result<(), FormatError> {
    let mut names = HashSet::new();
    let arrays = point_data
        .iter()
        .map(|(name, v)| (*name, v.len()))
        .chain(vector_data.iter().map(|(name, v)| (*name, v.len())));
    for (name, len) in arrays {
        check_name(name)?;
        if !names.insert(name) {
            return Err(FormatError::new(format!(
                "point data name `{name}` is used twice"
            )));
        }
        if len != n {
            return Err(FormatError::new(format!(
                "point data `{name}` has {len} values for {n} points"
            )));
        }
    }
    for (name, values) in point_data {
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            return Err(FormatError::new(format!(
                "point data `{name}` value {i} is not finite ({})",
                values[i]
            )));
        }
    }
    for (name, values) in vector_data {
        if let Some(i) = values.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
            return Err(FormatError::new(format!(
                "point data `{name}` vector {i} is not finite ({:?})",
                values[i]
            )));
        }
    }
    Ok(())
}

/// VTK array names are single whitespace-free tokens; ASCII keeps every reader happy.
fn check_name(name: &str) -> Result<(), FormatError> {
    if name.is_empty() {
        return Err(FormatError::new("point data name is empty"));
    }
    if let Some(c) = name.chars().find(|c| !c.is_ascii_graphic()) {
        return Err(FormatError::new(format!(
            "point data name {name:?} contains {c:?}: names must be ASCII without spaces"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_mesh::{POS, TRI};

    /// Reads back the sections we write (test-only; not a general VTK reader).
    fn sections(text: &str) -> Vec<(String, Vec<Vec<f64>>)> {
        let mut out: Vec<(String, Vec<Vec<f64>>)> = Vec::new();
        for line in text.lines().skip(4) {
            if line.starts_with(|c: char| c.is_ascii_alphabetic()) {
                if !line.starts_with("LOOKUP_TABLE") {
                    out.push((line.to_string(), Vec::new()));
                }
            } else {
                let row = line.split(' ').map(|t| t.parse().unwrap()).collect();
                out.last_mut().unwrap().1.push(row);
            }
        }
        out
    }

    #[test]
    fn writes_geometry_and_point_data_exactly() {
        let area = [1.5, 0.1 + 0.2, 3.0, 1e-9];
        let tag = [0.0, 1.0, 1.0, 0.0];
        let curv = [
            [0.1, -0.2, 0.3],
            [1.0, 2.0, 3.0],
            [0.0; 3],
            [f64::MAX, -0.0, 5e-324],
        ];
        let text = vtk_string(
            &POS,
            &TRI,
            &[("area", &area), ("tag", &tag)],
            &[("curvature", &curv)],
        )
        .unwrap();
        assert!(text.starts_with("# vtk DataFile Version 3.0\nflippy membrane\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 double\n"));
        let s = sections(&text);
        let heads: Vec<&str> = s.iter().map(|(h, _)| h.as_str()).collect();
        assert_eq!(
            heads,
            [
                "POINTS 4 double",
                "CELLS 4 16",
                "CELL_TYPES 4",
                "POINT_DATA 4",
                "SCALARS area double 1",
                "SCALARS tag double 1",
                "VECTORS curvature double"
            ]
        );
        assert_eq!(s[0].1, POS.iter().map(|p| p.to_vec()).collect::<Vec<_>>());
        assert_eq!(s[1].1[1], vec![3.0, 0.0, 3.0, 1.0]);
        assert_eq!(s[2].1, vec![vec![5.0]; 4]);
        assert_eq!(s[4].1.concat(), area.to_vec());
        assert_eq!(s[6].1, curv.iter().map(|p| p.to_vec()).collect::<Vec<_>>());
        assert!(s[6].1[3][1].is_sign_negative());
    }

    #[test]
    fn no_point_data_section_without_arrays() {
        let text = vtk_string(&POS, &TRI, &[], &[]).unwrap();
        assert!(!text.contains("POINT_DATA"));
        assert!(text.ends_with("CELL_TYPES 4\n5\n5\n5\n5\n"));
        let empty = vtk_string(&[], &[], &[], &[]).unwrap();
        assert!(empty.ends_with("POINTS 0 double\nCELLS 0 0\nCELL_TYPES 0\n"));
    }

    #[test]
    fn rejects_bad_input() {
        let ok = [1.0; 4];
        let short = [1.0; 3];
        let nan = [1.0, f64::NAN, 1.0, 1.0];
        let vecs = [[0.0; 3]; 4];
        let bad_pos = [[0.0, f64::INFINITY, 0.0]];
        let cases: Vec<(Result<String, FormatError>, &str)> = vec![
            (
                vtk_string(&POS, &TRI, &[("mean curvature", &ok)], &[]),
                "names must be ASCII without spaces",
            ),
            (vtk_string(&POS, &TRI, &[("", &ok)], &[]), "empty"),
            (vtk_string(&POS, &TRI, &[("énergie", &ok)], &[]), "ASCII"),
            (
                vtk_string(&POS, &TRI, &[("a", &ok)], &[("a", &vecs)]),
                "`a` is used twice",
            ),
            (
                vtk_string(&POS, &TRI, &[("area", &short)], &[]),
                "`area` has 3 values for 4 points",
            ),
            (
                vtk_string(&POS, &TRI, &[("area", &nan)], &[]),
                "`area` value 1 is not finite",
            ),
            (
                vtk_string(&POS, &TRI, &[], &[("k", &[[0.0; 3]; 3])]),
                "`k` has 3 values",
            ),
            (
                vtk_string(&POS, &[[0, 1, 4]], &[], &[]),
                "triangle 0 refers to vertex 4",
            ),
            (
                vtk_string(&bad_pos, &[], &[], &[]),
                "position 0 is not finite",
            ),
        ];
        for (result, fragment) in cases {
            let e = result.expect_err(fragment);
            assert!(
                e.to_string().contains(fragment),
                "want {fragment:?}, got {e}"
            );
        }
    }
}
