//! What flippy writes, read back by readers that are not flippy's: `vtkio`
//! (VTU, legacy VTK), `ply-rs-bw` (PLY), `tobj` (OBJ) and `quick-xml` (the
//! `.pvd` collection). Each check recomputes the geometry from what the
//! independent reader returns, so a writer that drops digits, reorders
//! corners or mislabels a cell type fails here.
//!
//! Also: binary PLY written by the independent crate reads in flippy as its
//! ASCII twin does; corrupt binary PLY gives errors naming the element and row;
//! the main script's trajectory is a ParaView time series whose frames and times
//! match its sweeps, does not change the run, and survives a resume.

use crate::common;

use flippy::io::ply::{parse_ply, parse_ply_bytes, ply_string};
use flippy::script::{RunOptions, ScriptHost};
use ply_rs_bw::ply::{
    Addable, DefaultElement, ElementDef, Encoding, Ply, Property, PropertyDef, PropertyType,
    ScalarType,
};
use rhai::{Dynamic, Map};
use std::path::{Path, PathBuf};
use vtkio::model::{Attribute, CellType, DataSet, Piece, Vtk};

/// A mesh as an independent reader returns it.
struct Read {
    points: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
}

impl Read {
    /// Σ |(b − a) × (c − a)| / 2 and Σ a · (b × c) / 6 over the triangles.
    fn area_volume(&self) -> (f64, f64) {
        let p = |i: u32| self.points[i as usize];
        let (mut area, mut volume) = (0.0, 0.0);
        for &[a, b, c] in &self.triangles {
            let (a, b, c) = (p(a), p(b), p(c));
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            area += 0.5 * norm(cross(u, v));
            volume += dot(a, cross(b, c)) / 6.0;
        }
        (area, volume)
    }

