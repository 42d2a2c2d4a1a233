//! ASCII PLY (Stanford polygon format 1.0): triangle meshes for MeshLab, Blender
//! and friends, written and read back.
//!
//! The reader accepts what other tools commonly write in ASCII: any scalar types,
//! extra vertex properties (normals, colours) and extra elements (edges, ...) are
//! skipped, `vertex_indices` or `vertex_index` for the face list. Binary PLY is
//! refused with a clear message rather than misread, and every error names its line.

use std::fmt::Write;

use super::{check_mesh, FormatError, TriMesh};

/// Writes an ASCII PLY with double-precision vertices and triangle faces.
/// Fails on non-finite positions or out-of-range triangle indices.
pub fn ply_string(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<String, FormatError> {
    check_mesh(positions, triangles)?;
    let mut s = String::with_capacity(64 * (positions.len() + triangles.len()) + 256);
    // Writing to a String cannot fail, hence the ignored fmt::Results.
    let _ = write!(
        s,
        "ply\nformat ascii 1.0\ncomment written by flippy\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        positions.len(),
        triangles.len()
    );
    for [x, y, z] in positions {
        let _ = writeln!(s, "{x:?} {y:?} {z:?}");
    }
    for [a, b, c] in triangles {
        let _ = writeln!(s, "3 {a} {b} {c}");
    }
    Ok(s)
}

/// Reads an ASCII PLY's vertex positions and triangles.
///
/// Needs a `vertex` element with `x`, `y`, `z` and a `face` element with a
/// `vertex_indices` (or `vertex_index`) list; faces must be triangles.
pub fn parse_ply(text: &str) -> Result<TriMesh, FormatError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let elements = parse_header(&mut lines)?;

    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut seen_vertex = false;
    let mut seen_face = false;
    for element in &elements {
        let role = Role::of(element);
        match role {
            Role::Vertex => seen_vertex = true,
            Role::Face => seen_face = true,
            Role::Other => {}
        }
        for index in 0..element.count {
            // Blank lines carry nothing; skipping them is kinder than failing.
            let Some((line_no, line)) = lines.by_ref().find(|(_, l)| !l.trim().is_empty()) else {
                return Err(FormatError::new(format!(
                    "file ends after {index} of {} `{}` elements (truncated?)",
                    element.count, element.name
                )));
            };
            let row = read_row(element, line_no, line)?;
            match role {
                Role::Vertex => positions.push(vertex(element, &row, line_no)?),
                Role::Face => triangles.push(face(element, &row, line_no, index)?),
                Role::Other => {}
            }
        }
    }
    if !seen_vertex {
        return Err(FormatError::new("no `vertex` element in the header"));
    }
    if !seen_face {
        return Err(FormatError::new("no `face` element in the header"));
    }
    if let Some((line_no, _)) = lines.find(|(_, l)| !l.trim().is_empty()) {
        return Err(FormatError::at(
            line_no,
            "unexpected data after the last element",
        ));
    }
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&v) = tri.iter().find(|&&v| v as usize >= positions.len()) {
            return Err(FormatError::new(format!(
                "face {t} refers to vertex {v}, but there are only {} vertices",
                positions.len()
            )));
        }
    }
    Ok((positions, triangles))
}

/// One property of an element: a scalar, or a list with an integer count.
#[derive(Debug)]
enum Property {
    Scalar { name: String },
    List { name: String },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar { name } | Property::List { name } => name,
        }
    }
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
    /// Header line, for errors about the element's declaration.
    line: usize,
}

enum Role {
    Vertex,
    Face,
    Other,
}

impl Role {
    fn of(element: &Element) -> Role {
        match element.name.as_str() {
            "vertex" => Role::Vertex,
            "face" => Role::Face,
            _ => Role::Other,
        }
    }
}

const SCALAR_TYPES: [&str; 16] = [
    "char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8", "uint8", "int16",
    "uint16", "int32", "uint32", "float32", "float64",
];
const INTEGER_TYPES: [&str; 12] = [
    "char", "uchar", "short", "ushort", "int", "uint", "int8", "uint8", "int16", "uint16", "int32",
    "uint32",
];

fn parse_header<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
) -> Result<Vec<Element>, FormatError> {
    match lines.next() {
        Some((_, "ply")) => {}
        Some((n, _)) => {
            return Err(FormatError::at(
                n,
                "not a PLY file: the first line must be `ply`",
            ))
        }
        None => return Err(FormatError::new("empty file: expected a PLY header")),
    }
    let mut elements: Vec<Element> = Vec::new();
    let mut format_seen = false;
    for (n, line) in lines.by_ref() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", "ascii", "1.0"] => format_seen = true,
            ["format", kind, ..] if kind.starts_with("binary") => {
                return Err(FormatError::at(
                    n,
                    format!("binary PLY not supported (format {kind}); convert it to ASCII first"),
                ))
            }
            ["format", ..] => {
                return Err(FormatError::at(
                    n,
                    format!("unsupported PLY format `{line}`: only `format ascii 1.0` is read"),
                ))
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            _ if !format_seen => {
                return Err(FormatError::at(
                    n,
                    "expected `format ascii 1.0` as the second line of the header",
                ))
            }
            ["element", name, count] => {
                let count = count.parse().map_err(|_| {
                    FormatError::at(
                        n,
                        format!("element `{name}` has an invalid count `{count}`"),
                    )
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                    line: n,
                });
            }
            ["property", rest @ ..] => {
                let Some(element) = elements.last_mut() else {
                    return Err(FormatError::at(n, "`property` before any `element`"));
                };
                element.properties.push(parse_property(rest, n)?);
            }
            ["end_header"] => {
                if !format_seen {
                    return Err(FormatError::at(n, "header has no `format` line"));
                }
                return Ok(elements);
            }
            _ => {
                return Err(FormatError::at(
                    n,
                    format!("unrecognised header line `{line}`"),
                ))
            }
        }
    }
    Err(FormatError::new(
        "the header never ends: no `end_header` line",
    ))
}

