//! Several lipid species that move and demix (issue 18 item 2).
//!
//! - The ΔE of a swap (Kawasaki or non-local) equals the from-scratch energy
//!   difference, for bending with per-species κ and c0 (Meyer, Jülicher,
//!   barycentric), per-species κ_G and the unlike-bond coupling J.
//! - Moves and flips with species: at kT = 0 an update is accepted exactly
//!   when the from-scratch energy does not rise (the preview and the applied
//!   paths), so their local ΔE carries the per-node κ, the Gaussian part and
//!   the bond change of a flip.
//! - Exact enumeration: on a frozen, rippled 4 × 4 periodic patch with four
//!   nodes of species 1, the configurations sampled by Kawasaki and by
//!   non-local swaps follow the Boltzmann weights of all C(16, 4) = 1820
//!   configurations (χ²), at kT = 1 and 2; a sampler whose ΔE misses one
//!   bond fails the same test.
//! - Bad combinations are refused with their reason.

use flippy::energy::{BendingScheme, Energy, LineTension, Species};
use flippy::geometry::Membrane;
use flippy::mc::{McParams, Outcome, SpeciesMoves, Updater, UserEnergy, UserEnergyForm};
use flippy::mesh::{icosphere, icosphere_radius_for_bond, periodic_patch, Mesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::collections::HashMap;

use crate::common;
use common::{blocked_mean, displaced, random_flip};

/// Two species with different κ, c0 and κ_G and a bond coupling.
fn two_species(kappa: f64, j: f64) -> Species {
    Species {
        count: 2,
        kappa: Some(vec![kappa, 12.0 * kappa]),
        c0: Some(vec![0.0, 0.9]),
        kappa_g: Some(vec![0.0, -4.0]),
        j,
    }
}

/// A perturbed 162-node vesicle, species 1 on a random third of the nodes,
/// its species' c0 applied.
fn vesicle_scene(scheme: BendingScheme, seed: u64) -> (Membrane, Energy) {
    let r = icosphere_radius_for_bond(3, 1.15);
    let mut m = Membrane::new(icosphere(3, r).unwrap());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let pos = m
        .mesh()
        .positions()
        .iter()
        .map(|&p| displaced(&mut rng, p, 0.06))
        .collect();
    m.set_positions(pos);
    let s = (0..m.n_nodes())
        .map(|_| (rng.gen::<f64>() < 0.33) as u8)
        .collect();
    m.set_species_all(s).unwrap();
    let e = Energy {
        kappa: Some(2.0),
        scheme,
        species: Some(two_species(2.0, 1.3)),
        ..Energy::default()
    };
    e.species.as_ref().unwrap().apply_c0(&mut m);
    (m, e)
}

/// The energy of `m`'s mesh and species from scratch: a fresh membrane,
/// its species' c0 applied.
fn scratch_energy(e: &Energy, mesh: &Mesh, species: &[u8]) -> f64 {
    let mut f = Membrane::new(mesh.clone());
    f.set_species_all(species.to_vec()).unwrap();
    if let Some(s) = &e.species {
        s.apply_c0(&mut f);
    }
    e.total(&f)
}

fn params(kt: f64, seed: u64) -> McParams {
    McParams {
        kt,
        l_min: 0.8,
        l_max: 1.7,
        step: 0.12,
        seed,
        ..McParams::default()
    }
}

/// The swap ΔE equals the from-scratch energy difference (to 1e-9 of the
/// energy scale) for unlike neighbours and unlike distant pairs, in the
/// three schemes with c0.
#[test]
fn swap_delta_equals_the_energy_difference_from_scratch() {
    for scheme in [
        BendingScheme::Meyer,
        BendingScheme::Julicher,
        BendingScheme::Barycentric,
    ] {
        let (mut m, e) = vesicle_scene(scheme, 3);
        let mc = Updater::new(&m, e.clone(), params(1.0, 1)).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let e0 = scratch_energy(&e, m.mesh(), m.species_all());
        let (mut near, mut far) = (0, 0);
        let mut worst: f64 = 0.0;
        while near + far < 200 {
            let i = rng.gen_range(0..m.n_nodes());
            let j = if near <= far {
                let ring = m.mesh().ring(i);
                ring[rng.gen_range(0..ring.len())] as usize
            } else {
                rng.gen_range(0..m.n_nodes())
            };
            if m.species(i) == m.species(j) {
                continue;
            }
            if m.mesh().bonded(i, j) {
                near += 1;
            } else {
                far += 1;
            }
            let d = mc.swap_delta(&mut m, i, j);
            let mut s = m.species_all().to_vec();
            s.swap(i, j);
            let e1 = scratch_energy(&e, m.mesh(), &s);
            let err = (d - (e1 - e0)).abs();
            worst = worst.max(err);
            assert!(
                err < 1e-9 * e0.abs().max(1.0),
                "{}: swap {i}–{j}: ΔE {d} vs {}",
                scheme.name(),
                e1 - e0
            );
            assert!(d.abs() > 1e-3, "a swap that changes nothing tests nothing");
        }
        println!("{}: worst |ΔE − Δ(total)| = {worst:.2e}", scheme.name());
    }
}

/// A user term that is zero: it forces the applied (not previewed) path.
struct Zero;
impl UserEnergy for Zero {
    fn node_energy(&mut self, _: usize, _: &Membrane) -> Result<f64, String> {
        Ok(0.0)
    }
    fn form(&self) -> UserEnergyForm {
        UserEnergyForm::PerNode
    }
}

/// At kT = 0 a move, flip or swap is accepted exactly when the energy from
/// scratch does not rise: the local ΔE has the right sign on every attempt
/// (ties within 1e-9 excepted), in the preview and the applied paths.
#[test]
fn moves_flips_and_swaps_accept_by_the_from_scratch_energy() {
    for (scheme, user) in [
        (BendingScheme::Meyer, false),
        (BendingScheme::Meyer, true),
        (BendingScheme::Julicher, false),
    ] {
        let (mut m, e) = vesicle_scene(scheme, 5);
        // A wide bond window, so that flips reach the Metropolis test.
        let p = McParams {
            l_max: 2.4,
            ..params(0.0, 2)
        };
        let mut mc = Updater::new(&m, e.clone(), p).unwrap();
        if user {
            mc.user = Some(Box::new(Zero));
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(13);
        let mut counts = [[0usize; 2]; 3];
        for k in 0..3000 {
            let before = m.clone();
            let e0 = scratch_energy(&e, m.mesh(), m.species_all());
            let i = rng.gen_range(0..m.n_nodes());
            let kind = k % 3;
            // The update's energy from scratch, computed on a copy.
            let (out, e_trial) = match kind {
                0 => {
                    let d = displaced(&mut rng, Vec3::zeros(), 0.1);
                    let mut mesh = m.mesh().clone();
                    mesh.set_position(i, mesh.position(i) + d);
                    let et = scratch_energy(&e, &mesh, m.species_all());
                    (mc.move_node_by(&mut m, i, d).unwrap(), et)
                }
                1 => match random_flip(&m, &mut rng, i) {
                    Some(t) => {
                        let mut mesh = m.mesh().clone();
                        mesh.flip(t);
                        let et = scratch_energy(&e, &mesh, m.species_all());
                        (mc.flip_edge(&mut m, t.i, t.j).unwrap(), et)
                    }
                    None => continue,
                },
                _ => {
                    let j = rng.gen_range(0..m.n_nodes());
                    if m.species(i) == m.species(j) {
                        continue;
                    }
                    let mut s = m.species_all().to_vec();
                    s.swap(i, j);
                    let et = scratch_energy(&e, m.mesh(), &s);
                    (mc.swap_nodes(&mut m, i, j).unwrap(), et)
                }
            };
            let de = e_trial - e0;
            let tie = 1e-9 * e0.abs();
            match out {
                Outcome::Accepted => {
                    counts[kind][0] += 1;
                    assert!(
                        de <= tie,
                        "{} (user {user}): accepted kind {kind} raised E by {de}",
                        scheme.name()
                    );
                    let e1 = scratch_energy(&e, m.mesh(), m.species_all());
                    assert!((e1 - e_trial).abs() <= tie, "the state is the trial one");
                }
                Outcome::Metropolis => {
                    counts[kind][1] += 1;
                    assert!(
                        de >= -tie,
                        "{} (user {user}): rejected kind {kind} would lower E by {}",
                        scheme.name(),
                        -de
                    );
                    assert_eq!(m.species_all(), before.species_all());
                    assert_eq!(m.mesh().positions(), before.mesh().positions());
                    assert_eq!(m.c0_all(), before.c0_all());
                }
                _ => {}
            }
        }
        println!(
            "{} (user {user}): [accepted, rejected] moves {:?}, flips {:?}, swaps {:?}",
            scheme.name(),
            counts[0],
            counts[1],
            counts[2]
        );
        for (kind, c) in counts.iter().enumerate() {
            assert!(c[0] > 15 && c[1] > 30, "kind {kind}: {c:?}");
        }
    }
}

/// The frozen patch of the enumeration: a 4 × 4 periodic lattice, rippled
/// (fixed random heights and in-plane jitter), so that each node's bending
/// and angle deficit differ and the per-species κ, c0 and κ_G all shape the
/// distribution along with J.
fn frozen_patch() -> Membrane {
    let base = periodic_patch(4, 4, 1.0).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(41);
    let pos = base
        .positions()
        .iter()
        .map(|&p| {
            p + Vec3::new(
                rng.gen_range(-0.06..0.06),
                rng.gen_range(-0.06..0.06),
                rng.gen_range(-0.25..0.25),
            )
        })
        .collect::<Vec<_>>();
    let mut mesh = base.clone();
    for (i, p) in pos.into_iter().enumerate() {
        mesh.set_position(i, p);
    }
    Membrane::new(mesh)
}

fn patch_energy() -> Energy {
    Energy {
        kappa: Some(1.0),
        species: Some(Species {
            count: 2,
            kappa: Some(vec![1.0, 3.0]),
            c0: Some(vec![0.0, 0.7]),
            kappa_g: Some(vec![0.0, -1.5]),
            j: 0.6,
        }),
        ..Energy::default()
    }
}

/// Every configuration of `minority` nodes of species 1 among `n`, with its
/// energy from scratch.
struct Configs {
    index: HashMap<Vec<u8>, usize>,
    energies: Vec<f64>,
}

fn enumerate(m: &Membrane, e: &Energy, minority: usize) -> Configs {
    let n = m.n_nodes();
    let (mut index, mut energies) = (HashMap::new(), Vec::new());
    for mask in 0u32..(1 << n) {
        if mask.count_ones() as usize != minority {
            continue;
        }
        let s: Vec<u8> = (0..n).map(|i| ((mask >> i) & 1) as u8).collect();
        energies.push(scratch_energy(e, m.mesh(), &s));
        index.insert(s, energies.len() - 1);
    }
    Configs { index, energies }
}

/// χ² (bins of < 5 expected pooled) of `samples` configurations against
/// the Boltzmann weights at `kt`, as a Wilson–Hilferty z-score, and the mean
/// energy's deviation in blocked standard errors.
fn chi2(
    label: &str,
    exact: &Configs,
    kt: f64,
    m: &mut Membrane,
    sweep: &mut dyn FnMut(&mut Membrane),
    samples: usize,
    thin: usize,
) -> (f64, f64) {
    for _ in 0..500 {
        sweep(m);
    }
    let mut counts = vec![0usize; exact.energies.len()];
    let mut es = Vec::with_capacity(samples * thin);
    for k in 0..samples * thin {
        sweep(m);
        let at = exact.index[m.species_all()];
        es.push(exact.energies[at]);
        if k % thin == 0 {
            counts[at] += 1;
        }
    }
    let e_min = exact.energies.iter().cloned().fold(f64::MAX, f64::min);
    let w: Vec<f64> = exact
        .energies
        .iter()
        .map(|e| (-(e - e_min) / kt).exp())
        .collect();
    let z: f64 = w.iter().sum();
    let (mut c2, mut bins, mut po, mut pe) = (0.0, 0, 0.0, 0.0);
    for (s, &wi) in w.iter().enumerate() {
        let ex = samples as f64 * wi / z;
        let o = counts[s] as f64;
        if ex < 5.0 {
            po += o;
            pe += ex;
        } else {
            c2 += (o - ex).powi(2) / ex;
            bins += 1;
        }
    }
    if pe > 0.0 {
        c2 += (po - pe).powi(2) / pe;
        bins += 1;
    }
    let k = (bins - 1) as f64;
    let zc = ((c2 / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    let e_exact: f64 = w
        .iter()
        .zip(&exact.energies)
        .map(|(a, b)| a * b)
        .sum::<f64>()
        / z;
    let (e_mean, se) = blocked_mean(&es);
    let mean = es.iter().sum::<f64>() / es.len() as f64;
    let var = es.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / es.len() as f64;
    let g = se * se * es.len() as f64 / var;
    let ze = (e_mean - e_exact) / se;
    println!(
        "{label}: {samples} samples every {thin} sweeps (inefficiency {g:.2}): χ² = {c2:.1}, \
         {bins} bins, z = {zc:.2}; ⟨E⟩ = {e_mean:.4} ± {se:.4} vs exact {e_exact:.4} ({ze:+.2} σ)"
    );
    assert!(
        g < thin as f64,
        "{label}: inefficiency {g:.2} ≥ thinning {thin}"
    );
    (zc, ze)
}

/// Exact enumeration of the 1820 configurations of four species-1 nodes on
/// the frozen 4 × 4 patch against the engine's Kawasaki and non-local swaps
/// (no moves, no flips) at kT = 1 and 2; then the test's own Kawasaki
/// sampler, right (passes) and with a ΔE that misses one bond of node i
/// (fails).
#[test]
fn swap_sampling_matches_exact_enumeration() {
    let start = {
        let mut m = frozen_patch();
        let mut s = vec![0u8; m.n_nodes()];
        for i in [0, 5, 10, 15] {
            s[i] = 1;
        }
        m.set_species_all(s).unwrap();
        patch_energy().species.unwrap().apply_c0(&mut m);
        m
    };
    let e = patch_energy();
    let exact = enumerate(&start, &e, 4);
    let (lo, hi) = exact
        .energies
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    println!(
        "{} configurations, energies {lo:.3} … {hi:.3}",
        exact.energies.len()
    );
    assert_eq!(exact.energies.len(), 1820);
    assert!(
        hi - lo > 6.0,
        "energies span too little to test the weights"
    );
    let samples = 40_000;
    for kt in [1.0, 2.0] {
        for (name, moves) in [
            (
                "kawasaki",
                SpeciesMoves {
                    kawasaki: 1.0,
                    ..SpeciesMoves::default()
                },
            ),
            (
                "non-local",
                SpeciesMoves {
                    swaps: 1.0,
                    ..SpeciesMoves::default()
                },
            ),
        ] {
            let mut m = start.clone();
            let mut mc = Updater::new(&m, e.clone(), params(kt, 7)).unwrap();
            mc.set_species_moves(moves).unwrap();
            // Local Kawasaki dynamics decorrelates slower (measured
            // inefficiencies are printed).
            let thin = if moves.kawasaki > 0.0 { 12 } else { 4 };
            let (z, ze) = chi2(
                &format!("kT = {kt}, {name}"),
                &exact,
                kt,
                &mut m,
                &mut |m| mc.species_sweep(m).unwrap(),
                samples,
                thin,
            );
            assert!(z < 3.09, "kT = {kt}, {name}: χ² z = {z:.2}");
            assert!(ze.abs() < 3.5, "kT = {kt}, {name}: ⟨E⟩ off by {ze:.2} σ");
        }
    }
    // The test's own Kawasaki sweep: ΔE from the engine (`swap_delta`),
    // optionally minus the bond change of node i's first neighbour.
    for (broken, seed) in [(false, 3), (true, 4)] {
        let kt = 1.0;
        let mut m = start.clone();
        let mc = Updater::new(&m, e.clone(), params(kt, 7)).unwrap();
        let sp = e.species.clone().unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut sweep = |m: &mut Membrane| {
            for _ in 0..m.n_nodes() {
                let i = rng.gen_range(0..m.n_nodes());
                let ring = m.mesh().ring(i);
                let j = ring[rng.gen_range(0..ring.len())] as usize;
                if m.species(i) == m.species(j) {
                    continue;
                }
                let mut de = mc.swap_delta(m, i, j);
                let n = m.mesh().ring(i)[0] as usize;
                if broken && n != j {
                    let sn = m.species(n);
                    let change = (sn != m.species(j)) as i32 - (sn != m.species(i)) as i32;
                    de -= sp.j * change as f64;
                }
                if de <= 0.0 || rng.gen::<f64>() < (-de / kt).exp() {
                    m.swap_species(i, j);
                    sp.apply_c0(m);
                }
            }
        };
        let (z, ze) = chi2(
            &format!("test sampler, broken = {broken}"),
            &exact,
            kt,
            &mut m,
            &mut sweep,
            samples,
            12,
        );
        let caught = z > 3.09 || ze.abs() > 3.5;
        assert_eq!(
            caught, broken,
            "broken = {broken}: z = {z:.2}, ⟨E⟩ {ze:.2} σ"
        );
    }
}

/// Combinations that cannot work are refused, naming the reason.
#[test]
fn bad_species_scenes_are_refused() {
    let (m, e) = vesicle_scene(BendingScheme::Meyer, 9);
    let refuse = |e: &Energy, m: &Membrane, want: &str| {
        let msg = Updater::new(m, e.clone(), params(1.0, 1))
            .err()
            .unwrap_or_default();
        assert!(msg.contains(want), "wanted “{want}”, got “{msg}”");
    };
    let mut kn = e.clone();
    kn.scheme = BendingScheme::KantorNelson;
    refuse(&kn, &m, "kantor_nelson scheme: it is an energy of edges");
    let mut line = e.clone();
    line.line = Some(LineTension::new(m.mesh(), 1.0, &[0, 1, 2]).unwrap());
    refuse(&line, &m, "cannot be combined with line_tension");
    let mut no_helfrich = e.clone();
    no_helfrich.kappa = None;
    refuse(&no_helfrich, &m, "needs a helfrich term");
    let bare = Membrane::new(m.mesh().clone());
    refuse(&e, &bare, "the mesh has no species assigned");
    let mut wrong_c0 = m.clone();
    let i = (0..m.n_nodes()).find(|&i| m.species(i) == 1).unwrap();
    wrong_c0.set_c0(i, 0.1);
    refuse(
        &e,
        &wrong_c0,
        &format!("node {i} has c0 = 0.1 but its species 1 has c0 = 0.9"),
    );
    let mut three = m.clone();
    three.set_species(0, 2);
    refuse(
        &e,
        &three,
        "node 0 is of species 2 but the energy has 2 species",
    );
    let mut short = e.clone();
    short.species.as_mut().unwrap().kappa = Some(vec![1.0]);
    refuse(&short, &m, "`kappa` has 1 values for 2 species");
    // Species moves without a species term.
    let mut mc = Updater::new(&bare, Energy::default(), params(1.0, 1)).unwrap();
    let msg = mc
        .set_species_moves(SpeciesMoves {
            kawasaki: 1.0,
            ..SpeciesMoves::default()
        })
        .unwrap_err();
    assert!(msg.contains("need a species energy term"), "{msg}");
}

/// Binder cumulant U = 1 − ⟨m⁴⟩/(3⟨m²⟩²) of the frozen flat L × L periodic
/// triangular lattice with J per unlike bond, under semi-grand species flips
/// at Δμ = 0 (the Ising model with J_s = J/2), and its blocked error.
fn binder(l: usize, kt: f64, equil: usize, sweeps: usize, seed: u64) -> (f64, f64) {
    let mut m = Membrane::new(periodic_patch(l, l, 1.0).unwrap());
    let n = m.n_nodes();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    m.set_species_all((0..n).map(|_| rng.gen_range(0..2u8)).collect())
        .unwrap();
    let e = Energy {
        species: Some(Species {
            count: 2,
            kappa: None,
            c0: None,
            kappa_g: None,
            j: 1.0,
        }),
        ..Energy::default()
    };
    let mut mc = Updater::new(&m, e, params(kt, seed)).unwrap();
    mc.set_species_moves(SpeciesMoves {
        flips: 1.0,
        ..SpeciesMoves::default()
    })
    .unwrap();
    for _ in 0..equil {
        mc.species_sweep(&mut m).unwrap();
    }
    let (mut m2, mut m4) = (Vec::with_capacity(sweeps), Vec::with_capacity(sweeps));
    for _ in 0..sweeps {
        mc.species_sweep(&mut m).unwrap();
        let ones = m.species_all().iter().filter(|&&s| s == 1).count() as f64;
        let mag = (2.0 * ones - n as f64) / n as f64;
        m2.push(mag * mag);
        m4.push(mag.powi(4));
    }
    // U from 20 blocks: the spread of the block values gives the error.
    let blocks = 20;
    let b = sweeps / blocks;
    let u_of = |a: &[f64], c: &[f64]| {
        let (s2, s4) = (
            a.iter().sum::<f64>() / a.len() as f64,
            c.iter().sum::<f64>() / c.len() as f64,
        );
        1.0 - s4 / (3.0 * s2 * s2)
    };
    let us: Vec<f64> = (0..blocks)
        .map(|k| u_of(&m2[k * b..(k + 1) * b], &m4[k * b..(k + 1) * b]))
        .collect();
    let mean = us.iter().sum::<f64>() / blocks as f64;
    let var = us.iter().map(|u| (u - mean).powi(2)).sum::<f64>() / (blocks - 1) as f64;
    (u_of(&m2, &m4), (var / blocks as f64).sqrt())
}

/// The demixing transition of the frozen flat lattice lies at the triangular
/// Ising critical point kT_c = 4J_s/ln 3 = 2J/ln 3 ≈ 1.820 J: the Binder
/// cumulants of L = 8 and L = 16 cross within 3 % of it. Long (minutes):
/// `cargo test --release --test library species:: -- --ignored --nocapture`; the
/// measured table is in docs/conventions.md.
#[test]
#[ignore]
fn demixing_transition_is_at_the_triangular_ising_critical_point() {
    let tc = 2.0 / 3f64.ln();
    let temps = [1.70, 1.76, 1.82, 1.88, 1.94];
    let sizes = [(8usize, 40_000usize), (16, 120_000)];
    let mut u = vec![vec![0.0; temps.len()]; sizes.len()];
    println!("| kT/J | U(L = 8) | U(L = 16) |\n| ---: | ---: | ---: |");
    for (t, &kt) in temps.iter().enumerate() {
        let mut row = format!("| {kt:.2} |");
        for (s, &(l, sweeps)) in sizes.iter().enumerate() {
            let (v, err) = binder(l, kt, 5000, sweeps, 17 + t as u64 * 10 + s as u64);
            u[s][t] = v;
            row += &format!(" {v:.4} ± {err:.4} |");
        }
        println!("{row}");
    }
    // The crossing: where U(16) − U(8) changes sign (linear between grid points).
    let d: Vec<f64> = (0..temps.len()).map(|t| u[1][t] - u[0][t]).collect();
    let k = (0..temps.len() - 1)
        .find(|&k| d[k] > 0.0 && d[k + 1] <= 0.0)
        .expect("the cumulants of the two sizes do not cross on the grid");
    let cross = temps[k] + (temps[k + 1] - temps[k]) * d[k] / (d[k] - d[k + 1]);
    println!(
        "crossing at kT = {cross:.4} J; exact {tc:.4} J ({:+.2} %)",
        100.0 * (cross / tc - 1.0)
    );
    assert!((cross / tc - 1.0).abs() < 0.03, "crossing {cross} vs {tc}");
}

/// A run with species, swaps and a lowered script energy that reads
/// `node.species`, checkpointed every 100 sweeps and resumed from sweep 100
/// in a new process: the final mesh, the trace and the species (saved by the
/// script) are byte-identical to the uninterrupted run's; the checkpoint
/// carries the species.
#[test]
fn resume_with_species_is_bit_identical() {
    let d = common::scratch_dir("species", "resume");
    let s = common::write_script(
        d.path(),
        "species.rhai",
        r#"
const SWEEPS = 300;
let mesh = icosphere(3, icosphere_radius(3, 1.2));
mesh.set_species_random(#{ counts: [110, 52], seed: 4 });
fn tilt(node, mesh, params) { if node.species == 1 { params.g * node.z } else { 0.0 } }
let e = helfrich(#{ kappa: 5.0 }) + species(#{ kappa: [5.0, 9.0], c0: [0.0, 0.5], kappa_g: [0.0, -2.0], j: 1.0 })
      + area_constraint(#{ k: 100.0, target: mesh.area }) + node_energy(Fn("tilt"), #{ g: 0.3 });
let mc = metropolis(mesh, e, #{ l_min: 1.0, l_max: 1.7, step: 0.15, seed: 3, kawasaki: 0.5, swaps: 0.2 });
mc.run(SWEEPS, 50);
save_egg(mesh, "final.json");
save_trace(mc, "trace.csv");
let rows = [];
for i in 0..mesh.nodes { rows.push([mesh.node(i).species]); }
save_csv("species.csv", ["species"], rows);
save_csv("counts.csv", ["unlike", "domains", "accepted"], [[mesh.unlike_bonds, mesh.domains(1), mc.stats.species.accepted]]);
"#,
    );
    let rt = common::resume_round_trip(
        &s,
        d.path(),
        &["final.json", "trace.csv", "species.csv", "counts.csv"],
    );
    let ck = std::fs::read_to_string(&rt.checkpoint).unwrap();
    assert!(
        ck.contains("\"species\""),
        "the checkpoint carries the species"
    );
    assert!(
        ck.contains("\"kawasaki\""),
        "the checkpoint carries the swap rates"
    );
    let stderr = String::from_utf8_lossy(&rt.first.stderr);
    // `node.species` lowers: no notice that the function runs interpreted
    // (a function using `mesh.species_counts`, which lowering lacks, gets one).
    assert!(!stderr.contains("runs in the Rhai interpreter"), "{stderr}");
}

/// Script errors name the problem: an unknown key of `species`, lists of
/// the wrong length, a species id out of range, a composition that does not
/// fit the mesh, swap rates without species.
#[test]
fn species_script_errors_are_clear() {
    let d = common::scratch_dir("species", "errors");
    let head = "let mesh = icosphere(3, icosphere_radius(3, 1.2));\n";
    for (body, want) in [
        (
            "let e = species(#{ kapa: [1.0, 2.0] });",
            "species: unknown parameter `kapa` (did you mean `kappa`?)",
        ),
        (
            "let e = species(#{ kappa: [1.0, 2.0], c0: [0.0] });",
            "species: `c0` has 1 values for 2 species",
        ),
        ("mesh.set_species([0, 1], 300);", "set_species: species must be 0 … 254, got 300"),
        (
            "mesh.set_species_random(#{ counts: [100, 10] });",
            "`counts` sum to 110, but the mesh has 162 nodes",
        ),
        (
            "let mc = metropolis(mesh, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.7, kawasaki: 1.0 });",
            "kawasaki / swaps / species_flips need a species energy term",
        ),
        (
            "let mc = metropolis(mesh, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.7, kawasaky: 1.0 });",
            "unknown parameter `kawasaky` (did you mean `kawasaki`?)",
        ),
    ] {
        let s = common::write_script(d.path(), "bad.rhai", &format!("{head}{body}\n"));
        let out = common::run_quiet(&s, &d.path().join("out"), &[]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{body}: ran");
        assert!(stderr.contains(want), "{body}: wanted “{want}”, got {stderr}");
        assert!(stderr.contains("bad.rhai:2"), "{body}: no line in {stderr}");
    }
}
