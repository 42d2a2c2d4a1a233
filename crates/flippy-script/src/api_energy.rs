//! Script functions that build energies: native terms composed with `+`, and
//! user-written terms from script functions.

use super::convert::{err, lift, node_list, vec3, Params, SResult};
use super::handles::{EnergySpec, MeshHandle, UserSpec};
use super::Ctx;
use flippy_core::energy::{
    Ade, AdeTarget, BendingScheme, Constraint, Elastic, Energy, External, Gaussian, LineTension,
    Particle, ParticleAxes,
};
use flippy_core::mc::UserEnergyForm;
use rhai::{Dynamic, Engine, FnPtr, Map, NativeCallContext};
use std::rc::Rc;

fn native(e: Energy) -> EnergySpec {
    EnergySpec {
        native: e,
        user: None,
    }
}

/// Register the energy constructors.
pub fn register(engine: &mut Engine, _ctx: &Rc<Ctx>) {
    engine.register_type_with_name::<EnergySpec>("Energy");

    engine.register_fn("helfrich", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new("helfrich", m, &["kappa", "scheme"])?;
        let scheme = match p.opt_str("scheme")? {
            None => BendingScheme::Meyer,
            Some(s) => lift(BendingScheme::parse(&s).map_err(|e| format!("helfrich: {e}")))?,
        };
        Ok(native(Energy {
            kappa: Some(p.non_negative("kappa", None)?),
            scheme,
            ..Energy::default()
        }))
    });
    engine.register_fn("area_constraint", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new("area_constraint", m, &["k", "target"])?;
        Ok(native(Energy {
            area: Some(Constraint {
                k: p.non_negative("k", None)?,
                target: p.positive("target", None)?,
            }),
            ..Energy::default()
        }))
    });
    engine.register_fn("volume_constraint", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new("volume_constraint", m, &["k", "target"])?;
        Ok(native(Energy {
            volume: Some(Constraint {
                k: p.non_negative("k", None)?,
                target: p.positive("target", None)?,
            }),
            ..Energy::default()
        }))
    });
    engine.register_fn("tension", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new("tension", m, &["sigma"])?;
        Ok(native(Energy {
            tension: Some(p.f64("sigma")?),
            ..Energy::default()
        }))
    });
    engine.register_fn("pressure", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new("pressure", m, &["dp"])?;
        Ok(native(Energy {
            pressure: Some(p.f64("dp")?),
            ..Energy::default()
        }))
    });
    engine.register_fn("gravity", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new("gravity", m, &["g"])?;
        Ok(native(Energy {
            external: vec![External::Gravity { g: p.f64("g")? }],
            ..Energy::default()
        }))
    });
    engine.register_fn("wall", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new("wall", m, &["z", "k"])?;
        Ok(native(Energy {
            external: vec![External::Wall {
                z0: p.f64("z")?,
                k: p.non_negative("k", Some(0.0))?,
            }],
            ..Energy::default()
        }))
    });
    engine.register_fn("trap", |mesh: MeshHandle, m: Map| -> SResult<EnergySpec> {
        let p = Params::new("trap", m, &["nodes", "k", "anchor"])?;
        let mb = mesh.read()?;
        let nodes = match p.get("nodes") {
            Some(v) => node_list(v, "trap: `nodes`", mb.n_nodes())?,
            None => return err("trap: missing required parameter `nodes`"),
        };
        let k = p.non_negative("k", None)?;
        let anchors = match p.get("anchor") {
            Some(v) => {
                let a = vec3(v, "trap: `anchor`")?;
                vec![a; nodes.len()]
            }
            None => nodes
                .iter()
                .map(|&i| {
                    let x = mb.mesh().position(i as usize);
                    [x.x, x.y, x.z]
                })
                .collect(),
        };
        Ok(native(Energy {
            external: vec![External::Trap { nodes, anchors, k }],
            ..Energy::default()
        }))
    });
    engine.register_fn("force", |mesh: MeshHandle, m: Map| -> SResult<EnergySpec> {
        let p = Params::new("force", m, &["nodes", "f"])?;
        let n = mesh.read()?.n_nodes();
        let nodes = match p.get("nodes") {
            Some(v) => node_list(v, "force: `nodes`", n)?,
            None => return err("force: missing required parameter `nodes`"),
        };
        let f = match p.get("f") {
            Some(v) => vec3(v, "force: `f`")?,
            None => return err("force: missing required parameter `f`"),
        };
        Ok(native(Energy {
            external: vec![External::Force { nodes, f }],
            ..Energy::default()
        }))
    });
    engine.register_fn(
        "elastic_region",
        |mesh: MeshHandle, m: Map| -> SResult<EnergySpec> {
            let p = Params::new("elastic_region", m, &["k", "nodes"])?;
            let mb = mesh.read()?;
            let nodes = match p.get("nodes") {
                Some(v) => node_list(v, "elastic_region: `nodes`", mb.n_nodes())?,
                None => return err("elastic_region: missing required parameter `nodes`"),
            };
            let k = p.non_negative("k", None)?;
            // Rest lengths are the bond lengths now, when the region is tagged.
            let e = Elastic::new(mb.mesh(), k, &nodes).or_else(err)?;
            Ok(native(Energy {
                elastic: Some(e),
                ..Energy::default()
            }))
        },
    );
    engine.register_fn(
        "line_tension",
        |mesh: MeshHandle, m: Map| -> SResult<EnergySpec> {
            let p = Params::new("line_tension", m, &["tau", "nodes"])?;
            let mb = mesh.read()?;
            let nodes = match p.get("nodes") {
                Some(v) => node_list(v, "line_tension: `nodes`", mb.n_nodes())?,
                None => return err("line_tension: missing required parameter `nodes`"),
            };
            let tau = p.non_negative("tau", None)?;
            let l = LineTension::new(mb.mesh(), tau, &nodes).or_else(err)?;
            Ok(native(Energy {
                line: Some(l),
                ..Energy::default()
            }))
        },
    );
    engine.register_fn("ade", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new("ade", m, &["kappa", "alpha", "delta_a0", "m0", "area"])?;
        let target = match (p.opt_f64("delta_a0")?, p.opt_f64("m0")?) {
            (Some(d), None) => AdeTarget::DeltaA0(d),
            (None, Some(m0)) => AdeTarget::M0(m0),
            (Some(_), Some(_)) => return err("ade: give `delta_a0` or `m0`, not both"),
            (None, None) => return err("ade: missing required parameter `delta_a0` (or `m0`)"),
        };
        let a = Ade {
            kappa: p.non_negative("kappa", None)?,
            alpha: p.non_negative("alpha", None)?,
            target,
            area: match p.opt_f64("area")? {
                Some(_) => Some(p.positive("area", None)?),
                None => None,
            },
        };
        a.validate().or_else(err)?;
        Ok(native(Energy {
            ade: Some(a),
            ..Energy::default()
        }))
    });
    engine.register_fn(
        "gaussian",
        |mesh: MeshHandle, m: Map| -> SResult<EnergySpec> {
            let p = Params::new("gaussian", m, &["kappa_g", "nodes", "kappa_g_other"])?;
            let mb = mesh.read()?;
            let nodes = match p.get("nodes") {
                Some(v) => Some(node_list(v, "gaussian: `nodes`", mb.n_nodes())?),
                None => None,
            };
            let other = match (&nodes, p.opt_f64("kappa_g_other")?) {
                (Some(_), Some(k)) => k,
                (Some(_), None) => {
                    return err("gaussian: with `nodes`, give `kappa_g_other` (κ_G of the rest)")
                }
                (None, Some(_)) => return err("gaussian: `kappa_g_other` needs `nodes`"),
                (None, None) => 0.0,
            };
            let g = Gaussian::new(mb.mesh(), p.f64("kappa_g")?, nodes.as_deref(), other)
                .or_else(err)?;
            Ok(native(Energy {
                gaussian: Some(g),
                ..Energy::default()
            }))
        },
    );
    engine.register_fn("particle", |m: Map| -> SResult<EnergySpec> {
        let p = Params::new(
            "particle",
            m,
            &["center", "radius", "w", "shell", "step", "axes"],
        )?;
        let center = match p.get("center") {
            Some(v) => vec3(v, "particle: `center`")?,
            None => return err("particle: missing required parameter `center`"),
        };
        let axes = match p.opt_str("axes")?.as_deref() {
            None | Some("xyz") => ParticleAxes::Xyz,
            Some("z") => ParticleAxes::Z,
            Some(o) => {
                return err(format!(
                    "particle: `axes` must be \"xyz\" or \"z\", got \"{o}\""
                ))
            }
        };
        let q = Particle {
            center,
            radius: p.positive("radius", None)?,
            w: p.f64_or("w", 0.0)?,
            shell: p.positive("shell", None)?,
            step: p.non_negative("step", Some(0.0))?,
            axes,
        };
        q.validate().or_else(err)?;
        Ok(native(Energy {
            particles: vec![q],
            ..Energy::default()
        }))
    });
    engine.register_fn(
        "custom_energy",
        |ctx: NativeCallContext, f: FnPtr, params: Dynamic| {
            user_energy(&ctx, "custom_energy", f, params, UserEnergyForm::Updated)
        },
    );
    engine.register_fn(
        "node_energy",
        |ctx: NativeCallContext, f: FnPtr, params: Dynamic| {
            user_energy(&ctx, "node_energy", f, params, UserEnergyForm::PerNode)
        },
    );
    engine.register_fn("+", |a: EnergySpec, b: EnergySpec| -> SResult<EnergySpec> {
        if a.user.is_some() && b.user.is_some() {
            return err(
                "an energy can hold only one script-written term; put both in one function",
            );
        }
        let native = a.native.combine(b.native).or_else(err)?;
        Ok(EnergySpec {
            native,
            user: a.user.or(b.user),
        })
    });
    engine.register_fn("to_string", |e: &mut EnergySpec| describe(e));
    engine.register_fn("to_debug", |e: &mut EnergySpec| describe(e));
}

