//! Exact undo: flip + unflip, tentative move + revert, and rejected Updater moves and
//! flips leave rings, positions, per-node geometry and totals bit-identical.

use flippy_core::energy::{Constraint, Energy};
use flippy_core::geometry::{Membrane, MoveUndo};
use flippy_core::mc::{McParams, Outcome, Updater, UserEnergy, UserEnergyForm};
use flippy_core::mesh::{icosphere, icosphere_radius_for_bond, Mesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Every stored bit of a membrane: positions, rings, per-node geometry, the
/// Helfrich terms, spontaneous curvatures and the totals.
#[derive(Debug, PartialEq, Eq)]
struct Snapshot {
    pos: Vec<[u64; 3]>,
    rings: Vec<Vec<u32>>,
    nodes: Vec<Vec<u64>>,
    totals: [u64; 4],
}

fn bits(v: &Vec3) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

fn snapshot(m: &Membrane) -> Snapshot {
    let mesh = m.mesh();
    let t = m.totals();
    Snapshot {
        pos: mesh.positions().iter().map(bits).collect(),
        rings: (0..mesh.n_nodes()).map(|i| mesh.ring(i).to_vec()).collect(),
        nodes: (0..m.n_nodes())
            .map(|i| {
                let g = m.node(i);
                let mut b = vec![
                    g.area.to_bits(),
                    g.volume.to_bits(),
                    g.unit_bending.to_bits(),
                ];
                b.extend(bits(&g.curvature));
                b.extend(bits(&g.normal));
                b.push(m.node_helfrich(i).to_bits());
                b.push(m.c0(i).to_bits());
                b
            })
            .collect(),
        totals: [
            t.area.to_bits(),
            t.volume.to_bits(),
            t.unit_bending.to_bits(),
            t.helfrich.to_bits(),
        ],
    }
}

/// A generic (jittered) sphere with spontaneous curvature on some nodes, so that
/// every stored quantity is non-trivial.
fn membrane(seed: u64) -> Membrane {
    let r = icosphere_radius_for_bond(4, 1.0);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut mesh = icosphere(4, r).unwrap();
    let pos: Vec<Vec3> = mesh
        .positions()
        .iter()
        .map(|p| {
            p + Vec3::new(
                rng.gen_range(-0.1..0.1),
                rng.gen_range(-0.1..0.1),
                rng.gen_range(-0.1..0.1),
            )
        })
        .collect();
    mesh = Mesh::from_rings(
        pos,
        (0..mesh.n_nodes()).map(|i| mesh.ring(i).to_vec()).collect(),
        vec![false; mesh.n_nodes()],
        mesh.boundary(),
    )
    .unwrap();
    let n = mesh.n_nodes();
    let c0 = (0..n).map(|i| if i % 3 == 0 { 0.3 } else { 0.0 }).collect();
    Membrane::with_c0(mesh, c0)
}

#[test]
fn flip_and_unflip_restore_everything() {
    let mut m = membrane(1);
    let before = snapshot(&m);
    let mut undo = MoveUndo::default();
    let mut flipped = 0;
    for [i, j] in m.mesh().edges() {
        let (i, j) = (i as usize, j as usize);
        let Some(t) = m.mesh().flip_topology(i, j) else {
            continue;
        };
        if m.mesh().bonded(t.k, t.l) || m.mesh().valence(i) <= 3 || m.mesh().valence(j) <= 3 {
            continue;
        }
        // Mesh level.
        let mut mesh = m.mesh().clone();
        let rec = mesh.flip(t);
        assert!(mesh.bonded(t.k, t.l) && !mesh.bonded(i, j));
        mesh.unflip(&rec);
        assert_eq!(&mesh, m.mesh(), "Mesh::unflip of {i}–{j}");
        // Membrane level.
        m.apply_flip(t, &mut undo);
        assert_ne!(snapshot(&m), before, "flip of {i}–{j} changed nothing");
        m.revert(&undo);
        assert_eq!(snapshot(&m), before, "apply_flip + revert of {i}–{j}");
        flipped += 1;
    }
    println!("{flipped} edges flipped and restored bit for bit");
    assert!(flipped > 100);
}

#[test]
fn move_and_revert_restore_everything() {
    let mut m = membrane(2);
    let before = snapshot(&m);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let mut undo = MoveUndo::default();
    for _ in 0..2000 {
        let i = rng.gen_range(0..m.n_nodes());
        let d = Vec3::new(
            rng.gen_range(-0.3..0.3),
            rng.gen_range(-0.3..0.3),
            rng.gen_range(-0.3..0.3),
        );
        let p = m.mesh().position(i) + d;
        m.apply_move(i, p, &mut undo);
        assert_ne!(snapshot(&m), before);
        m.revert(&undo);
        assert_eq!(snapshot(&m), before, "apply_move + revert of node {i}");
    }
}

/// A per-node user energy that depends on position and valence, so the user-energy
/// code path (apply + revert) is exercised.
struct Wobbly;
impl UserEnergy for Wobbly {
    fn node_energy(&mut self, node: usize, m: &Membrane) -> Result<f64, String> {
        let p = m.mesh().position(node);
        Ok(3.0 * p.z * p.z / (1.0 + p.x * p.x) + (m.mesh().valence(node) as f64 - 6.0).powi(2))
    }
    fn form(&self) -> UserEnergyForm {
        UserEnergyForm::PerNode
    }
}

/// Drive single moves and flips at a low temperature and check that every
/// rejected one (Metropolis, bond length, hard core, topology) left the
/// membrane bit-identical; counts the rejections per cause.
fn rejected_updates_leave_no_trace(with_user: bool) {
    let mut m = membrane(3);
    let r = icosphere_radius_for_bond(4, 1.0);
    let energy = Energy {
        kappa: Some(20.0),
        area: Some(Constraint {
            k: 100.0,
            target: 4.0 * std::f64::consts::PI * r * r,
        }),
        volume: Some(Constraint {
            k: 100.0,
            target: 4.0 * std::f64::consts::PI * r.powi(3) / 3.0,
        }),
        ..Energy::default()
    };
    let params = McParams {
        kt: 0.05,
        l_min: 0.9,
        l_max: 1.6,
        step: 0.3,
        min_valence: 5,
        seed: 11,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params).unwrap();
    if with_user {
        mc.user = Some(Box::new(Wobbly));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let mut rejected = std::collections::BTreeMap::new();
    let mut accepted = 0;
    for step in 0..6000 {
        let before = snapshot(&m);
        let i = rng.gen_range(0..m.n_nodes());
        let out = if step % 2 == 0 {
            mc.move_node(&mut m, i).unwrap()
        } else {
            let ring = m.mesh().ring(i);
            let j = ring[rng.gen_range(0..ring.len())] as usize;
            mc.flip_edge(&mut m, i, j).unwrap()
        };
        if out == Outcome::Accepted {
            accepted += 1;
        } else {
            *rejected
                .entry(format!(
                    "{}{out:?}",
                    if step % 2 == 0 { "move " } else { "flip " }
                ))
                .or_insert(0) += 1;
            assert_eq!(
                snapshot(&m),
                before,
                "step {step}: rejected ({out:?}) update changed the membrane"
            );
        }
    }
    println!("user energy {with_user}: accepted {accepted}, rejected {rejected:?}");
    for cause in [
        "move Metropolis",
        "move BondLength",
        "flip Metropolis",
        "flip Topology",
    ] {
        assert!(
            rejected.get(cause).copied().unwrap_or(0) > 10,
            "too few '{cause}' rejections"
        );
    }
}

#[test]
fn rejected_native_updates_leave_no_trace() {
    rejected_updates_leave_no_trace(false);
}

#[test]
fn rejected_user_energy_updates_leave_no_trace() {
    rejected_updates_leave_no_trace(true);
}

/// A user energy that fails on any node whose position or ring differs from the
/// membrane it was made for: it succeeds before a tentative update and fails after it.
struct FailsOnChange {
    pos: Vec<Vec3>,
    rings: Vec<Vec<u32>>,
    form: UserEnergyForm,
}

impl UserEnergy for FailsOnChange {
    fn node_energy(&mut self, node: usize, m: &Membrane) -> Result<f64, String> {
        if m.mesh().position(node) != self.pos[node] || m.mesh().ring(node) != self.rings[node] {
            return Err(format!("user energy refused node {node}"));
        }
        Ok(0.0)
    }
    fn form(&self) -> UserEnergyForm {
        self.form
    }
}

/// A user energy that fails on the tentative state: the move or flip returns its error
/// and the membrane is restored bit for bit.
#[test]
fn failing_user_energy_reverts_the_tentative_update() {
    for form in [UserEnergyForm::PerNode, UserEnergyForm::Updated] {
        let mut m = membrane(5);
        let params = McParams {
            l_min: 0.8,
            l_max: 1.7,
            step: 0.05,
            ..McParams::default()
        };
        let energy = Energy {
            kappa: Some(1.0),
            ..Energy::default()
        };
        let mut mc = Updater::new(&m, energy, params).unwrap();
        mc.user = Some(Box::new(FailsOnChange {
            pos: m.mesh().positions().to_vec(),
            rings: (0..m.n_nodes())
                .map(|i| m.mesh().ring(i).to_vec())
                .collect(),
            form,
        }));
        let before = snapshot(&m);
        let e = mc
            .move_node_by(&mut m, 7, Vec3::new(0.01, 0.0, 0.0))
            .expect_err("the move must fail");
        assert!(e.contains("user energy refused node"), "{form:?}: {e}");
        assert_eq!(snapshot(&m), before, "{form:?}: a failed move left a trace");
        let mut failed = 0;
        for i in 0..m.n_nodes() {
            let j = m.mesh().ring(i)[0] as usize;
            if let Err(e) = mc.flip_edge(&mut m, i, j) {
                assert!(e.contains("user energy refused node"), "{form:?}: {e}");
                failed += 1;
            }
            assert_eq!(snapshot(&m), before, "{form:?}: flip {i}–{j} left a trace");
        }
        assert!(
            failed > 5,
            "{form:?}: only {failed} flips reached the user energy"
        );
    }
}
