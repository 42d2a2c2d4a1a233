//! PLY (Stanford polygon format 1.0): triangle meshes for MeshLab, Blender and
//! friends, written as ASCII and read back from ASCII or binary.
//!
//! The reader accepts what other tools commonly write: `format ascii 1.0`,
//! `binary_little_endian 1.0` or `binary_big_endian 1.0`; any scalar types (x, y, z
//! as float or double, list counts as uchar or int, ...); extra vertex properties
//! (normals, colours) and extra elements (edges, ...), which are skipped;
//! `vertex_indices` or `vertex_index` for the face list. Every error names its
//! line (ASCII) or its element, row and byte offset (binary); a truncated or
//! corrupt file is an error, never a panic or a huge allocation.

use std::borrow::Cow;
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

/// Reads an ASCII PLY's vertex positions and triangles (see [`parse_ply_bytes`],
/// which also reads binary PLY).
pub fn parse_ply(text: &str) -> Result<TriMesh, FormatError> {
    parse_ply_bytes(text.as_bytes())
}

/// Reads a PLY's vertex positions and triangles, ASCII or binary.
///
/// Needs a `vertex` element with `x`, `y`, `z` and a `face` element with a
/// `vertex_indices` (or `vertex_index`) list; faces must be triangles.
pub fn parse_ply_bytes(bytes: &[u8]) -> Result<TriMesh, FormatError> {
    let header = parse_header(bytes)?;
    let body = &bytes[header.body_start..];
    let (positions, triangles) = match header.format {
        Format::Ascii => read_ascii(&header, body)?,
        Format::Binary { big_endian } => read_binary(&header, body, big_endian)?,
    };
    if !header.elements.iter().any(|e| e.name == "vertex") {
        return Err(FormatError::new("no `vertex` element in the header"));
    }
    if !header.elements.iter().any(|e| e.name == "face") {
        return Err(FormatError::new("no `face` element in the header"));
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

/// How the element data after the header is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    Binary { big_endian: bool },
}

/// A PLY scalar type (both the classic and the sized names map here).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// Decodes one value from exactly `self.size()` bytes. Every PLY type is
    /// exactly representable as an f64 (integers have at most 32 bits).
    fn decode(self, b: &[u8], big_endian: bool) -> f64 {
        macro_rules! num {
            ($t:ty) => {{
                let a = b.try_into().expect("slice of the type's size");
                f64::from(if big_endian {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                })
            }};
        }
        match self {
            Scalar::I8 => num!(i8),
            Scalar::U8 => num!(u8),
            Scalar::I16 => num!(i16),
            Scalar::U16 => num!(u16),
            Scalar::I32 => num!(i32),
            Scalar::U32 => num!(u32),
            Scalar::F32 => num!(f32),
            Scalar::F64 => num!(f64),
        }
    }
}

/// One property of an element: a scalar, or a list with an integer count.
#[derive(Debug)]
enum Property {
    Scalar {
        name: String,
        ty: Scalar,
    },
    List {
        name: String,
        count: Scalar,
        item: Scalar,
    },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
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

impl Element {
    /// Index of the scalar property `name`.
    fn scalar(&self, name: &str) -> Option<usize> {
        self.properties
            .iter()
            .position(|p| matches!(p, Property::Scalar { name: n, .. } if n == name))
    }

    /// Index of the face's vertex list, under either common name.
    fn index_list(&self) -> Option<usize> {
        self.properties.iter().position(|p| {
            matches!(p, Property::List { name, .. } if name == "vertex_indices" || name == "vertex_index")
        })
    }

    /// The x, y, z property indices of a `vertex` element.
    fn xyz(&self) -> Result<[usize; 3], FormatError> {
        let mut out = [0; 3];
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            out[k] = self.scalar(axis).ok_or_else(|| {
                FormatError::at(
                    self.line,
                    format!("`vertex` element has no scalar property `{axis}`"),
                )
            })?;
        }
        Ok(out)
    }

    /// The vertex list's property index of a `face` element.
    fn faces(&self) -> Result<usize, FormatError> {
        self.index_list().ok_or_else(|| {
            FormatError::at(self.line, "`face` element has no `vertex_indices` list")
        })
    }
}

