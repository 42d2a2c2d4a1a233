//! Tests of the parallel move sweep: bits against the same schedule run
//! without speculation and across thread counts, an exact two-node system
//! coupled only through the volume constraint, and the serial sweep's
//! distribution — each with a deliberately broken variant that must fail.

use super::*;
use crate::energy::{Ade, AdeTarget, Constraint, Energy};
use crate::mc::{BondRule, FlipMode, McParams, MoveShape, Updater};
use crate::mesh::{icosphere, icosphere_radius_for_bond};

/// What [`run`] returns: fingerprint, move and flip counts, totals' bits,
/// preview counts.
type RunResult = (Fingerprint, [u64; 3], [u64; 2], (u64, u64));

type Fingerprint = (Vec<[u64; 3]>, Vec<Vec<u32>>);

/// Positions and rings of a membrane, as bits.
fn fingerprint(m: &Membrane) -> Fingerprint {
    let mesh = m.mesh();
    (
        mesh.positions()
            .iter()
            .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect(),
        (0..mesh.n_nodes()).map(|i| mesh.ring(i).to_vec()).collect(),
    )
}

/// The demo scene's parameters (l_min = 2, l_max = 4, δ = l_min/8, κ = 10,
/// K_A = 1000, K_V = 100): a sphere of `n_triang`, squashed by `squash` in
/// z (the demo's 0.8 starts with bonds outside the window), reduced volume
/// target `v_red`, optionally with ADE.
fn scene(
    n_triang: usize,
    squash: f64,
    v_red: f64,
    ade: bool,
    seed: u64,
) -> (Membrane, Energy, McParams) {
    let l_min = 2.0;
    let r = icosphere_radius_for_bond(n_triang, l_min);
    let mut m = Membrane::new(icosphere(n_triang, r).unwrap());
    m.scale(Vec3::new(1.0, 1.0, squash));
    let a0 = 4.0 * std::f64::consts::PI * r * r;
    let energy = Energy {
        kappa: Some(10.0),
        area: Some(Constraint {
            k: 1000.0,
            target: a0,
        }),
        volume: Some(Constraint {
            k: 100.0,
            target: v_red * 4.0 * std::f64::consts::PI * r.powi(3) / 3.0,
        }),
        ade: ade.then_some(Ade {
            kappa: 10.0,
            alpha: 2.0,
            target: AdeTarget::DeltaA0(1.1),
            area: None,
        }),
        ..Energy::default()
    };
    let params = McParams {
        kt: 1.0,
        l_min,
        l_max: 2.0 * l_min,
        step: l_min / 8.0,
        move_shape: MoveShape::Cube,
        bond_rule: BondRule::Toward,
        flip_mode: FlipMode::UniformEdge,
        min_valence: 4,
        max_valence: None,
        hard_core: true,
        strict_self_avoidance: false,
        frame_tension: None,
        box_step: 0.01,
        seed,
    };
    (m, energy, params)
}

/// `sweeps` full sweeps of a scene with `domains` on `threads`, with the
/// test hooks set by `hook`: the final fingerprint, move statistics, bits of
/// the totals, and the preview counts.
fn run(
    n_triang: usize,
    squash: f64,
    ade: bool,
    domains: usize,
    threads: usize,
    sweeps: usize,
    hook: impl Fn(&mut Parallel),
) -> RunResult {
    let (mut m, energy, params) = scene(n_triang, squash, 0.6, ade, 5);
    let mut mc = Updater::new(&m, energy, params).unwrap();
    mc.set_domains(&m, domains).unwrap();
    mc.set_threads(threads).unwrap();
    hook(mc.parallel.as_mut().unwrap());
    for _ in 0..sweeps {
        mc.sweep(&mut m).unwrap();
    }
    if ade && !mc.parallel.as_ref().unwrap().trust_stale {
        // The running M is the from-scratch one, to the bit (fixed point).
        assert_eq!(mc.ade.q, mean_curvature::total_fixed(m.mesh()));
        assert_eq!(mc.ade.token, Some(m.generation()));
    }
    let s = mc.stats();
    (
        fingerprint(&m),
        [s.moves.accepted, s.moves.attempts, s.flips.accepted],
        [m.totals().area.to_bits(), m.totals().volume.to_bits()],
        mc.parallel_counts().unwrap(),
    )
}

