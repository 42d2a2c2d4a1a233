//! Script access to the analysis layer: statistics of time series, shape
//! descriptors, exact reference energies (spheroid, axisymmetric vesicles).

use super::convert::{err, lift, number, to_array, Params, SResult};
use super::handles::{McHandle, MeshHandle};
use super::Ctx;
use flippy_analysis::{axisymmetric, shape, spectrum, spheroid, stats};
use rhai::{Array, Dynamic, Engine, Map, INT};
use std::rc::Rc;

fn floats(a: &Array, what: &str) -> SResult<Vec<f64>> {
    a.iter().map(|v| number(v, what)).collect()
}

/// The Milner–Safran fit of m-averaged means (index = l) as the script's map
/// `#{kappa, sigma_bar, model}`, `model[l]` the fitted variance (0 below l = 2).
fn milner_safran_map(
    means: &Array,
    kt: f64,
    l_lo: INT,
    l_hi: INT,
    wavenumber: spectrum::Wavenumber,
) -> SResult<Map> {
    let v = floats(means, "milner_safran_fit: means")?;
    if l_lo < 2 || l_hi < l_lo + 1 {
        return err(format!(
            "milner_safran_fit: the l range must satisfy 2 <= l_lo < l_hi, got {l_lo}..{l_hi}"
        ));
    }
    let ls: Vec<usize> = (0..v.len()).collect();
    let (kappa, sigma_bar) =
        spectrum::fit_milner_safran(&ls, &v, kt, (l_lo as usize, l_hi as usize), wavenumber);
    let mut m = Map::new();
    m.insert("kappa".into(), kappa.into());
    m.insert("sigma_bar".into(), sigma_bar.into());
    let model: Array = ls
        .iter()
        .map(|&l| {
            Dynamic::from_float(if l >= 2 {
                spectrum::milner_safran_variance(l, kappa, sigma_bar, kt, wavenumber)
            } else {
                0.0
            })
        })
        .collect();
    m.insert("model".into(), model.into());
    Ok(m)
}