fn parse_property(words: &[&str], n: usize) -> Result<Property, FormatError> {
    match words {
        ["list", count_type, item_type, name] => {
            for ty in [count_type, item_type] {
                if !INTEGER_TYPES.contains(ty) && !SCALAR_TYPES.contains(ty) {
                    return Err(FormatError::at(n, format!("unknown property type `{ty}`")));
                }
            }
            if !INTEGER_TYPES.contains(count_type) {
                return Err(FormatError::at(
                    n,
                    format!("list count type must be an integer type, not `{count_type}`"),
                ));
            }
            Ok(Property::List {
                name: name.to_string(),
            })
        }
        [ty, name] if SCALAR_TYPES.contains(ty) => Ok(Property::Scalar {
            name: name.to_string(),
        }),
        [ty, _] => Err(FormatError::at(n, format!("unknown property type `{ty}`"))),
        _ => Err(FormatError::at(n, "malformed `property` line")),
    }
}

/// Values of one data line, one entry per property (a list gives its items).
type Row<'a> = Vec<Vec<&'a str>>;

fn read_row<'a>(element: &Element, n: usize, line: &'a str) -> Result<Row<'a>, FormatError> {
    let mut tokens = line.split_whitespace();
    let mut row = Vec::with_capacity(element.properties.len());
    for p in &element.properties {
        let missing = || {
            FormatError::at(
                n,
                format!(
                    "`{}` line ends before property `{}`",
                    element.name,
                    p.name()
                ),
            )
        };
        match p {
            Property::Scalar { .. } => row.push(vec![tokens.next().ok_or_else(missing)?]),
            Property::List { name } => {
                let count = tokens.next().ok_or_else(missing)?;
                let count: usize = count.parse().map_err(|_| {
                    FormatError::at(n, format!("list `{name}` has an invalid length `{count}`"))
                })?;
                let items: Vec<&str> = tokens.by_ref().take(count).collect();
                if items.len() < count {
                    return Err(FormatError::at(
                        n,
                        format!(
                            "list `{name}` announces {count} items but has {}",
                            items.len()
                        ),
                    ));
                }
                row.push(items);
            }
        }
    }
    if tokens.next().is_some() {
        return Err(FormatError::at(
            n,
            format!(
                "`{}` line has more values than its {} properties",
                element.name,
                element.properties.len()
            ),
        ));
    }
    Ok(row)
}

fn vertex(element: &Element, row: &Row<'_>, n: usize) -> Result<[f64; 3], FormatError> {
    let mut out = [0.0; 3];
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        let Some(i) = element
            .properties
            .iter()
            .position(|p| matches!(p, Property::Scalar { name } if name == axis))
        else {
            return Err(FormatError::at(
                element.line,
                format!("`vertex` element has no scalar property `{axis}`"),
            ));
        };
        let token = row[i][0];
        out[k] = match token.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => {
                return Err(FormatError::at(
                    n,
                    format!("vertex {axis} `{token}` is not a finite number"),
                ))
            }
        };
    }
    Ok(out)
}

