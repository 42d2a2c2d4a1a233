//! Exact tests of the local energy change of node moves and flips, as the
//! updater assembles it (the Meyer previews `Membrane::preview_move` and
//! `preview_flip`, and `local_bending` of an alternative scheme), against
//! the from-scratch energy difference on a small irregular, non-flat
//! vesicle. The updater's ΔE is not returned, so it is read off the
//! acceptance rule at kT = 0 (accepted iff ΔE ≤ 0): a surface tension σ is
//! set just above and just below the σ* = −κ Δb / ΔA that makes the
//! from-scratch change zero, so the two decisions bracket the updater's
//! bending change to 10⁻⁶ of its size (Δb the bending energy per unit κ,
//! ΔA the area change, both summed over every node from positions).

use super::*;
use crate::energy::{node_bending, BendingScheme, Energy};
use crate::geometry::MoveUndo;
use crate::mesh::{icosphere, icosphere_radius_for_bond, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const KAPPA: f64 = 3.0;

/// A 42-node icosphere of bond 1, squashed to 0.8 in z and jittered by up
/// to 0.08 per coordinate (no symmetry that could make a wrong term cancel);
/// with `c0`, every third node has c0 = 0.4 (the spontaneous-curvature
/// branches of the previews).
fn vesicle(c0: bool) -> Membrane {
    let r = icosphere_radius_for_bond(2, 1.0);
    let mut mesh = icosphere(2, r).unwrap();
    mesh.scale(Vec3::new(1.0, 1.0, 0.8));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    for i in 0..mesh.n_nodes() {
        let j = Vec3::new(
            rng.gen_range(-0.08..0.08),
            rng.gen_range(-0.08..0.08),
            rng.gen_range(-0.08..0.08),
        );
        let p = mesh.position(i) + j;
        mesh.set_position(i, p);
    }
    let c = (0..mesh.n_nodes())
        .map(|i| if c0 && i % 3 == 0 { 0.4 } else { 0.0 })
        .collect();
    Membrane::with_c0(mesh, c)
}

/// Bending energy per unit κ in `scheme` and area, both from positions.
fn scratch(m: &Membrane, scheme: BendingScheme) -> (f64, f64) {
    let b = (0..m.n_nodes())
        .map(|i| node_bending(m.mesh(), scheme, i, m.c0(i), None))
        .sum();
    (b, m.totals_from_scratch().area)
}

fn updater(m: &Membrane, scheme: BendingScheme, sigma: f64) -> Updater {
    let energy = Energy {
        kappa: Some(KAPPA),
        scheme,
        tension: Some(sigma),
        ..Energy::default()
    };
    let params = McParams {
        kt: 0.0,
        l_min: 0.5,
        l_max: 2.0,
        step: 0.1,
        move_shape: MoveShape::Cube,
        bond_rule: BondRule::Across,
        flip_mode: FlipMode::CppUncorrected,
        min_valence: 3,
        max_valence: None,
        hard_core: false,
        strict_self_avoidance: false,
        frame_tension: None,
        box_step: 0.01,
        seed: 1,
    };
    Updater::new(m, energy, params).unwrap()
}

/// The two tensions bracketing σ* for a change (Δb, ΔA), each with whether
/// the from-scratch ΔE = κΔb + σΔA is ≤ 0 there. `None` if the change is
/// too small to pin anything.
fn bracket(db: f64, da: f64) -> Option<[(f64, bool); 2]> {
    if (KAPPA * db).abs() < 1e-4 || da.abs() < 1e-6 {
        return None;
    }
    let star = -KAPPA * db / da;
    let d = 1e-6 * star.abs();
    Some([star + d, star - d].map(|s| (s, KAPPA * db + s * da <= 0.0)))
}

fn schemes() -> impl Iterator<Item = (BendingScheme, bool)> {
    BendingScheme::ALL
        .into_iter()
        .flat_map(|s| [(s, false), (s, true)])
        .filter(|&(s, c0)| !c0 || s.supports_c0())
}

#[test]
fn move_delta_e_equals_the_scratch_difference_in_every_scheme() {
    for (scheme, c0) in schemes() {
        let m = vesicle(c0);
        let (b0, a0) = scratch(&m, scheme);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let mut checked = 0;
        for i in 0..m.n_nodes() {
            let d = Vec3::new(
                rng.gen_range(-0.1..0.1),
                rng.gen_range(-0.1..0.1),
                rng.gen_range(-0.1..0.1),
            );
            let mut moved = m.clone();
            moved.set_position(i, m.mesh().position(i) + d);
            let (b1, a1) = scratch(&moved, scheme);
            let Some(pair) = bracket(b1 - b0, a1 - a0) else {
                continue;
            };
            for (sigma, downhill) in pair {
                let mut mm = m.clone();
                let mut mc = updater(&mm, scheme, sigma);
                let out = mc.move_node_by(&mut mm, i, d).unwrap();
                let want = if downhill {
                    Outcome::Accepted
                } else {
                    Outcome::Metropolis
                };
                assert_eq!(
                    out,
                    want,
                    "{} c0 {c0}: move of node {i}, κΔb = {}, σ = {sigma}",
                    scheme.name(),
                    KAPPA * (b1 - b0)
                );
            }
            checked += 1;
        }
        assert!(checked >= 40, "{}: only {checked} moves", scheme.name());
    }
}

#[test]
fn flip_delta_e_equals_the_scratch_difference_in_every_scheme() {
    for (scheme, c0) in schemes() {
        let m = vesicle(c0);
        let (b0, a0) = scratch(&m, scheme);
        let mut checked = 0;
        for i in 0..m.n_nodes() {
            for &j in m.mesh().ring(i) {
                let j = j as usize;
                if j < i {
                    continue;
                }
                let Some(t) = m.mesh().flip_topology(i, j) else {
                    continue;
                };
                let mut flipped = m.clone();
                flipped.apply_flip(t, &mut MoveUndo::default());
                let (b1, a1) = scratch(&flipped, scheme);
                let Some(pair) = bracket(b1 - b0, a1 - a0) else {
                    continue;
                };
                let mut refused = false;
                for (sigma, downhill) in pair {
                    let mut mm = m.clone();
                    let mut mc = updater(&mm, scheme, sigma);
                    let out = mc.flip_edge(&mut mm, i, j).unwrap();
                    if !matches!(out, Outcome::Accepted | Outcome::Metropolis) {
                        // A topological or bond-window refusal: not a test of ΔE.
                        refused = true;
                        continue;
                    }
                    let want = if downhill {
                        Outcome::Accepted
                    } else {
                        Outcome::Metropolis
                    };
                    assert_eq!(
                        out,
                        want,
                        "{} c0 {c0}: flip {i}–{j}, κΔb = {}, σ = {sigma}",
                        scheme.name(),
                        KAPPA * (b1 - b0)
                    );
                }
                checked += !refused as usize;
            }
        }
        assert!(checked >= 40, "{}: only {checked} flips", scheme.name());
    }
}
