//! Monte Carlo moves of spherical particles: a uniform random displacement
//! of the centre (a cube of half-width `step`, or a segment along z), rejected
//! if a membrane node would end inside the core or two cores would overlap,
//! else Metropolis on the change of adhesion energy. The proposal is
//! symmetric and the membrane moves see the particle as a fixed potential, so
//! the joint chain keeps detailed balance.

use super::{Outcome, Updater};
use crate::energy::{Particle, ParticleAxes};
use crate::geometry::Membrane;
use crate::mesh::Vec3;
use rand::Rng;

impl Updater {
    /// One move attempt per mobile particle, in order (no RNG draws when
    /// none is mobile, so scenes without particles keep their streams).
    pub fn particle_sweep(&mut self, m: &Membrane) {
        for k in 0..self.energy.particles.len() {
            if self.energy.particles[k].mobile() {
                let o = self.try_particle_move(m, k);
                self.stats.particles.record(o);
            }
        }
    }

    /// Attempt one random displacement of particle `k`.
    pub fn try_particle_move(&mut self, m: &Membrane, k: usize) -> Outcome {
        let q: &Particle = &self.energy.particles[k];
        let s = q.step;
        let d = match q.axes {
            ParticleAxes::Xyz => Vec3::new(
                self.rng.gen_range(-s..s),
                self.rng.gen_range(-s..s),
                self.rng.gen_range(-s..s),
            ),
            ParticleAxes::Z => Vec3::new(0.0, 0.0, self.rng.gen_range(-s..s)),
        };
        let q = &self.energy.particles[k];
        let old = Vec3::from(q.center);
        let new = old + d;
        let mesh = m.mesh();
        if q.first_node_in_core(mesh, &new).is_some() {
            return Outcome::Wall;
        }
        let overlap = self.energy.particles.iter().enumerate().any(|(k2, q2)| {
            k2 != k && mesh.min_image(Vec3::from(q2.center) - new).norm() < q.radius + q2.radius
        });
        if overlap {
            return Outcome::HardCore;
        }
        // Only this particle's shell moves; a node in the shells of several
        // particles adheres to each of them.
        let de = -q.w * (q.adhered_area_at(m, &new) - q.adhered_area_at(m, &old));
        if !self.metropolis(de, 1.0) {
            return Outcome::Metropolis;
        }
        self.energy.particles[k].center = [new.x, new.y, new.z];
        Outcome::Accepted
    }
}
