//! Replica exchange is exact where the answer is known: one mobile node (the
//! interior node of a 3 × 3 framed patch) in an asymmetric double well
//! along z, U = H((z/a)² − 1)² + s z/a, held near the axis by a stiff
//! harmonic term in x and y. The x–y part separates, so each rung's well
//! population P(z > 0) is a 1-D quadrature of exp(−U/kT).
//!
//! At the coldest rung the barrier is at least 25 kT from either well (H = 26)
//! and the step (0.1) is a tenth of the well separation (2a = 1): plain
//! Metropolis started in the upper well never leaves it, while exchange over a
//! temperature ladder, or over a ladder of barrier heights, gives every rung's
//! population within 3 standard errors. The errors are honest: blocks are four
//! mean round trips long, and blocks four times longer must not give a larger
//! error beyond the noise of the estimate (a blocking plateau), which fails if
//! the observable remembers longer than a round trip. Two more tests recompute
//! every swap decision from scratch: on the double well (a temperature and
//! barrier ladder, energies from the test's own potential) and on a vesicle
//! with native Hamiltonian rungs (κ, volume target, c0; energies of freshly
//! built membranes).
//!
//! Why the plateau check: with a ladder of barriers 25 … 1.2 and 10 moves
//! between exchanges, a walker crossed the barrier about once per 80 rounds
//! at the top rung but stayed there ~5 rounds per visit, so it kept its well
//! for ~10 round trips. Blocks of four round trips then gave errors 2.5 times
//! too small: six seeds scattered by 0.017 about a mean of 0.1209 (exact
//! 0.1209) while each claimed ± 0.007, and one seed read +5 σ. The rule was
//! right; the error bar was not.

use flippy::energy::Energy;
use flippy::ensemble::exchange::{Ladder, Rung};
use flippy::geometry::Membrane;
use flippy::mc::{McParams, UserEnergy, UserEnergyForm};
use flippy::mesh::{planar_patch, Vec3};

const A: f64 = 0.5;
const TILT: f64 = 1.0;

/// The double well on node `c` about its rest position `x0`.
#[derive(Clone)]
struct DoubleWell {
    c: usize,
    x0: Vec3,
    h: f64,
    /// Stiffness of the x–y confinement: stiff enough that the bond window
    /// (bonds in [0.3, 1.7]) cuts off no weight that the quadrature counts.
    k_xy: f64,
}

fn u_z(h: f64, z: f64) -> f64 {
    let q = (z / A) * (z / A) - 1.0;
    h * q * q + TILT * z / A
}

impl DoubleWell {
    fn at(&self, p: Vec3) -> f64 {
        let d = p - self.x0;
        u_z(self.h, d.z) + 0.5 * self.k_xy * (d.x * d.x + d.y * d.y)
    }
}

impl UserEnergy for DoubleWell {
    fn node_energy(&mut self, node: usize, m: &Membrane) -> Result<f64, String> {
        Ok(if node == self.c {
            self.at(m.mesh().position(node))
        } else {
            0.0
        })
    }
    fn form(&self) -> UserEnergyForm {
        UserEnergyForm::PerNode
    }
}

/// P(z > 0) = ∫₀ e^{−U/kT} / ∫ e^{−U/kT} by Simpson's rule on [−1.2, 1.2]
/// (beyond, the weight is below e^{−20}).
fn exact_upper(kt: f64, h: f64) -> f64 {
    let n = 24_000;
    let (lo, hi) = (-1.2, 1.2);
    let dz = (hi - lo) / n as f64;
    let (mut up, mut all) = (0.0, 0.0);
    for k in 0..=n {
        let z: f64 = lo + k as f64 * dz;
        let w = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let f = w * (-u_z(h, z) / kt).exp();
        all += f;
        if z > 0.0 {
            up += f;
        } else if z == 0.0 {
            up += 0.5 * f;
        }
    }
    up / all
}

/// The patch with its free node displaced to z = z0, and that node.
fn patch(z0: f64) -> (Membrane, usize, Vec3) {
    let mut mesh = planar_patch(3, 3, 1.0).unwrap();
    let c = (0..mesh.n_nodes()).find(|&i| !mesh.is_frame(i)).unwrap();
    let x0 = mesh.position(c);
    mesh.set_position(c, x0 + Vec3::new(0.0, 0.0, z0));
    (Membrane::new(mesh), c, x0)
}

fn params() -> McParams {
    McParams {
        l_min: 0.3,
        l_max: 1.7,
        step: 0.1,
        seed: 11,
        ..McParams::default()
    }
}

