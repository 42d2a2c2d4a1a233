//! Script read-outs of the state of native energy terms: the particles'
//! centres, adhered areas and wrapped fractions, the elastic region's
//! spring energy and the domain's line energy and boundary length.

use super::convert::{err, to_array, SResult};
use super::handles::{McHandle, McState};
use flippy_core::energy::Particle;
use flippy_core::geometry::Membrane;
use rhai::{Dynamic, Engine, Map, INT};

/// Run `f` on particle `k` of the updater's scene and its membrane.
fn with_particle<R>(
    mc: &McHandle,
    k: INT,
    f: impl FnOnce(&Particle, &Membrane) -> R,
) -> SResult<R> {
    let st = mc.read()?;
    let ps = &st.updater.energy.particles;
    if k < 0 || k as usize >= ps.len() {
        return err(format!(
            "particle {k} does not exist (the scene has {} particles)",
            ps.len()
        ));
    }
    let m = membrane(&st)?;
    Ok(f(&ps[k as usize], &m))
}

fn membrane(st: &McState) -> SResult<std::cell::Ref<'_, Membrane>> {
    st.mesh
        .try_borrow()
        .or_else(|_| err("the mesh is in use by a running updater"))
}

fn particle_map(q: &Particle, m: &Membrane) -> Map {
    let mut r = Map::new();
    r.insert("center".into(), Dynamic::from_array(to_array(&q.center)));
    r.insert("radius".into(), q.radius.into());
    r.insert("w".into(), q.w.into());
    r.insert("shell".into(), q.shell.into());
    r.insert("effective_radius".into(), q.effective_radius().into());
    r.insert("adhered_area".into(), q.adhered_area(m).into());
    r.insert("wrapped_fraction".into(), q.wrapped_fraction(m).into());
    r
}

/// Register the read-outs.
pub fn register(engine: &mut Engine) {
    engine.register_get("particles", |mc: &mut McHandle| -> SResult<rhai::Array> {
        let st = mc.read()?;
        let m = membrane(&st)?;
        Ok(st
            .updater
            .energy
            .particles
            .iter()
            .map(|q| Dynamic::from_map(particle_map(q, &m)))
            .collect())
    });
    engine.register_fn("wrapped_fraction", |mc: &mut McHandle, k: INT| {
        with_particle(mc, k, |q, m| q.wrapped_fraction(m))
    });
    engine.register_fn("adhered_area", |mc: &mut McHandle, k: INT| {
        with_particle(mc, k, |q, m| q.adhered_area(m))
    });
    engine.register_get("spring_energy", |mc: &mut McHandle| -> SResult<f64> {
        let st = mc.read()?;
        let m = membrane(&st)?;
        Ok(st.updater.energy.spring_energy(&m))
    });
    engine.register_get("line_energy", |mc: &mut McHandle| -> SResult<f64> {
        let st = mc.read()?;
        let m = membrane(&st)?;
        Ok(st.updater.energy.line_energy(&m))
    });
    engine.register_get("line_length", |mc: &mut McHandle| -> SResult<f64> {
        let st = mc.read()?;
        let m = membrane(&st)?;
        Ok(st
            .updater
            .energy
            .line
            .as_ref()
            .map_or(0.0, |l| l.length(m.mesh())))
    });
    engine.register_get("adhesion_energy", |mc: &mut McHandle| -> SResult<f64> {
        let st = mc.read()?;
        let m = membrane(&st)?;
        Ok(st.updater.energy.adhesion_energy(&m))
    });
}
