//! Long runs of the demo scene do not drift: kept totals equal a from-scratch
//! re-sum to 1e-9, no two non-bonded nodes come closer than l_min, the mesh
//! validates and nothing is NaN.

use flippy::cli::bench::demo_scene;
use flippy::energy::Energy;
use flippy::geometry::{node_geometry, Membrane, Totals};
use flippy::mc::{BondRule, McParams, Updater};
use flippy::mesh::periodic_patch;
use flippy::spatial::min_nonbonded_distance;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::Instant;

use crate::common;
use common::swept;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// Largest relative difference between kept and from-scratch totals.
fn drift(m: &Membrane) -> f64 {
    let (k, s): (&Totals, Totals) = (m.totals(), m.totals_from_scratch());
    [
        rel(k.area, s.area),
        rel(k.volume, s.volume),
        rel(k.unit_bending, s.unit_bending),
        rel(k.helfrich, s.helfrich),
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

/// Nodes whose cached geometry is not bit-identical to a fresh computation.
fn stale_nodes(m: &Membrane) -> usize {
    (0..m.n_nodes())
        .filter(|&i| m.node(i) != node_geometry(m.mesh(), i, None))
        .count()
}

fn check_end_state(name: &str, m: &Membrane, l_min: f64) {
    let d = drift(m);
    let stale = stale_nodes(m);
    let closest = min_nonbonded_distance(m.mesh());
    let (lo, hi) = m.mesh().bond_length_range();
    println!(
        "{name}: drift {d:.2e}, {stale} stale node caches, closest non-bonded {closest:.4}, bonds [{lo:.3}, {hi:.3}], \
         A = {:.2}, V = {:.2}, E_bend/8π = {:.4}",
        m.area(),
        m.volume(),
        m.unit_bending_energy() / (8.0 * std::f64::consts::PI)
    );
    assert!(d < 1e-9, "{name}: kept totals drifted by {d:e}");
    // The caches are a function of positions and rings only, so a mesh rebuilt
    // from a checkpoint has the very same caches.
    assert_eq!(
        stale, 0,
        "{name}: node caches differ from a fresh computation"
    );
    assert!(
        closest >= l_min,
        "{name}: non-bonded nodes at {closest} < l_min = {l_min}"
    );
    m.mesh()
        .validate()
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(m
        .mesh()
        .positions()
        .iter()
        .all(|p| p.iter().all(|c| c.is_finite())));
}

/// 10⁴ demo sweeps with the `Toward` bond rule at the given l_max.
fn demo_run(l_max: f64) {
    let scene = demo_scene(7, 2024).unwrap();
    let mut m = scene.membrane;
    let mut params = scene.params;
    params.bond_rule = BondRule::Toward;
    params.l_max = l_max;
    let l_min = params.l_min;
    let mut mc = Updater::new(&m, scene.energy, params).unwrap();
    let t0 = Instant::now();
    for _ in 0..10_000 {
        mc.sweep(&mut m).unwrap();
    }
    let s = mc.stats();
    println!(
        "l_max = {l_max}: 10⁴ sweeps of {} nodes in {:.2} s, move acc. {:.3}, flip acc. {:.3}, v = {:.4}",
        m.n_nodes(),
        t0.elapsed().as_secs_f64(),
        s.moves.acceptance(),
        s.flips.acceptance(),
        m.reduced_volume()
    );
    check_end_state(&format!("demo, l_max = {l_max}"), &m, l_min);
}

#[test]
fn demo_no_drift_lmax_3_4() {
    demo_run(3.4);
}

#[test]
fn demo_no_drift_lmax_4() {
    demo_run(4.0);
}

/// Sweeps re-sum the totals from the node caches; single moves and flips do
/// not, so 10⁶ of them in a row test the incremental sums themselves.
#[test]
fn single_updates_no_drift() {
    let scene = demo_scene(7, 77).unwrap();
    let mut m = scene.membrane;
    let mut params = scene.params;
    params.bond_rule = BondRule::Toward;
    params.l_max = 3.4;
    let l_min = params.l_min;
    let mut mc = swept(&mut m, scene.energy, params, 200);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let n = m.n_nodes();
    let mut flips = 0;
    for k in 0..1_000_000 {
        let i = rng.gen_range(0..n);
        if k % 8 == 7 {
            let ring = m.mesh().ring(i);
            let j = ring[rng.gen_range(0..ring.len())] as usize;
            if mc.flip_edge(&mut m, i, j).unwrap() == flippy::mc::Outcome::Accepted {
                flips += 1;
            }
        } else {
            mc.move_node(&mut m, i).unwrap();
        }
    }
    println!(
        "single updates: {flips} accepted flips, move acceptance {:.3}",
        mc.stats().moves.acceptance()
    );
    check_end_state("single updates", &m, l_min);
}

/// A periodic patch: moves across the box edge wrap the node into the box.
#[test]
fn periodic_patch_no_drift() {
    let mut m = Membrane::new(periodic_patch(16, 16, 1.15).unwrap());
    let energy = Energy {
        kappa: Some(2.0),
        tension: Some(0.2),
        ..Energy::default()
    };
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.7,
        step: 0.2,
        seed: 4,
        ..McParams::default()
    };
    let mc = swept(&mut m, energy, params, 1000);
    let s = mc.stats();
    println!(
        "periodic: move acc. {:.3}, flip acc. {:.3}",
        s.moves.acceptance(),
        s.flips.acceptance()
    );
    check_end_state("periodic_patch(16, 16)", &m, 1.0);
}
