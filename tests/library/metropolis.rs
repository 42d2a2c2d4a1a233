//! The samplers draw from the Boltzmann distribution: a trapped node's ⟨Δx²⟩ = kT/k
//! per axis, a node under bending energy and an active bond window against a 3-D
//! quadrature of exp(−E/kT), exact enumeration of flip-reachable triangulations against the sampled
//! histogram (χ² test) for the corrected flip modes, and flip validity is symmetric
//! (a valid flip's reverse is valid), which detailed balance needs.

use flippy::energy::{Constraint, Energy, External};
use flippy::geometry::Membrane;
use flippy::mc::{FlipMode, McParams, MoveShape, Outcome, Updater, UserEnergy, UserEnergyForm};
use flippy::mesh::{icosphere, icosphere_radius_for_bond, planar_patch, Mesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::collections::HashMap;

use crate::common;
use common::blocked_mean;

/// (a) One free node in a harmonic trap: ⟨Δx²⟩ = ⟨Δy²⟩ = ⟨Δz²⟩ = kT/k, at
/// kT = 0.4, 1 and 2.5.
///
/// The 3 × 3 patch's only interior node has six bonds of length 1 and two
/// non-bonded nodes at √3. With k = 100 kT (σ = 0.1 per axis at every
/// temperature) a bond leaves [0.3, 1.7] or the hard core (0.3) is touched only
/// beyond 7σ, a weight below 10⁻¹⁰: the truncation of the Gaussian is far below
/// the statistical error. Scaling k with kT keeps the geometry of the test the
/// same while the engine's kT changes: an acceptance that drops kT samples
/// ⟨Δx²⟩ = 1/k (0.025 and 0.004 instead of 0.01 at kT = 0.4 and 2.5), one that
/// squares it kT²/k, both tens of standard errors away.
#[test]
fn trapped_node_has_equipartition_moments() {
    for (kt, seed) in [(0.4, 4), (1.0, 5), (2.5, 6)] {
        trapped_node_at(kt, seed);
    }
}

fn trapped_node_at(kt: f64, seed: u64) {
    let mesh = planar_patch(3, 3, 1.0).unwrap();
    let free: Vec<usize> = (0..mesh.n_nodes()).filter(|&i| !mesh.is_frame(i)).collect();
    assert_eq!(free.len(), 1);
    let c = free[0];
    let x0 = mesh.position(c);
    let k = 100.0 * kt;
    let energy = Energy {
        external: vec![External::Trap {
            nodes: vec![c as u32],
            anchors: vec![[x0.x, x0.y, x0.z]],
            k,
        }],
        ..Energy::default()
    };
    let mut m = Membrane::new(mesh);
    for shape in [MoveShape::Cube, MoveShape::Ball] {
        let params = McParams {
            kt,
            l_min: 0.3,
            l_max: 1.7,
            step: 0.2,
            move_shape: shape,
            seed,
            ..McParams::default()
        };
        let mut mc = Updater::new(&m, energy.clone(), params).unwrap();
        for _ in 0..10_000 {
            mc.move_node(&mut m, c).unwrap();
        }
        let n = 1 << 20;
        let mut sq = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        #[allow(clippy::needless_range_loop)]
        for s in 0..n {
            mc.move_node(&mut m, c).unwrap();
            let d = m.mesh().position(c) - x0;
            for a in 0..3 {
                sq[a][s] = d[a] * d[a];
            }
        }
        let acc = mc.stats().moves.acceptance();
        // Proposals beyond the window need the node 5σ out first: a handful in
        // 2·10⁶, each for a configuration of Boltzmann weight < 10⁻¹⁰.
        let out = mc.stats().moves.bond_length + mc.stats().moves.hard_core;
        assert!(out < 100, "{out} moves hit the bond window");
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            let (mean, se) = blocked_mean(&sq[a]);
            let z = (mean - kt / k) / se;
            println!("kT = {kt}, {shape:?}: ⟨Δ{name}²⟩ = {mean:.6} ± {se:.6} (kT/k = {}), {z:+.2} σ; acceptance {acc:.3}", kt / k);
            assert!(
                z.abs() < 3.0,
                "kT = {kt}: ⟨Δ{name}²⟩ = {mean} ± {se}, expected {}",
                kt / k
            );
            assert!(
                se < 0.01 * kt / k,
                "standard error {se} too large to test anything"
            );
        }
    }
}