/// What the header says, and where the element data starts.
struct Header {
    format: Format,
    elements: Vec<Element>,
    /// Byte offset of the first data byte (after `end_header` and its newline).
    body_start: usize,
    /// Number of header lines, so that ASCII data lines are numbered in the file.
    lines: usize,
}

/// The header's lines: (1-based number, text without the line break, byte
/// offset just past the line break). Header bytes that are not UTF-8 become
/// U+FFFD, so that a corrupt header gets a message about its content.
fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, Cow<'_, str>, usize)> {
    let mut pos = 0;
    let mut n = 0;
    std::iter::from_fn(move || {
        if pos >= bytes.len() {
            return None;
        }
        let rest = &bytes[pos..];
        let len = rest.iter().position(|&b| b == b'\n');
        let (line, next) = match len {
            Some(k) => (&rest[..k], pos + k + 1),
            None => (rest, bytes.len()),
        };
        pos = next;
        n += 1;
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        Some((n, String::from_utf8_lossy(line), next))
    })
}

fn parse_header(bytes: &[u8]) -> Result<Header, FormatError> {
    let mut lines = lines(bytes);
    match lines.next() {
        Some((_, first, _)) if first == "ply" => {}
        Some((n, _, _)) => {
            return Err(FormatError::at(
                n,
                "not a PLY file: the first line must be `ply`",
            ))
        }
        None => return Err(FormatError::new("empty file: expected a PLY header")),
    }
    let mut elements: Vec<Element> = Vec::new();
    let mut format = None;
    for (n, line, end) in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", kind, "1.0"] if format.is_none() => {
                format = Some(match *kind {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Binary { big_endian: false },
                    "binary_big_endian" => Format::Binary { big_endian: true },
                    _ => {
                        return Err(FormatError::at(
                            n,
                            format!("unsupported PLY format `{line}`: expected ascii, binary_little_endian or binary_big_endian, version 1.0"),
                        ))
                    }
                })
            }
            ["format", ..] => {
                return Err(FormatError::at(
                    n,
                    format!("unsupported PLY format `{line}`: expected ascii, binary_little_endian or binary_big_endian, version 1.0"),
                ))
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            _ if format.is_none() => {
                return Err(FormatError::at(
                    n,
                    "expected `format ascii 1.0` (or a binary format) as the second line of the header",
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
                let Some(format) = format else {
                    return Err(FormatError::at(n, "header has no `format` line"));
                };
                return Ok(Header {
                    format,
                    elements,
                    body_start: end,
                    lines: n,
                });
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
    let ty = |name: &str| {
        Scalar::parse(name)
            .ok_or_else(|| FormatError::at(n, format!("unknown property type `{name}`")))
    };
    match words {
        ["list", count_type, item_type, name] => {
            let count = ty(count_type)?;
            let item = ty(item_type)?;
            if !count.is_integer() {
                return Err(FormatError::at(
                    n,
                    format!("list count type must be an integer type, not `{count_type}`"),
                ));
            }
            Ok(Property::List {
                name: name.to_string(),
                count,
                item,
            })
        }
        [ty_name, name] => Ok(Property::Scalar {
            name: name.to_string(),
            ty: ty(ty_name)?,
        }),
        _ => Err(FormatError::at(n, "malformed `property` line")),
    }
}

/// Element data as text, one element per non-blank line.
fn read_ascii(header: &Header, body: &[u8]) -> Result<TriMesh, FormatError> {
    let text = String::from_utf8_lossy(body);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (header.lines + i + 1, l.trim_end_matches('\r')));
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for element in &header.elements {
        for index in 0..element.count {
            // Blank lines carry nothing; skipping them is kinder than failing.
            let Some((line_no, line)) = lines.by_ref().find(|(_, l)| !l.trim().is_empty()) else {
                return Err(FormatError::new(format!(
                    "file ends after {index} of {} `{}` elements (truncated?)",
                    element.count, element.name
                )));
            };
            let row = read_row(element, line_no, line)?;
            match element.name.as_str() {
                "vertex" => positions.push(vertex(element, &row, line_no)?),
                "face" => triangles.push(face(element, &row, line_no, index)?),
                _ => {}
            }
        }
    }
    if let Some((line_no, _)) = lines.find(|(_, l)| !l.trim().is_empty()) {
        return Err(FormatError::at(
            line_no,
            "unexpected data after the last element",
        ));
    }
    Ok((positions, triangles))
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
            Property::List { name, .. } => {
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
    let xyz = element.xyz()?;
    let mut out = [0.0; 3];
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        let token = row[xyz[k]][0];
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
    let items = &row[element.faces()?];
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

/// Element data as packed binary values, in header order, without padding.
fn read_binary(header: &Header, body: &[u8], big_endian: bool) -> Result<TriMesh, FormatError> {
    let mut data = Binary {
        body,
        pos: 0,
        start: header.body_start,
        big_endian,
    };
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut values = Vec::new();
    for element in &header.elements {
        if element.properties.is_empty() {
            // Rows of nothing take no bytes; a huge count must not spin.
            continue;
        }
        let role = match element.name.as_str() {
            "vertex" => Some(Ok(element.xyz()?)),
            "face" => Some(Err(element.faces()?)),
            _ => None,
        };
        for index in 0..element.count {
            let at = Where { element, index };
            match role {
                Some(Ok(xyz)) => {
                    data.row(at, |k, v| {
                        if let Some(axis) = xyz.iter().position(|&i| i == k) {
                            values.push((axis, v));
                        }
                    })?;
                    let mut p = [0.0; 3];
                    for &(axis, v) in &values {
                        if !v.is_finite() {
                            return Err(FormatError::new(format!(
                                "vertex {index}: {} = {v} is not a finite number",
                                ["x", "y", "z"][axis]
                            )));
                        }
                        p[axis] = v;
                    }
                    values.clear();
                    positions.push(p);
                }
                Some(Err(list)) => {
                    data.row(at, |k, v| {
                        if k == list {
                            values.push((k, v));
                        }
                    })?;
                    if values.len() != 3 {
                        return Err(FormatError::new(format!(
                            "face {index} has {} vertices; only triangles are supported",
                            values.len()
                        )));
                    }
                    let mut t = [0; 3];
                    for (slot, &(_, v)) in t.iter_mut().zip(&values) {
                        if v < 0.0 || v.fract() != 0.0 || v > f64::from(u32::MAX) {
                            return Err(FormatError::new(format!(
                                "face {index}: vertex index {v} is not a non-negative integer"
                            )));
                        }
                        *slot = v as u32;
                    }
                    values.clear();
                    triangles.push(t);
                }
                None => data.row(at, |_, _| {})?,
            }
        }
    }
    let left = body.len() - data.pos;
    if left > 0 {
        return Err(FormatError::new(format!(
            "{left} {} of unexpected data after the last element (from byte {}): the header's counts are wrong or the file is corrupt",
            if left == 1 { "byte" } else { "bytes" },
            data.start + data.pos
        )));
    }
    Ok((positions, triangles))
}

/// Which row is being read, for error messages.
#[derive(Clone, Copy)]
struct Where<'a> {
    element: &'a Element,
    index: usize,
}

/// A cursor over the binary element data.
struct Binary<'a> {
    body: &'a [u8],
    pos: usize,
    /// File offset of `body[0]`, so that errors give positions in the file.
    start: usize,
    big_endian: bool,
}

impl Binary<'_> {
    /// The next `n` bytes, or an error naming the row and property they belong to.
    fn take(&mut self, n: usize, at: Where<'_>, property: &str) -> Result<&[u8], FormatError> {
        let left = self.body.len() - self.pos;
        if n > left {
            return Err(FormatError::new(format!(
                "binary data ends in `{}` element {} (of {}), property `{property}`, at byte {} of the file: it needs {n} more bytes but only {left} are left (truncated file, or a header that does not match the data)",
                at.element.name,
                at.index,
                at.element.count,
                self.start + self.pos,
            )));
        }
        let b = &self.body[self.pos..self.pos + n];
        self.pos += n;
        Ok(b)
    }

    /// Reads one row, handing each value to `sink` with its property index (a
    /// list's items each come with the list's index).
    fn row(&mut self, at: Where<'_>, mut sink: impl FnMut(usize, f64)) -> Result<(), FormatError> {
        let big = self.big_endian;
        for (k, p) in at.element.properties.iter().enumerate() {
            match p {
                Property::Scalar { name, ty } => {
                    let v = ty.decode(self.take(ty.size(), at, name)?, big);
                    sink(k, v);
                }
                Property::List { name, count, item } => {
                    let c = count.decode(self.take(count.size(), at, name)?, big);
                    if c < 0.0 {
                        return Err(FormatError::new(format!(
                            "`{}` element {}: list `{name}` has a negative length {c} (corrupt data, or the wrong byte order)",
                            at.element.name, at.index
                        )));
                    }
                    // Sized before reading, so a corrupt count cannot allocate or loop past the data.
                    let bytes = self.take((c as usize).saturating_mul(item.size()), at, name)?;
                    for chunk in bytes.chunks_exact(item.size()) {
                        sink(k, item.decode(chunk, big));
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_mesh::{POS, TRI};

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
                good.replace("format ascii 1.0", "format binary_little_endian 2.0"),
                Some(2),
                "unsupported PLY format `format binary_little_endian 2.0`",
            ),
            (
                good.replace("format ascii 1.0", "format ascii 2.0"),
                Some(2),
                "expected ascii, binary_little_endian or binary_big_endian, version 1.0",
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

    /// Hand-built binary PLY of `pos`/`tri` with the given types, an extra vertex
    /// property (`red`, uchar) and an extra element (`edge`) to skip.
    fn binary_ply(
        pos: &[[f64; 3]],
        tri: &[[u32; 3]],
        big: bool,
        float: &str,
        count: &str,
        index: &str,
    ) -> Vec<u8> {
        let order = if big { "big" } else { "little" };
        let mut b = format!(
            "ply\nformat binary_{order}_endian 1.0\ncomment hand-built\nelement vertex {}\n\
             property {float} x\nproperty {float} y\nproperty uchar red\nproperty {float} z\n\
             element face {}\nproperty list {count} {index} vertex_indices\n\
             element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n",
            pos.len(),
            tri.len()
        )
        .into_bytes();
        let put = |b: &mut Vec<u8>, le: &[u8], be: &[u8]| b.extend(if big { be } else { le });
        for p in pos {
            for (k, x) in p.iter().enumerate() {
                match float {
                    "float" => put(
                        &mut b,
                        &(*x as f32).to_le_bytes(),
                        &(*x as f32).to_be_bytes(),
                    ),
                    _ => put(&mut b, &x.to_le_bytes(), &x.to_be_bytes()),
                }
                if k == 1 {
                    b.push(200); // red
                }
            }
        }
        for t in tri {
            match count {
                "uchar" => b.push(3),
                _ => put(&mut b, &3i32.to_le_bytes(), &3i32.to_be_bytes()),
            }
            for &v in t {
                match index {
                    "uint" => put(&mut b, &v.to_le_bytes(), &v.to_be_bytes()),
                    _ => put(&mut b, &(v as i32).to_le_bytes(), &(v as i32).to_be_bytes()),
                }
            }
        }
        put(&mut b, &[0, 0, 0, 0, 1, 0, 0, 0], &[0, 0, 0, 0, 0, 0, 0, 1]);
        b
    }

    #[test]
    fn binary_reads_like_its_ascii_twin() {
        // Values a float holds exactly, so that the float and double files agree.
        let pos32: Vec<[f64; 3]> = POS.iter().map(|p| p.map(|x| f64::from(x as f32))).collect();
        for big in [false, true] {
            for count in ["uchar", "int"] {
                for index in ["int", "uint"] {
                    let b = binary_ply(&POS, &TRI, big, "double", count, index);
                    let want = parse_ply(&ply_string(&POS, &TRI).unwrap()).unwrap();
                    assert_eq!(
                        parse_ply_bytes(&b).unwrap(),
                        want,
                        "double {big} {count} {index}"
                    );
                    let b = binary_ply(&pos32, &TRI, big, "float", count, index);
                    let want = parse_ply(&ply_string(&pos32, &TRI).unwrap()).unwrap();
                    assert_eq!(
                        parse_ply_bytes(&b).unwrap(),
                        want,
                        "float {big} {count} {index}"
                    );
                }
            }
        }
        // Windows line ends in the header are accepted as in ASCII files.
        let b = binary_ply(&POS, &TRI, false, "double", "uchar", "int");
        let end = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        let mut crlf = String::from_utf8(b[..end].to_vec())
            .unwrap()
            .replace('\n', "\r\n")
            .into_bytes();
        crlf.extend(&b[end..]);
        assert_eq!(
            parse_ply_bytes(&crlf).unwrap(),
            (POS.to_vec(), TRI.to_vec())
        );
    }

    #[test]
    fn truncated_binary_names_element_row_and_property() {
        let b = binary_ply(&POS, &TRI, false, "double", "uchar", "int");
        let body = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        // Every cut inside the data is an error naming where it ends, never a panic.
        for cut in body..b.len() {
            let e = parse_ply_bytes(&b[..cut]).unwrap_err().to_string();
            assert!(e.starts_with("binary data ends in `"), "cut at {cut}: {e}");
        }
        // Vertex rows are 3 doubles and a uchar (25 bytes): byte 2·25 + 8 + 3 is inside vertex 2's y.
        let e = parse_ply_bytes(&b[..body + 2 * 25 + 11])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`vertex` element 2 (of 4), property `y`, at byte")
                && e.contains("needs 8 more bytes but only 3 are left"),
            "{e}"
        );
        let e = parse_ply_bytes(&b[..body + 4 * 25 + 13 + 2])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`face` element 1 (of 4), property `vertex_indices`"),
            "{e}"
        );
    }

    #[test]
    fn corrupt_binary_gives_errors_not_panics() {
        let good = binary_ply(&POS, &TRI, false, "double", "int", "int");
        let body = good.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        let faces = body + 4 * 25;
        let with = |at: usize, bytes: &[u8]| {
            let mut b = good.clone();
            b[at..at + bytes.len()].copy_from_slice(bytes);
            b
        };
        let mut trailing = good.clone();
        trailing.push(0);
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (
                with(faces, &(-1i32).to_le_bytes()),
                "`face` element 0: list `vertex_indices` has a negative length -1",
            ),
            (
                with(faces, &i32::MAX.to_le_bytes()),
                "needs 8589934588 more bytes",
            ),
            (
                with(faces, &4i32.to_le_bytes()),
                "face 0 has 4 vertices; only triangles are supported",
            ),
            (
                with(faces, &2i32.to_le_bytes()),
                "face 0 has 2 vertices; only triangles are supported",
            ),
            (
                with(faces + 4, &(-1i32).to_le_bytes()),
                "face 0: vertex index -1 is not a non-negative integer",
            ),
            (
                with(faces + 4, &9i32.to_le_bytes()),
                "face 0 refers to vertex 9, but there are only 4 vertices",
            ),
            (
                with(body + 25, &f64::NAN.to_le_bytes()),
                "vertex 1: x = NaN is not a finite number",
            ),
            (
                with(body + 25 + 17, &f64::INFINITY.to_le_bytes()),
                "vertex 1: z = inf is not a finite number",
            ),
            (trailing, "1 byte of unexpected data after the last element"),
            // Little-endian data read as big-endian: the counts become huge.
            (
                reheader(&good, body, "binary_little_endian", "binary_big_endian"),
                "binary data ends in `face` element 0",
            ),
        ];
        for (bytes, fragment) in cases {
            let e = parse_ply_bytes(&bytes).expect_err(fragment).to_string();
            assert!(e.contains(fragment), "want {fragment:?}, got {e}");
        }
        // An element of empty rows with an absurd count is skipped, not looped over.
        let b = reheader(
            &good,
            body,
            "element edge 1",
            "element nothing 18446744073709551615\nelement edge 1",
        );
        assert_eq!(parse_ply_bytes(&b).unwrap(), (POS.to_vec(), TRI.to_vec()));
    }

    /// `file` with `from` replaced by `to` in its (ASCII) header of `body` bytes.
    fn reheader(file: &[u8], body: usize, from: &str, to: &str) -> Vec<u8> {
        let header = std::str::from_utf8(&file[..body]).unwrap();
        assert!(header.contains(from));
        let mut b = header.replacen(from, to, 1).into_bytes();
        b.extend(&file[body..]);
        b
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
