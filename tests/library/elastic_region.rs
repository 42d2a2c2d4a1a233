//! Purely elastic regions: the bonds between tagged nodes survive 10⁴ sweeps
//! while the fluid part keeps flipping; the spring energy of a uniformly
//! stretched region is Σ k/2 (ε l0)²; and the local ΔE of single moves and
//! flips (springs, and particle adhesion with its changing node areas)
//! equals the change of the total energy.

use flippy::energy::{Elastic, Energy, Particle, ParticleAxes};
use flippy::geometry::{FlipPreview, Membrane, MovePreview};
use flippy::mc::McParams;
use flippy::mesh::{icosphere, icosphere_radius_for_bond, planar_patch, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::common;
use common::{displaced, random_flip, swept};

fn vesicle() -> Membrane {
    let r = icosphere_radius_for_bond(4, 1.0);
    Membrane::new(icosphere(4, r).unwrap())
}

/// Bonds with both ends in `tagged`, as sorted pairs.
fn inner_bonds(m: &Membrane, e: &Elastic) -> Vec<[u32; 2]> {
    let mut b: Vec<[u32; 2]> = m
        .mesh()
        .edges()
        .into_iter()
        .filter(|&[i, j]| e.is_tagged(i as usize) && e.is_tagged(j as usize))
        .map(|mut p| {
            p.sort_unstable();
            p
        })
        .collect();
    b.sort_unstable();
    b
}

#[test]
fn elastic_region_keeps_its_bonds_while_the_fluid_part_flips() {
    let mut m = vesicle();
    // The upper cap (about a third of the nodes) is elastic.
    let nodes: Vec<u32> = (0..m.n_nodes() as u32)
        .filter(|&i| m.mesh().position(i as usize).z > 0.3 * 4.0)
        .collect();
    assert!(nodes.len() > 40 && nodes.len() < m.n_nodes() / 2);
    let region = Elastic::new(m.mesh(), 50.0, &nodes).unwrap();
    let before = inner_bonds(&m, &region);
    assert_eq!(before.len(), region.springs().len());
    let all_before = m.mesh().edges();
    let energy = Energy {
        kappa: Some(10.0),
        elastic: Some(region.clone()),
        ..Energy::default()
    };
    let params = McParams {
        l_min: 1.0,
        l_max: 1.6,
        seed: 5,
        ..McParams::default()
    };
    let mc = swept(&mut m, energy, params, 10_000);
    let accepted_flips = mc.stats().flips.accepted;
    assert_eq!(
        inner_bonds(&m, &region),
        before,
        "the region's bonds changed"
    );
    // Every accepted flip was outside the region (its bonds are unchanged),
    // and the fluid part did reorganise.
    eprintln!(
        "{accepted_flips} accepted flips outside the region ({} springs kept)",
        before.len()
    );
    assert!(accepted_flips > 10_000, "only {accepted_flips} flips");
    let changed = m
        .mesh()
        .edges()
        .iter()
        .filter(|e| !all_before.contains(e))
        .count();
    assert!(changed > 50, "only {changed} bonds differ from the start");
    m.mesh().validate().unwrap();
}

#[test]
fn spring_energy_of_a_uniform_stretch_matches_the_formula() {
    let mut m = Membrane::new(planar_patch(12, 12, 1.2).unwrap());
    let nodes: Vec<u32> = (0..m.n_nodes() as u32).collect();
    let k = 37.0;
    let region = Elastic::new(m.mesh(), k, &nodes).unwrap();
    assert_eq!(region.springs().len(), m.mesh().n_edges());
    assert_eq!(region.energy(m.mesh()), 0.0);
    for eps in [1e-3, 0.02, -0.05, 0.1] {
        let mut s = m.clone();
        s.scale(Vec3::new(1.0 + eps, 1.0 + eps, 1.0 + eps));
        let expected: f64 = region
            .springs()
            .iter()
            .map(|sp| 0.5 * k * (eps * sp.l0).powi(2))
            .sum();
        let got = region.energy(s.mesh());
        assert!(
            (got - expected).abs() <= 1e-9 * expected,
            "ε = {eps}: {got} vs {expected}"
        );
    }
    // A region tagged on a stretched copy is at rest there.
    m.scale(Vec3::new(1.1, 1.1, 1.1));
    assert_eq!(
        Elastic::new(m.mesh(), k, &nodes).unwrap().energy(m.mesh()),
        0.0
    );
}

#[test]
fn local_delta_e_of_moves_and_flips_equals_the_change_of_the_total() {
    let mut m = vesicle();
    let nodes: Vec<u32> = (0..m.n_nodes() as u32)
        .filter(|&i| m.mesh().position(i as usize).x > 0.5)
        .collect();
    let elastic = Elastic::new(m.mesh(), 40.0, &nodes).unwrap();
    let r = m
        .mesh()
        .positions()
        .iter()
        .map(|p| p.norm())
        .fold(0.0, f64::max);
    // A particle on the +z pole whose shell reaches a cap of nodes.
    let energy = Energy {
        kappa: Some(10.0),
        elastic: Some(elastic),
        particles: vec![Particle {
            center: [0.0, 0.0, r + 2.6],
            radius: 2.5,
            w: 1.7,
            shell: 1.0,
            step: 0.0,
            axes: ParticleAxes::Xyz,
        }],
        ..Energy::default()
    };
    energy.check_membrane(&m).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let (mut pv, mut fp) = (MovePreview::default(), FlipPreview::default());
    let (mut moves, mut flips, mut in_shell) = (0, 0, 0);
    for step in 0..4000 {
        let i = rng.gen_range(0..m.n_nodes());
        let e0 = energy.total(&m);
        let de = if step % 2 == 0 {
            let old = m.mesh().position(i);
            let p = displaced(&mut rng, old, 0.2);
            let dp = energy.position_delta(m.mesh(), i, &old, &p);
            if dp == f64::INFINITY {
                continue;
            }
            m.preview_move(i, &p, &mut pv);
            if pv
                .touched()
                .any(|n| energy.adhesion_of_nodes(&m, &[n]) != 0.0)
            {
                in_shell += 1;
            }
            let de = energy.delta_global(m.totals(), &pv.delta)
                + dp
                + energy.adhesion_move_delta(&m, &pv);
            m.commit_move(&pv);
            moves += 1;
            de
        } else {
            let Some(t) = random_flip(&m, &mut rng, i) else {
                continue;
            };
            if !energy.flip_allowed(&t) {
                continue;
            }
            m.preview_flip(t, &mut fp);
            let de =
                energy.delta_global(m.totals(), &fp.delta) + energy.adhesion_flip_delta(&m, &fp);
            m.commit_flip(&fp);
            flips += 1;
            de
        };
        let e1 = energy.total(&m);
        assert!(
            (de - (e1 - e0)).abs() < 1e-9 * (1.0 + e0.abs()),
            "step {step}: local ΔE {de} vs change of the total {}",
            e1 - e0
        );
    }
    assert!(
        moves > 1000 && flips > 200 && in_shell > 20,
        "{moves} moves, {flips} flips, {in_shell} in the shell"
    );
}
