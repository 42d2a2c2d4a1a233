//! Script functions that write and read files: eggs, legacy VTK / PLY / OBJ meshes
//! (`.vtu` and `.pvd` time series are in `api_vtu`),
//! CSV traces, and pictures (shaded render, cross-section, trace plot).
//! Relative output paths are written under the run's output directory.

use super::convert::{err, lift, number, type_name, Params, SResult};
use super::handles::{McHandle, MeshHandle};
use super::Ctx;
use flippy_core::geometry::Membrane;
use flippy_core::mesh::{rings_from_triangles, Boundary, Mesh, Vec3};
use flippy_io::{atomic::write_atomic, checkpoint, csv::CsvTrace, obj, ply, repair, vtk};
use flippy_plot::render;
use rhai::{Engine, Map};
use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;

/// Positions and triangles as plain arrays.
pub fn plain(m: &Membrane) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let pos = m
        .mesh()
        .positions()
        .iter()
        .map(|p| [p.x, p.y, p.z])
        .collect();
    (pos, m.mesh().triangles())
}

fn write(path: &Path, bytes: &[u8]) -> SResult<()> {
    write_atomic(path, bytes).or_else(|e| err(format!("cannot write {}: {e}", path.display())))
}

/// Write a VTK legacy file with the per-node fields.
pub fn save_vtk(m: &Membrane, path: &Path) -> Result<(), String> {
    let (pos, tris) = plain(m);
    let f = super::api_vtu::NodeFields::of(m);
    let text =
        vtk::vtk_string(&pos, &tris, &f.scalars(), &f.vectors()).map_err(|e| e.to_string())?;
    write_atomic(path, text.as_bytes()).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Render a shaded PNG of the membrane, coloured by mean curvature.
pub fn render_png(
    m: &Membrane,
    path: &Path,
    view: render::View,
    title: Option<String>,
    color: bool,
    spheres: &[([f64; 3], f64)],
    values: Option<Vec<f64>>,
) -> Result<(), String> {
    let (mut pos, mut tris) = plain(m);
    let custom_values = values.is_some();
    let mut color_by: Vec<f64> = values.unwrap_or_else(|| {
        (0..m.n_nodes())
            .map(|i| 0.5 * m.node(i).mean_curvature2())
            .collect()
    });
    // Particles as grey spheres (NaN colour) drawn with the membrane.
    for &(c, r) in spheres {
        let s = flippy_core::mesh::icosphere(6, r).map_err(|e| e.to_string())?;
        let base = pos.len() as u32;
        pos.extend(
            s.positions()
                .iter()
                .map(|p| [p.x + c[0], p.y + c[1], p.z + c[2]]),
        );
        tris.extend(
            s.triangles()
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
        color_by.resize(pos.len(), f64::NAN);
    }
    let opts = render::RenderOptions {
        view,
        title,
        color_by: if color { Some(color_by) } else { None },
        // The colour bar names what it shows: the default colouring is the
        // discrete mean curvature H = ½ K·n̂, in inverse lengths.
        color_label: Some(if custom_values {
            "value (from the script)".into()
        } else {
            "mean curvature H [1/length]".into()
        }),
        ..render::RenderOptions::default()
    };
    let png = render::render_mesh_png(&pos, &tris, &opts)?;
    write_atomic(path, &png).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Write the trace of an updater as CSV.
pub fn trace_csv(mc: &McHandle) -> Result<String, String> {
    let st =
        mc.0.try_borrow()
            .map_err(|_| "cannot read the trace while the updater is running".to_string())?;
    let mut t = CsvTrace::new([
        "sweep",
        "energy",
        "area",
        "volume",
        "reduced_volume",
        "unit_bending_energy",
        "move_acceptance",
        "flip_acceptance",
    ])
    .map_err(|e| e.to_string())?;
    for r in &st.trace {
        t.push(&[
            r.sweep as f64,
            r.energy,
            r.area,
            r.volume,
            r.reduced_volume,
            r.unit_bending_energy,
            r.move_acceptance,
            r.flip_acceptance,
        ])
        .map_err(|e| e.to_string())?;
    }
    Ok(t.to_string())
}

/// Plot an updater's trace (energy, reduced volume, acceptance) as SVG or PNG.
pub fn plot_trace(mc: &McHandle, path: &Path, title: &str) -> Result<(), String> {
    let st =
        mc.0.try_borrow()
            .map_err(|_| "cannot plot the trace while the updater is running".to_string())?;
    if st.trace.is_empty() {
        return Err(
            "plot_trace: the trace is empty (use mc.run(total, every, ...) or mc.record())".into(),
        );
    }
    let x: Vec<f64> = st.trace.iter().map(|r| r.sweep as f64).collect();
    let e: Vec<f64> = st.trace.iter().map(|r| r.energy).collect();
    let v: Vec<f64> = st.trace.iter().map(|r| r.reduced_volume).collect();
    let ma: Vec<f64> = st.trace.iter().map(|r| r.move_acceptance).collect();
    let series: Vec<(&str, &[f64])> = vec![
        ("energy [kT]", &e),
        ("reduced volume", &v),
        ("move acceptance", &ma),
    ];
    write_plot(
        path,
        &x,
        &series,
        "sweep",
        title,
        render::PlotLayout::Panels,
    )
}

/// Write panels of `series` against `x` as PNG (by extension) or SVG, atomically.
fn write_plot(
    path: &Path,
    x: &[f64],
    series: &[(&str, &[f64])],
    x_label: &str,
    title: &str,
    layout: render::PlotLayout,
) -> Result<(), String> {
    let plot = render::TracePlot {
        x,
        series,
        x_label,
        title,
        layout,
    };
    let is_png = path.extension().map(|e| e == "png").unwrap_or(false);
    let bytes = if is_png {
        plot.png(900, 700)?
    } else {
        plot.svg()?.into_bytes()
    };
    write_atomic(path, &bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Plot named series against `x` (one panel each, or all on shared axes) as
/// SVG or PNG, by extension.
pub fn plot_series(
    path: &Path,
    x_label: &str,
    x: &[f64],
    series: &[(String, Vec<f64>)],
    title: &str,
    layout: render::PlotLayout,
) -> Result<(), String> {
    if series.is_empty() {
        return Err("plot_series: no series to plot".into());
    }
    for (name, ys) in series {
        if ys.len() != x.len() {
            return Err(format!(
                "plot_series: series `{name}` has {} values but x has {}",
                ys.len(),
                x.len()
            ));
        }
    }
    let refs: Vec<(&str, &[f64])> = series
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    write_plot(path, x, &refs, x_label, title, layout)
}

/// Numbers of a script array, naming the array in errors.
fn numbers(a: &rhai::Array, what: &str) -> SResult<Vec<f64>> {
    a.iter()
        .enumerate()
        .map(|(i, v)| number(v, &format!("{what}[{i}]")))
        .collect()
}

/// A membrane from a triangle soup read from PLY or OBJ.
fn membrane_from_triangles(
    pos: Vec<[f64; 3]>,
    tris: Vec<[u32; 3]>,
    what: &str,
) -> SResult<MeshHandle> {
    let (rings, open) = match rings_from_triangles(pos.len(), &tris) {
        Ok(r) => r,
        Err(e) => return err(format!("{what}: not an oriented manifold: {e}")),
    };
    let boundary = if open.iter().any(|&o| o) {
        Boundary::Frame
    } else {
        Boundary::Closed
    };
    let pos: Vec<Vec3> = pos.into_iter().map(Vec3::from).collect();
    match Mesh::from_rings(pos, rings, open, boundary) {
        Ok(m) => Ok(MeshHandle(Rc::new(RefCell::new(Membrane::new(m))))),
        Err(e) => err(format!("{what}: invalid mesh: {e}")),
    }
}

/// A mesh file's text. Bytes that are not UTF-8 become U+FFFD instead of
/// failing the read, so that stray bytes in an OBJ are reported by line,
/// instead of a bare "stream did not contain valid UTF-8".
fn read_mesh_text(file: &Path, path: &str) -> SResult<String> {
    let bytes = std::fs::read(file).or_else(|e| err(format!("cannot read {path}: {e}")))?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// Register the file functions.
pub fn register(engine: &mut Engine, ctx: &Rc<Ctx>) {
    let c = ctx.clone();
    engine.register_fn(
        "save_egg",
        move |m: MeshHandle, path: &str| -> SResult<()> {
            lift(checkpoint::save_egg(
                &*m.read()?,
                &c.write_path("save_egg", path)?,
            ))
        },
    );
    let c = ctx.clone();
    engine.register_fn("load_egg", move |path: &str| -> SResult<MeshHandle> {
        let file = c.read_path("load_egg", path)?;
        let m = lift(checkpoint::load_egg(&file).map_err(|e| repair::with_hint(&e.to_string())))?;
        Ok(MeshHandle(Rc::new(RefCell::new(m))))
    });
    // `load_egg(path, #{ repair: true })`: order and orient the rings first.
    let c = ctx.clone();
    engine.register_fn(
        "load_egg",
        move |path: &str, options: Map| -> SResult<MeshHandle> {
            let p = Params::new("load_egg", options, &["repair"])?;
            let file = c.read_path("load_egg", path)?;
            if !p.bool_or("repair", false)? {
                let m = lift(
                    checkpoint::load_egg(&file).map_err(|e| repair::with_hint(&e.to_string())),
                )?;
                return Ok(MeshHandle(Rc::new(RefCell::new(m))));
            }
            let (m, report) = lift(repair::load_egg_repaired(&file))?;
            if report != Default::default() && !c.opts.quiet {
                c.notice(format!("load_egg: {path}: {}", repair::describe(&report)));
            }
            Ok(MeshHandle(Rc::new(RefCell::new(m))))
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "save_vtk",
        move |m: MeshHandle, path: &str| -> SResult<()> {
            lift(save_vtk(&*m.read()?, &c.write_path("save_vtk", path)?))
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "save_ply",
        move |m: MeshHandle, path: &str| -> SResult<()> {
            let (pos, tris) = plain(&*m.read()?);
            let text = lift(ply::ply_string(&pos, &tris).map_err(|e| e.to_string()))?;
            write(&c.write_path("save_ply", path)?, text.as_bytes())
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "save_obj",
        move |m: MeshHandle, path: &str| -> SResult<()> {
            let (pos, tris) = plain(&*m.read()?);
            let text = lift(obj::obj_string(&pos, &tris).map_err(|e| e.to_string()))?;
            write(&c.write_path("save_obj", path)?, text.as_bytes())
        },
    );
    let c = ctx.clone();
    engine.register_fn("load_ply", move |path: &str| -> SResult<MeshHandle> {
        // Bytes, not text: a PLY may be binary after its header.
        let file = c.read_path("load_ply", path)?;
        let bytes = std::fs::read(&file).or_else(|e| err(format!("cannot read {path}: {e}")))?;
        let (pos, tris) = lift(ply::parse_ply_bytes(&bytes).map_err(|e| format!("{path}: {e}")))?;
        membrane_from_triangles(pos, tris, path)
    });
    let c = ctx.clone();
    engine.register_fn("load_obj", move |path: &str| -> SResult<MeshHandle> {
        let text = read_mesh_text(&c.read_path("load_obj", path)?, path)?;
        let (pos, tris) = lift(obj::parse_obj(&text).map_err(|e| format!("{path}: {e}")))?;
        membrane_from_triangles(pos, tris, path)
    });
    let c = ctx.clone();
    engine.register_fn(
        "render_png",
        move |m: MeshHandle, path: &str| -> SResult<()> {
            lift(render_png(
                &*m.read()?,
                &c.write_path("render_png", path)?,
                render::View::default(),
                None,
                true,
                &[],
                None,
            ))
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "render_png",
        move |m: MeshHandle, path: &str, opts: Map| -> SResult<()> {
            let p = Params::new(
                "render_png",
                opts,
                &["view", "title", "color", "particles", "values"],
            )?;
            let n = m.read()?.n_nodes();
            let values = match p.get("values") {
                None => None,
                Some(v) => {
                    let arr = v.clone().into_array().or_else(|_| {
                        err(format!(
                            "render_png: `values` must be an array of numbers, got {}",
                            type_name(v)
                        ))
                    })?;
                    if arr.len() != n {
                        return err(format!(
                            "render_png: `values` has {} entries but the mesh has {n} nodes",
                            arr.len()
                        ));
                    }
                    Some(
                        arr.iter()
                            .map(|x| super::convert::number(x, "render_png: `values`"))
                            .collect::<SResult<Vec<f64>>>()?,
                    )
                }
            };
            let spheres: Vec<([f64; 3], f64)> = match p.get("particles") {
                None => Vec::new(),
                Some(v) => match v.clone().try_cast::<McHandle>() {
                    Some(mc) => mc
                        .read()?
                        .updater
                        .energy
                        .particles
                        .iter()
                        .map(|q| (q.center, q.radius))
                        .collect(),
                    None => {
                        return err(format!(
                            "render_png: `particles` must be an updater (its particles are drawn), got {}",
                            type_name(v)
                        ))
                    }
                },
            };
            let view = match p.opt_str("view")?.as_deref() {
                // Views relative to the shape: "side" looks along an axis of the
                // largest extent, so a disc is seen edge-on; "top" along the smallest.
                Some("side") => {
                    let a = flippy_analysis::shape::principal_axes(&*m.read()?).axes[1];
                    render::View::Direction([a.x, a.y, a.z])
                }
                Some("top") => {
                    let a = flippy_analysis::shape::principal_axes(&*m.read()?).axes[0];
                    render::View::Direction([a.x, a.y, a.z])
                }
                Some(v) => lift(
                    render::parse_view(v)
                        .map_err(|e| format!("render_png: {e} (or \"side\", \"top\")")),
                )?,
                None => render::View::default(),
            };
            lift(render_png(
                &*m.read()?,
                &c.write_path("render_png", path)?,
                view,
                p.opt_str("title")?,
                p.bool_or("color", true)?,
                &spheres,
                values,
            ))
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "cross_section",
        move |m: MeshHandle, path: &str, opts: Map| -> SResult<()> {
            let p = Params::new("cross_section", opts, &["normal", "offset", "title"])?;
            // Default plane: through the centroid, containing the shape's axis of
            // smallest extent (a discocyte's symmetry axis), so the cut shows its profile.
            let axes = flippy_analysis::shape::principal_axes(&*m.read()?);
            let normal = match p.get("normal") {
                Some(v) => super::convert::vec3(v, "cross_section: `normal`")?,
                None => axes.axes[1].into(),
            };
            let nv = Vec3::from(normal);
            let offset = match p.opt_f64("offset")? {
                Some(o) => o,
                None if nv.norm() > 0.0 => nv.normalize().dot(&axes.centroid),
                None => 0.0,
            };
            let title = p
                .opt_str("title")?
                .unwrap_or_else(|| "cross-section".into());
            let (pos, tris) = plain(&*m.read()?);
            let out = c.write_path("cross_section", path)?;
            let bytes = if out.extension().map(|x| x == "png").unwrap_or(false) {
                lift(render::cross_section_png(
                    &pos, &tris, normal, offset, &title, 800, 800,
                ))?
            } else {
                lift(render::cross_section_svg(
                    &pos, &tris, normal, offset, &title,
                ))?
                .into_bytes()
            };
            write(&out, &bytes)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "save_trace",
        move |mc: McHandle, path: &str| -> SResult<()> {
            let text = lift(trace_csv(&mc))?;
            write(&c.write_path("save_trace", path)?, text.as_bytes())
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "save_csv",
        move |path: &str, header: rhai::Array, rows: rhai::Array| -> SResult<()> {
            let names: Vec<String> = header
                .iter()
                .map(|h| {
                    h.clone().into_string().or_else(|_| {
                        err(format!(
                            "save_csv: column names must be strings, got {}",
                            type_name(h)
                        ))
                    })
                })
                .collect::<SResult<_>>()?;
            let mut t = lift(CsvTrace::new(&names).map_err(|e| format!("save_csv: {e}")))?;
            for (k, row) in rows.into_iter().enumerate() {
                let row = row.clone().into_array().or_else(|_| {
                    err(format!(
                        "save_csv: row {k} must be an array, got {}",
                        type_name(&row)
                    ))
                })?;
                let vals = row
                    .iter()
                    .map(|v| super::convert::number(v, &format!("save_csv: row {k}")))
                    .collect::<SResult<Vec<f64>>>()?;
                lift(t.push(&vals).map_err(|e| format!("save_csv: row {k}: {e}")))?;
            }
            write(&c.write_path("save_csv", path)?, t.to_string().as_bytes())
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "plot_trace",
        move |mc: McHandle, path: &str| -> SResult<()> {
            lift(plot_trace(
                &mc,
                &c.write_path("plot_trace", path)?,
                "energy trace",
            ))
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "plot_trace",
        move |mc: McHandle, path: &str, title: &str| -> SResult<()> {
            lift(plot_trace(&mc, &c.write_path("plot_trace", path)?, title))
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "plot_series",
        move |path: &str, opts: rhai::Map| -> SResult<()> {
            let p = Params::new(
                "plot_series",
                opts,
                &["x", "x_label", "series", "title", "layout"],
            )?;
            let x = match p.get("x").and_then(|v| v.clone().try_cast::<rhai::Array>()) {
                Some(a) => numbers(&a, "plot_series: x")?,
                None => return err("plot_series: `x` must be an array of numbers"),
            };
            let series = match p
                .get("series")
                .and_then(|v| v.clone().try_cast::<rhai::Map>())
            {
                Some(m) => {
                    let mut out = Vec::new();
                    for (name, v) in m {
                        let what = format!("plot_series: series `{name}`");
                        match v.try_cast::<rhai::Array>() {
                            Some(a) => out.push((name.to_string(), numbers(&a, &what)?)),
                            None => return err(format!("{what} must be an array of numbers")),
                        }
                    }
                    out
                }
                None => return err("plot_series: `series` must be a map of name: [numbers]"),
            };
            let x_label = p.opt_str("x_label")?.unwrap_or_else(|| "x".into());
            let title = p.opt_str("title")?.unwrap_or_default();
            let layout = match p.opt_str("layout")?.as_deref() {
                None | Some("panels") => render::PlotLayout::Panels,
                Some("shared") => render::PlotLayout::Shared,
                Some(other) => {
                    return err(format!(
                        "plot_series: `layout` must be \"panels\" or \"shared\", got \"{other}\""
                    ))
                }
            };
            lift(plot_series(
                &c.write_path("plot_series", path)?,
                &x_label,
                &x,
                &series,
                &title,
                layout,
            ))
        },
    );
    let c = ctx.clone();
    engine.register_fn("out_dir", move || {
        c.opts.out_dir.to_string_lossy().to_string()
    });
}
