//! Script functions that build and inspect meshes and nodes.

use super::convert::{err, lift, number, to_array, SResult};
use super::handles::{MeshHandle, MeshView, NodeView};
use super::Ctx;
use flippy_core::energy::{bending_energy, BendingScheme};
use flippy_core::geometry::Membrane;
use flippy_core::mesh::{self, Boundary, Vec3};
use rhai::{Array, Dynamic, Engine, FnPtr, NativeCallContext, INT};
use std::cell::RefCell;
use std::rc::Rc;

fn wrap(m: Result<mesh::Mesh, mesh::MeshError>) -> SResult<MeshHandle> {
    match m {
        Ok(m) => Ok(MeshHandle(Rc::new(RefCell::new(Membrane::new(m))))),
        Err(e) => err(e.to_string()),
    }
}

fn count(n: INT, what: &str) -> SResult<usize> {
    if n < 0 {
        return err(format!("{what} must be ≥ 0, got {n}"));
    }
    Ok(n as usize)
}

fn node_index(m: &Membrane, i: INT) -> SResult<usize> {
    if i < 0 || i as usize >= m.n_nodes() {
        return err(format!(
            "node {i} does not exist (the mesh has {} nodes: 0..{})",
            m.n_nodes(),
            m.n_nodes() as i64 - 1
        ));
    }
    Ok(i as usize)
}

/// Refuse positions with a coordinate beyond ±[`mesh::MAX_COORDINATE`],
/// naming the first such node (`what` is the function refusing them).
pub(crate) fn positions_in_range<'a>(
    what: &str,
    pos: impl IntoIterator<Item = &'a Vec3>,
) -> SResult<()> {
    for (i, p) in pos.into_iter().enumerate() {
        if let Err(m) = mesh::check_position([p.x, p.y, p.z]) {
            return err(format!("{what}: node {i}: {m}"));
        }
    }
    Ok(())
}

fn boundary_name(b: Boundary) -> &'static str {
    match b {
        Boundary::Closed => "closed",
        Boundary::Frame => "frame",
        Boundary::Periodic { .. } => "periodic",
    }
}