/// Mean and standard error from blocks of `len` samples.
fn blocked(x: &[f64], len: usize) -> (f64, f64, usize) {
    let means: Vec<f64> = x
        .chunks_exact(len)
        .map(|b| b.iter().sum::<f64>() / len as f64)
        .collect();
    let nb = means.len();
    let m = means.iter().sum::<f64>() / nb as f64;
    let var = means.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (nb - 1) as f64;
    (m, (var / nb as f64).sqrt(), nb)
}

/// A ladder's rungs and how long it runs.
struct LadderTest<'a> {
    kts: &'a [f64],
    hs: &'a [f64],
    k_xy: f64,
    /// Moves of the one node between exchanges.
    every: u64,
    rounds: u64,
}

/// Run a ladder and compare every rung's P(z > 0) with the quadrature.
fn check_ladder(t: LadderTest) {
    let (kts, hs) = (t.kts, t.hs);
    let (_, c, x0) = patch(0.0);
    let rungs: Vec<Rung> = kts
        .iter()
        .zip(hs)
        .map(|(&kt, &h)| Rung {
            kt,
            energy: Energy::default(),
            c0: None,
            user: Some(Box::new(DoubleWell {
                c,
                x0,
                h,
                k_xy: t.k_xy,
            })),
        })
        .collect();
    // Every walker starts in the upper (disfavoured) well.
    let starts = (0..rungs.len()).map(|_| patch(A).0).collect();
    let mut ladder = Ladder::new(rungs, starts, &params(), 3).unwrap();
    ladder.flips = false;
    let n = kts.len();
    let every = t.every;
    let mut up: Vec<Vec<f64>> = vec![Vec::new(); n];
    ladder.run(t.rounds / 20, every, |_, _, _| {}).unwrap();
    ladder.clear_round_trips();
    ladder
        .run(t.rounds, every, |r, m, _| {
            let z = m.mesh().position(c).z - x0.z;
            up[r].push(if z > 0.0 { 1.0 } else { 0.0 });
        })
        .unwrap();
    let trips = ladder.round_trips();
    assert!(trips.len() >= 100, "only {} round trips", trips.len());
    let trip = trips.iter().sum::<u64>() as f64 / trips.len() as f64 * every as f64;
    let len = (4.0 * trip) as usize;
    println!(
        "{} round trips, mean {trip:.0} sweeps; blocks of {len}; pair acceptance {:.3?}",
        trips.len(),
        ladder.pair_acceptance()
    );
    for r in 0..n {
        let exact = exact_upper(kts[r], hs[r]);
        let (m, se, nb) = blocked(&up[r], len);
        // The plateau: four times longer blocks, and the uncertainty of
        // their error estimate, se / √(2(n − 1)).
        let (_, se4, nb4) = blocked(&up[r], 4 * len);
        let noise4 = se4 / (2.0 * (nb4 - 1) as f64).sqrt();
        let z = (m - exact) / se;
        println!(
            "rung {r}: kT {} H {}: P(z>0) = {m:.4} ± {se:.4} ({nb} blocks; {se4:.4} ± {noise4:.4} in blocks 4× longer), exact {exact:.4}, {z:+.2} σ",
            kts[r], hs[r]
        );
        assert!(nb >= 80, "{nb} blocks");
        assert!(
            se4 < se + 3.0 * noise4,
            "rung {r}: the error grows with the block length ({se} → {se4} ± {noise4}): the blocks are shorter than the correlation time"
        );
        assert!(z.abs() < 3.0, "rung {r}: {m} ± {se}, exact {exact}");
        assert!(se < 0.03, "rung {r}: error {se} too large to test anything");
    }
}

const KTS: [f64; 7] = [1.0, 1.6, 2.5, 4.0, 6.3, 10.0, 16.0];
/// Barrier height at the coldest rung: the barrier is H + 1 from the lower
/// well and H − 1 from the upper one (tilt ±1), so ≥ 25 kT from both.
const H_COLD: f64 = 26.0;
/// The stiff confinement that the temperature ladder needs (at kT = 16 the
/// node wanders far in z, and the bonds must stay clear of the window).
const K_XY_STIFF: f64 = 1600.0;

#[test]
fn plain_metropolis_stays_in_its_well_at_the_coldest_rung() {
    let (mut m, c, x0) = patch(A);
    let mut dw = DoubleWell {
        c,
        x0,
        h: H_COLD,
        k_xy: K_XY_STIFF,
    };
    let mut mc = flippy::mc::Updater::new(&m, Energy::default(), params()).unwrap();
    let mut upper = 0;
    let n = 400_000;
    for _ in 0..n {
        let mut u: flippy::mc::UserRef = Some(&mut dw);
        mc.move_sweep_with(&mut m, &mut u).unwrap();
        if m.mesh().position(c).z > x0.z {
            upper += 1;
        }
    }
    let exact = exact_upper(1.0, H_COLD);
    println!(
        "plain Metropolis: P(z>0) = {}, exact {exact:.4}",
        upper as f64 / n as f64
    );
    assert!(exact < 0.2);
    assert_eq!(upper, n, "the barrier was crossed");
}