    /// The triangles' corner positions, which do not depend on how a reader
    /// numbers the vertices.
    fn corners(&self) -> Vec<[[f64; 3]; 3]> {
        self.triangles
            .iter()
            .map(|t| t.map(|i| self.points[i as usize]))
            .collect()
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The one inline unstructured-grid piece of a VTK file, read by vtkio,
/// with its point data as (name, components, values).
fn read_vtk(path: &Path) -> (Read, Vec<(String, usize, Vec<f64>)>) {
    let vtk = Vtk::import(path).unwrap_or_else(|e| panic!("vtkio cannot read {path:?}: {e}"));
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("{path:?} is not an unstructured grid: {:?}", vtk.data)
    };
    assert_eq!(pieces.len(), 1, "{path:?}: one piece");
    let Piece::Inline(piece) = pieces.into_iter().next().unwrap() else {
        panic!("{path:?}: the piece is not inline")
    };
    let flat: Vec<f64> = piece.points.cast_into().expect("points are numbers");
    assert_eq!(flat.len() % 3, 0);
    let points = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    assert!(
        piece.cells.types.iter().all(|t| *t == CellType::Triangle),
        "{path:?}: every cell is a triangle"
    );
    let (connectivity, offsets) = piece.cells.cell_verts.into_xml();
    let mut triangles = Vec::new();
    let mut start = 0;
    for end in offsets {
        let cell = &connectivity[start as usize..end as usize];
        assert_eq!(cell.len(), 3, "{path:?}: a cell of {} points", cell.len());
        triangles.push([cell[0] as u32, cell[1] as u32, cell[2] as u32]);
        start = end;
    }
    assert_eq!(triangles.len(), piece.cells.types.len());
    let arrays = piece
        .data
        .point
        .into_iter()
        .map(|a| match a {
            Attribute::DataArray(d) => {
                let comps = d.elem.num_comp() as usize;
                (d.name, comps, d.data.cast_into().expect("numeric array"))
            }
            Attribute::Field { name, .. } => panic!("unexpected field {name}"),
        })
        .collect();
    (Read { points, triangles }, arrays)
}

/// A PLY's vertices and faces, read by ply-rs-bw.
fn read_ply(path: &Path) -> Read {
    let mut f = std::fs::File::open(path).unwrap();
    let ply = ply_rs_bw::parser::Parser::<DefaultElement>::new()
        .read_ply(&mut f)
        .unwrap_or_else(|e| panic!("ply-rs-bw cannot read {path:?}: {e}"));
    let num = |p: &Property| match p {
        Property::Double(x) => *x,
        Property::Float(x) => f64::from(*x),
        other => panic!("coordinate {other:?}"),
    };
    let points = ply.payload["vertex"]
        .iter()
        .map(|v| [num(&v["x"]), num(&v["y"]), num(&v["z"])])
        .collect();
    let triangles = ply.payload["face"]
        .iter()
        .map(|f| match &f["vertex_indices"] {
            Property::ListInt(l) => {
                assert_eq!(l.len(), 3);
                [l[0] as u32, l[1] as u32, l[2] as u32]
            }
            other => panic!("face list {other:?}"),
        })
        .collect();
    Read { points, triangles }
}

/// An OBJ's one model, read by tobj.
fn read_obj(path: &Path) -> Read {
    let (models, _) = tobj::load_obj(path, &tobj::LoadOptions::default())
        .unwrap_or_else(|e| panic!("tobj cannot read {path:?}: {e}"));
    assert_eq!(models.len(), 1, "{path:?}: one model");
    let m = &models[0].mesh;
    assert!(m.face_arities.is_empty(), "all faces are triangles");
    Read {
        points: m
            .positions
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
        triangles: m
            .indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
    }
}

/// What flippy says about a mesh it wrote.
struct Written {
    points: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    area: f64,
    volume: f64,
    node_areas: Vec<f64>,
}

fn floats(v: &Dynamic) -> Vec<f64> {
    v.clone()
        .into_array()
        .unwrap()
        .into_iter()
        .map(|x| x.as_float().unwrap())
        .collect()
}

/// Runs a script that builds mesh `m` from `make`, writes it in every format
/// as `name.*`, and reports its positions, area, volume and node areas.
fn write_every_format(host: &ScriptHost, make: &str, name: &str) -> Written {
    let src = format!(
        "{make}\n\
         save_vtu(m, \"{name}.vtu\"); save_vtk(m, \"{name}.vtk\");\n\
         save_ply(m, \"{name}.ply\"); save_obj(m, \"{name}.obj\");\n\
         let a = []; for i in 0..m.nodes {{ a.push(m.node(i).area); }}\n\
         #{{ positions: m.positions(), area: m.area, volume: m.volume, node_areas: a }}"
    );
    let out: Map = host.engine.eval(&src).unwrap_or_else(|e| {
        panic!(
            "{}",
            flippy::script::describe_eval_error("t.rhai", &src, &e)
        )
    });
    let points = out["positions"]
        .clone()
        .into_array()
        .unwrap()
        .iter()
        .map(|p| floats(p).try_into().unwrap())
        .collect();
    Written {
        points,
        // The script's meshes keep the icosphere's triangles (only nodes move).
        triangles: flippy::mesh::icosphere(3, 2.0).unwrap().triangles(),
        area: out["area"].as_float().unwrap(),
        volume: out["volume"].as_float().unwrap(),
        node_areas: floats(&out["node_areas"]),
    }
}

/// Points, triangles, area and volume of `read` against what flippy wrote.
fn check_geometry(what: &str, read: &Read, w: &Written, same_numbering: bool) {
    let want = Read {
        points: w.points.clone(),
        triangles: w.triangles.clone(),
    };
    if same_numbering {
        assert_eq!(read.points, w.points, "{what}: points");
        assert_eq!(read.triangles, w.triangles, "{what}: triangles");
    } else {
        assert_eq!(
            read.points.len(),
            w.points.len(),
            "{what}: number of points"
        );
        assert_eq!(read.corners(), want.corners(), "{what}: triangle corners");
    }
    let (area, volume) = read.area_volume();
    assert!(
        rel(area, w.area) < 1e-12,
        "{what}: area {area} vs flippy's {}",
        w.area
    );
    assert!(
        rel(volume, w.volume) < 1e-12,
        "{what}: volume {volume} vs flippy's {}",
        w.volume
    );
}

#[test]
fn every_format_reads_back_in_an_independent_reader() {
    let dir = common::scratch_dir("readers", "formats");
    let host = ScriptHost::new(RunOptions {
        out_dir: dir.to_path_buf(),
        quiet: true,
        ..RunOptions::default()
    });
    let sphere = "let m = icosphere(3, 2.0);";
    // Anisotropic, sheared and bumped: no symmetry left to hide a swapped coordinate.
    let deformed = "let m = icosphere(3, 2.0);\n\
         for i in 0..m.nodes { let p = m.node(i).pos;\n\
           m.set_position(i, [1.3 * p[0] + 0.1, 0.8 * p[1] + 0.05 * p[2], p[2] + 0.2 * p[0] * p[0] - 0.7]); }\n\
         m.set_c0_fn(|node| 0.1 * node.z);\n\
         m.recompute();";
    for (name, make) in [("sphere", sphere), ("deformed", deformed)] {
        let w = write_every_format(&host, make, name);
        assert_eq!(w.points.len(), 162);
        for ext in ["vtu", "vtk"] {
            let what = format!("{name}.{ext} (vtkio)");
            let (read, arrays) = read_vtk(&dir.join(format!("{name}.{ext}")));
            check_geometry(&what, &read, &w, true);
            let names: Vec<&str> = arrays.iter().map(|a| a.0.as_str()).collect();
            assert_eq!(
                names,
                [
                    "mean_curvature",
                    "area",
                    "unit_bending_energy",
                    "c0",
                    "frame",
                    "curvature_vector"
                ],
                "{what}"
            );
            for (array, comps, values) in &arrays {
                let want = if array == "curvature_vector" { 3 } else { 1 };
                assert_eq!(*comps, want, "{what}: {array} components");
                assert_eq!(
                    values.len(),
                    want * w.points.len(),
                    "{what}: {array} length"
                );
            }
            // The node areas, exactly, and they add up to the area of the triangles read.
            assert_eq!(arrays[1].2, w.node_areas, "{what}: node areas");
            let sum: f64 = arrays[1].2.iter().sum();
            assert!(
                rel(sum, read.area_volume().0) < 1e-12,
                "{what}: Σ node area"
            );
        }
        check_geometry(
            &format!("{name}.ply (ply-rs-bw)"),
            &read_ply(&dir.join(format!("{name}.ply"))),
            &w,
            true,
        );
        check_geometry(
            &format!("{name}.obj (tobj)"),
            &read_obj(&dir.join(format!("{name}.obj"))),
            &w,
            false,
        );
    }
}

/// A PLY of `points`/`triangles` written by ply-rs-bw in `encoding`, with
/// vertex coordinates of type `float` and face-list counts of type `count`.
fn ply_by_the_crate(
    points: &[[f64; 3]],
    triangles: &[[u32; 3]],
    encoding: Encoding,
    float: ScalarType,
    count: ScalarType,
) -> Vec<u8> {
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = encoding;
    let mut vertex = ElementDef::new("vertex".to_string());
    for axis in ["x", "y", "z"] {
        vertex.properties.add(PropertyDef::new(
            axis.to_string(),
            PropertyType::Scalar(float.clone()),
        ));
    }
    // A property flippy does not use, between the coordinates and the faces.
    vertex.properties.add(PropertyDef::new(
        "quality".to_string(),
        PropertyType::Scalar(ScalarType::UShort),
    ));
    ply.header.elements.add(vertex);
    let mut face = ElementDef::new("face".to_string());
    face.properties.add(PropertyDef::new(
        "vertex_indices".to_string(),
        PropertyType::List(count, ScalarType::Int),
    ));
    ply.header.elements.add(face);
    let vertices = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut v = DefaultElement::new();
            for (axis, x) in ["x", "y", "z"].iter().zip(p) {
                let value = match float {
                    ScalarType::Float => Property::Float(*x as f32),
                    _ => Property::Double(*x),
                };
                v.insert(axis.to_string(), value);
            }
            v.insert("quality".to_string(), Property::UShort(i as u16));
            v
        })
        .collect();
    ply.payload.insert("vertex".to_string(), vertices);
    let faces = triangles
        .iter()
        .map(|t| {
            let mut f = DefaultElement::new();
            f.insert(
                "vertex_indices".to_string(),
                Property::ListInt(t.iter().map(|&i| i as i32).collect()),
            );
            f
        })
        .collect();
    ply.payload.insert("face".to_string(), faces);
    let mut buf = Vec::new();
    ply_rs_bw::writer::Writer::new()
        .write_ply(&mut buf, &mut ply)
        .expect("ply-rs-bw writes");
    buf
}

