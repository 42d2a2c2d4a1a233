//! Box moves of a periodic patch (the frame-tension ensemble): the sampled
//! projected area against a quadrature of its exact distribution, the
//! invariants of a run that mixes box, node and flip moves, and the errors of
//! scenes that cannot have a box.

use flippy::energy::{Energy, Particle, ParticleAxes};
use flippy::geometry::Membrane;
use flippy::mc::{McParams, Outcome, Updater};
use flippy::mesh::{icosphere, periodic_patch, Boundary, Vec3};
use flippy::spatial::min_nonbonded_distance;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::common;
use common::blocked_mean;

fn projected_area(m: &Membrane) -> f64 {
    match m.mesh().boundary() {
        Boundary::Periodic { lx, ly } => lx * ly,
        _ => unreachable!("periodic patches only"),
    }
}

/// With the node positions frozen in scaled coordinates, the box scale s is
/// the only variable, and the frame-tension ensemble gives it the density
/// A^{N+1} exp(−(E(s) + τA)/kT) in ln s (A = A₀s²: the Jacobian A^N of the 2N
/// scaled in-plane coordinates, times one A for d ln A), zero wherever a bond
/// leaves the window or two beads overlap. Box moves alone must sample that:
/// ⟨A⟩ and ⟨A²⟩ against a quadrature in ln s (step 10⁻⁴, each point's energy
/// from scratch), within 4 standard errors; the measure A^N instead of
/// A^{N+1} must be more than 6 errors away (the test can tell them apart).
///
/// At kT = 0.4, 1 and 2.5, with κ and τ scaled by kT: the exact distribution
/// is then the same at every temperature, while the engine's kT changes, so a
/// box acceptance that drops kT (or applies it to the Jacobian term too)
/// samples another distribution at kT ≠ 1.
///
/// With a particle that moves in x and y (it scales with the box, so it is
/// one more in-plane coordinate pair of the configuration), far above the
/// patch (no contact), the measure is A^{N+2}; a box move that forgot the
/// particle (A^{N+1}) must be more than 6 errors away.
#[test]
fn box_moves_sample_the_exact_projected_area_distribution() {
    // Full length at kT = 1 (where the one-power-less control is asserted);
    // a quarter at the other temperatures, whose errors stay below 0.5 %.
    for (kt, seed, samples, particle) in [
        (1.0, 21, 1 << 18, false),
        (0.4, 22, 1 << 16, false),
        (2.5, 23, 1 << 16, false),
        (1.0, 24, 1 << 18, true),
    ] {
        box_moves_at(kt, seed, samples, particle);
    }
}

