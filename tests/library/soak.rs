//! Soak: 10⁶ sweeps of the biconcave scene at 642 nodes with invariants
//! checked every 10⁴ sweeps — no NaN, no drift of the kept sums beyond 1e-9
//! relative, no self-intersection (an independent triangle–triangle test, not
//! the hard-core cell list), a valid mesh. Long (minutes):
//! `cargo test --release --test library soak:: -- --ignored --nocapture`
//! (`SOAK_SWEEPS=N` shortens it).

use flippy::cli::bench::demo_scene;
use flippy::mc::{BondRule, FlipMode, Updater};
use flippy::mesh::{Mesh, Vec3};

/// Whether segment p–q crosses triangle abc (Möller–Trumbore, t in [0, 1]).
fn segment_hits_triangle(p: Vec3, q: Vec3, a: Vec3, b: Vec3, c: Vec3) -> bool {
    let d = q - p;
    let (e1, e2) = (b - a, c - a);
    let h = d.cross(&e2);
    let det = e1.dot(&h);
    if det.abs() < 1e-14 {
        return false;
    }
    let s = p - a;
    let u = s.dot(&h) / det;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = s.cross(&e1);
    let v = d.dot(&qv) / det;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let t = e2.dot(&qv) / det;
    (0.0..=1.0).contains(&t)
}

/// Pairs of triangles without a shared vertex that intersect (brute force).
fn self_intersections(mesh: &Mesh) -> usize {
    let tris = mesh.triangles();
    let x = |i: u32| mesh.position(i as usize);
    let mut count = 0;
    for (s, t1) in tris.iter().enumerate() {
        for t2 in &tris[s + 1..] {
            if t1.iter().any(|v| t2.contains(v)) {
                continue;
            }
            let (a, b, c) = (x(t1[0]), x(t1[1]), x(t1[2]));
            let (d, e, f) = (x(t2[0]), x(t2[1]), x(t2[2]));
            let hit = [(a, b), (b, c), (c, a)]
                .iter()
                .any(|&(p, q)| segment_hits_triangle(p, q, d, e, f))
                || [(d, e), (e, f), (f, d)]
                    .iter()
                    .any(|&(p, q)| segment_hits_triangle(p, q, a, b, c));
            if hit {
                count += 1;
            }
        }
    }
    count
}

#[test]
fn intersection_test_finds_a_crossing() {
    let m = flippy::mesh::icosphere(2, 5.0).unwrap();
    assert_eq!(self_intersections(&m), 0);
    let mut m2 = m.clone();
    // Push one node through the opposite side of the sphere.
    let p = m2.position(0);
    m2.set_position(0, -p * 1.5);
    assert!(self_intersections(&m2) > 0);
}

#[test]
#[ignore]
fn million_sweeps_keep_every_invariant() {
    let sweeps: u64 = std::env::var("SOAK_SWEEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let scene = demo_scene(7, 2024).unwrap();
    let mut m = scene.membrane;
    let mut params = scene.params;
    // The physically sound defaults: l_max ≤ √3 l_min, detailed-balance flips.
    params.l_max = 3.4;
    params.bond_rule = BondRule::Toward;
    params.flip_mode = FlipMode::UniformEdge;
    let mut mc = Updater::new(&m, scene.energy, params).unwrap();
    let t0 = std::time::Instant::now();
    let mut worst_drift = 0.0f64;
    for k in 1..=sweeps {
        mc.sweep(&mut m).unwrap();
        if k % 10_000 == 0 || k == sweeps {
            let kept = *m.totals();
            let fresh = m.totals_from_scratch();
            for (a, b) in [
                (kept.area, fresh.area),
                (kept.volume, fresh.volume),
                (kept.unit_bending, fresh.unit_bending),
            ] {
                assert!(a.is_finite(), "sweep {k}: NaN/inf in the totals");
                worst_drift = worst_drift.max(((a - b) / b).abs());
            }
            assert!(worst_drift < 1e-9, "sweep {k}: drift {worst_drift:e}");
            m.mesh()
                .validate()
                .unwrap_or_else(|e| panic!("sweep {k}: {e}"));
            let hits = self_intersections(m.mesh());
            assert_eq!(hits, 0, "sweep {k}: {hits} intersecting triangle pairs");
            println!(
                "sweep {k}: {:.0} s, E = {:.3}, v = {:.4}, drift {worst_drift:.1e}, no intersections",
                t0.elapsed().as_secs_f64(),
                mc.energy.total(&m),
                m.reduced_volume()
            );
        }
    }
}