/// A deformed icosphere's positions and triangles, as plain data.
fn deformed_sphere() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let m = flippy::mesh::icosphere(3, 2.0).unwrap();
    let points = m
        .positions()
        .iter()
        .map(|p| [1.3 * p.x + 0.1, 0.8 * p.y, p.z + 0.2 * p.x * p.x])
        .collect();
    (points, m.triangles())
}

#[test]
fn binary_ply_from_another_writer_reads_as_its_ascii_twin() {
    let (points, triangles) = deformed_sphere();
    let points32: Vec<[f64; 3]> = points
        .iter()
        .map(|p| p.map(|x| f64::from(x as f32)))
        .collect();
    let mut checked = 0;
    for encoding in [Encoding::BinaryLittleEndian, Encoding::BinaryBigEndian] {
        for count in [ScalarType::UChar, ScalarType::Int] {
            for (float, pts) in [
                (ScalarType::Double, &points),
                (ScalarType::Float, &points32),
            ] {
                let what = format!("{encoding:?}, {float:?} coordinates, {count:?} counts");
                let binary =
                    ply_by_the_crate(pts, &triangles, encoding, float.clone(), count.clone());
                let ascii = ply_by_the_crate(
                    pts,
                    &triangles,
                    Encoding::Ascii,
                    float.clone(),
                    count.clone(),
                );
                let from_binary =
                    parse_ply_bytes(&binary).unwrap_or_else(|e| panic!("{what}: {e}"));
                let (mut ascii_points, ascii_triangles) =
                    parse_ply(std::str::from_utf8(&ascii).unwrap())
                        .unwrap_or_else(|e| panic!("{what} (ASCII): {e}"));
                if float == ScalarType::Float {
                    // The text holds the shortest decimal that rounds to the float,
                    // not its exact value: compare after that rounding.
                    for p in &mut ascii_points {
                        *p = p.map(|x| f64::from(x as f32));
                    }
                }
                assert!(
                    from_binary.0 == ascii_points,
                    "{what}: points differ from the ASCII twin's"
                );
                assert!(
                    from_binary.1 == ascii_triangles,
                    "{what}: triangles differ from the ASCII twin's"
                );
                assert!(
                    from_binary.0 == *pts,
                    "{what}: points differ from those written"
                );
                assert!(
                    from_binary.1 == triangles,
                    "{what}: triangles differ from those written"
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 8);
    // flippy's own ASCII file, through the crate's binary writer and back.
    let own = parse_ply(&ply_string(&points, &triangles).unwrap()).unwrap();
    let binary = ply_by_the_crate(
        &own.0,
        &own.1,
        Encoding::BinaryLittleEndian,
        ScalarType::Double,
        ScalarType::UChar,
    );
    assert_eq!(parse_ply_bytes(&binary).unwrap(), own);
}

/// A membrane loaded from binary PLY by a script is the mesh it was written from.
#[test]
fn load_ply_reads_binary_in_a_script() {
    let dir = common::scratch_dir("readers", "load_binary");
    let (points, triangles) = deformed_sphere();
    let file = dir.join("m.ply");
    let bytes = ply_by_the_crate(
        &points,
        &triangles,
        Encoding::BinaryBigEndian,
        ScalarType::Double,
        ScalarType::UChar,
    );
    std::fs::write(&file, bytes).unwrap();
    std::fs::write(
        dir.join("m_ascii.ply"),
        ply_string(&points, &triangles).unwrap(),
    )
    .unwrap();
    let host = ScriptHost::new(RunOptions {
        out_dir: dir.to_path_buf(),
        quiet: true,
        ..RunOptions::default()
    });
    let d = dir.display();
    let out: Map = host
        .engine
        .eval(&format!(
            "let b = load_ply(\"{d}/m.ply\"); let a = load_ply(\"{d}/m_ascii.ply\");\n\
             #{{ n: b.nodes, area: [b.area, a.area], volume: [b.volume, a.volume], boundary: b.boundary }}"
        ))
        .unwrap();
    assert_eq!(out["n"].as_int().unwrap(), 162);
    let (area, volume) = (floats(&out["area"]), floats(&out["volume"]));
    assert_eq!(area[0], area[1]);
    assert_eq!(volume[0], volume[1]);
    let read = Read { points, triangles };
    let (a, v) = read.area_volume();
    assert!(
        rel(area[0], a) < 1e-12 && rel(volume[0], v) < 1e-12,
        "{area:?} {volume:?} vs {a} {v}"
    );
    assert_eq!(out["boundary"].clone().into_string().unwrap(), "closed");
}

/// Broken binary PLY through `load_ply` in `flippy run`: an error naming the
/// file and where in it, exit code 1, never a panic.
#[test]
fn corrupt_binary_ply_is_reported_by_element_and_row() {
    let dir = common::scratch_dir("readers", "bad_binary");
    let (points, triangles) = deformed_sphere();
    let good = ply_by_the_crate(
        &points,
        &triangles,
        Encoding::BinaryLittleEndian,
        ScalarType::Float,
        ScalarType::UChar,
    );
    let body = good.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    // Vertex rows are 3 floats and a ushort (14 bytes); a face row is 1 + 3·4 bytes.
    let faces = body + 14 * points.len();
    let with = |at: usize, bytes: &[u8]| {
        let mut b = good.clone();
        b[at..at + bytes.len()].copy_from_slice(bytes);
        b
    };
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "cut_in_vertices",
            good[..body + 14 * 100 + 5].to_vec(),
            "binary data ends in `vertex` element 100 (of 162), property `y`",
        ),
        (
            "cut_in_faces",
            good[..faces + 13 * 7 + 2].to_vec(),
            "binary data ends in `face` element 7 (of 320), property `vertex_indices`",
        ),
        (
            "header_only",
            good[..body].to_vec(),
            "binary data ends in `vertex` element 0 (of 162), property `x`",
        ),
        (
            "quad",
            with(faces + 13 * 5, &[4]),
            "face 5 has 4 vertices; only triangles are supported",
        ),
        (
            "index_out_of_range",
            with(faces + 1, &500i32.to_le_bytes()),
            "face 0 refers to vertex 500, but there are only 162 vertices",
        ),
        (
            "negative_index",
            with(faces + 13 + 1, &(-2i32).to_le_bytes()),
            "face 1: vertex index -2 is not a non-negative integer",
        ),
        (
            "nan_coordinate",
            with(body + 14 * 3 + 8, &f32::NAN.to_le_bytes()),
            "vertex 3: z = NaN is not a finite number",
        ),
        (
            "trailing_bytes",
            [good.clone(), vec![0; 5]].concat(),
            "5 bytes of unexpected data after the last element",
        ),
    ];
    for (name, bytes, fragment) in cases {
        let ply = dir.join(format!("{name}.ply"));
        std::fs::write(&ply, bytes).unwrap();
        let script = common::write_script(
            &dir,
            &format!("{name}.rhai"),
            &format!("let m = load_ply(\"{}\");\n", ply.display()),
        );
        let out = common::run_quiet(&script, &dir.join("out"), &[]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        let want = format!("{}: {fragment}", ply.display());
        assert!(stderr.contains(&want), "{name}: want {want:?} in\n{stderr}");
    }
}

/// The frames of a `.pvd`, read with an XML parser: (timestep, file).
fn read_pvd(path: &Path) -> Vec<(f64, String)> {
    use quick_xml::events::Event;
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let mut reader = quick_xml::Reader::from_str(&text);
    let mut buf = Vec::new();
    let (mut collection, mut out) = (false, Vec::new());
    loop {
        match reader.read_event(&mut buf) {
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) => {
                let attr = |name: &[u8]| {
                    e.attributes()
                        .map(|a| a.expect("well-formed attribute"))
                        .find(|a| a.key == name)
                        .map(|a| a.unescape_and_decode_value(&reader).unwrap())
                };
                match e.name() {
                    b"VTKFile" => collection = attr(b"type").as_deref() == Some("Collection"),
                    b"DataSet" => out.push((
                        attr(b"timestep")
                            .expect("timestep")
                            .parse()
                            .expect("numeric timestep"),
                        attr(b"file").expect("file"),
                    )),
                    _ => {}
                }
            }
            Ok(Event::Eof) => break,
            Err(e) => panic!("{path:?} is not well-formed XML: {e}"),
            _ => {}
        }
        buf.clear();
    }
    assert!(collection, "{path:?}: <VTKFile type=\"Collection\">");
    out
}

/// The `TimeValue` field of a `.vtu`, read with an XML parser.
fn time_value(path: &Path) -> f64 {
    use quick_xml::events::Event;
    let text = std::fs::read_to_string(path).unwrap();
    let mut reader = quick_xml::Reader::from_str(&text);
    let mut buf = Vec::new();
    let mut in_time = false;
    loop {
        match reader.read_event(&mut buf).unwrap() {
            Event::Start(e) if e.name() == b"DataArray" => {
                in_time = e.attributes().any(|a| {
                    a.map(|a| a.key == b"Name" && &*a.value == b"TimeValue")
                        .unwrap_or(false)
                });
            }
            Event::Text(t) if in_time => {
                return t
                    .unescape_and_decode(&reader)
                    .unwrap()
                    .trim()
                    .parse()
                    .unwrap()
            }
            Event::Eof => panic!("{path:?} has no TimeValue"),
            _ => {}
        }
        buf.clear();
    }
}

/// Runs the main script for `sweeps` sweeps with a frame every `every` into `out`.
fn biconcave(script: &Path, out: &Path, sweeps: u64, every: u64) {
    let r = common::run_quiet(
        script,
        out,
        &[
            "--set",
            &format!("SWEEPS={sweeps}"),
            "--set",
            &format!("FRAME_EVERY={every}"),
        ],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

fn main_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/biconcave.rhai")
}

#[test]
fn main_script_trajectory_is_a_time_series() {
    let dir = common::scratch_dir("readers", "biconcave");
    let out = dir.join("out");
    biconcave(&main_script(), &out, 600, 200);
    let pvd = out.join("biconcave_traj.pvd");
    let frames = read_pvd(&pvd);
    let times: Vec<f64> = frames.iter().map(|f| f.0).collect();
    assert_eq!(
        times,
        [0.0, 200.0, 400.0, 600.0],
        "one frame per 200 sweeps, with the sweep as time"
    );
    let mut last = None;
    for (time, file) in &frames {
        let path = out.join(file);
        assert!(path.is_file(), "{file} is listed and exists");
        let (read, arrays) = read_vtk(&path);
        assert_eq!(
            (read.points.len(), read.triangles.len()),
            (642, 1280),
            "{file}"
        );
        assert_eq!(arrays.len(), 6, "{file}: point data");
        assert_eq!(time_value(&path), *time, "{file}: TimeValue");
        last = Some(read);
    }
    // The last frame is the final shape the script saves.
    let (end, _) = read_vtk(&out.join("biconcave.vtk"));
    let last = last.unwrap();
    assert_eq!(last.points, end.points);
    assert_eq!(last.triangles, end.triangles);

    // The same run without the trajectory line writes the same results: frames
    // only read the state.
    let text = std::fs::read_to_string(main_script()).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("trajectory("))
        .expect("the main script writes a trajectory");
    let without = common::write_script(&dir, "no_traj.rhai", &text.replace(line, ""));
    let plain = dir.join("plain");
    biconcave(&without, &plain, 600, 200);
    assert!(!plain.join("biconcave_traj.pvd").exists());
    for f in [
        "biconcave.json",
        "biconcave_trace.csv",
        "biconcave.vtk",
        "biconcave.png",
    ] {
        assert!(
            std::fs::read(out.join(f)).unwrap() == std::fs::read(plain.join(f)).unwrap(),
            "{f} differs with and without the trajectory"
        );
    }
}

/// A run stopped and resumed writes the same collection and frames as one that
/// was not: frames after the resume point are written again, each listed once.
#[test]
fn resumed_trajectory_appends_each_frame_once() {
    let dir = common::scratch_dir("readers", "resume");
    let script = common::write_script(
        &dir,
        "t.rhai",
        "const SWEEPS = 50;\n\
         let m = icosphere(2, icosphere_radius(2, 1.2));\n\
         let mc = metropolis(m, helfrich(#{ kappa: 10.0 }), #{ l_min: 1.0, l_max: 1.7, seed: 5 });\n\
         trajectory(mc, \"t\", #{ every: 10 });\n\
         mc.run(SWEEPS, 0);\n",
    );
    let (whole, part) = (dir.join("whole"), dir.join("part"));
    let ok = |r: std::process::Output| {
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr))
    };
    ok(common::run_quiet(&script, &whole, &[]));
    // Stopped at 35 with its last checkpoint at 20, as after a crash.
    ok(common::run_quiet(
        &script,
        &part,
        &["--set", "SWEEPS=35", "--checkpoint-every", "20"],
    ));
    let before: Vec<f64> = read_pvd(&part.join("t.pvd")).iter().map(|f| f.0).collect();
    assert_eq!(
        before,
        [0.0, 10.0, 20.0, 30.0],
        "the stopped run's collection is valid"
    );
    ok(common::run_quiet(
        &script,
        &part,
        // The checkpoint's run was asked for 35 sweeps: extend it to 50.
        &[
            "--resume",
            part.join("checkpoint.json").to_str().unwrap(),
            "--set",
            "SWEEPS=50",
        ],
    ));
    let frames = read_pvd(&part.join("t.pvd"));
    let times: Vec<f64> = frames.iter().map(|f| f.0).collect();
    assert_eq!(times, [0.0, 10.0, 20.0, 30.0, 40.0, 50.0]);
    assert_eq!(
        std::fs::read(part.join("t.pvd")).unwrap(),
        std::fs::read(whole.join("t.pvd")).unwrap()
    );
    for (_, file) in frames {
        assert!(
            std::fs::read(part.join(&file)).unwrap() == std::fs::read(whole.join(&file)).unwrap(),
            "{file}: the resumed frame is the uninterrupted run's"
        );
    }
}
