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
        let (token, q) = mc.ade.raw();
        assert_eq!(q, mean_curvature::total_fixed(m.mesh()));
        assert_eq!(token, Some(m.generation()));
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

/// Mean and its error from blocking: the largest standard error over
/// successive pairwise block averages while ≥ 16 blocks remain (the mean
/// bond length's correlation time is thousands of sweeps: with ≥ 32 blocks
/// its error came out half the scatter of independent 5000-sweep means).
fn blocked(x: &[f64]) -> (f64, f64) {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let mut v = x.to_vec();
    let mut best = 0.0f64;
    while v.len() >= 16 {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / (n - 1.0);
        best = best.max((var / n).sqrt());
        v = v.chunks_exact(2).map(|c| 0.5 * (c[0] + c[1])).collect();
    }
    (mean, best)
}

/// Largest deviation, in combined errors, between two samplers' moments.
fn max_sigma(a: &[(f64, f64)], b: &[(f64, f64)], names: &[&str]) -> f64 {
    let mut worst = 0.0f64;
    for ((x, y), name) in a.iter().zip(b).zip(names) {
        let z = (x.0 - y.0) / (x.1 * x.1 + y.1 * y.1).sqrt();
        eprintln!(
            "  {name}: {:.6} ± {:.6} vs {:.6} ± {:.6}: {z:+.2} σ",
            x.0, x.1, y.0, y.1
        );
        worst = worst.max(z.abs());
    }
    worst
}