/// Register mesh constructors, getters and edits.
pub fn register(engine: &mut Engine, _ctx: &Rc<Ctx>) {
    engine.register_type_with_name::<MeshHandle>("Mesh");
    engine.register_type_with_name::<NodeView>("Node");
    engine.register_type_with_name::<MeshView>("MeshView");

    engine.register_fn("icosphere", |n: INT, r: Dynamic| -> SResult<MeshHandle> {
        let r = number(&r, "icosphere: radius")?;
        wrap(mesh::icosphere(count(n, "icosphere: n_triang")?, r))
    });
    engine.register_fn(
        "icosphere_radius",
        |n: INT, l_min: Dynamic| -> SResult<f64> {
            let l = number(&l_min, "icosphere_radius: l_min")?;
            if l <= 0.0 {
                return err(format!("icosphere_radius: l_min must be > 0, got {l}"));
            }
            Ok(mesh::icosphere_radius_for_bond(
                count(n, "icosphere_radius: n_triang")?,
                l,
            ))
        },
    );
    engine.register_fn(
        "planar_patch",
        |nx: INT, ny: INT, a: Dynamic| -> SResult<MeshHandle> {
            let a = number(&a, "planar_patch: spacing")?;
            wrap(mesh::planar_patch(count(nx, "nx")?, count(ny, "ny")?, a))
        },
    );
    engine.register_fn(
        "periodic_patch",
        |nx: INT, ny: INT, a: Dynamic| -> SResult<MeshHandle> {
            let a = number(&a, "periodic_patch: spacing")?;
            wrap(mesh::periodic_patch(count(nx, "nx")?, count(ny, "ny")?, a))
        },
    );

    // Global quantities, on the script's mesh and on the view an energy function gets.
    macro_rules! globals {
        ($t:ty, $get:expr) => {
            engine.register_get("nodes", |m: &mut $t| {
                $get(m, |m: &Membrane| m.n_nodes() as INT)
            });
            engine.register_get("area", |m: &mut $t| $get(m, |m: &Membrane| m.area()));
            engine.register_get("volume", |m: &mut $t| $get(m, |m: &Membrane| m.volume()));
            engine.register_get("unit_bending_energy", |m: &mut $t| {
                $get(m, |m: &Membrane| m.unit_bending_energy())
            });
            engine.register_get("helfrich_sum", |m: &mut $t| {
                $get(m, |m: &Membrane| m.totals().helfrich)
            });
            engine.register_get("reduced_volume", |m: &mut $t| {
                $get(m, |m: &Membrane| m.reduced_volume())
            });
            engine.register_get("integrated_mean_curvature", |m: &mut $t| -> SResult<f64> {
                $get(m, mean_curvature_of)?
            });
            engine.register_get("delta_a", |m: &mut $t| -> SResult<f64> {
                $get(m, |m: &Membrane| -> SResult<f64> {
                    Ok(flippy_core::energy::reduced_area_difference(
                        mean_curvature_of(m)?,
                        m.area(),
                    ))
                })?
            });
            engine.register_get("edges", |m: &mut $t| {
                $get(m, |m: &Membrane| m.mesh().n_edges() as INT)
            });
            engine.register_get("triangles", |m: &mut $t| {
                $get(m, |m: &Membrane| m.mesh().n_triangles() as INT)
            });
            engine.register_fn("node", |m: &mut $t, i: INT| -> SResult<NodeView> {
                $get(m, |m: &Membrane| -> SResult<NodeView> {
                    Ok(NodeView::of(m, node_index(m, i)?))
                })?
            });
        };
    }
    /// M = ½ Σ l_e θ_e from scratch (every ring closed).
    fn mean_curvature_of(m: &Membrane) -> SResult<f64> {
        if !flippy_core::geometry::mean_curvature::supports(m.mesh()) {
            return err(
                "integrated_mean_curvature: a framed patch's rim edges have one \
                        triangle, so M is not defined; use a closed mesh or a periodic patch",
            );
        }
        Ok(flippy_core::geometry::mean_curvature::integrated_mean_curvature(m.mesh()))
    }
    // Both return a Result: the script's mesh can be in use by an updater
    // (see `MeshHandle::read`); a view never is.
    fn on_handle<R>(h: &mut MeshHandle, f: impl FnOnce(&Membrane) -> R) -> SResult<R> {
        Ok(f(&*h.read()?))
    }
    fn on_view<R>(h: &mut MeshView, f: impl FnOnce(&Membrane) -> R) -> SResult<R> {
        h.with(f).map_or_else(
            || {
                err("this `mesh` was an energy function's argument and is valid only during that call; \
                     read what you need there and return or store numbers"
                    .to_string())
            },
            Ok,
        )
    }
    globals!(MeshHandle, on_handle);
    globals!(MeshView, on_view);

    engine.register_get("boundary", |m: &mut MeshHandle| -> SResult<String> {
        Ok(boundary_name(m.read()?.mesh().boundary()).to_string())
    });
    engine.register_fn(
        "bending_energy",
        |m: &mut MeshHandle, scheme: &str| -> SResult<f64> {
            let scheme = BendingScheme::parse(scheme).map_err(|e| format!("bending_energy: {e}"));
            Ok(bending_energy(&*m.read()?, lift(scheme)?))
        },
    );
    engine.register_fn("bond_range", |m: &mut MeshHandle| -> SResult<Array> {
        let (lo, hi) = m.read()?.mesh().bond_length_range();
        Ok(to_array(&[lo, hi]))
    });
    engine.register_fn("validate", |m: &mut MeshHandle| -> SResult<bool> {
        match m.read()?.mesh().validate() {
            Ok(()) => Ok(true),
            Err(e) => err(format!("invalid mesh: {e}")),
        }
    });
    engine.register_fn("self_intersections", |m: &mut MeshHandle| -> SResult<INT> {
        let found = flippy_analysis::intersect::self_intersections(m.read()?.mesh());
        Ok(lift(found)?.count() as INT)
    });
    engine.register_fn(
        "euler_characteristic",
        |m: &mut MeshHandle| -> SResult<INT> { Ok(m.read()?.mesh().euler_characteristic()) },
    );
    engine.register_fn(
        "scale",
        |m: &mut MeshHandle, x: Dynamic, y: Dynamic, z: Dynamic| -> SResult<()> {
            let s = Vec3::new(
                number(&x, "scale: x")?,
                number(&y, "scale: y")?,
                number(&z, "scale: z")?,
            );
            if s.iter().any(|c| *c <= 0.0) {
                return err("scale: factors must be > 0");
            }
            let mut mb = m.write()?;
            let scaled: Vec<Vec3> = mb
                .mesh()
                .positions()
                .iter()
                .map(|p| p.component_mul(&s))
                .collect();
            positions_in_range("scale", &scaled)?;
            mb.scale(s);
            Ok(())
        },
    );
    engine.register_fn("scale", |m: &mut MeshHandle, s: Dynamic| -> SResult<()> {
        let s = number(&s, "scale: factor")?;
        if s <= 0.0 {
            return err("scale: factor must be > 0");
        }
        let mut mb = m.write()?;
        let scaled: Vec<Vec3> = mb.mesh().positions().iter().map(|p| p * s).collect();
        positions_in_range("scale", &scaled)?;
        mb.scale(Vec3::new(s, s, s));
        Ok(())
    });
    engine.register_fn(
        "translate",
        |m: &mut MeshHandle, x: Dynamic, y: Dynamic, z: Dynamic| -> SResult<()> {
            let d = Vec3::new(
                number(&x, "translate: x")?,
                number(&y, "translate: y")?,
                number(&z, "translate: z")?,
            );
            let mut mb = m.write()?;
            let pos: Vec<Vec3> = mb.mesh().positions().iter().map(|p| p + d).collect();
            positions_in_range("translate", &pos)?;
            mb.set_positions(pos);
            Ok(())
        },
    );
    engine.register_fn("copy", |m: &mut MeshHandle| -> SResult<MeshHandle> {
        Ok(MeshHandle(Rc::new(RefCell::new(m.read()?.clone()))))
    });
    engine.register_fn("recompute", |m: &mut MeshHandle| -> SResult<()> {
        m.write()?.recompute_all();
        Ok(())
    });
    engine.register_fn("positions", |m: &mut MeshHandle| -> SResult<Array> {
        Ok(m.read()?
            .mesh()
            .positions()
            .iter()
            .map(|p| Dynamic::from_array(to_array(&[p.x, p.y, p.z])))
            .collect())
    });
    engine.register_fn(
        "set_position",
        |m: &mut MeshHandle, i: INT, p: Array| -> SResult<()> {
            let mut mb = m.write()?;
            let i = node_index(&mb, i)?;
            let v = super::convert::vec3(&Dynamic::from_array(p), "set_position: position")?;
            if let Err(m) = mesh::check_position(v) {
                return err(format!("set_position: node {i}: {m}"));
            }
            mb.set_position(i, Vec3::from(v));
            Ok(())
        },
    );

    // Spontaneous curvature.
    engine.register_fn(
        "set_c0",
        |m: &mut MeshHandle, i: INT, c0: Dynamic| -> SResult<()> {
            let c = number(&c0, "set_c0: c0")?;
            let mut mb = m.write()?;
            let i = node_index(&mb, i)?;
            mb.set_c0(i, c);
            Ok(())
        },
    );
    engine.register_fn(
        "set_c0_all",
        |m: &mut MeshHandle, c0: Dynamic| -> SResult<()> {
            let c = number(&c0, "set_c0_all: c0")?;
            let mut mb = m.write()?;
            for i in 0..mb.n_nodes() {
                mb.set_c0(i, c);
            }
            Ok(())
        },
    );
    engine.register_fn(
        "set_c0_where",
        |ctx: NativeCallContext, m: &mut MeshHandle, pred: FnPtr, c0: Dynamic| -> SResult<INT> {
            let c = number(&c0, "set_c0_where: c0")?;
            let n = m.read()?.n_nodes();
            let mut count = 0;
            for i in 0..n {
                let view = NodeView::of(&*m.read()?, i);
                let hit: bool = pred.call_within_context(&ctx, (view,))?;
                if hit {
                    m.write()?.set_c0(i, c);
                    count += 1;
                }
            }
            Ok(count)
        },
    );
    engine.register_fn(
        "set_c0_fn",
        |ctx: NativeCallContext, m: &mut MeshHandle, f: FnPtr| -> SResult<()> {
            let n = m.read()?.n_nodes();
            for i in 0..n {
                let view = NodeView::of(&*m.read()?, i);
                let v: Dynamic = f.call_within_context(&ctx, (view,))?;
                let c = number(&v, "set_c0_fn: returned c0")?;
                m.write()?.set_c0(i, c);
            }
            Ok(())
        },
    );
    engine.register_fn(
        "nodes_where",
        |ctx: NativeCallContext, m: &mut MeshHandle, pred: FnPtr| -> SResult<Array> {
            let n = m.read()?.n_nodes();
            let mut out = Array::new();
            for i in 0..n {
                let view = NodeView::of(&*m.read()?, i);
                if pred.call_within_context::<bool>(&ctx, (view,))? {
                    out.push(Dynamic::from_int(i as INT));
                }
            }
            Ok(out)
        },
    );

    // Node views.
    engine.register_get("id", |n: &mut NodeView| n.id);
    engine.register_get("pos", |n: &mut NodeView| to_array(&n.pos));
    engine.register_get("x", |n: &mut NodeView| n.pos[0]);
    engine.register_get("y", |n: &mut NodeView| n.pos[1]);
    engine.register_get("z", |n: &mut NodeView| n.pos[2]);
    engine.register_get("area", |n: &mut NodeView| n.area);
    engine.register_get("volume", |n: &mut NodeView| n.volume);
    engine.register_get("curvature", |n: &mut NodeView| to_array(&n.curvature));
    engine.register_get("normal", |n: &mut NodeView| to_array(&n.normal));
    engine.register_get("mean_curvature", |n: &mut NodeView| n.mean_curvature);
    engine.register_get("unit_bending_energy", |n: &mut NodeView| {
        n.unit_bending_energy
    });
    engine.register_get("energy", |n: &mut NodeView| n.energy);
    engine.register_get("c0", |n: &mut NodeView| n.c0);
    engine.register_get("valence", |n: &mut NodeView| n.neighbours.len() as INT);
    engine.register_get("frame", |n: &mut NodeView| n.frame);
    engine.register_get("neighbours", |n: &mut NodeView| -> Array {
        n.neighbours
            .iter()
            .map(|&j| Dynamic::from_int(j as INT))
            .collect()
    });
    engine.register_fn("to_string", |n: &mut NodeView| {
        format!(
            "Node {} at ({:.4}, {:.4}, {:.4}): area {:.4}, H {:.4}, valence {}",
            n.id,
            n.pos[0],
            n.pos[1],
            n.pos[2],
            n.area,
            n.mean_curvature,
            n.neighbours.len()
        )
    });
    engine.register_fn("to_string", |m: &mut MeshHandle| -> SResult<String> {
        let m = m.read()?;
        Ok(format!(
            "Mesh ({}): {} nodes, area {:.4}, volume {:.4}, reduced volume {:.4}, unit bending energy {:.4}",
            boundary_name(m.mesh().boundary()),
            m.n_nodes(),
            m.area(),
            m.volume(),
            m.reduced_volume(),
            m.unit_bending_energy()
        ))
    });
    engine.register_fn("to_debug", |m: &mut MeshHandle| -> SResult<String> {
        Ok(format!("Mesh({} nodes)", m.read()?.n_nodes()))
    });
}
