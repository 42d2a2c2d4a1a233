//! Particle adhesion near the membrane, against values worked out by hand:
//! the adhered area and energy of a particle at known heights above a flat
//! triangular lattice, and the height distribution that particle moves
//! sample between the lattice and a fixed lid particle, against the exact
//! (piecewise constant) Boltzmann density at kT = 1 and 2.5.
//!
//! The lattice: `planar_patch` with spacing 1, whose interior nodes each carry
//! the hexagonal Voronoi area √3/2. A particle of radius a, shell s, centred
//! at height z above an interior node, holds in its shell the nodes at
//! in-plane distance r with r² + z² < (a + s)² (none is in the core when
//! z ≥ a). The lattice distances are 0 (one node), 1 (six), √3 (six), 2 (six).

use flippy::energy::{Energy, Particle, ParticleAxes};
use flippy::geometry::Membrane;
use flippy::mc::{McParams, Updater};
use flippy::mesh::{planar_patch, Vec3};

use crate::common;
use common::blocked_mean;

/// Voronoi area of a node of the unit triangular lattice.
const NODE_AREA: f64 = 0.866_025_403_784_438_6; // √3/2

/// A flat 11 × 11 patch and its node closest to the middle (far from the rim).
fn lattice() -> (Membrane, usize, Vec3) {
    let m = Membrane::new(planar_patch(11, 11, 1.0).unwrap());
    let n = m.n_nodes();
    let mid = m
        .mesh()
        .positions()
        .iter()
        .fold(Vec3::zeros(), |a, p| a + p)
        / n as f64;
    let c = (0..n)
        .min_by(|&i, &j| {
            let di = (m.mesh().position(i) - mid).norm();
            let dj = (m.mesh().position(j) - mid).norm();
            di.total_cmp(&dj)
        })
        .unwrap();
    assert!(!m.mesh().is_frame(c));
    let x0 = m.mesh().position(c);
    (m, c, x0)
}

fn particle(at: Vec3, radius: f64, shell: f64, w: f64) -> Particle {
    Particle {
        center: [at.x, at.y, at.z],
        radius,
        w,
        shell,
        step: 0.0,
        axes: ParticleAxes::Z,
    }
}

/// Adhered area and adhesion energy −w A at heights where the shell holds
/// the centre node only, the centre and its six neighbours, and the first
/// three rings (1 + 6 + 6 + 6 = 19 nodes); a = 2.
#[test]
fn adhered_area_and_energy_at_known_heights() {
    let (m, c, x0) = lattice();
    assert!(
        (m.node_area(c) - NODE_AREA).abs() < 1e-12,
        "an interior node's area is the lattice's"
    );
    let w = 0.7;
    // (a + s)² − z² against the lattice's r² = 0, 1, 3, 4, 7:
    for (shell, z, nodes) in [
        (0.6, 2.5, 1),   // 6.76 − 6.25 = 0.51: r = 0 only
        (0.6, 2.1, 7),   // 6.76 − 4.41 = 2.35: r² = 0, 1
        (1.2, 2.05, 19), // 10.24 − 4.2025 = 6.04: r² = 0, 1, 3, 4
        (0.6, 2.7, 0),   // beyond the shell
    ] {
        let q = particle(x0 + Vec3::new(0.0, 0.0, z), 2.0, shell, w);
        let area = nodes as f64 * NODE_AREA;
        let got = q.adhered_area(&m);
        println!("shell {shell}, z = {z}: adhered area {got} (expected {nodes} × √3/2 = {area})");
        assert!(
            (got - area).abs() < 1e-12,
            "adhered area {got}, expected {area}"
        );
        let energy = Energy {
            particles: vec![q],
            ..Energy::default()
        };
        let e = energy.total(&m);
        assert!(
            (e + w * area).abs() < 1e-12,
            "adhesion energy {e}, expected {}",
            -w * area
        );
    }
}

/// A z-only particle (a = 2, s = 0.6, w = 0.5) above the centre node of the
/// frozen lattice, under a fixed lid particle (radius 1 at height 6), moves
/// in z ∈ [2, 3] (the core keeps it off the centre node, the lid's core
/// above 3). Its adhered area is 7 × √3/2 for z < 2.4 (= √(2.6² − 1)), √3/2
/// for z < 2.6 and 0 above, so its density is exp(w A(z)/kT) on three
/// intervals; ⟨z⟩, ⟨z²⟩ and ⟨A⟩ follow in closed form. Sampled by particle
/// moves alone at kT = 1 and 2.5, within 4 standard errors each bounded at
/// 0.5 % of the moment.
#[test]
fn particle_moves_sample_the_exact_height_distribution() {
    let (m, _, x0) = lattice();
    let (a, shell, w) = (2.0, 0.6, 0.5);
    let steps = [
        (2.0, 2.4, 7.0 * NODE_AREA),
        (2.4, 2.6, NODE_AREA),
        (2.6, 3.0, 0.0),
    ];
    for kt in [1.0, 2.5] {
        let (mut z0, mut z1, mut z2, mut za) = (0.0, 0.0, 0.0, 0.0);
        for &(lo, hi, area) in &steps {
            let b: f64 = (w * area / kt).exp();
            z0 += b * (hi - lo);
            z1 += b * (hi * hi - lo * lo) / 2.0;
            z2 += b * (hi * hi * hi - lo * lo * lo) / 3.0;
            za += b * (hi - lo) * area;
        }
        let exact = [z1 / z0, z2 / z0, za / z0];
        let mut mobile = particle(x0 + Vec3::new(0.0, 0.0, 2.5), a, shell, w);
        mobile.step = 0.15;
        let lid = particle(x0 + Vec3::new(0.0, 0.0, 6.0), 1.0, 0.2, 0.0);
        let energy = Energy {
            particles: vec![mobile, lid],
            ..Energy::default()
        };
        let params = McParams {
            kt,
            seed: 13,
            ..McParams::default()
        };
        let mut mc = Updater::new(&m, energy, params).unwrap();
        for _ in 0..10_000 {
            mc.particle_sweep(&m);
        }
        let n = 1 << 20;
        let mut series = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        #[allow(clippy::needless_range_loop)]
        for s in 0..n {
            mc.particle_sweep(&m);
            let q = &mc.energy.particles[0];
            let z = q.center[2] - x0.z;
            series[0][s] = z;
            series[1][s] = z * z;
            series[2][s] = q.adhered_area(&m);
        }
        let acc = mc.stats().particles.acceptance();
        for (k, name) in ["⟨z⟩", "⟨z²⟩", "⟨A⟩"].iter().enumerate() {
            let (mean, se) = blocked_mean(&series[k]);
            let zs = (mean - exact[k]) / se;
            println!(
                "kT = {kt}: {name} sampled {mean:.5} ± {se:.5}, exact {:.5} ({zs:+.2} σ); acceptance {acc:.3}",
                exact[k]
            );
            assert!(
                zs.abs() < 4.0,
                "kT = {kt}: {name} = {mean} ± {se}, exact {}",
                exact[k]
            );
            assert!(
                se < 0.005 * exact[k],
                "{name}: error {se} too large to test anything"
            );
        }
    }
}
