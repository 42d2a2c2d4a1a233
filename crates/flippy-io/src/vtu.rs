//! VTK XML output: one membrane as an UnstructuredGrid (`.vtu`) and a time
//! series of them as a ParaView collection (`.pvd`).
//!
//! The `.vtu` holds the points, the triangles (cell type 5), the per-node arrays
//! of the legacy writer ([`super::vtk`]) and, when given, the simulation time as
//! the `TimeValue` field that VTK readers pick up. Arrays are written as ASCII in
//! their shortest round-trip form: exact, inspectable, and at membrane sizes
//! (hundreds to tens of thousands of nodes) small enough that the size of base64
//! binary would not pay for losing both.
//!
//! The `.pvd` lists the frames with their times and paths relative to the `.pvd`
//! itself. [`parse_pvd`] reads back what [`pvd_string`] writes, so that a resumed
//! run can append to the collection an earlier run left behind.

use std::fmt::Write;

use super::vtk::{check_point_data, VTK_TRIANGLE};
use super::{check_mesh, FormatError};

/// Builds a VTK XML UnstructuredGrid (ASCII data arrays): `Points`, `Cells` with
/// one triangle per cell, one `PointData` array per `point_data` and
/// `vector_data` entry (vectors with three components), and, if `time` is given,
/// a `TimeValue` field.
///
/// Fails as [`super::vtk::vtk_string`] does: on bad array names, lengths or
/// non-finite values, non-finite positions, triangles referring to missing
/// points, and also on a non-finite `time`.
pub fn vtu_string(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    point_data: &[(&str, &[f64])],
    vector_data: &[(&str, &[[f64; 3]])],
    time: Option<f64>,
) -> Result<String, FormatError> {
    check_mesh(positions, triangles)?;
    check_point_data(positions.len(), point_data, vector_data)?;
    if let Some(t) = time.filter(|t| !t.is_finite()) {
        return Err(FormatError::new(format!("time {t} is not finite")));
    }
    let n = positions.len();
    let n_arrays = point_data.len() + vector_data.len();
    let mut s = String::with_capacity(64 * (n + triangles.len()) * (1 + n_arrays) + 1024);
    // Writing to a String cannot fail, hence the ignored fmt::Results below.
    s.push_str(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n\
         <UnstructuredGrid>\n",
    );
    if let Some(t) = time {
        let _ = writeln!(
            s,
            "<FieldData>\n<DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">\n{t:?}\n</DataArray>\n</FieldData>"
        );
    }
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{}\">",
        triangles.len()
    );
    if n_arrays > 0 {
        s.push_str("<PointData");
        // The first scalar and vector are the ones a viewer colours by default.
        if let Some((name, _)) = point_data.first() {
            let _ = write!(s, " Scalars=\"{}\"", xml_escape(name));
        }
        if let Some((name, _)) = vector_data.first() {
            let _ = write!(s, " Vectors=\"{}\"", xml_escape(name));
        }
        s.push_str(">\n");
        for (name, values) in point_data {
            let _ = writeln!(
                s,
                "<DataArray type=\"Float64\" Name=\"{}\" format=\"ascii\">",
                xml_escape(name)
            );
            for x in values.iter() {
                let _ = writeln!(s, "{x:?}");
            }
            s.push_str("</DataArray>\n");
        }
        for (name, values) in vector_data {
            let _ = writeln!(
                s,
                "<DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"3\" format=\"ascii\">",
                xml_escape(name)
            );
            for [x, y, z] in values.iter() {
                let _ = writeln!(s, "{x:?} {y:?} {z:?}");
            }
            s.push_str("</DataArray>\n");
        }
        s.push_str("</PointData>\n");
    }
    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for [x, y, z] in positions {
        let _ = writeln!(s, "{x:?} {y:?} {z:?}");
    }
    s.push_str("</DataArray>\n</Points>\n<Cells>\n");
    s.push_str("<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for [a, b, c] in triangles {
        let _ = writeln!(s, "{a} {b} {c}");
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 1..=triangles.len() {
        let _ = writeln!(s, "{}", 3 * k);
    }
    s.push_str("</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in triangles {
        let _ = writeln!(s, "{VTK_TRIANGLE}");
    }
    s.push_str("</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    Ok(s)
}

/// One frame of a `.pvd` collection: its time and its file, relative to the
/// `.pvd` (with `/` separators, as ParaView expects on every platform).
#[derive(Debug, Clone, PartialEq)]
pub struct PvdEntry {
    /// The frame's time (flippy writes the sweep number).
    pub time: f64,
    /// The frame's file, relative to the collection.
    pub file: String,
}

/// Builds a ParaView collection listing `entries` in the given order, each as
/// one `DataSet` line.
///
/// Fails on a non-finite time, an empty file name, or a file name with a
/// newline (it would break the one-entry-per-line form [`parse_pvd`] reads).
pub fn pvd_string(entries: &[PvdEntry]) -> Result<String, FormatError> {
    let mut s = String::with_capacity(96 * entries.len() + 200);
    s.push_str(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n\
         <Collection>\n",
    );
    for (k, e) in entries.iter().enumerate() {
        if !e.time.is_finite() {
            return Err(FormatError::new(format!(
                "frame {k}: time {} is not finite",
                e.time
            )));
        }
        if e.file.is_empty() || e.file.contains(['\n', '\r']) {
            return Err(FormatError::new(format!(
                "frame {k}: file name {:?} is empty or has a line break",
                e.file
            )));
        }
        // `{}` on f64 is exact (shortest round trip) and prints sweeps as integers.
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
            e.time,
            xml_escape(&e.file)
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    Ok(s)
}

/// Reads the frames of a collection written by [`pvd_string`]: one `DataSet`
/// element per line with `timestep` and `file` attributes. Errors name the line.
///
/// Not a general XML reader: it exists so that a resumed run can keep the frames
/// an earlier run listed; independent readers check the files in the tests.
pub fn parse_pvd(text: &str) -> Result<Vec<PvdEntry>, FormatError> {
    if !text.contains("<VTKFile type=\"Collection\"") {
        return Err(FormatError::new(
            "not a ParaView collection: no <VTKFile type=\"Collection\"> element",
        ));
    }
    if !text.contains("</VTKFile>") {
        return Err(FormatError::new(
            "the collection is cut short: no </VTKFile> at the end",
        ));
    }
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let line = line.trim();
        if !line.starts_with("<DataSet") {
            continue;
        }
        let time_text = attribute(line, "timestep")
            .ok_or_else(|| FormatError::at(n, "`DataSet` has no `timestep` attribute"))?;
        let time = time_text
            .parse::<f64>()
            .ok()
            .filter(|t| t.is_finite())
            .ok_or_else(|| {
                FormatError::at(n, format!("timestep `{time_text}` is not a finite number"))
            })?;
        let file = attribute(line, "file")
            .ok_or_else(|| FormatError::at(n, "`DataSet` has no `file` attribute"))?;
        out.push(PvdEntry {
            time,
            file: xml_unescape(file).map_err(|e| FormatError::at(n, e.0))?,
        });
    }
    Ok(out)
}

/// The raw value of `name="..."` in one XML tag.
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

/// Escapes the five characters XML gives meaning to inside attribute values.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// An XML entity that [`xml_unescape`] refuses (the message names it).
#[derive(Debug)]
struct EntityError(String);

/// Undoes [`xml_escape`]; other entities are refused, since flippy never writes them.
fn xml_unescape(s: &str) -> Result<String, EntityError> {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(k) = rest.find('&') {
        out.push_str(&rest[..k]);
        rest = &rest[k..];
        let end = rest
            .find(';')
            .ok_or_else(|| EntityError(format!("unterminated entity in `{s}`")))?;
        out.push(match &rest[..=end] {
            "&amp;" => '&',
            "&lt;" => '<',
            "&gt;" => '>',
            "&quot;" => '"',
            "&apos;" => '\'',
            other => return Err(EntityError(format!("unknown entity `{other}` in `{s}`"))),
        });
        rest = &rest[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_mesh::{POS, TRI};

    /// The text between `<DataArray ... Name="name" ...>` and its end tag.
    fn array<'a>(text: &'a str, name: &str) -> Vec<&'a str> {
        let key = format!("Name=\"{name}\"");
        let start = text.find(&key).unwrap_or_else(|| panic!("no {name}"));
        let body = &text[start..];
        let body = &body[body.find('>').unwrap() + 1..];
        let end = body.find("</DataArray>").unwrap();
        body[..end].split_whitespace().collect()
    }

    #[test]
    fn writes_geometry_point_data_and_time_exactly() {
        let area = [1.5, 0.1 + 0.2, 3.0, 1e-9];
        let curv = [
            [0.1, -0.2, 0.3],
            [1.0, 2.0, 3.0],
            [0.0; 3],
            [f64::MAX, -0.0, 5e-324],
        ];
        let text = vtu_string(
            &POS,
            &TRI,
            &[("area", &area)],
            &[("curvature", &curv)],
            Some(1000.0),
        )
        .unwrap();
        assert!(text.contains("<Piece NumberOfPoints=\"4\" NumberOfCells=\"4\">"));
        assert!(text.contains("<PointData Scalars=\"area\" Vectors=\"curvature\">"));
        let nums = |name| -> Vec<f64> {
            array(&text, name)
                .iter()
                .map(|t| t.parse().unwrap())
                .collect()
        };
        assert_eq!(nums("Points"), POS.concat());
        assert_eq!(nums("area"), area);
        assert_eq!(nums("curvature"), curv.concat());
        assert!(nums("curvature")[10].is_sign_negative());
        assert_eq!(
            nums("connectivity"),
            TRI.concat()
                .iter()
                .map(|&v| f64::from(v))
                .collect::<Vec<_>>()
        );
        assert_eq!(nums("offsets"), [3.0, 6.0, 9.0, 12.0]);
        assert_eq!(nums("types"), [5.0; 4]);
        assert_eq!(nums("TimeValue"), [1000.0]);
        assert!(text.ends_with("</Piece>\n</UnstructuredGrid>\n</VTKFile>\n"));
    }

    #[test]
    fn no_point_data_or_time_unless_given() {
        let text = vtu_string(&POS, &TRI, &[], &[], None).unwrap();
        assert!(!text.contains("PointData"));
        assert!(!text.contains("FieldData"));
        let empty = vtu_string(&[], &[], &[], &[], None).unwrap();
        assert!(empty.contains("NumberOfPoints=\"0\" NumberOfCells=\"0\""));
    }

    #[test]
    fn rejects_what_the_legacy_writer_rejects_and_bad_times() {
        let ok = [1.0; 4];
        let nan = [1.0, f64::NAN, 1.0, 1.0];
        let cases = [
            (
                vtu_string(&POS, &TRI, &[("a b", &ok)], &[], None),
                "ASCII without spaces",
            ),
            (
                vtu_string(&POS, &TRI, &[("a", &ok), ("a", &ok)], &[], None),
                "used twice",
            ),
            (
                vtu_string(&POS, &TRI, &[("a", &ok[..3])], &[], None),
                "3 values for 4 points",
            ),
            (
                vtu_string(&POS, &TRI, &[("a", &nan)], &[], None),
                "value 1 is not finite",
            ),
            (
                vtu_string(&POS, &[[0, 1, 7]], &[], &[], None),
                "refers to vertex 7",
            ),
            (
                vtu_string(&POS, &TRI, &[], &[], Some(f64::INFINITY)),
                "time inf is not finite",
            ),
        ];
        for (result, fragment) in cases {
            let e = result.expect_err(fragment).to_string();
            assert!(e.contains(fragment), "want {fragment:?}, got {e}");
        }
    }

    #[test]
    fn names_with_xml_characters_are_escaped() {
        let ok = [1.0; 4];
        let text = vtu_string(&POS, &TRI, &[("a<b>&\"c'", &ok)], &[], None).unwrap();
        assert!(text.contains("Name=\"a&lt;b&gt;&amp;&quot;c&apos;\""));
        assert_eq!(
            xml_unescape("a&lt;b&gt;&amp;&quot;c&apos;").unwrap(),
            "a<b>&\"c'"
        );
    }

    #[test]
    fn pvd_round_trips_and_lists_frames_in_order() {
        let entries = vec![
            PvdEntry {
                time: 0.0,
                file: "traj/traj_000000000.vtu".into(),
            },
            PvdEntry {
                time: 1000.0,
                file: "traj/a&b \"x\".vtu".into(),
            },
            PvdEntry {
                time: 0.1 + 0.2,
                file: "t.vtu".into(),
            },
        ];
        let text = pvd_string(&entries).unwrap();
        assert!(text.contains("<DataSet timestep=\"1000\" group=\"\" part=\"0\" file=\"traj/a&amp;b &quot;x&quot;.vtu\"/>"));
        assert_eq!(parse_pvd(&text).unwrap(), entries);
        assert_eq!(parse_pvd(&pvd_string(&[]).unwrap()).unwrap(), []);
    }

    #[test]
    fn pvd_errors_name_the_problem() {
        let good = pvd_string(&[PvdEntry {
            time: 5.0,
            file: "f.vtu".into(),
        }])
        .unwrap();
        let cases = [
            (
                good.replace("timestep=\"5\"", "timestep=\"five\""),
                "line 4: timestep `five` is not a finite number",
            ),
            (
                good.replace(" file=", " name="),
                "line 4: `DataSet` has no `file` attribute",
            ),
            (
                good.replace("f.vtu", "f&x;.vtu"),
                "line 4: unknown entity `&x;`",
            ),
            (good.replace("</VTKFile>", ""), "cut short"),
            (
                "<VTKFile type=\"UnstructuredGrid\"></VTKFile>".into(),
                "not a ParaView collection",
            ),
        ];
        for (text, fragment) in cases {
            let e = parse_pvd(&text).expect_err(fragment).to_string();
            assert!(e.contains(fragment), "want {fragment:?}, got {e}");
        }
        let bad = [PvdEntry {
            time: f64::NAN,
            file: "f.vtu".into(),
        }];
        assert!(pvd_string(&bad)
            .unwrap_err()
            .message
            .contains("frame 0: time NaN"));
        let bad = [PvdEntry {
            time: 1.0,
            file: "a\nb".into(),
        }];
        assert!(pvd_string(&bad).unwrap_err().message.contains("line break"));
    }
}
