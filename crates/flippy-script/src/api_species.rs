//! Script functions for lipid species: the `species(…)` energy term, the
//! assignment of species to nodes (by node list, predicate or at random with
//! a fixed composition), and their analysis (unlike bonds, domains, the
//! boundary length).

use super::convert::{err, lift, node_list, number, Params, SResult};
use super::handles::{EnergySpec, MeshHandle, MeshView, NodeView};
use super::Ctx;
use flippy_core::energy::{Energy, Species};
use flippy_core::geometry::species::{boundary_length, domains, unlike_bonds};
use flippy_core::geometry::Membrane;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rhai::{Array, Dynamic, Engine, FnPtr, Map, NativeCallContext, INT};
use std::rc::Rc;

/// A list of numbers (one per species).
fn numbers(v: &Dynamic, what: &str) -> SResult<Vec<f64>> {
    let Ok(a) = v.clone().into_array() else {
        return err(format!(
            "{what} must be an array of numbers, one per species"
        ));
    };
    a.iter().map(|x| number(x, what)).collect()
}

/// A species id in 0 … 254.
fn species_id(s: INT, what: &str) -> SResult<u8> {
    if (0..255).contains(&s) {
        Ok(s as u8)
    } else {
        err(format!("{what}: species must be 0 … 254, got {s}"))
    }
}

/// Node counts per species for `n` nodes from `counts` (summing to n) or
/// `fractions` (rounded, the last species taking the rest).
fn composition(p: &Params, n: usize) -> SResult<Vec<usize>> {
    match (p.get("counts"), p.get("fractions")) {
        (Some(c), None) => {
            let c = numbers(c, "set_species_random: `counts`")?;
            if c.iter().any(|&x| x < 0.0 || x.fract() != 0.0) {
                return err("set_species_random: `counts` must be whole numbers ≥ 0");
            }
            let c: Vec<usize> = c.iter().map(|&x| x as usize).collect();
            if c.iter().sum::<usize>() != n {
                return err(format!(
                    "set_species_random: `counts` sum to {}, but the mesh has {n} nodes",
                    c.iter().sum::<usize>()
                ));
            }
            Ok(c)
        }
        (None, Some(f)) => {
            let f = numbers(f, "set_species_random: `fractions`")?;
            let total: f64 = f.iter().sum();
            if f.iter().any(|&x| x < 0.0) || (total - 1.0).abs() > 1e-9 {
                return err(format!(
                    "set_species_random: `fractions` must be ≥ 0 and sum to 1, got sum {total}"
                ));
            }
            let mut c: Vec<usize> = f.iter().map(|&x| (x * n as f64).round() as usize).collect();
            let head: usize = c[..c.len() - 1].iter().sum();
            if head > n {
                return err(
                    "set_species_random: `fractions` round to more nodes than the mesh has",
                );
            }
            let last = c.len() - 1;
            c[last] = n - head;
            Ok(c)
        }
        (Some(_), Some(_)) => err("set_species_random: give `counts` or `fractions`, not both"),
        (None, None) => err("set_species_random: missing `counts` (or `fractions`)"),
    }
}