/// Whether the Updater accepts flipping `i–j` of `m` when the energy is zero
/// (then every valid flip is accepted without drawing a random number).
fn flip_valid(m: &Membrane, i: usize, j: usize, params: &McParams) -> bool {
    let mut c = m.clone();
    let mut u = Updater::new(&c, Energy::new(), params.clone()).unwrap();
    u.flip_edge(&mut c, i, j).unwrap() == Outcome::Accepted
}

/// For every edge whose flip is topologically possible, the flip's validity
/// must equal its reverse's validity in the flipped state; otherwise the
/// proposal of the reverse move has probability zero and detailed balance fails.
fn count_asymmetric(mesh: &Mesh, params: &McParams) -> (usize, usize) {
    let m = Membrane::new(mesh.clone());
    let (mut valid, mut asym) = (0, 0);
    for [i, j] in mesh.edges() {
        let (i, j) = (i as usize, j as usize);
        let Some(t) = mesh.flip_topology(i, j) else {
            continue;
        };
        if t.k == t.l || mesh.bonded(t.k, t.l) || mesh.valence(i) <= 3 || mesh.valence(j) <= 3 {
            continue;
        }
        let mut flipped = mesh.clone();
        flipped.flip(t);
        let fwd = flip_valid(&m, i, j, params);
        let rev = flip_valid(&Membrane::new(flipped), t.k, t.l, params);
        valid += fwd as usize;
        if fwd != rev {
            asym += 1;
        }
    }
    (valid, asym)
}

#[test]
fn flip_validity_is_symmetric() {
    // A bond window wide enough for every jittered bond, so the length rule
    // (which lets a bond outside the window be flipped away) does not enter.
    let params = McParams {
        l_min: 0.3,
        l_max: 3.0,
        ..McParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(17);
    let mut jitter = |mesh: &Mesh, amp: f64| -> Mesh {
        let pos: Vec<Vec3> = mesh
            .positions()
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if mesh.is_frame(i) || amp == 0.0 {
                    *p
                } else {
                    p + Vec3::new(
                        rng.gen_range(-amp..amp),
                        rng.gen_range(-amp..amp),
                        rng.gen_range(-amp..amp),
                    )
                }
            })
            .collect();
        let rings = (0..mesh.n_nodes()).map(|i| mesh.ring(i).to_vec()).collect();
        let frame = (0..mesh.n_nodes()).map(|i| mesh.is_frame(i)).collect();
        Mesh::from_rings(pos, rings, frame, mesh.boundary()).unwrap()
    };
    let sphere = icosphere(3, icosphere_radius_for_bond(3, 1.0)).unwrap();
    let patch = planar_patch(8, 8, 1.0).unwrap();
    let mut total_asym = 0;
    for (name, base) in [("icosphere(3)", &sphere), ("planar_patch(8, 8)", &patch)] {
        for amp in [0.0, 0.2, 0.4] {
            let mesh = jitter(base, amp);
            let (valid, asym) = count_asymmetric(&mesh, &params);
            println!("{name}, jitter {amp}: {valid} valid flips, {asym} with a different validity of the reverse");
            total_asym += asym;
        }
    }
    assert_eq!(total_asym, 0, "flip validity is not symmetric");
}

/// Valence energy ε (v_i − 6)² per node: depends on connectivity only.
struct ValenceEnergy {
    eps: f64,
}

impl UserEnergy for ValenceEnergy {
    fn node_energy(&mut self, node: usize, m: &Membrane) -> Result<f64, String> {
        Ok(self.eps * (m.mesh().valence(node) as f64 - 6.0).powi(2))
    }
    fn form(&self) -> UserEnergyForm {
        UserEnergyForm::PerNode
    }
}

