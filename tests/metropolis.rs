//! The samplers draw from the Boltzmann distribution: a trapped node's ⟨Δx²⟩ = kT/k
//! per axis, a node under bending energy and an active bond window against a 3-D
//! quadrature of exp(−E/kT), exact enumeration of flip-reachable triangulations against the sampled
//! histogram (χ² test) for the corrected flip modes, and flip validity is symmetric
//! (a valid flip's reverse is valid), which detailed balance needs.

use flippy::energy::{Energy, External};
use flippy::geometry::Membrane;
use flippy::mc::{FlipMode, McParams, MoveShape, Outcome, Updater, UserEnergy, UserEnergyForm};
use flippy::mesh::{icosphere, icosphere_radius_for_bond, planar_patch, Mesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::collections::HashMap;

mod common;
use common::blocked_mean;

/// (a) One free node in a harmonic trap: ⟨Δx²⟩ = ⟨Δy²⟩ = ⟨Δz²⟩ = kT/k.
///
/// The 3 × 3 patch's only interior node has six bonds of length 1 and two
/// non-bonded nodes at √3. With k = 100 (σ = 0.1 per axis) a bond leaves
/// [0.3, 1.7] or the hard core (0.3) is touched only beyond 7σ, a weight
/// below 10⁻¹⁰: the truncation of the Gaussian is far below the statistical error.
#[test]
fn trapped_node_has_equipartition_moments() {
    let mesh = planar_patch(3, 3, 1.0).unwrap();
    let free: Vec<usize> = (0..mesh.n_nodes()).filter(|&i| !mesh.is_frame(i)).collect();
    assert_eq!(free.len(), 1);
    let c = free[0];
    let x0 = mesh.position(c);
    let (k, kt) = (100.0, 1.0);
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
            seed: 5,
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
            println!("{shape:?}: ⟨Δ{name}²⟩ = {mean:.6} ± {se:.6} (kT/k = {}), {z:+.2} σ; acceptance {acc:.3}", kt / k);
            assert!(
                z.abs() < 3.0,
                "⟨Δ{name}²⟩ = {mean} ± {se}, expected {}",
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

/// All triangulations reachable by valid flips from `start` (BFS, validity
/// decided by the Updater itself), with their energies.
fn enumerate(
    start: &Membrane,
    params: &McParams,
    eps: f64,
) -> (HashMap<Vec<[u32; 2]>, usize>, Vec<f64>) {
    let mut index = HashMap::new();
    let mut states = vec![start.clone()];
    let mut energies = vec![valence_energy(start.mesh(), eps)];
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
                    energies.push(valence_energy(c.mesh(), eps));
                    states.push(c);
                }
            }
        }
    }
    (index, energies)
}

/// Sample with flip sweeps only, recording the state every `thin` sweeps;
/// returns the Wilson–Hilferty z-score of the χ² statistic (bins with fewer
/// than 5 expected counts pooled; p > 0.001 ⇔ z < 3.09) and the z-score of the
/// mean energy (blocked error over every sweep) against its exact value.
#[allow(clippy::too_many_arguments)]
fn chi2_flip_sampling(
    start: &Membrane,
    params: &McParams,
    eps: f64,
    mode: FlipMode,
    index: &HashMap<Vec<[u32; 2]>, usize>,
    weights: &[f64],
    samples: usize,
    thin: usize,
    energies_exact: &[f64],
) -> (f64, f64) {
    let mut m = start.clone();
    let mut p = params.clone();
    p.flip_mode = mode;
    let mut mc = Updater::new(&m, Energy::new(), p).unwrap();
    mc.user = Some(Box::new(ValenceEnergy { eps }));
    for _ in 0..200 {
        mc.flip_sweep(&mut m).unwrap();
    }
    let mut counts = vec![0usize; weights.len()];
    let mut energies = Vec::with_capacity(samples * thin);
    for s in 0..samples * thin {
        mc.flip_sweep(&mut m).unwrap();
        energies.push(valence_energy(m.mesh(), eps));
        if s % thin == 0 {
            let k = key(m.mesh());
            let &at = index
                .get(&k)
                .expect("sampler reached a triangulation the enumeration did not");
            counts[at] += 1;
        }
    }
    // Statistical inefficiency of the energy per sweep, to justify the thinning.
    let (e_mean, se) = blocked_mean(&energies);
    let mean = energies.iter().sum::<f64>() / energies.len() as f64;
    let var = energies.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / energies.len() as f64;
    let g = se * se * energies.len() as f64 / var;
    let z_total: f64 = weights.iter().sum();
    let (mut chi2, mut bins) = (0.0, 0);
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    for (s, &w) in weights.iter().enumerate() {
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
    let e_exact = weights
        .iter()
        .zip(energies_exact)
        .map(|(w, e)| w * e)
        .sum::<f64>()
        / z_total;
    let z_e = (e_mean - e_exact) / se;
    let f = &mc.stats().flips;
    println!(
        "{mode:?}: {samples} samples every {thin} sweeps (energy inefficiency {g:.2} sweeps), \
         flip acceptance {:.3}: χ² = {chi2:.1}, dof = {dof}, χ²/dof = {:.3}, z = {z:.2}; \
         ⟨E⟩ = {e_mean:.4} ± {se:.4} vs exact {e_exact:.4} ({z_e:+.2} σ)",
        f.acceptance(),
        chi2 / k
    );
    (z, z_e)
}

/// (b) Exact enumeration of the triangulations of a framed patch (fixed
/// positions, flips only) with the energy ε Σ (v_i − 6)², against sampled
/// histograms.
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
    let (index, energies) = enumerate(&start, &params, eps);
    let weights: Vec<f64> = energies
        .iter()
        .map(|e| (-(e - energies[0]) / params.kt).exp())
        .collect();
    println!(
        "{} reachable triangulations, energies {:.1} … {:.1}",
        energies.len(),
        energies[0],
        energies.iter().cloned().fold(0.0, f64::max)
    );
    assert!(energies.len() >= 10, "too few states to test anything");
    let samples = 40_000;
    let thin = 4;
    for mode in [FlipMode::UniformEdge, FlipMode::RandomNeighbour] {
        let (z, z_e) = chi2_flip_sampling(
            &start, &params, eps, mode, &index, &weights, samples, thin, &energies,
        );
        assert!(
            z < 3.09,
            "{mode:?}: sampled triangulations do not follow the Boltzmann weights (z = {z:.2})"
        );
        assert!(z_e.abs() < 3.0, "{mode:?}: mean energy off by {z_e:.2} σ");
    }
    // The C++ protocol's proposal is not symmetric: it must visibly miss.
    let (z, z_e) = chi2_flip_sampling(
        &start,
        &params,
        eps,
        FlipMode::CppUncorrected,
        &index,
        &weights,
        samples,
        thin,
        &energies,
    );
    assert!(
        z > 3.09 && z_e.abs() > 3.0,
        "CppUncorrected unexpectedly unbiased (z = {z:.2}, energy {z_e:.2} σ)"
    );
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
            assert!(
                se < 0.02 * exact[k].abs(),
                "{name}: error {se} too large to test anything"
            );
        }
    }
}