/// Register the species functions.
pub fn register(engine: &mut Engine, ctx: &Rc<Ctx>) {
    engine.register_fn("species", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new("species", m, &["count", "kappa", "c0", "kappa_g", "j"])?;
        let list = |k: &str| -> SResult<Option<Vec<f64>>> {
            p.get(k)
                .map(|v| numbers(v, &format!("species: `{k}`")))
                .transpose()
        };
        let (kappa, c0, kappa_g) = (list("kappa")?, list("c0")?, list("kappa_g")?);
        let count = match p.opt_uint("count")? {
            Some(c) => c as usize,
            None => match [&kappa, &c0, &kappa_g].iter().find_map(|v| v.as_ref()) {
                Some(v) => v.len(),
                None => {
                    return err("species: give `count` or at least one per-species list \
                                (`kappa`, `c0`, `kappa_g`)")
                }
            },
        };
        let s = Species {
            count,
            kappa,
            c0,
            kappa_g,
            j: p.f64_or("j", 0.0)?,
        };
        lift(s.validate())?;
        Ok(EnergySpec {
            native: Energy {
                species: Some(s),
                ..Energy::default()
            },
            user: None,
        })
    });

    engine.register_fn(
        "set_species",
        |m: &mut MeshHandle, nodes: Dynamic, s: INT| -> SResult<()> {
            let s = species_id(s, "set_species")?;
            let mut mb = m.write()?;
            let nodes = node_list(&nodes, "set_species: nodes", mb.n_nodes())?;
            for i in nodes {
                mb.set_species(i as usize, s);
            }
            Ok(())
        },
    );
    engine.register_fn(
        "set_species_all",
        |m: &mut MeshHandle, s: INT| -> SResult<()> {
            let s = species_id(s, "set_species_all")?;
            let mut mb = m.write()?;
            let n = mb.n_nodes();
            lift(mb.set_species_all(vec![s; n]))
        },
    );
    engine.register_fn(
        "set_species_where",
        |ctx: NativeCallContext, m: &mut MeshHandle, pred: FnPtr, s: INT| -> SResult<INT> {
            let s = species_id(s, "set_species_where")?;
            let n = m.read()?.n_nodes();
            let mut count = 0;
            for i in 0..n {
                let view = NodeView::of(&*m.read()?, i);
                if pred.call_within_context::<bool>(&ctx, (view,))? {
                    m.write()?.set_species(i, s);
                    count += 1;
                }
            }
            Ok(count)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "set_species_random",
        move |m: &mut MeshHandle, opts: Map| -> SResult<()> {
            let p = Params::new("set_species_random", opts, &["counts", "fractions", "seed"])?;
            let mut mb = m.write()?;
            let n = mb.n_nodes();
            let counts = composition(&p, n)?;
            if counts.len() > 255 {
                return err("set_species_random: at most 255 species");
            }
            // The run's --seed, as for metropolis, else the `seed` key.
            let seed = c.opts.seed.unwrap_or(p.opt_uint("seed")?.unwrap_or(1));
            let mut s: Vec<u8> = counts
                .iter()
                .enumerate()
                .flat_map(|(k, &c)| std::iter::repeat_n(k as u8, c))
                .collect();
            s.shuffle(&mut Xoshiro256PlusPlus::seed_from_u64(seed));
            lift(mb.set_species_all(s))
        },
    );
    engine.register_get("species", |n: &mut NodeView| n.species);

    macro_rules! analysis {
        ($t:ty, $get:expr) => {
            engine.register_get("unlike_bonds", |m: &mut $t| -> SResult<INT> {
                $get(m, |m: &Membrane| {
                    unlike_bonds(m.mesh(), m.species_all()) as INT
                })
            });
            engine.register_get("species_boundary_length", |m: &mut $t| -> SResult<f64> {
                $get(m, |m: &Membrane| boundary_length(m.mesh(), m.species_all()))
            });
            engine.register_get("species_counts", |m: &mut $t| -> SResult<Array> {
                $get(m, |m: &Membrane| {
                    let top = m.species_all().iter().copied().max().unwrap_or(0) as usize;
                    let mut c = vec![0 as INT; top + 1];
                    for i in 0..m.n_nodes() {
                        c[m.species(i) as usize] += 1;
                    }
                    c.into_iter().map(Dynamic::from_int).collect::<Array>()
                })
            });
            engine.register_fn("domains", |m: &mut $t, s: INT| -> SResult<INT> {
                let s = species_id(s, "domains")?;
                $get(m, |m: &Membrane| {
                    domains(m.mesh(), m.species_all(), s) as INT
                })
            });
        };
    }
    fn on_handle<R>(h: &mut MeshHandle, f: impl FnOnce(&Membrane) -> R) -> SResult<R> {
        Ok(f(&*h.read()?))
    }
    fn on_view<R>(h: &mut MeshView, f: impl FnOnce(&Membrane) -> R) -> SResult<R> {
        h.with(f).map_or_else(
            || err("this `mesh` was an energy function's argument and is valid only during that call"),
            Ok,
        )
    }
    analysis!(MeshHandle, on_handle);
    analysis!(MeshView, on_view);
}