/// A script-written energy term; a function that reads a `params` key it was
/// not given is an error here, where the energy is built, and not a failure
/// in the middle of the run (the interpreter only meets the key when it runs).
fn user_energy(
    ctx: &NativeCallContext,
    what: &str,
    fnptr: FnPtr,
    params: Dynamic,
    form: UserEnergyForm,
) -> SResult<EnergySpec> {
    let spec = UserSpec {
        fnptr,
        params,
        form,
    };
    if let Err(super::lower::LowerFailure::Invalid(why)) = super::lower::lower_or_reject(ctx, &spec)
    {
        return err(format!(
            "{what}: energy function `{}`: {why}",
            spec.fnptr.fn_name()
        ));
    }
    Ok(EnergySpec {
        native: Energy::default(),
        user: Some(spec),
    })
}

/// One-line description of an energy.
pub fn describe(e: &EnergySpec) -> String {
    let n = &e.native;
    let mut parts = Vec::new();
    if let Some(k) = n.kappa {
        parts.push(format!("helfrich(kappa = {k})"));
    }
    if let Some(c) = n.area {
        parts.push(format!(
            "area_constraint(k = {}, target = {})",
            c.k, c.target
        ));
    }
    if let Some(c) = n.volume {
        parts.push(format!(
            "volume_constraint(k = {}, target = {})",
            c.k, c.target
        ));
    }
    if let Some(s) = n.tension {
        parts.push(format!("tension(sigma = {s})"));
    }
    if let Some(p) = n.pressure {
        parts.push(format!("pressure(dp = {p})"));
    }
    for x in &n.external {
        parts.push(format!("{x:?}"));
    }
    if let Some(el) = &n.elastic {
        parts.push(format!(
            "elastic_region(k = {}, {} nodes, {} springs)",
            el.k(),
            el.nodes().len(),
            el.springs().len()
        ));
    }
    if let Some(l) = &n.line {
        parts.push(format!(
            "line_tension(tau = {}, {} nodes)",
            l.tau(),
            l.nodes().len()
        ));
    }
    if let Some(a) = &n.ade {
        let t = match a.target {
            AdeTarget::DeltaA0(d) => format!("delta_a0 = {d}"),
            AdeTarget::M0(m) => format!("m0 = {m}"),
        };
        let area = a
            .area
            .map_or("the area constraint's target".into(), |x| x.to_string());
        parts.push(format!(
            "ade(kappa = {}, alpha = {}, {t}, area = {area})",
            a.kappa, a.alpha
        ));
    }
    if let Some(g) = &n.gaussian {
        parts.push(match g.nodes() {
            None => format!("gaussian(kappa_g = {})", g.kappa_g()),
            Some(v) => format!(
                "gaussian(kappa_g = {} on {} nodes, kappa_g_other = {})",
                g.kappa_g(),
                v.len(),
                g.kappa_g_other()
            ),
        });
    }
    for q in &n.particles {
        parts.push(format!(
            "particle(center = {:?}, radius = {}, w = {}, shell = {}, step = {})",
            q.center, q.radius, q.w, q.shell, q.step
        ));
    }
    if let Some(u) = &e.user {
        parts.push(format!("script energy `{}`", u.fnptr.fn_name()));
    }
    if parts.is_empty() {
        "Energy(empty)".into()
    } else {
        format!("Energy: {}", parts.join(" + "))
    }
}