fn key(mesh: &Mesh) -> Vec<[u32; 2]> {
    let mut e = mesh.edges();
    e.sort_unstable();
    e
}

fn valence_energy(mesh: &Mesh, eps: f64) -> f64 {
    (0..mesh.n_nodes())
        .map(|i| eps * (mesh.valence(i) as f64 - 6.0).powi(2))
        .sum()
}

/// The exact flip-only distribution of a frozen patch: every triangulation
/// reachable by valid flips from the start (BFS, validity decided by the
/// Updater itself), its energy and its Boltzmann weight at the params' kT.
struct Exact {
    index: HashMap<Vec<[u32; 2]>, usize>,
    energies: Vec<f64>,
    weights: Vec<f64>,
}

impl Exact {
    fn enumerate(
        start: &Membrane,
        params: &McParams,
        energy_of: &dyn Fn(&Membrane) -> f64,
    ) -> Exact {
        let mut index = HashMap::new();
        let mut states = vec![start.clone()];
        let mut energies = vec![energy_of(start)];
        index.insert(key(start.mesh()), 0);
        let mut head = 0;
        while head < states.len() {
            let s = states[head].clone();
            head += 1;
            for [i, j] in s.mesh().edges() {
                let mut c = s.clone();
                let mut u = Updater::new(&c, Energy::new(), params.clone()).unwrap();
                if u.flip_edge(&mut c, i as usize, j as usize).unwrap() == Outcome::Accepted {
                    let k = key(c.mesh());
                    if let std::collections::hash_map::Entry::Vacant(slot) = index.entry(k) {
                        slot.insert(states.len());
                        // From scratch: a fresh membrane of the flipped mesh.
                        energies.push(energy_of(&Membrane::new(c.mesh().clone())));
                        states.push(c);
                    }
                }
            }
        }
        let weights = energies
            .iter()
            .map(|e| (-(e - energies[0]) / params.kt).exp())
            .collect();
        Exact {
            index,
            energies,
            weights,
        }
    }

    fn mean_energy(&self) -> f64 {
        let z: f64 = self.weights.iter().sum();
        self.weights
            .iter()
            .zip(&self.energies)
            .map(|(w, e)| w * e)
            .sum::<f64>()
            / z
    }
}

/// What a flip sampling run gave: the Wilson–Hilferty z-score of its χ²
/// against the exact weights, the z-score of its mean energy, and the
/// statistical inefficiency g of the energy per sweep.
struct FlipRun {
    z: f64,
    z_e: f64,
    g: f64,
}