fn box_moves_at(kt: f64, seed: u64, samples: usize, particle: bool) {
    // A rough 6 × 6 patch: random heights on the perfect lattice, so the
    // bending energy falls as the box grows (E ∝ s⁻² roughly) and the bond
    // window allows ln s ∈ [−0.26, 0.26].
    let mut m = Membrane::new(periodic_patch(6, 6, 1.3).unwrap());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    let pos: Vec<Vec3> = m
        .mesh()
        .positions()
        .iter()
        .map(|p| Vec3::new(p.x, p.y, 0.15 * rng.gen_range(-1.0..1.0)))
        .collect();
    m.set_positions(pos);
    let rough = Energy {
        kappa: Some(2.0 * kt),
        particles: if particle {
            vec![Particle {
                center: [1.0, 2.0, 6.0],
                radius: 1.0,
                w: 1.0,
                shell: 0.3,
                step: 0.1,
                axes: ParticleAxes::Xyz,
            }]
        } else {
            Vec::new()
        },
        ..Energy::default()
    };
    // In-plane coordinate pairs that scale with the box.
    let n = (m.n_nodes() + particle as usize) as f64;
    let a0 = projected_area(&m);
    // τ below kT (N + 1)/A₀ ≈ 0.7: the entropy pushes the box against l_max,
    // so the window's edge shapes the distribution too.
    let tau = 0.45 * kt;
    let params = McParams {
        kt,
        frame_tension: Some(tau),
        box_step: 0.04,
        seed,
        ..McParams::default()
    };
    // Quadrature over ε = ln s.
    let (mut z, mut s1, mut s2) = (0.0, 0.0, 0.0);
    // The same with the measure A^N (a plausible mistake), to show the test
    // tells them apart.
    let (mut zw, mut s1w) = (0.0, 0.0);
    let e0 = rough.total(&m);
    let (lo2, hi2) = (params.l_min.powi(2), params.l_max.powi(2));
    let h = 1e-4;
    let mut inside = 0usize;
    let (mut w_max, mut w_edge) = (0.0f64, 0.0);
    for k in -3000..3000 {
        let eps = (k as f64 + 0.5) * h;
        let mut t = m.clone();
        t.edit_mesh(|mesh| mesh.scale_box(eps.exp())).unwrap();
        let mesh = t.mesh();
        let window = mesh.edges().iter().all(|&[i, j]| {
            let l2 = mesh.delta(i as usize, j as usize).norm_squared();
            (lo2..=hi2).contains(&l2)
        });
        if !window || min_nonbonded_distance(mesh) < params.l_min {
            continue;
        }
        inside += 1;
        let a = a0 * (2.0 * eps).exp();
        let w = ((n + 1.0) * 2.0 * eps - (rough.total(&t) - e0 + tau * (a - a0)) / params.kt).exp();
        w_max = w_max.max(w);
        w_edge = w; // the last allowed point: the upper edge of the window
        z += w;
        s1 += w * a;
        let ww = w * (-2.0 * eps).exp();
        zw += ww;
        s1w += ww * a;
        s2 += w * a * a;
    }
    assert!(inside > 3000, "{inside} of 6000 points allowed");
    assert!(
        w_edge > 0.05 * w_max,
        "the window's edge should carry weight: {w_edge} vs peak {w_max}"
    );
    let exact = [s1 / z, s2 / z];
    let wrong_mean = s1w / zw;

    let mut mc = Updater::new(&m, rough, params).unwrap();
    let mut series = [vec![0.0; samples], vec![0.0; samples]];
    for _ in 0..5000 {
        mc.box_move(&mut m).unwrap();
    }
    let [first, second] = &mut series;
    for (a1, a2) in first.iter_mut().zip(second.iter_mut()) {
        mc.box_move(&mut m).unwrap();
        let a = projected_area(&m);
        *a1 = a;
        *a2 = a * a;
    }
    let acc = mc.stats().boxes.acceptance();
    assert!(acc > 0.2 && acc < 0.95, "box acceptance {acc}");
    for (k, name) in ["⟨A⟩", "⟨A²⟩"].iter().enumerate() {
        let (mean, se) = blocked_mean(&series[k]);
        let zs = (mean - exact[k]) / se;
        println!(
            "kT = {kt}, particle {particle}: {name}: sampled {mean:.5} ± {se:.5}, quadrature {:.5} ({zs:+.2} σ); acceptance {acc:.3}",
            exact[k]
        );
        assert!(
            zs.abs() < 4.0,
            "kT = {kt}: {name} = {mean} ± {se}, quadrature {}",
            exact[k]
        );
        assert!(
            se < 0.005 * exact[k],
            "{name}: error {se} too large to test anything"
        );
        if k == 0 && kt == 1.0 {
            let off = (mean - wrong_mean) / se;
            println!("  with the measure one power lower: {wrong_mean:.5} ({off:+.1} σ away)");
            assert!(
                off.abs() > 6.0,
                "the test cannot tell the measure from one power lower"
            );
        }
    }
}

/// A tensionless fluid patch with box, node and flip moves: after every 100
/// sweeps the mesh is valid, the incrementally kept sums equal a recompute,
/// no non-bonded pair is closer than l_min, every bond is in the window, and
/// the box has moved.
#[test]
fn box_node_and_flip_moves_together_keep_every_invariant() {
    let mut m = Membrane::new(periodic_patch(8, 8, 1.3).unwrap());
    let a0 = projected_area(&m);
    let energy = Energy {
        kappa: Some(10.0),
        ..Energy::default()
    };
    let params = McParams {
        frame_tension: Some(0.0),
        step: 0.2,
        seed: 4,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params.clone()).unwrap();
    let mut areas = Vec::new();
    for block in 0..10 {
        for _ in 0..100 {
            mc.sweep(&mut m).unwrap();
        }
        m.mesh().validate().unwrap();
        let t = m.totals_from_scratch();
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
        assert!(
            rel(m.area(), t.area) < 1e-10,
            "area drift after block {block}"
        );
        assert!(
            rel(m.unit_bending_energy(), t.helfrich) < 1e-9,
            "bending drift after block {block}"
        );
        assert!(
            min_nonbonded_distance(m.mesh()) >= params.l_min,
            "beads overlap"
        );
        let (lo, hi) = m.mesh().bond_length_range();
        assert!(
            lo >= params.l_min && hi <= params.l_max,
            "bond {lo}..{hi} outside the window"
        );
        areas.push(projected_area(&m));
    }
    let b = &mc.stats().boxes;
    assert_eq!(b.attempts, 1000, "one box move per sweep");
    assert!(b.accepted > 100, "box moves accepted: {}", b.accepted);
    assert!(
        areas.iter().any(|a| (a - a0).abs() > 1e-3 * a0),
        "the projected area never changed: {areas:?}"
    );
}

