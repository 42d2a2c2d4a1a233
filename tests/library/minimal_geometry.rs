//! "Model no more than a scene needs": with no bending term, moves and flips
//! update only the total area and volume, from the touched triangles. These
//! tests check that the shortcut is exact (against from-scratch sums), that it
//! makes the same Metropolis decisions as the total energy says, that reading
//! a membrane in between (refresh) changes nothing, and that checkpoints of
//! such runs resume bit-identically.

use flippy::energy::{Constraint, Energy, External};
use flippy::geometry::{Membrane, MoveUndo};
use flippy::io::checkpoint::Checkpoint;
use flippy::mc::{McParams, Outcome, Updater};
use flippy::mesh::{icosphere, icosphere_radius_for_bond, periodic_patch, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn sphere() -> Membrane {
    let r = icosphere_radius_for_bond(3, 1.0);
    let mut m = Membrane::new(icosphere(3, r).unwrap());
    m.scale(Vec3::new(1.0, 1.0, 0.9));
    m
}

/// Tension, pressure, an area and a volume constraint, and gravity: every
/// term that reads no node geometry.
fn light_energy(m: &Membrane) -> Energy {
    Energy {
        tension: Some(0.5),
        pressure: Some(0.2),
        area: Some(Constraint {
            k: 50.0,
            target: m.area() * 1.02,
        }),
        volume: Some(Constraint {
            k: 50.0,
            target: m.volume() * 0.95,
        }),
        external: vec![External::Gravity { g: 0.01 }],
        ..Energy::default()
    }
}

fn params(kt: f64, seed: u64) -> McParams {
    McParams {
        kt,
        l_min: 0.8,
        l_max: 1.7,
        step: 0.1,
        seed,
        ..McParams::default()
    }
}

#[test]
fn area_and_volume_changes_match_from_scratch_sums() {
    let mut m = sphere();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    for _ in 0..300 {
        let i = rng.gen_range(0..m.n_nodes());
        let p = m.mesh().position(i) + Vec3::new(rng.gen(), rng.gen(), rng.gen()) * 0.2;
        let d = m.light_move_delta(i, &p);
        let before = m.totals_from_scratch();
        let mut trial = m.clone();
        trial.set_position(i, p);
        let after = trial.totals_from_scratch();
        assert!((d.area - (after.area - before.area)).abs() < 1e-11 * before.area);
        assert!((d.volume - (after.volume - before.volume)).abs() < 1e-11 * before.volume);
        m.light_commit_move(i, p, &d);
        let j = m.mesh().ring(i)[0] as usize;
        if let Some(t) = m.mesh().flip_topology(i, j) {
            if m.mesh().bonded(t.k, t.l) {
                continue;
            }
            let d = m.light_flip_delta(t);
            let before = m.totals_from_scratch();
            let mut trial = m.clone();
            trial.apply_flip(t, &mut MoveUndo::default());
            let after = trial.totals_from_scratch();
            assert!((d.area - (after.area - before.area)).abs() < 1e-11 * before.area);
            assert!((d.volume - (after.volume - before.volume)).abs() < 1e-11 * before.volume);
        }
    }
    // The incremental sums agree with the triangles, and a refresh brings the
    // node caches back bit for bit.
    let t = *m.totals();
    let s = m.totals_from_scratch();
    assert!((t.area - s.area).abs() < 1e-11 * s.area);
    assert!((t.volume - s.volume).abs() < 1e-11 * s.volume);
    assert!(m.is_stale() && t.unit_bending.is_nan());
    m.refresh();
    assert!(m.caches_match_scratch());
    assert!((m.totals().unit_bending - s.unit_bending).abs() < 1e-9 * s.unit_bending);
}

#[test]
fn zero_temperature_decisions_follow_the_total_energy() {
    let mut m = sphere();
    let e = light_energy(&m);
    let mut mc = Updater::new(&m, e.clone(), params(0.0, 2)).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let (mut accepted, mut rejected) = (0, 0);
    for _ in 0..600 {
        let i = rng.gen_range(0..m.n_nodes());
        let d = Vec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        ) * 0.1;
        let mut trial = m.clone();
        trial.refresh();
        let e0 = e.total(&trial);
        let p = trial.mesh().position(i) + d;
        trial.set_position(i, p);
        let de = e.total(&trial) - e0;
        match mc.move_node_by(&mut m, i, d).unwrap() {
            Outcome::Accepted => {
                accepted += 1;
                assert!(de <= 1e-9, "accepted a move with ΔE = {de}");
            }
            Outcome::Metropolis => {
                rejected += 1;
                assert!(de > -1e-9, "rejected a move with ΔE = {de}");
            }
            _ => {}
        }
    }
    assert!(m.is_stale(), "the area/volume-only path was not taken");
    assert!(accepted > 50 && rejected > 50, "{accepted} / {rejected}");
}

#[test]
fn stale_node_geometry_is_never_read_silently() {
    let mut m = sphere();
    let mut mc = Updater::new(&m, light_energy(&m), params(1.0, 4)).unwrap();
    mc.sweep(&mut m).unwrap();
    assert!(m.is_stale());
    let r = std::panic::catch_unwind(|| m.node(0).area);
    assert!(r.is_err(), "reading a stale node did not panic");
}

/// Reading the membrane between sweeps (a refresh) does not change the run,
/// and a checkpoint taken mid-run resumes bit-identically, on a sphere and on
/// a periodic patch (positions wrap).
#[test]
fn refresh_and_resume_do_not_change_the_run() {
    let scenes: Vec<Membrane> = vec![sphere(), Membrane::new(periodic_patch(8, 8, 1.1).unwrap())];
    for m0 in scenes {
        let e = if m0.mesh().is_frame(0) || m0.volume() == 0.0 {
            Energy {
                tension: Some(0.3),
                ..Energy::default()
            }
        } else {
            light_energy(&m0)
        };
        let run = |sweeps: usize, read_every: usize| {
            let mut m = m0.clone();
            let mut mc = Updater::new(&m, e.clone(), params(1.0, 5)).unwrap();
            for s in 0..sweeps {
                mc.sweep(&mut m).unwrap();
                if read_every > 0 && s % read_every == 0 {
                    m.refresh();
                }
            }
            (m, mc)
        };
        let key = |m: &Membrane| {
            let pos: Vec<[u64; 3]> = m
                .mesh()
                .positions()
                .iter()
                .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                .collect();
            let rings: Vec<Vec<u32>> = (0..m.n_nodes())
                .map(|i| m.mesh().ring(i).to_vec())
                .collect();
            (
                pos,
                rings,
                m.totals().area.to_bits(),
                m.totals().volume.to_bits(),
            )
        };
        let (reference, ref_mc) = run(60, 0);
        assert!(ref_mc.stats().flips.accepted > 0 && ref_mc.stats().moves.accepted > 0);
        let (read, _) = run(60, 7);
        assert!(
            key(&read) == key(&reference),
            "reading the mesh changed the run"
        );
        let (mut half, half_mc) = run(30, 0);
        half.refresh();
        let json = serde_json::to_string(&Checkpoint::capture(
            &half,
            &e,
            half_mc.state(),
            serde_json::json!({}),
        ))
        .unwrap();
        let ckpt = Checkpoint::parse(&json).unwrap();
        let mut m = ckpt.membrane().unwrap();
        let mut mc = Updater::new(&m, e.clone(), params(1.0, 0)).unwrap();
        mc.restore(&m, ckpt.updater.clone()).unwrap();
        for _ in 0..30 {
            mc.sweep(&mut m).unwrap();
        }
        assert!(key(&m) == key(&reference), "resumed run differs");
    }
}
