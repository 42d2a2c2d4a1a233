//! Reproducibility: the same seed gives bit-identical runs, and a run stopped at
//! sweep 500, serialized (serde_json), rebuilt from positions + rings and resumed
//! is bit-identical at sweep 1000 to the uninterrupted run.

use flippy::cli::bench::demo_scene;
use flippy::energy::Energy;
use flippy::geometry::{Membrane, Totals};
use flippy::mc::{FlipMode, McParams, Updater, UpdaterState};
use flippy::mesh::{periodic_patch, planar_patch, Boundary, Mesh, Vec3};

use crate::common;
use common::{run_sweeps, swept};

/// Positions (as bits), rings and totals (as bits) of a membrane.
fn fingerprint(m: &Membrane) -> (Vec<[u64; 3]>, Vec<Vec<u32>>, [u64; 4]) {
    let mesh = m.mesh();
    let t = m.totals();
    (
        mesh.positions()
            .iter()
            .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect(),
        (0..mesh.n_nodes()).map(|i| mesh.ring(i).to_vec()).collect(),
        [
            t.area.to_bits(),
            t.volume.to_bits(),
            t.unit_bending.to_bits(),
            t.helfrich.to_bits(),
        ],
    )
}

/// What a checkpoint holds, round-tripped through JSON.
#[derive(serde::Serialize, serde::Deserialize)]
struct Checkpoint {
    positions: Vec<[f64; 3]>,
    rings: Vec<Vec<u32>>,
    totals: Totals,
    updater: UpdaterState,
}

impl Checkpoint {
    /// What a checkpoint of `m` and its updater `mc` holds.
    fn capture(m: &Membrane, mc: &Updater) -> Self {
        let mesh = m.mesh();
        Checkpoint {
            positions: mesh.positions().iter().map(|p| [p.x, p.y, p.z]).collect(),
            rings: (0..mesh.n_nodes()).map(|i| mesh.ring(i).to_vec()).collect(),
            totals: *m.totals(),
            updater: mc.state(),
        }
    }

    /// The membrane rebuilt from positions and rings (with the `frame` flags
    /// and `boundary` of the original mesh) with its kept totals restored, and
    /// the updater state to restore.
    fn rebuild(self, frame: Vec<bool>, boundary: Boundary) -> (Membrane, UpdaterState) {
        let mesh = Mesh::from_rings(
            self.positions
                .iter()
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect(),
            self.rings,
            frame,
            boundary,
        )
        .unwrap();
        let mut m = Membrane::new(mesh);
        m.restore_totals(self.totals);
        (m, self.updater)
    }
}

fn run(seed: u64, mode: Option<FlipMode>, sweeps: usize) -> (Membrane, Updater) {
    let scene = demo_scene(3, seed).unwrap();
    let mut m = scene.membrane;
    let mut params = scene.params;
    if let Some(mode) = mode {
        params.flip_mode = mode;
    }
    let mc = swept(&mut m, scene.energy, params, sweeps);
    (m, mc)
}

#[test]
fn same_seed_same_run() {
    let (a, _) = run(42, None, 1000);
    let (b, _) = run(42, None, 1000);
    let (c, _) = run(43, None, 1000);
    assert!(
        fingerprint(&a) == fingerprint(&b),
        "same seed, different runs"
    );
    assert!(
        fingerprint(&a) != fingerprint(&c),
        "different seeds, same run"
    );
}

#[test]
fn checkpoint_resume_is_bit_identical() {
    for mode in [
        FlipMode::CppUncorrected,
        FlipMode::UniformEdge,
        FlipMode::RandomNeighbour,
    ] {
        let (reference, ref_mc) = run(7, Some(mode), 1000);
        let (half, half_mc) = run(7, Some(mode), 500);
        let json = serde_json::to_string(&Checkpoint::capture(&half, &half_mc)).unwrap();
        drop((half, half_mc));
        let ckpt: Checkpoint = serde_json::from_str(&json).unwrap();
        let n = ckpt.positions.len();
        let (mut m, state) = ckpt.rebuild(vec![false; n], Boundary::Closed);
        let scene = demo_scene(3, 0).unwrap();
        let mut mc = Updater::new(&m, scene.energy, scene.params).unwrap();
        mc.restore(&m, state).unwrap();
        assert_eq!(mc.sweeps(), 500);
        run_sweeps(&mut mc, &mut m, 500);
        assert!(
            fingerprint(&m) == fingerprint(&reference),
            "{mode:?}: resumed run differs from the uninterrupted one"
        );
        assert_eq!(mc.stats(), ref_mc.stats(), "{mode:?}: statistics differ");
        assert_eq!(mc.sweeps(), 1000);
        println!(
            "{mode:?}: resumed run bit-identical at sweep 1000 ({} bytes of JSON, flip acceptance {:.3})",
            json.len(),
            mc.stats().flips.acceptance()
        );
    }
}

/// Checkpoint/resume on open surfaces: a periodic patch (positions wrap into the
/// box) and a framed patch, with bending and tension.
#[test]
fn checkpoint_resume_patches_is_bit_identical() {
    let energy = Energy {
        kappa: Some(5.0),
        tension: Some(0.5),
        ..Energy::default()
    };
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.7,
        step: 0.2,
        seed: 3,
        ..McParams::default()
    };
    for (name, mesh) in [
        ("periodic", periodic_patch(10, 10, 1.15).unwrap()),
        ("framed", planar_patch(10, 10, 1.15).unwrap()),
    ] {
        let mut reference = Membrane::new(mesh.clone());
        let ref_mc = swept(&mut reference, energy.clone(), params.clone(), 1000);
        let mut half = Membrane::new(mesh.clone());
        let half_mc = swept(&mut half, energy.clone(), params.clone(), 500);
        let hm = half.mesh();
        let frame = (0..hm.n_nodes()).map(|i| hm.is_frame(i)).collect();
        let json = serde_json::to_string(&Checkpoint::capture(&half, &half_mc)).unwrap();
        let ckpt: Checkpoint = serde_json::from_str(&json).unwrap();
        let (mut m, state) = ckpt.rebuild(frame, mesh.boundary());
        let mut mc = Updater::new(&m, energy.clone(), params.clone()).unwrap();
        mc.restore(&m, state).unwrap();
        run_sweeps(&mut mc, &mut m, 500);
        let (a, b) = (fingerprint(&m), fingerprint(&reference));
        let moved = a.0.iter().zip(&b.0).filter(|(x, y)| x != y).count();
        println!(
            "{name}: {moved} positions differ, rings equal {}, totals equal {}; flip acceptance {:.3}",
            a.1 == b.1,
            a.2 == b.2,
            mc.stats().flips.acceptance()
        );
        assert!(
            a == b,
            "{name}: resumed run differs from the uninterrupted one"
        );
        assert_eq!(mc.stats(), ref_mc.stats());
    }
}