/// Moments sampled by the two-node system of
/// [`two_nodes_coupled_by_the_volume_match_the_exact_gaussian`]: the means,
/// variances and covariance of the heights along the volume gradients,
/// and the exact values.
fn two_node_moments(sweeps: usize, hook: impl Fn(&mut Parallel)) -> (Vec<(f64, f64)>, Vec<f64>) {
    let r = 3.0;
    let mesh = icosphere(3, r).unwrap();
    let n = mesh.n_nodes();
    let pos = mesh.positions().to_vec();
    let by_z = |a: &usize, b: &usize| pos[*a].z.total_cmp(&pos[*b].z);
    let top = (0..n).max_by(by_z).unwrap();
    let bottom = (0..n).min_by(by_z).unwrap();
    let mut free = vec![top as u32, bottom as u32];
    free.sort_unstable();
    let frozen: Vec<u32> = (0..n as u32).filter(|i| !free.contains(i)).collect();
    let anchors =
        |ids: &[u32]| -> Vec<[f64; 3]> { ids.iter().map(|&i| pos[i as usize].into()).collect() };
    let m0 = Membrane::new(mesh.clone());
    let (v0, vt) = (m0.volume(), m0.volume() + 0.05);
    let (kt, k, kv) = (1.0, 400.0, 1.0e5);
    let energy = Energy {
        volume: Some(Constraint { k: kv, target: vt }),
        external: vec![
            crate::energy::External::Trap {
                anchors: anchors(&frozen),
                nodes: frozen,
                k: 1e12,
            },
            crate::energy::External::Trap {
                anchors: anchors(&free),
                nodes: free.clone(),
                k,
            },
        ],
        ..Energy::default()
    };
    let bonds: Vec<f64> = mesh
        .edges()
        .iter()
        .map(|&[i, j]| mesh.delta(i as usize, j as usize).norm())
        .collect();
    let (lo, hi) = bonds
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &l| (a.min(l), b.max(l)));
    let params = McParams {
        kt,
        l_min: 0.5 * lo,
        l_max: 2.0 * hi,
        step: 0.06,
        seed: 17,
        ..McParams::default()
    };
    // V is linear in one node's position (its triangles' cone volumes) and
    // the two poles share no triangle, so V = V₀ + g_a·u_a + g_b·u_b exactly:
    // the heights h = u·ĝ are jointly Gaussian with precision
    // k I + (2 K_V/V_t) s sᵀ (s = |g|) and mean −A⁻¹ b, b = (2 K_V/V_t)(V₀ − V_t) s.
    let grad = |i: usize| {
        let mut g = Vec3::zeros();
        for a in 0..3 {
            let mut e = Vec3::zeros();
            e[a] = 1e-3;
            let vol = |p: Vec3| {
                let mut mm = Membrane::new(mesh.clone());
                mm.set_position(i, p);
                mm.recompute_all();
                mm.volume()
            };
            g[a] = (vol(pos[i] + e) - vol(pos[i] - e)) / 2e-3;
        }
        g
    };
    let (ga, gb) = (grad(free[0] as usize), grad(free[1] as usize));
    let (sa, sb) = (ga.norm(), gb.norm());
    let (na, nb) = (ga / sa, gb / sb);
    let c = 2.0 * kv / vt;
    let a = [
        [k + c * sa * sa, c * sa * sb],
        [c * sa * sb, k + c * sb * sb],
    ];
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let inv = [
        [a[1][1] / det, -a[0][1] / det],
        [-a[1][0] / det, a[0][0] / det],
    ];
    let b = [c * (v0 - vt) * sa, c * (v0 - vt) * sb];
    let mu = [
        -(inv[0][0] * b[0] + inv[0][1] * b[1]),
        -(inv[1][0] * b[0] + inv[1][1] * b[1]),
    ];
    let exact = vec![mu[0], mu[1], kt * inv[0][0], kt * inv[1][1], kt * inv[0][1]];
    assert!(
        exact[4] / (exact[2] * exact[3]).sqrt() < -0.4,
        "a strong coupling: {exact:?}"
    );

    let mut m = Membrane::new(mesh);
    let mut mc = Updater::new(&m, energy, params).unwrap();
    mc.set_domains(&m, 2).unwrap();
    // The poles are in different domains (the layout's Morton order puts
    // z's top bit first), and so in the same batch in most sweeps.
    let half = |i: u32| mc.layout.iter().position(|&j| j == i).unwrap() < n / 2;
    assert_ne!(half(free[0]), half(free[1]));
    hook(mc.parallel.as_mut().unwrap());
    let mut series: [Vec<f64>; 5] = Default::default();
    for s in 0..sweeps + 500 {
        mc.move_sweep(&mut m).unwrap();
        if s < 500 {
            continue;
        }
        let ha = na.dot(&(m.mesh().position(free[0] as usize) - pos[free[0] as usize]));
        let hb = nb.dot(&(m.mesh().position(free[1] as usize) - pos[free[1] as usize]));
        series[0].push(ha);
        series[1].push(hb);
        series[2].push((ha - mu[0]).powi(2));
        series[3].push((hb - mu[1]).powi(2));
        series[4].push((ha - mu[0]) * (hb - mu[1]));
    }
    (series.iter().map(|x| blocked(x)).collect(), exact)
}

const TWO_NODE: [&str; 5] = ["<h_a>", "<h_b>", "var h_a", "var h_b", "cov(h_a, h_b)"];

/// Two free nodes in different domains, each in a harmonic trap, coupled
/// only through the volume constraint (every other node frozen): their
/// height means, variances and covariance (correlation ≈ −0.66) against the
/// exact Gaussian, within 4 blocked standard errors. (Deciding with the
/// batch's starting volume, `stale_totals`, shrinks |cov| by ~3 %: 1–2 σ at
/// this length, so this test shows exactness, not that power; the vesicle
/// test below shows power.)
#[test]
fn two_nodes_coupled_by_the_volume_match_the_exact_gaussian() {
    let (got, exact) = two_node_moments(60_000, |_| {});
    let mut worst = 0.0f64;
    for ((g, e), name) in got.iter().zip(&exact).zip(TWO_NODE) {
        let z = (g.0 - e) / g.1;
        eprintln!("  {name}: {:.6} ± {:.6}, exact {e:.6}: {z:+.2} σ", g.0, g.1);
        worst = worst.max(z.abs());
    }
    assert!(
        worst < 4.0,
        "the parallel sweep is {worst:.1} σ off the exact moments"
    );
}