#[test]
fn temperature_exchange_gives_the_exact_well_populations() {
    check_ladder(LadderTest {
        kts: &KTS,
        hs: &[H_COLD; 7],
        k_xy: K_XY_STIFF,
        every: 10,
        rounds: 40_000,
    });
}

/// A ladder of barrier heights at kT = 1, down to a rung with no barrier at
/// all (H = 0.6 < tilt / 1.54), with 100 moves between exchanges so that a
/// walker forgets its well during one visit to the top rungs. The x–y
/// confinement is softer than the temperature test's (at kT = 1 the bonds
/// stay clear of the window at σ_xy = 0.05) so that the node diffuses in z
/// faster: the proposal is a ball, and a stiff x–y term rejects most of it.
#[test]
fn hamiltonian_exchange_over_the_barrier_height_is_exact() {
    check_ladder(LadderTest {
        kts: &[1.0; 5],
        hs: &[H_COLD, 10.0, 4.0, 1.6, 0.6],
        k_xy: 400.0,
        every: 100,
        rounds: 12_000,
    });
}

/// Every swap decision and the acceptance rates, recomputed from the
/// positions before each round with the test's own energy, and from β.
#[test]
fn swap_decisions_recomputed_from_scratch() {
    let hs = [25.0, 12.0, 25.0, 6.0];
    let kts = [1.0, 1.0, 2.0, 3.0];
    let (_, c, x0) = patch(0.0);
    let rungs: Vec<Rung> = (0..4)
        .map(|r| Rung {
            kt: kts[r],
            energy: Energy::default(),
            c0: None,
            user: Some(Box::new(DoubleWell {
                c,
                x0,
                h: hs[r],
                k_xy: K_XY_STIFF,
            })),
        })
        .collect();
    let starts = (0..4)
        .map(|r| patch(if r % 2 == 0 { A } else { -A }).0)
        .collect();
    let mut ladder = Ladder::new(rungs, starts, &params(), 9).unwrap();
    ladder.flips = false;
    ladder.record = true;
    let energy = |h: f64, p: Vec3| {
        DoubleWell {
            c,
            x0,
            h,
            k_xy: K_XY_STIFF,
        }
        .at(p)
    };
    let (mut attempts, mut accepted) = ([0u64; 3], [0u64; 3]);
    for round in 0..4000u64 {
        ladder.sweep(5).unwrap();
        let pos: Vec<Vec3> = (0..4)
            .map(|r| ladder.membrane_at(r).mesh().position(c))
            .collect();
        let before = ladder.swaps.len();
        ladder.exchange().unwrap();
        let recs = &ladder.swaps[before..];
        let pairs: Vec<usize> = ((round % 2) as usize..3).step_by(2).collect();
        assert_eq!(recs.len(), pairs.len(), "even/odd pairs alternate");
        for (rec, &i) in recs.iter().zip(&pairs) {
            assert_eq!((rec.rung, rec.round), (i, round));
            let j = i + 1;
            let (bi, bj) = (1.0 / kts[i], 1.0 / kts[j]);
            let e = [
                energy(hs[i], pos[i]),
                energy(hs[j], pos[j]),
                energy(hs[i], pos[j]),
                energy(hs[j], pos[i]),
            ];
            for (mine, recorded) in e.iter().zip(rec.energies) {
                assert!((mine - recorded).abs() < 1e-9 * (1.0 + mine.abs()));
            }
            assert_eq!(rec.betas, [bi, bj]);
            let delta = bi * e[2] + bj * e[3] - bi * e[0] - bj * e[1];
            let accept = delta <= 0.0 || rec.u < (-delta).exp();
            assert_eq!(accept, rec.accepted, "round {round} pair {i}: Δ = {delta}");
            attempts[i] += 1;
            accepted[i] += accept as u64;
        }
    }
    let rates = ladder.pair_acceptance();
    for i in 0..3 {
        assert_eq!(ladder.pair_attempts()[i], attempts[i]);
        assert_eq!(ladder.pair_accepted()[i], accepted[i]);
        let rate = accepted[i] as f64 / attempts[i] as f64;
        assert_eq!(rates[i], rate);
        assert!(rate > 0.01 && rate < 0.99, "pair {i}: rate {rate}");
    }
    // kT = 0 is refused.
    let bad = vec![
        Rung {
            kt: 1.0,
            energy: Energy::default(),
            c0: None,
            user: None,
        },
        Rung {
            kt: 0.0,
            energy: Energy::default(),
            c0: None,
            user: None,
        },
    ];
    let e = Ladder::new(bad, vec![patch(0.0).0, patch(0.0).0], &params(), 1)
        .err()
        .unwrap();
    assert!(e.contains("kT = 0"), "{e}");
}