/// Register the analysis functions.
pub fn register(engine: &mut Engine, _ctx: &Rc<Ctx>) {
    engine.register_fn("mean", |a: Array| -> SResult<f64> {
        let x = floats(&a, "mean")?;
        if x.is_empty() {
            return err("mean of an empty array");
        }
        Ok(x.iter().sum::<f64>() / x.len() as f64)
    });
    engine.register_fn("autocorrelation_time", |a: Array| -> SResult<f64> {
        let x = floats(&a, "autocorrelation_time")?;
        Ok(stats::integrated_autocorrelation_time(&x))
    });
    engine.register_fn("block_average", |a: Array| -> SResult<Map> {
        let x = floats(&a, "block_average")?;
        if x.len() < 2 {
            return err("block_average needs at least 2 values");
        }
        let b = stats::block_average(&x);
        let mut m = Map::new();
        m.insert("mean".into(), b.mean.into());
        m.insert("std_error".into(), b.std_error.into());
        m.insert("n_blocks".into(), (b.n_blocks as INT).into());
        m.insert("block_size".into(), (b.block_size as INT).into());
        m.insert("converged".into(), b.converged.into());
        Ok(m)
    });
    engine.register_fn(
        "vesicle_modes",
        |mesh: MeshHandle, l_max: INT| -> SResult<Array> {
            if !(2..=40).contains(&l_max) {
                return err(format!("vesicle_modes: l_max must be 2..=40, got {l_max}"));
            }
            let m = mesh.read()?;
            if m.mesh().boundary() != flippy_core::mesh::Boundary::Closed {
                return err("vesicle_modes: needs a closed (vesicle) mesh");
            }
            let pts: Vec<[f64; 3]> = m
                .mesh()
                .positions()
                .iter()
                .map(|p| [p.x, p.y, p.z])
                .collect();
            // Node areas weight each node by the solid angle it covers.
            let w: Vec<f64> = m.nodes().iter().map(|g| g.area).collect();
            Ok(
                spectrum::spherical_harmonic_amplitudes(&pts, Some(&w), l_max as usize)
                    .into_iter()
                    .map(|(l, s)| Dynamic::from_float(s / (2 * l + 1) as f64))
                    .collect(),
            )
        },
    );
    engine.register_fn(
        "milner_safran_fit",
        |means: Array, kt: f64, l_lo: INT, l_hi: INT| -> SResult<Map> {
            milner_safran_map(&means, kt, l_lo, l_hi, spectrum::Wavenumber::Continuum)
        },
    );
    engine.register_fn(
        "milner_safran_fit",
        |means: Array, opts: Map| -> SResult<Map> {
            let p = Params::new(
                "milner_safran_fit",
                opts,
                &["kT", "l_lo", "l_hi", "nodes", "wavenumber"],
            )?;
            let kt = p.positive("kT", Some(1.0))?;
            let l_lo = p.opt_uint("l_lo")?.unwrap_or(2) as INT;
            let l_hi = match p.opt_uint("l_hi")? {
                Some(l) => l as INT,
                None => return err("milner_safran_fit: `l_hi` is required (the highest l fitted)"),
            };
            let wavenumber = match p.opt_str("wavenumber")?.as_deref() {
                None | Some("lattice") => match p.opt_uint("nodes")? {
                    Some(n) if n >= 12 => spectrum::Wavenumber::TriangularLattice {
                        spacing: spectrum::sphere_lattice_spacing(n as usize),
                    },
                    Some(n) => {
                        return err(format!(
                            "milner_safran_fit: `nodes` must be the mesh's node count (≥ 12), got {n}"
                        ))
                    }
                    None => {
                        return err(
                            "milner_safran_fit: the lattice wavenumber needs `nodes: mesh.nodes` \
                             (or `wavenumber: \"continuum\"`)",
                        )
                    }
                },
                Some("continuum") => spectrum::Wavenumber::Continuum,
                Some(other) => {
                    return err(format!(
                        "milner_safran_fit: `wavenumber` must be \"lattice\" or \"continuum\", got \"{other}\""
                    ))
                }
            };
            if let spectrum::Wavenumber::TriangularLattice { spacing } = wavenumber {
                // Past the first maximum of 1 − J₀ (x = 3.8317, the first zero
                // of J₁) the lattice eigenvalue falls again: the mesh no longer
                // resolves the mode.
                let x = ((l_hi * (l_hi + 1)) as f64).sqrt() * spacing;
                if x > 3.8317 {
                    return err(format!(
                        "milner_safran_fit: l_hi = {l_hi} is finer than the mesh resolves \
                         (√(l(l+1))·a/R = {x:.2} > 3.83 with a/R = {spacing:.3}); lower l_hi"
                    ));
                }
            }
            milner_safran_map(&means, kt, l_lo, l_hi, wavenumber)
        },
    );
    engine.register_fn("equilibration_index", |a: Array| -> SResult<INT> {
        let x = floats(&a, "equilibration_index")?;
        Ok(stats::equilibration_index(&x) as INT)
    });
    engine.register_fn("trace_column", |mc: &mut McHandle, name: &str| -> SResult<Array> {
        let st = mc.read()?;
        let pick = |r: &super::handles::TraceRow| -> Option<f64> {
            Some(match name {
                "sweep" => r.sweep as f64,
                "energy" => r.energy,
                "area" => r.area,
                "volume" => r.volume,
                "reduced_volume" => r.reduced_volume,
                "unit_bending_energy" => r.unit_bending_energy,
                "move_acceptance" => r.move_acceptance,
                "flip_acceptance" => r.flip_acceptance,
                _ => return None,
            })
        };
        let mut out = Array::new();
        for r in &st.trace {
            match pick(r) {
                Some(x) => out.push(Dynamic::from_float(x)),
                None => {
                    return err(format!(
                        "trace_column: unknown column `{name}`; valid: sweep, energy, area, volume, reduced_volume, unit_bending_energy, move_acceptance, flip_acceptance"
                    ))
                }
            }
        }
        Ok(out)
    });
    engine.register_fn("principal_axes", |m: &mut MeshHandle| -> SResult<Map> {
        let p = shape::principal_axes(&*m.read()?);
        let mut out = Map::new();
        out.insert(
            "centroid".into(),
            Dynamic::from_array(to_array(&[p.centroid.x, p.centroid.y, p.centroid.z])),
        );
        out.insert("moments".into(), Dynamic::from_array(to_array(&p.moments)));
        out.insert(
            "axes".into(),
            Dynamic::from_array(
                p.axes
                    .iter()
                    .map(|a| Dynamic::from_array(to_array(&[a.x, a.y, a.z])))
                    .collect(),
            ),
        );
        out.insert("asphericity".into(), p.asphericity().into());
        Ok(out)
    });
    engine.register_fn(
        "spheroid_bending_energy",
        |a: Dynamic, c: Dynamic| -> SResult<f64> {
            let (a, c) = (
                number(&a, "spheroid_bending_energy: a")?,
                number(&c, "spheroid_bending_energy: c")?,
            );
            if a <= 0.0 || c <= 0.0 {
                return err("spheroid_bending_energy: semi-axes must be > 0");
            }
            Ok(spheroid::spheroid_bending_energy(a, c))
        },
    );
    engine.register_fn(
        "axisymmetric_reference",
        |v: Dynamic, branch: &str| -> SResult<Map> {
            let v = number(&v, "axisymmetric_reference: v")?;
            let b: axisymmetric::Branch = lift(branch.parse().map_err(
                |e: axisymmetric::AxisymmetricError| format!("axisymmetric_reference: {e}"),
            ))?;
            let s = lift(
                axisymmetric::axisymmetric_reference(v, b)
                    .map_err(|e| format!("axisymmetric_reference: {e}")),
            )?;
            let mut m = Map::new();
            m.insert("v".into(), s.v.into());
            m.insert("branch".into(), branch.to_string().into());
            m.insert("reduced_energy".into(), s.reduced_energy.into());
            m.insert("area".into(), s.area.into());
            m.insert("volume".into(), s.volume.into());
            m.insert(
                "contour".into(),
                Dynamic::from_array(
                    s.contour
                        .iter()
                        .map(|p| Dynamic::from_array(to_array(p)))
                        .collect(),
                ),
            );
            Ok(m)
        },
    );
}