fn face(element: &Element, row: &Row<'_>, n: usize, index: usize) -> Result<[u32; 3], FormatError> {
    let Some(i) = element.properties.iter().position(|p| {
        matches!(p, Property::List { name } if name == "vertex_indices" || name == "vertex_index")
    }) else {
        return Err(FormatError::at(element.line, "`face` element has no `vertex_indices` list"));
    };
    let items = &row[i];
    if items.len() != 3 {
        return Err(FormatError::at(
            n,
            format!(
                "face {index} has {} vertices; only triangles are supported",
                items.len()
            ),
        ));
    }
    let mut out = [0; 3];
    for (k, token) in items.iter().enumerate() {
        out[k] = token.parse().map_err(|_| {
            FormatError::at(
                n,
                format!("face {index}: vertex index `{token}` is not a non-negative integer"),
            )
        })?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::io::test_mesh::{POS, TRI};

    #[test]
    fn round_trip_is_exact() {
        let text = ply_string(&POS, &TRI).unwrap();
        let (p, t) = parse_ply(&text).unwrap();
        assert_eq!(p, POS);
        assert_eq!(t, TRI);
        let crlf = text.replace('\n', "\r\n");
        assert_eq!(parse_ply(&crlf).unwrap(), (POS.to_vec(), TRI.to_vec()));
    }

    #[test]
    fn reads_other_writers_extras() {
        let text = "ply\nformat ascii 1.0\ncomment made by hand\nobj_info x\n\
            element vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
            property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n\
            element face 1\nproperty list uint8 int32 vertex_index\nproperty uchar flags\n\
            element edge 2\nproperty int vertex1\nproperty int vertex2\nend_header\n\
            0 0 0 0 0 1 255\n1 0 0 0 0 1 255\n\n0 1 0 0 0 1 255\n3 0 1 2 7\n0 1\n1 2\n";
        let (p, t) = parse_ply(text).unwrap();
        assert_eq!(p, [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        assert_eq!(t, [[0, 1, 2]]);
    }

    #[test]
    fn malformed_inputs_name_their_line() {
        let good = ply_string(&POS, &TRI).unwrap();
        // Header is 10 lines; vertices on lines 11-14, faces on 15-18.
        let cases: Vec<(String, Option<usize>, &str)> = vec![
            (
                good.replace("format ascii 1.0", "format binary_little_endian 1.0"),
                Some(2),
                "binary PLY not supported",
            ),
            (
                good.replace("format ascii 1.0", "format ascii 2.0"),
                Some(2),
                "only `format ascii 1.0`",
            ),
            (
                good.replacen("ply", "plx", 1),
                Some(1),
                "first line must be `ply`",
            ),
            (String::new(), None, "empty file"),
            (
                good.replace("end_header\n", ""),
                Some(10),
                "unrecognised header line",
            ),
            (
                good.replace("end_header", "end"),
                Some(10),
                "unrecognised header line `end`",
            ),
            (
                good.replace("ply\nformat ascii 1.0\n", "ply\n"),
                Some(3),
                "expected `format ascii 1.0`",
            ),
            (
                good.replace("element vertex 4", "element vertex four"),
                Some(4),
                "invalid count `four`",
            ),
            (
                good.replace("property double x", "property quad x"),
                Some(5),
                "unknown property type `quad`",
            ),
            (
                good.replace("list uchar int", "list float int"),
                Some(9),
                "list count type must be an integer",
            ),
            (
                good.replace("3 1 3 2", "4 1 3 2 0"),
                Some(18),
                "face 3 has 4 vertices; only triangles are supported",
            ),
            (
                good.replace("3 1 3 2", "3 1 3"),
                Some(18),
                "announces 3 items but has 2",
            ),
            (
                good.replace("3 1 3 2", "3 1 3 9"),
                None,
                "face 3 refers to vertex 9, but there are only 4 vertices",
            ),
            (
                good.replace("3 1 3 2", "3 1 -3 2"),
                Some(18),
                "`-3` is not a non-negative integer",
            ),
            (
                good.replace("1.0 0.0 0.0", "1.0 nan 0.0"),
                Some(12),
                "vertex y `nan` is not a finite number",
            ),
            (
                good.replace("1.0 0.0 0.0", "1.0 0.0"),
                Some(12),
                "ends before property `z`",
            ),
            (
                good.replace("1.0 0.0 0.0", "1.0 0.0 0.0 5"),
                Some(12),
                "more values than its 3 properties",
            ),
            (
                good[..good.len() - 3].to_string(),
                Some(18),
                "announces 3 items but has 2",
            ),
            (
                good.replace("3 1 3 2\n", ""),
                None,
                "file ends after 3 of 4 `face` elements",
            ),
            (
                format!("{good}3 0 1 2\n"),
                Some(19),
                "unexpected data after the last element",
            ),
            (
                good.replace("property double x", "property double u"),
                Some(4),
                "no scalar property `x`",
            ),
            (
                good.replace("vertex_indices", "corners"),
                Some(8),
                "no `vertex_indices` list",
            ),
            (
                good.replace(
                    "element face 4\nproperty list uchar int vertex_indices\n",
                    "",
                )
                .replace("3 0 1 2\n3 0 3 1\n3 0 2 3\n3 1 3 2\n", ""),
                None,
                "no `face` element",
            ),
            (
                "ply\nformat ascii 1.0\nproperty int x\nend_header\n".to_string(),
                Some(3),
                "`property` before any `element`",
            ),
        ];
        for (text, line, fragment) in &cases {
            let e = match parse_ply(text) {
                Ok(_) => panic!("accepted: want {fragment:?}"),
                Err(e) => e,
            };
            assert!(
                e.to_string().contains(fragment),
                "want {fragment:?}, got {e}"
            );
            assert_eq!(e.line, *line, "{e}");
        }
    }

    #[test]
    fn writer_rejects_bad_mesh() {
        assert!(ply_string(&POS, &[[0, 1, 4]])
            .unwrap_err()
            .message
            .contains("vertex 4"));
        assert!(ply_string(&[[f64::NAN, 0.0, 0.0]], &[])
            .unwrap_err()
            .message
            .contains("not finite"));
    }
}
