//! Wavefront OBJ: triangle meshes as `v` and `f` lines, written and read back.
//!
//! The reader takes the common forms other tools write: `f a b c`, `a/t`, `a/t/n`,
//! `a//n`, negative (relative) indices, an optional `w` or vertex colours after
//! `v x y z`. Statements that carry no geometry we use (`vt`, `vn`, `g`, `o`, `s`,
//! `usemtl`, `mtllib`, `l`, ...) are skipped. Faces that are not triangles are
//! refused rather than silently split, since a quad in a membrane mesh is a bug.

use std::fmt::Write;

use super::{check_mesh, FormatError, TriMesh};

/// Writes an OBJ with one `v` line per position and one 1-based `f` line per triangle.
/// Fails on non-finite positions or out-of-range triangle indices.
pub fn obj_string(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<String, FormatError> {
    check_mesh(positions, triangles)?;
    let mut s = String::with_capacity(64 * (positions.len() + triangles.len()) + 64);
    // Writing to a String cannot fail, hence the ignored fmt::Results.
    let _ = writeln!(
        s,
        "# written by flippy: {} vertices, {} triangles",
        positions.len(),
        triangles.len()
    );
    for [x, y, z] in positions {
        let _ = writeln!(s, "v {x:?} {y:?} {z:?}");
    }
    for [a, b, c] in triangles {
        let _ = writeln!(s, "f {} {} {}", a + 1, b + 1, c + 1);
    }
    Ok(s)
}

/// Reads an OBJ's vertex positions and triangles (0-based).
pub fn parse_obj(text: &str) -> Result<TriMesh, FormatError> {
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut triangles = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let content = line.split('#').next().unwrap_or("");
        let mut words = content.split_whitespace();
        match words.next() {
            Some("v") => {
                let values: Vec<&str> = words.collect();
                // x y z, x y z w, or x y z r g b (a common colour extension).
                if !matches!(values.len(), 3 | 4 | 6) {
                    return Err(FormatError::at(
                        n,
                        format!(
                            "`v` needs x y z (optionally w, or r g b), found {} values",
                            values.len()
                        ),
                    ));
                }
                let mut p = [0.0; 3];
                for (k, token) in values.iter().take(3).enumerate() {
                    p[k] = match token.parse::<f64>() {
                        Ok(x) if x.is_finite() => x,
                        _ => {
                            return Err(FormatError::at(
                                n,
                                format!("vertex coordinate `{token}` is not a finite number"),
                            ))
                        }
                    };
                }
                positions.push(p);
            }
            Some("f") => {
                let corners: Vec<&str> = words.collect();
                if corners.len() != 3 {
                    return Err(FormatError::at(
                        n,
                        format!(
                            "face has {} vertices; only triangles are supported",
                            corners.len()
                        ),
                    ));
                }
                let mut tri = [0; 3];
                for (k, corner) in corners.iter().enumerate() {
                    tri[k] = vertex_index(corner, positions.len(), n)?;
                }
                triangles.push(tri);
            }
            _ => {}
        }
    }
    Ok((positions, triangles))
}

/// Resolves one face corner (`a`, `a/t`, `a/t/n`, `a//n`) to a 0-based index,
/// given the number of vertices defined so far (negative indices count back from it).
fn vertex_index(corner: &str, defined: usize, n: usize) -> Result<u32, FormatError> {
    let token = corner.split('/').next().unwrap_or("");
    let index: i64 = token.parse().map_err(|_| {
        FormatError::at(n, format!("face vertex `{corner}` is not an integer index"))
    })?;
    let resolved = match index {
        0 => {
            return Err(FormatError::at(
                n,
                "face vertex index 0 is invalid: OBJ indices start at 1",
            ))
        }
        i if i > 0 => i - 1,
        i => defined as i64 + i,
    };
    if resolved < 0 || resolved >= defined as i64 {
        return Err(FormatError::at(
            n,
            format!(
                "face vertex index {index} is out of range: {defined} vertices are defined so far"
            ),
        ));
    }
    u32::try_from(resolved)
        .map_err(|_| FormatError::at(n, format!("face vertex index {index} is too large")))
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_mesh::{POS, TRI};

    #[test]
    fn round_trip_is_exact() {
        let text = obj_string(&POS, &TRI).unwrap();
        assert!(text.contains("\nf 1 2 3\n"));
        assert_eq!(parse_obj(&text).unwrap(), (POS.to_vec(), TRI.to_vec()));
        assert_eq!(
            parse_obj(&text.replace('\n', "\r\n")).unwrap(),
            (POS.to_vec(), TRI.to_vec())
        );
    }

    #[test]
    fn reads_slash_forms_negative_indices_and_extras() {
        let text =
            "# cube corner\nmtllib m.mtl\no thing\nv 0 0 0\nv 1 0 0 1.0\nv 0 1 0 0.5 0.5 0.5\n\
            vt 0 0\nvn 0 0 1\ng side\nusemtl red\ns off\n\
            f 1/1 2/1/1 3//1\nf -3 -2 -1  # relative\nv 0 0 1\nf -1 1 2\nl 1 2\n";
        let (p, t) = parse_obj(text).unwrap();
        assert_eq!(p.len(), 4);
        assert_eq!(p[2], [0.0, 1.0, 0.0]);
        assert_eq!(t, [[0, 1, 2], [0, 1, 2], [3, 0, 1]]);
    }

    #[test]
    fn malformed_inputs_name_their_line() {
        let head = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
        let cases = [
            (
                "f 1 2 3 4",
                "face has 4 vertices; only triangles are supported",
            ),
            ("f 1 2", "face has 2 vertices"),
            ("f 0 1 2", "index 0 is invalid: OBJ indices start at 1"),
            (
                "f 1 2 5",
                "index 5 is out of range: 4 vertices are defined so far",
            ),
            ("f 1 2 -5", "index -5 is out of range"),
            ("f 1 2 x/1", "`x/1` is not an integer index"),
            ("f 1 2 /1", "`/1` is not an integer index"),
            ("v 1 2", "found 2 values"),
            ("v 1 2 3 4 5", "found 5 values"),
            ("v 1 nan 3", "`nan` is not a finite number"),
            ("v 1 1e999 3", "`1e999` is not a finite number"),
            ("v 1 one 3", "`one` is not a finite number"),
        ];
        for (line, fragment) in cases {
            let e = parse_obj(&format!("{head}{line}\n")).expect_err(line);
            assert_eq!(e.line, Some(5), "{e}");
            assert!(
                e.to_string().contains(fragment),
                "want {fragment:?}, got {e}"
            );
            assert!(e.to_string().starts_with("line 5: "), "{e}");
        }
        // A face before the vertices it names is out of range at that point.
        let e = parse_obj("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap_err();
        assert_eq!(e.line, Some(1));
    }

    #[test]
    fn writer_rejects_bad_mesh() {
        assert!(obj_string(&POS, &[[0, 1, 4]])
            .unwrap_err()
            .message
            .contains("vertex 4"));
        assert!(obj_string(&[[0.0, f64::NEG_INFINITY, 0.0]], &[]).is_err());
    }
}