/// Native Hamiltonian rungs — κ, a volume target and c0 (a rung parameter,
/// put on the configuration that sits at the rung) — on a 42-node vesicle
/// with flips: every recorded energy re-evaluated from scratch (a fresh
/// `Membrane` built from the configuration's positions and rings with the
/// rung's c0, and `Energy::total` of the rung's terms), every Δ and
/// decision recomputed, and the acceptance rates counted again. This also
/// catches cross energies not recomputed (E_i(x_j) taken as E_j(x_j)) and a
/// c0 that does not follow the rung.
#[test]
fn native_hamiltonian_swaps_recomputed_from_scratch() {
    use flippy::energy::Constraint;
    use flippy::mesh::{icosphere, icosphere_radius_for_bond};
    let mesh = icosphere(1, icosphere_radius_for_bond(1, 1.15)).unwrap();
    let v0 = Membrane::new(mesh.clone()).volume();
    let kappas = [10.0, 9.0, 8.0, 7.0];
    let targets = [v0, v0, 0.98 * v0, 0.96 * v0];
    let c0s = [0.0, 0.05, 0.1, 0.15];
    let kts = [1.0, 1.0, 1.1, 1.2];
    let energy = |r: usize| Energy {
        kappa: Some(kappas[r]),
        volume: Some(Constraint {
            k: 20.0,
            target: targets[r],
        }),
        ..Energy::default()
    };
    let rungs: Vec<Rung> = (0..4)
        .map(|r| Rung {
            kt: kts[r],
            energy: energy(r),
            c0: Some(c0s[r]),
            user: None,
        })
        .collect();
    let starts = (0..4).map(|_| Membrane::new(mesh.clone())).collect();
    let p = McParams {
        step: 0.15,
        seed: 4,
        ..McParams::default()
    };
    let mut ladder = Ladder::new(rungs, starts, &p, 17).unwrap();
    ladder.record = true;
    let scratch = |r: usize, m: &Membrane| {
        let fresh = Membrane::with_c0(m.mesh().clone(), vec![c0s[r]; m.n_nodes()]);
        energy(r).total(&fresh)
    };
    let (mut attempts, mut accepted) = ([0u64; 3], [0u64; 3]);
    for round in 0..600u64 {
        ladder.sweep(2).unwrap();
        // The c0 of the configuration at each rung is the rung's.
        for (r, &c0) in c0s.iter().enumerate() {
            let m = ladder.membrane_at(r);
            assert!(
                m.c0_all().iter().all(|&c| c == c0),
                "round {round}: rung {r} has the wrong c0"
            );
        }
        let confs: Vec<Membrane> = (0..4).map(|r| ladder.membrane_at(r).clone()).collect();
        let before = ladder.swaps.len();
        ladder.exchange().unwrap();
        for rec in &ladder.swaps[before..] {
            let (i, j) = (rec.rung, rec.rung + 1);
            let e = [
                scratch(i, &confs[i]),
                scratch(j, &confs[j]),
                scratch(i, &confs[j]),
                scratch(j, &confs[i]),
            ];
            for (mine, recorded) in e.iter().zip(rec.energies) {
                assert!(
                    (mine - recorded).abs() < 1e-8 * (1.0 + mine.abs()),
                    "round {round} pair {i}: from scratch {mine}, recorded {recorded}"
                );
            }
            let (bi, bj) = (1.0 / kts[i], 1.0 / kts[j]);
            assert_eq!(rec.betas, [bi, bj]);
            let delta = bi * e[2] + bj * e[3] - bi * e[0] - bj * e[1];
            let accept = delta <= 0.0 || rec.u < (-delta).exp();
            assert_eq!(accept, rec.accepted, "round {round} pair {i}: Δ = {delta}");
            attempts[i] += 1;
            accepted[i] += accept as u64;
        }
    }
    let rates = ladder.pair_acceptance();
    println!("pair acceptance {rates:.3?}");
    for i in 0..3 {
        assert_eq!(ladder.pair_attempts()[i], attempts[i]);
        assert_eq!(ladder.pair_accepted()[i], accepted[i]);
        assert!(
            rates[i] > 0.02 && rates[i] < 0.98,
            "pair {i}: rate {}",
            rates[i]
        );
    }
}