/// Blocked moments of a near-spherical vesicle (bending, area and
/// volume constraints, uniform-edge flips) sampled by the serial sweep
/// (`domains` 0) or the parallel one: energy, area, volume and unit bending
/// from scratch, the mean bond length, and the energy's second moment.
fn vesicle_moments(
    n_triang: usize,
    domains: usize,
    sweeps: usize,
    seed: u64,
    hook: fn(&mut Parallel),
) -> Vec<(f64, f64)> {
    let (mut m, energy, params) = scene(n_triang, 1.0, V_RED, false, seed);
    let mut mc = Updater::new(&m, energy, params).unwrap();
    if domains > 1 {
        mc.set_domains(&m, domains).unwrap();
        hook(mc.parallel.as_mut().unwrap());
    }
    let warm = WARM;
    let mut series: [Vec<f64>; 6] = Default::default();
    for s in 0..warm + sweeps {
        mc.sweep(&mut m).unwrap();
        if s < warm {
            continue;
        }
        let t = m.totals_from_scratch();
        let e = mc.energy.global_energy(&t);
        let mesh = m.mesh();
        let edges = mesh.edges();
        let bond = edges
            .iter()
            .map(|&[i, j]| mesh.delta(i as usize, j as usize).norm())
            .sum::<f64>()
            / edges.len() as f64;
        for (x, v) in series
            .iter_mut()
            .zip([e, t.area, t.volume, t.unit_bending, bond, e * e])
        {
            x.push(v);
        }
    }
    series.iter().map(|x| blocked(x)).collect()
}

const V_RED: f64 = 0.99;
const WARM: usize = 3000;

const VESICLE: [&str; 6] = [
    "energy",
    "area",
    "volume",
    "unit bending",
    "bond length",
    "energy²",
];

/// The parallel sweep samples the serial sweep's distribution: six blocked
/// moments of a 162-node vesicle agree within 4 combined errors. With 2
/// domains of 81 nodes, 32 of each per batch, conflicts are frequent, so the
/// validation is exercised hard; the broken variant that trusts stale
/// previews is caught (7.4 σ on the area, 4.5 σ on the volume).
#[test]
fn parallel_sweep_samples_the_serial_distribution() {
    let sweeps = 20_000;
    let serial = vesicle_moments(3, 0, sweeps, 3, |_| {});
    eprintln!("serial vs parallel:");
    let parallel = vesicle_moments(3, 2, sweeps, 4, |_| {});
    let good = max_sigma(&serial, &parallel, &VESICLE);
    assert!(good < 4.0, "parallel vs serial: {good:.1} σ");
    eprintln!("serial vs broken (stale previews trusted):");
    let broken = vesicle_moments(3, 2, sweeps, 4, |p| p.trust_stale = true);
    let bad = max_sigma(&serial, &broken, &VESICLE);
    assert!(
        bad > 6.0,
        "the test lacks power: the broken sweep is only {bad:.1} σ off"
    );
}

/// The same comparison at 642 nodes (4 domains) and 2562 nodes (16
/// domains), longer (many minutes; run with `--ignored`; figures in
/// docs/performance.md).
#[test]
#[ignore]
fn parallel_sweep_samples_the_serial_distribution_long() {
    for (n_triang, domains, sweeps) in [(7, 4, 20_000), (15, 16, 8_000)] {
        eprintln!("{n_triang}: serial vs {domains} domains:");
        let serial = vesicle_moments(n_triang, 0, sweeps, 13, |_| {});
        let parallel = vesicle_moments(n_triang, domains, sweeps, 14, |_| {});
        let good = max_sigma(&serial, &parallel, &VESICLE);
        assert!(good < 4.0, "parallel vs serial: {good:.1} σ");
    }
}