/// Sample with `sweep` (one flip sweep per call), recording the state every
/// `thin` sweeps; χ² with bins of fewer than 5 expected counts pooled
/// (p > 0.001 ⇔ z < 3.09), and the mean energy (blocked error over every
/// sweep) against its exact value. Every sweep's state must be one the
/// enumeration found.
fn chi2_flip_sampling(
    label: &str,
    mc: &mut Updater,
    m: &mut Membrane,
    sweep: &mut dyn FnMut(&mut Updater, &mut Membrane),
    exact: &Exact,
    samples: usize,
    thin: usize,
) -> FlipRun {
    for _ in 0..200 {
        sweep(mc, m);
    }
    let mut counts = vec![0usize; exact.weights.len()];
    let mut energies = Vec::with_capacity(samples * thin);
    for s in 0..samples * thin {
        sweep(mc, m);
        let &at = exact
            .index
            .get(&key(m.mesh()))
            .expect("sampler reached a triangulation the enumeration did not");
        energies.push(exact.energies[at]);
        if s % thin == 0 {
            counts[at] += 1;
        }
    }
    // Statistical inefficiency of the energy per sweep, to justify the thinning.
    let (e_mean, se) = blocked_mean(&energies);
    let mean = energies.iter().sum::<f64>() / energies.len() as f64;
    let var = energies.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / energies.len() as f64;
    let g = se * se * energies.len() as f64 / var;
    let z_total: f64 = exact.weights.iter().sum();
    let (mut chi2, mut bins) = (0.0, 0);
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    for (s, &w) in exact.weights.iter().enumerate() {
        let e = samples as f64 * w / z_total;
        let o = counts[s] as f64;
        if e < 5.0 {
            pool_o += o;
            pool_e += e;
        } else {
            chi2 += (o - e) * (o - e) / e;
            bins += 1;
        }
    }
    if pool_e > 0.0 {
        chi2 += (pool_o - pool_e).powi(2) / pool_e;
        bins += 1;
    }
    let dof = bins - 1;
    let k = dof as f64;
    let z = ((chi2 / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    let e_exact = exact.mean_energy();
    let z_e = (e_mean - e_exact) / se;
    let f = &mc.stats().flips;
    println!(
        "{label}: {samples} samples every {thin} sweeps (energy inefficiency {g:.2} sweeps), \
         flip acceptance {:.3}: χ² = {chi2:.1}, dof = {dof}, χ²/dof = {:.3}, z = {z:.2}; \
         ⟨E⟩ = {e_mean:.4} ± {se:.4} vs exact {e_exact:.4} ({z_e:+.2} σ)",
        f.acceptance(),
        chi2 / k
    );
    FlipRun { z, z_e, g }
}

/// The engine's own flip sweep.
fn engine_sweep(mc: &mut Updater, m: &mut Membrane) {
    mc.flip_sweep(m).unwrap();
}

/// A uniform-edge flip sweep driven from outside the engine: as many
/// proposals as edges, each a uniformly drawn edge handed to `flip_edge`,
/// except that a fraction `bias` of the proposals that would raise the
/// valence energy are refused before the engine sees them. With `bias` = 0
/// this is the engine's UniformEdge protocol; with `bias` > 0 the uphill
/// acceptance is (1 − bias) times the Metropolis one, a wrong sampler of the
/// kind the χ² test must catch (the bias is the test's, not the engine's).
fn biased_sweep(
    mc: &mut Updater,
    m: &mut Membrane,
    rng: &mut Xoshiro256PlusPlus,
    bias: f64,
    eps: f64,
) {
    let n = m.mesh().edges().len();
    for _ in 0..n {
        let edges = m.mesh().edges();
        let [i, j] = edges[rng.gen_range(0..edges.len())];
        let (i, j) = (i as usize, j as usize);
        let mesh = m.mesh();
        if let Some(t) = mesh.flip_topology(i, j) {
            let e = |v: usize, d: f64| {
                eps * (v as f64 + d - 6.0).powi(2) - eps * (v as f64 - 6.0).powi(2)
            };
            let de = e(mesh.valence(i), -1.0)
                + e(mesh.valence(j), -1.0)
                + e(mesh.valence(t.k), 1.0)
                + e(mesh.valence(t.l), 1.0);
            if de > 0.0 && rng.gen::<f64>() < bias {
                continue;
            }
        }
        mc.flip_edge(m, i, j).unwrap();
    }
}

/// (b) Exact enumeration of the triangulations of a framed patch (fixed
/// positions, flips only) with the energy ε Σ (v_i − 6)², against sampled
/// histograms, for the engine's two corrected flip modes. The thinning must
/// exceed the measured statistical inefficiency (else the χ² of correlated
/// samples means nothing), and the test must see a small error: a sweep that
/// refuses 3 % of the uphill proposals (an acceptance 0.97 × Metropolis for
/// ΔE > 0) must fail it, while the same sweep without the bias passes.
#[test]
fn flip_sampling_matches_exact_enumeration() {
    let eps = 0.5;
    // Bonds are 1 or √3 long (l_max < 2), so no triangle is ever degenerate.
    let params = McParams {
        kt: 1.0,
        l_min: 0.9,
        l_max: 1.9,
        seed: 99,
        ..McParams::default()
    };
    let start = Membrane::new(planar_patch(6, 5, 1.0).unwrap());
    let exact = Exact::enumerate(&start, &params, &|m: &Membrane| {
        valence_energy(m.mesh(), eps)
    });
    let energies = &exact.energies;
    println!(
        "{} reachable triangulations, energies {:.1} … {:.1}",
        energies.len(),
        energies[0],
        energies.iter().cloned().fold(0.0, f64::max)
    );
    assert!(energies.len() >= 10, "too few states to test anything");
    let samples = 40_000;
    let thin = 4;
    let run =
        |mode: FlipMode, samples: usize, sweep: &mut dyn FnMut(&mut Updater, &mut Membrane)| {
            let mut m = start.clone();
            let mut p = params.clone();
            p.flip_mode = mode;
            let mut mc = Updater::new(&m, Energy::new(), p).unwrap();
            mc.user = Some(Box::new(ValenceEnergy { eps }));
            chi2_flip_sampling(
                &format!("{mode:?}"),
                &mut mc,
                &mut m,
                sweep,
                &exact,
                samples,
                thin,
            )
        };
    for mode in [FlipMode::UniformEdge, FlipMode::RandomNeighbour] {
        let r = run(mode, samples, &mut engine_sweep);
        assert!(
            r.z < 3.09,
            "{mode:?}: sampled triangulations do not follow the Boltzmann weights (z = {:.2})",
            r.z
        );
        assert!(
            r.z_e.abs() < 3.0,
            "{mode:?}: mean energy off by {:.2} σ",
            r.z_e
        );
        assert!(
            r.g < thin as f64,
            "{mode:?}: inefficiency {:.2} sweeps exceeds the thinning {thin}",
            r.g
        );
    }
    // The C++ protocol's proposal is not symmetric: it must visibly miss.
    let r = run(FlipMode::CppUncorrected, samples, &mut engine_sweep);
    assert!(
        r.z > 3.09 && r.z_e.abs() > 3.0,
        "CppUncorrected unexpectedly unbiased (z = {:.2}, energy {:.2} σ)",
        r.z,
        r.z_e
    );
    // The test's own sweep: unbiased it passes, with a 3 % bias it fails.
    // The bias shifts ⟨E⟩ by ≈ 0.02 (measured at 40 000 samples: −4.2 σ), so
    // these runs are twice as long, for ≈ 6 σ.
    for (bias, seed) in [(0.0, 3), (0.03, 4)] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let r = run(
            FlipMode::UniformEdge,
            2 * samples,
            &mut |mc: &mut Updater, m: &mut Membrane| biased_sweep(mc, m, &mut rng, bias, eps),
        );
        let caught = r.z > 3.09 || r.z_e.abs() > 3.0;
        assert_eq!(
            caught,
            bias > 0.0,
            "sweep refusing {bias} of uphill proposals: z = {:.2}, energy {:.2} σ",
            r.z,
            r.z_e
        );
    }
}

/// (b′) The same exact enumeration with the native energy: a jittered,
/// non-flat 6 × 5 patch (fixed positions, flips only) with Meyer bending
/// κ = 2 and an area constraint, at kT = 1 and 2. The energy of each
/// triangulation is the engine's total of a fresh membrane; the sampler's
/// flips use the local ΔE of the flip preview, so this checks that ΔE, the
/// acceptance at each temperature and the proposal together.
#[test]
fn native_flip_sampling_matches_exact_enumeration() {
    let base = planar_patch(6, 5, 1.0).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(23);
    let pos: Vec<Vec3> = (0..base.n_nodes())
        .map(|i| {
            let p = base.position(i);
            if base.is_frame(i) {
                p + Vec3::new(0.0, 0.0, rng.gen_range(-0.1..0.1))
            } else {
                p + Vec3::new(
                    rng.gen_range(-0.08..0.08),
                    rng.gen_range(-0.08..0.08),
                    rng.gen_range(-0.3..0.3),
                )
            }
        })
        .collect();
    let rings = (0..base.n_nodes()).map(|i| base.ring(i).to_vec()).collect();
    let frame = (0..base.n_nodes()).map(|i| base.is_frame(i)).collect();
    let start = Membrane::new(Mesh::from_rings(pos, rings, frame, base.boundary()).unwrap());
    let a0 = start.area();
    let energy = Energy {
        kappa: Some(2.0),
        // The target below the start's area: flips that shorten bonds lower
        // this term, so it shapes the distribution along with the bending.
        area: Some(Constraint {
            k: 5.0,
            target: 0.97 * a0,
        }),
        ..Energy::default()
    };
    for kt in [1.0, 2.0] {
        let params = McParams {
            kt,
            l_min: 0.7,
            l_max: 1.9,
            seed: 31,
            ..McParams::default()
        };
        let exact = Exact::enumerate(&start, &params, &|m: &Membrane| energy.total(m));
        let (lo, hi) = exact
            .energies
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &e| (a.min(e), b.max(e)));
        println!(
            "kT = {kt}: {} reachable triangulations, energies {lo:.3} … {hi:.3}",
            exact.energies.len()
        );
        assert!(
            exact.energies.len() >= 10,
            "too few states to test anything"
        );
        assert!(
            hi - lo > 3.0 * kt,
            "energies span too little to test the weights"
        );
        // Measured inefficiencies 2.0 and 3.2 sweeps at kT = 1 (UniformEdge,
        // RandomNeighbour), 3.3 at kT = 2 (RandomNeighbour there: 5.3).
        let thin = 8;
        // The Hastings factor of RandomNeighbour does not involve kT: it is
        // checked at kT = 1; UniformEdge at both temperatures.
        let modes: &[FlipMode] = if kt == 1.0 {
            &[FlipMode::UniformEdge, FlipMode::RandomNeighbour]
        } else {
            &[FlipMode::UniformEdge]
        };
        for &mode in modes {
            let mut m = start.clone();
            let mut p = params.clone();
            p.flip_mode = mode;
            let mut mc = Updater::new(&m, energy.clone(), p).unwrap();
            let r = chi2_flip_sampling(
                &format!("kT = {kt}, {mode:?}"),
                &mut mc,
                &mut m,
                &mut engine_sweep,
                &exact,
                40_000,
                thin,
            );
            assert!(r.z < 3.09, "kT = {kt}, {mode:?}: χ² z = {:.2}", r.z);
            assert!(
                r.z_e.abs() < 3.0,
                "kT = {kt}, {mode:?}: ⟨E⟩ off by {:.2} σ",
                r.z_e
            );
            assert!(
                r.g < thin as f64,
                "kT = {kt}, {mode:?}: inefficiency {:.2}",
                r.g
            );
        }
    }
}