/// The speculative sweep is bit for bit the same schedule run with every
/// preview computed at its decision on the current membrane — so every
/// preview it used was still valid when accepted — on 1 and on 2 threads,
/// with many recomputed previews (4 domains of 160 nodes: 16 nodes of each
/// per batch), with ADE, and from the demo's squashed start (bonds outside
/// the window). Trusting stale previews (the deliberately broken variant)
/// gives another trajectory.
#[test]
fn speculation_changes_no_bit() {
    for (domains, ade, squash) in [(4, true, 0.8), (64, false, 0.8)] {
        let sweeps = 12;
        let exact = run(7, squash, ade, domains, 1, sweeps, |p| {
            p.no_speculation = true
        });
        let one = run(7, squash, ade, domains, 1, sweeps, |_| {});
        let two = run(7, squash, ade, domains, 2, sweeps, |_| {});
        let (all, recomputed) = one.3;
        eprintln!("domains {domains}: {all} previews, {recomputed} recomputed");
        assert!(recomputed > 0, "the test needs conflicts in batches");
        assert!(
            one.0 == exact.0 && one.1 == exact.1 && one.2 == exact.2,
            "speculation changed the chain (domains {domains})"
        );
        assert!(
            two.0 == one.0 && two.1 == one.1 && two.2 == one.2,
            "2 threads changed the chain (domains {domains})"
        );
        assert_eq!(two.3, one.3);
        let broken = run(7, squash, ade, domains, 1, sweeps, |p| p.trust_stale = true);
        assert!(broken.0 != exact.0, "stale previews went unnoticed");
    }
}

/// `domains` changes the chain (it defines the schedule); a serial updater
/// takes no threads; script energies and unsupported terms are refused by
/// name.
#[test]
fn domains_define_the_chain_and_refusals_are_clear() {
    let a = run(7, 0.8, false, 3, 1, 3, |_| {});
    let b = run(7, 0.8, false, 5, 1, 3, |_| {});
    assert!(a.0 != b.0);
    let (m, energy, params) = scene(7, 0.8, 0.6, false, 1);
    let mut serial = Updater::new(&m, energy.clone(), params.clone()).unwrap();
    let e = serial.set_threads(2).unwrap_err();
    assert!(e.contains("domains"), "{e}");
    let mut e2 = energy.clone();
    e2.scheme = crate::energy::BendingScheme::Julicher;
    let mut mc = Updater::new(&m, e2, params.clone()).unwrap();
    let e = mc.set_domains(&m, 4).unwrap_err();
    assert!(
        e.contains("domains = 4") && e.contains("bending scheme"),
        "{e}"
    );
    struct Dummy;
    impl crate::mc::UserEnergy for Dummy {
        fn node_energy(&mut self, _: usize, _: &Membrane) -> Result<f64, String> {
            Ok(0.0)
        }
        fn form(&self) -> crate::mc::UserEnergyForm {
            crate::mc::UserEnergyForm::PerNode
        }
    }
    let mut mc = Updater::new(&m, energy, params).unwrap();
    mc.user = Some(Box::new(Dummy));
    let e = mc.set_domains(&m, 4).unwrap_err();
    assert!(e.contains("script energy"), "{e}");
    mc.user = None;
    mc.set_domains(&m, 4).unwrap();
    let mut d = Dummy;
    let mut u: UserRef = Some(&mut d);
    let mut m = m;
    let e = mc.move_sweep_with(&mut m, &mut u).unwrap_err();
    assert!(e.contains("script energy"), "{e}");
}

/// A checkpointed parallel updater resumes the same chain.
#[test]
fn checkpoint_resumes_the_parallel_chain() {
    let (mut m, energy, params) = scene(7, 0.8, 0.6, false, 9);
    let mut mc = Updater::new(&m, energy.clone(), params.clone()).unwrap();
    mc.set_domains(&m, 6).unwrap();
    for _ in 0..3 {
        mc.sweep(&mut m).unwrap();
    }
    let st = mc.state();
    assert_eq!(st.domains, 6);
    let saved = m.clone();
    for _ in 0..3 {
        mc.sweep(&mut m).unwrap();
    }
    let mut m2 = saved;
    let mut again = Updater::new(&m2, energy, params).unwrap();
    again.restore(&m2, st).unwrap();
    assert_eq!(again.domains(), 6);
    again.set_threads(2).unwrap();
    for _ in 0..3 {
        again.sweep(&mut m2).unwrap();
    }
    assert!(fingerprint(&m) == fingerprint(&m2));
}