/// Scenes without a box refuse frame tension with a message that says why;
/// bad values are named.
#[test]
fn frame_tension_needs_a_periodic_patch_and_valid_values() {
    let sphere = Membrane::new(icosphere(2, 3.0).unwrap());
    let with_tau = McParams {
        frame_tension: Some(0.0),
        ..McParams::default()
    };
    let e = Updater::new(&sphere, Energy::default(), with_tau.clone())
        .err()
        .unwrap();
    assert!(e.contains("periodic patch"), "{e}");

    let patch = Membrane::new(periodic_patch(6, 6, 1.3).unwrap());
    let bad = McParams {
        frame_tension: Some(f64::NAN),
        ..McParams::default()
    };
    let e = Updater::new(&patch, Energy::default(), bad).err().unwrap();
    assert!(e.contains("frame_tension"), "{e}");
    for step in [0.0, -0.1, 1.5, f64::INFINITY] {
        let bad = McParams {
            box_step: step,
            ..with_tau.clone()
        };
        let e = Updater::new(&patch, Energy::default(), bad).err().unwrap();
        assert!(e.contains("box_step"), "{step}: {e}");
    }
    // A box move without frame tension is a clear error, not a silent no-op.
    let mut p = patch.clone();
    let mut mc = Updater::new(&p, Energy::default(), McParams::default()).unwrap();
    let e = mc.box_move(&mut p).err().unwrap();
    assert!(e.contains("frame_tension"), "{e}");
    // With it, box moves on a zero-energy patch are accepted or stopped by the
    // bond window, nothing else (no energy: no Metropolis rejection at τ = 0
    // for a growing box).
    let mut mc = Updater::new(&p, Energy::default(), with_tau).unwrap();
    let mut accepted = 0;
    for _ in 0..2000 {
        match mc.box_move(&mut p).unwrap() {
            Outcome::Accepted => accepted += 1,
            Outcome::BondLength | Outcome::HardCore | Outcome::Metropolis => {}
            o => panic!("unexpected outcome {o:?}"),
        }
    }
    assert!(accepted > 100, "{accepted} of 2000 box moves accepted");
}

/// Particles and box moves: no node ever ends inside a core, a particle that
/// moves in x and y is carried with the box (its in-plane centre stays at the
/// same scaled position), and a z-only particle keeps its x and y.
#[test]
fn box_moves_respect_particle_cores_and_carry_mobile_particles() {
    use flippy::energy::{Particle, ParticleAxes};
    let mut m = Membrane::new(periodic_patch(12, 12, 1.3).unwrap());
    let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
        unreachable!()
    };
    let a = 2.0;
    let particle = |axes, x: f64, y: f64| Particle {
        center: [x, y, -(a + 0.3)],
        radius: a,
        w: 0.0,
        shell: 0.5,
        step: 0.05,
        axes,
    };
    let energy = Energy {
        kappa: Some(10.0),
        particles: vec![
            particle(ParticleAxes::Xyz, 0.3 * lx, 0.3 * ly),
            particle(ParticleAxes::Z, 0.7 * lx, 0.7 * ly),
        ],
        ..Energy::default()
    };
    let params = McParams {
        frame_tension: Some(0.0),
        box_step: 0.01,
        step: 0.2,
        seed: 9,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params).unwrap();
    let z_only = mc.energy.particles[1].center;
    for _ in 0..300 {
        let before = m.mesh().boundary();
        let c0 = mc.energy.particles[0].center;
        let o = mc.box_move(&mut m).unwrap();
        let (Boundary::Periodic { lx: x0, .. }, Boundary::Periodic { lx: x1, .. }) =
            (before, m.mesh().boundary())
        else {
            unreachable!()
        };
        let c1 = mc.energy.particles[0].center;
        let s = x1 / x0;
        assert!(
            (c1[0] - s * c0[0]).abs() < 1e-12 && (c1[1] - s * c0[1]).abs() < 1e-12,
            "{o:?}: {c0:?} -> {c1:?}, scale {s}"
        );
        assert_eq!(c1[2], c0[2]);
        mc.move_sweep(&mut m).unwrap();
        for q in &mc.energy.particles {
            assert!(
                q.first_node_in_core(m.mesh(), &Vec3::from(q.center))
                    .is_none(),
                "a node entered a core"
            );
        }
    }
    let z = mc.energy.particles[1].center;
    assert_eq!(
        [z[0], z[1]],
        [z_only[0], z_only[1]],
        "the z-only particle moved in-plane"
    );
    assert!(mc.stats().boxes.accepted > 20, "{:?}", mc.stats().boxes);
}