/// Exact Boltzmann moments of the free node of a 3 × 3 patch under bending
/// energy and an active bond window, by 3-D quadrature of exp(−E/kT) on a grid
/// (midpoint rule; the energy of every grid point is computed from scratch).
/// Returns ⟨x²+y²⟩, ⟨z²⟩, ⟨z²(x²+y²)⟩ and ⟨E⟩ relative to the flat position.
fn quadrature_moments(
    mesh: &Mesh,
    c: usize,
    energy: &Energy,
    params: &McParams,
    h: f64,
    half: [f64; 3],
) -> [f64; 4] {
    let x0 = mesh.position(c);
    let ring: Vec<Vec3> = mesh
        .ring(c)
        .iter()
        .map(|&j| mesh.position(j as usize))
        .collect();
    let others: Vec<Vec3> = (0..mesh.n_nodes())
        .filter(|&j| j != c && !mesh.ring(c).contains(&(j as u32)))
        .map(|j| mesh.position(j))
        .collect();
    let mut m = Membrane::new(mesh.clone());
    let n = half.map(|w| (w / h).round() as i64);
    let (mut z0, mut acc) = (0.0, [0.0; 4]);
    let mut positions: Vec<Vec3> = (0..mesh.n_nodes()).map(|j| mesh.position(j)).collect();
    for ix in -n[0]..n[0] {
        for iy in -n[1]..n[1] {
            for iz in -n[2]..n[2] {
                let d = Vec3::new(
                    (ix as f64 + 0.5) * h,
                    (iy as f64 + 0.5) * h,
                    (iz as f64 + 0.5) * h,
                );
                let p = x0 + d;
                let bonded_ok = ring.iter().all(|q| {
                    let l = (p - q).norm();
                    l >= params.l_min && l <= params.l_max
                });
                let core_ok = others.iter().all(|q| (p - q).norm() >= params.l_min);
                if !(bonded_ok && core_ok) {
                    continue;
                }
                positions[c] = p;
                m.set_positions(positions.clone());
                let e = energy.total(&m);
                let w = (-e / params.kt).exp();
                let r2 = d.x * d.x + d.y * d.y;
                z0 += w;
                acc[0] += w * r2;
                acc[1] += w * d.z * d.z;
                acc[2] += w * d.z * d.z * r2;
                acc[3] += w * e;
            }
        }
    }
    acc.map(|a| a / z0)
}

