//! Static apparent κ of each bending scheme on a flat periodic patch: impose
//! h = ε cos(q·x) on the nodes' in-plane positions (perfect lattice, then a
//! lattice randomised by fluid MC) and compare the discrete energy with the
//! continuum ¼ ε² q⁴ lx ly.
use flippy::analysis::quenched::flat_positions;
use flippy::energy::{bending_energy, BendingScheme, Energy};
use flippy::geometry::Membrane;
use flippy::mc::{McParams, Updater};
use flippy::mesh::{periodic_patch, Boundary, Vec3};

mod common;
use common::env;

fn main() {
    let n: usize = env("N", 24);
    let a: f64 = env("A", 1.3);
    let mut m = Membrane::new(periodic_patch(n, n, a).unwrap());
    let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
        unreachable!()
    };
    let report = |m: &mut Membrane, label: &str| {
        let flat = flat_positions(m.mesh());
        for (nx, ny) in [
            (1, 0),
            (0, 1),
            (2, 0),
            (2, 2),
            (3, 0),
            (4, 0),
            (0, 4),
            (5, 0),
        ] {
            let (qx, qy) = (
                2.0 * std::f64::consts::PI * nx as f64 / lx,
                2.0 * std::f64::consts::PI * ny as f64 / ly,
            );
            let q = qx.hypot(qy);
            let eps = 0.02;
            let pos: Vec<Vec3> = flat
                .iter()
                .map(|p| Vec3::new(p.x, p.y, eps * (qx * p.x + qy * p.y).cos()))
                .collect();
            m.set_positions(pos);
            let exact = 0.25 * eps * eps * q.powi(4) * lx * ly;
            let mut line = format!("{label} q {q:.3} qa {:.3}", q * a);
            for s in BendingScheme::ALL {
                line += &format!("  {} {:.4}", s.name(), bending_energy(m, s) / exact);
            }
            println!("{line}");
        }
        m.set_positions(flat);
    };
    report(&mut m, "perfect");
    let energy = Energy {
        kappa: Some(20.0),
        ..Energy::default()
    };
    let params = McParams {
        step: 0.3,
        seed: env("SEED", 3),
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params).unwrap();
    for _ in 0..env("EQUIL", 3000u64) {
        mc.sweep(&mut m).unwrap();
    }
    report(&mut m, "random");
}