/// (c) The whole node-move path — Meyer bending energy, the bond window that
/// couples the height to the in-plane position, the hard-core check and the
/// Metropolis rule — samples exactly exp(−E/kT): the free node of a 3 × 3
/// patch, with κ small enough that both the curvature energy and the window
/// shape its distribution, against a 3-D quadrature of the same model.
///
/// The window [0.85, 1.2] around bonds of length 1 confines the node to
/// |r_∥| ≲ 0.15 and |z| ≤ 0.66 (where its six bonds reach 1.2); the bending
/// energy (≈ 7κz² from the node alone, plus its neighbours' share) then cuts
/// the height distribution well inside that. Grid step 0.004: the midpoint
/// rule's error at the window's edge is below 0.3 % of each moment (halving the
/// step changes them by less than that), below the sampling error of ~0.5 %.
#[test]
fn node_moves_sample_bending_and_bond_window_exactly() {
    let mesh = planar_patch(3, 3, 1.0).unwrap();
    let c = (0..mesh.n_nodes()).find(|&i| !mesh.is_frame(i)).unwrap();
    let x0 = mesh.position(c);
    for kappa in [0.5, 3.0] {
        let energy = Energy {
            kappa: Some(kappa),
            ..Energy::default()
        };
        let params = McParams {
            kt: 1.0,
            l_min: 0.85,
            l_max: 1.2,
            step: 0.12,
            seed: 11,
            ..McParams::default()
        };
        let exact = quadrature_moments(&mesh, c, &energy, &params, 0.004, [0.2, 0.2, 0.7]);
        let mut m = Membrane::new(mesh.clone());
        let mut mc = Updater::new(&m, energy.clone(), params.clone()).unwrap();
        for _ in 0..20_000 {
            mc.move_node(&mut m, c).unwrap();
        }
        let n = 1 << 21;
        let mut series = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        #[allow(clippy::needless_range_loop)]
        for s in 0..n {
            mc.move_node(&mut m, c).unwrap();
            let d = m.mesh().position(c) - x0;
            let r2 = d.x * d.x + d.y * d.y;
            series[0][s] = r2;
            series[1][s] = d.z * d.z;
            series[2][s] = d.z * d.z * r2;
            series[3][s] = energy.total(&m);
        }
        let acc = mc.stats().moves.acceptance();
        for (k, name) in ["⟨r∥²⟩", "⟨z²⟩", "⟨z²r∥²⟩", "⟨E⟩"].iter().enumerate()
        {
            let (mean, se) = blocked_mean(&series[k]);
            let z = (mean - exact[k]) / se;
            println!(
                "κ = {kappa}: {name} sampled {mean:.6} ± {se:.6}, quadrature {:.6}, {z:+.2} σ; acceptance {acc:.3}",
                exact[k]
            );
            assert!(
                z.abs() < 4.0,
                "κ = {kappa}: {name} = {mean} ± {se}, quadrature gives {}",
                exact[k]
            );
            // 0.5 % of the moment: then |z| < 4 bounds a bias at 2 %.
            assert!(
                se < 0.005 * exact[k].abs(),
                "{name}: error {se} too large to test anything"
            );
        }
    }
}
