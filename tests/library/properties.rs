//! Property tests: random Monte Carlo histories keep every invariant, and
//! random damage to valid files never panics the readers.
//!
//! * Updater: random sequences of node moves (random and deliberately large
//!   displacements), flips (of nodes and of edges), move / flip / full sweeps
//!   and temperature / step changes, with random seeds, kT ∈ [0, 10], step,
//!   flip mode, bond rule and energy, on small icospheres, a framed planar
//!   patch and a periodic patch. After every operation: `validate()` passes,
//!   every per-node cache equals `node_geometry` from scratch bit for bit, the
//!   kept totals equal `totals_from_scratch()` to 1e-9 relative, and with the
//!   hard core on no two non-bonded nodes are closer than l_min.
//! * Readers: a valid egg or checkpoint text, truncated, with bytes flipped,
//!   characters deleted / duplicated / inserted, or numbers turned into
//!   strings, is either read or refused with an error by `parse_egg` +
//!   `membrane_from_egg` and `Checkpoint::parse` + `.membrane()` (+ the
//!   updater's `restore`, as `--resume` does) — never a panic.
//!
//! Case counts are set so the whole file runs in a few seconds in release.

use flippy::energy::{Constraint, Energy};
use flippy::geometry::{node_geometry, Membrane, NodeGeom, Totals};
use flippy::io::checkpoint::{membrane_from_egg, membrane_to_egg, Checkpoint};
use flippy::io::egg::{egg_to_json, parse_egg};
use flippy::mc::{BondRule, FlipMode, McParams, MoveShape, Updater};
use flippy::mesh::{
    icosphere, icosphere_radius_for_bond, periodic_patch, planar_patch, Boundary, Vec3,
};
use flippy::spatial::min_nonbonded_distance;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

use crate::common;
use common::checkpoint_after;

/// `cases` random cases from a fixed seed: every run (and CI) tests the same
/// cases; failures found are also kept in `properties.proptest-regressions`.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        rng_seed: RngSeed::Fixed(0x5eed_f11b),
        ..ProptestConfig::with_cases(cases)
    }
}

const L_MIN: f64 = 1.0;
const L_MAX: f64 = 1.7;

/// The small meshes the histories run on; every start has all bonds inside
/// [l_min, l_max] and all non-bonded pairs at least l_min apart.
#[derive(Debug, Clone, Copy)]
enum Scene {
    Icosphere(usize),
    Framed,
    Periodic,
}

fn build(scene: Scene) -> Membrane {
    let mesh = match scene {
        Scene::Icosphere(n) => icosphere(n, icosphere_radius_for_bond(n, 1.1 * L_MIN)),
        Scene::Framed => planar_patch(7, 7, 1.05 * L_MIN),
        Scene::Periodic => periodic_patch(6, 6, 1.2 * L_MIN),
    };
    Membrane::new(mesh.unwrap())
}

/// One step of a random history. Node and edge numbers are taken modulo the
/// mesh's counts.
#[derive(Debug, Clone)]
enum Op {
    Move(usize),
    /// A given displacement, up to 2 l_min: provokes bond-length and
    /// hard-core rejections and periodic wrap-arounds.
    MoveBy(usize, [f64; 3]),
    FlipNode(usize),
    FlipEdge(usize),
    MoveSweep,
    FlipSweep,
    Sweep,
    SetKt(f64),
    SetStep(f64),
    SetC0(usize, f64),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        4 => any::<usize>().prop_map(Op::Move),
        3 => (any::<usize>(), prop::array::uniform3(-2.0..2.0f64)).prop_map(|(i, d)| Op::MoveBy(i, d)),
        3 => any::<usize>().prop_map(Op::FlipNode),
        3 => any::<usize>().prop_map(Op::FlipEdge),
        1 => Just(Op::MoveSweep),
        1 => Just(Op::FlipSweep),
        1 => Just(Op::Sweep),
        1 => (0.0..10.0f64).prop_map(Op::SetKt),
        1 => (0.01..0.6f64).prop_map(Op::SetStep),
        1 => (any::<usize>(), -1.0..1.0f64).prop_map(|(i, c)| Op::SetC0(i, c)),
    ]
}

fn scene() -> impl Strategy<Value = Scene> {
    prop_oneof![
        (1usize..=3).prop_map(Scene::Icosphere),
        Just(Scene::Framed),
        Just(Scene::Periodic),
    ]
}

/// Energy terms chosen by `mask`, with targets relative to the start so the
/// constraints pull (closed surfaces only for area and volume).
fn energy(m: &Membrane, mask: u8, kappa: f64, sigma: f64) -> Energy {
    let closed = m.mesh().boundary() == Boundary::Closed;
    Energy {
        kappa: (mask & 1 != 0).then_some(kappa),
        area: (closed && mask & 2 != 0).then_some(Constraint {
            k: 100.0,
            target: 0.95 * m.area(),
        }),
        volume: (closed && mask & 4 != 0).then_some(Constraint {
            k: 100.0,
            target: 0.8 * m.volume(),
        }),
        tension: (mask & 8 != 0).then_some(sigma),
        ..Energy::default()
    }
}

fn same_bits(a: &NodeGeom, b: &NodeGeom) -> bool {
    let s = |x: f64, y: f64| x.to_bits() == y.to_bits();
    let v = |x: &Vec3, y: &Vec3| (0..3).all(|k| s(x[k], y[k]));
    s(a.area, b.area)
        && s(a.volume, b.volume)
        && s(a.unit_bending, b.unit_bending)
        && v(&a.curvature, &b.curvature)
        && v(&a.normal, &b.normal)
}

fn close(kept: f64, fresh: f64) -> bool {
    (kept - fresh).abs() <= 1e-9 * fresh.abs().max(1.0)
}

/// Every invariant of a membrane under an updater; `Err` says which broke.
fn check(m: &Membrane, hard_core: bool, step: usize, what: &Op) -> Result<(), String> {
    let at = format!("after step {step} ({what:?})");
    m.mesh()
        .validate()
        .map_err(|e| format!("{at}: validate: {e}"))?;
    for i in 0..m.n_nodes() {
        let fresh = node_geometry(m.mesh(), i, None);
        if !same_bits(&m.node(i), &fresh) {
            return Err(format!(
                "{at}: node {i} cache {:?} differs from scratch {fresh:?}",
                m.node(i)
            ));
        }
        let h = fresh.helfrich(m.c0(i));
        if h.to_bits() != m.node_helfrich(i).to_bits() {
            return Err(format!(
                "{at}: node {i} Helfrich cache {} differs from scratch {h}",
                m.node_helfrich(i)
            ));
        }
    }
    let (kept, fresh): (&Totals, Totals) = (m.totals(), m.totals_from_scratch());
    let pairs = [
        ("area", kept.area, fresh.area),
        ("volume", kept.volume, fresh.volume),
        ("unit_bending", kept.unit_bending, fresh.unit_bending),
        ("helfrich", kept.helfrich, fresh.helfrich),
    ];
    for (name, k, f) in pairs {
        if !close(k, f) {
            return Err(format!("{at}: kept {name} {k} differs from scratch {f}"));
        }
    }
    if hard_core {
        let d = min_nonbonded_distance(m.mesh());
        if d < L_MIN {
            return Err(format!(
                "{at}: non-bonded nodes {d} apart, closer than l_min"
            ));
        }
    }
    Ok(())
}

#[derive(Debug, Clone)]
struct History {
    scene: Scene,
    seed: u64,
    kt: f64,
    step: f64,
    flip_mode: FlipMode,
    bond_rule: BondRule,
    ball: bool,
    hard_core: bool,
    mask: u8,
    kappa: f64,
    sigma: f64,
    ops: Vec<Op>,
}

fn history() -> impl Strategy<Value = History> {
    (
        (scene(), any::<u64>(), 0.0..10.0f64, 0.01..0.5f64),
        (
            prop_oneof![
                Just(FlipMode::UniformEdge),
                Just(FlipMode::RandomNeighbour),
                Just(FlipMode::CppUncorrected)
            ],
            prop_oneof![Just(BondRule::Toward), Just(BondRule::Across)],
            any::<bool>(),
            prop::bool::weighted(0.85),
        ),
        (any::<u8>(), 0.0..30.0f64, -1.0..1.0f64),
        prop::collection::vec(op(), 1..40),
    )
        .prop_map(
            |(
                (scene, seed, kt, step),
                (flip_mode, bond_rule, ball, hard_core),
                (mask, kappa, sigma),
                ops,
            )| History {
                scene,
                seed,
                kt,
                step,
                flip_mode,
                bond_rule,
                ball,
                hard_core,
                mask,
                kappa,
                sigma,
                ops,
            },
        )
}

/// Run a history, checking after every step; returns the accepted moves and flips.
fn run_history(h: &History) -> Result<(u64, u64), String> {
    let mut m = build(h.scene);
    assert!(
        min_nonbonded_distance(m.mesh()) >= L_MIN,
        "the start satisfies the hard core"
    );
    let params = McParams {
        kt: h.kt,
        l_min: L_MIN,
        l_max: L_MAX,
        step: h.step,
        move_shape: if h.ball {
            MoveShape::Ball
        } else {
            MoveShape::Cube
        },
        bond_rule: h.bond_rule,
        flip_mode: h.flip_mode,
        hard_core: h.hard_core,
        seed: h.seed,
        ..McParams::default()
    };
    let e = energy(&m, h.mask, h.kappa, h.sigma);
    let mut upd = Updater::new(&m, e, params).map_err(|e| format!("Updater::new: {e}"))?;
    let n = m.n_nodes();
    check(&m, h.hard_core, 0, &Op::Sweep)?;
    for (k, op) in h.ops.iter().enumerate() {
        let r = match *op {
            Op::Move(i) => upd.move_node(&mut m, i % n).map(drop),
            Op::MoveBy(i, d) => upd.move_node_by(&mut m, i % n, Vec3::from(d)).map(drop),
            Op::FlipNode(i) => upd.flip_node(&mut m, i % n).map(drop),
            Op::FlipEdge(e) => {
                let edges = m.mesh().edges();
                let [i, j] = edges[e % edges.len()];
                upd.flip_edge(&mut m, i as usize, j as usize).map(drop)
            }
            Op::MoveSweep => upd.move_sweep(&mut m),
            Op::FlipSweep => upd.flip_sweep(&mut m),
            Op::Sweep => upd.sweep(&mut m),
            Op::SetKt(t) => upd.set_kt(t),
            Op::SetStep(s) => upd.set_step(s),
            Op::SetC0(i, c) => {
                m.set_c0(i % n, c);
                Ok(())
            }
        };
        r.map_err(|e| format!("step {k} ({op:?}) failed: {e}"))?;
        // Bending-free energies leave node caches stale; reading brings them
        // up to date (and must agree with scratch afterwards).
        m.refresh();
        check(&m, h.hard_core, k + 1, op)?;
    }
    Ok((upd.stats().moves.accepted, upd.stats().flips.accepted))
}

proptest! {
    #![proptest_config(config(384))]

    #[test]
    fn random_histories_keep_every_invariant(h in history()) {
        if let Err(e) = run_history(&h) {
            return Err(TestCaseError::fail(e));
        }
    }
}

/// The histories really change the mesh: on every scene a few sweeps accept
/// moves and flips, so the invariants above are tested on moving meshes.
#[test]
fn sweeps_accept_moves_and_flips_on_every_scene() {
    for scene in [
        Scene::Icosphere(1),
        Scene::Icosphere(3),
        Scene::Framed,
        Scene::Periodic,
    ] {
        let h = History {
            scene,
            seed: 11,
            kt: 5.0,
            step: 0.2,
            flip_mode: FlipMode::UniformEdge,
            bond_rule: BondRule::Toward,
            ball: false,
            hard_core: true,
            mask: 1,
            kappa: 0.5,
            sigma: 0.0,
            ops: vec![Op::Sweep; 20],
        };
        let (moves, flips) = run_history(&h).unwrap();
        assert!(
            moves > 0 && flips > 0,
            "{scene:?}: {moves} moves and {flips} flips accepted"
        );
    }
}

// ---- readers under random damage ----

/// A valid egg of a closed 12-node icosphere, and of a framed 4 × 4 patch
/// (whose open rings exercise the rim detection).
fn valid_eggs() -> [String; 2] {
    let ico = Membrane::new(icosphere(0, 2.0).unwrap());
    let patch = Membrane::new(planar_patch(4, 4, 1.2).unwrap());
    [
        egg_to_json(&membrane_to_egg(&ico)),
        egg_to_json(&membrane_to_egg(&patch)),
    ]
}

/// A valid checkpoint of a few sweeps on a 12-node icosphere.
fn valid_checkpoint() -> String {
    let mut m = Membrane::new(icosphere(0, 2.0).unwrap());
    m.set_c0(3, 0.25);
    let energy = Energy {
        kappa: Some(2.0),
        ..Energy::default()
    };
    let params = McParams {
        l_min: 1.0,
        l_max: 2.5,
        seed: 5,
        ..McParams::default()
    };
    serde_json::to_string(&checkpoint_after(&mut m, &energy, params, 3)).unwrap()
}

/// One kind of damage; positions are fractions of the current length.
#[derive(Debug, Clone)]
enum Damage {
    Truncate(f64),
    FlipBit(f64, u8),
    Delete(f64, usize),
    Duplicate(f64, usize),
    Insert(f64, char),
    /// Put quotes around the k-th number.
    Quote(usize),
    /// Replace the k-th number by another one (negative, huge, fractional).
    Renumber(usize, f64),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (0.0..1.0f64).prop_map(Damage::Truncate),
        (0.0..1.0f64, 0u8..8).prop_map(|(p, b)| Damage::FlipBit(p, b)),
        (0.0..1.0f64, 1usize..20).prop_map(|(p, n)| Damage::Delete(p, n)),
        (0.0..1.0f64, 1usize..40).prop_map(|(p, n)| Damage::Duplicate(p, n)),
        (
            0.0..1.0f64,
            prop::sample::select(vec![
                '{', '}', '[', ']', ',', ':', '"', '-', '0', '9', 'e', '.', ' ', 'x'
            ])
        )
            .prop_map(|(p, c)| Damage::Insert(p, c)),
        any::<usize>().prop_map(Damage::Quote),
        (
            any::<usize>(),
            prop::sample::select(vec![
                -1.0,
                0.0,
                1.5,
                1e300,
                4294967296.0,
                7.0,
                11.0,
                12.0,
                2.0
            ])
        )
            .prop_map(|(k, x)| Damage::Renumber(k, x)),
    ]
}

/// Byte ranges of the JSON numbers in `s`.
fn numbers(s: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < s.len() {
        let starts =
            s[k].is_ascii_digit() || (s[k] == b'-' && s.get(k + 1).is_some_and(u8::is_ascii_digit));
        if starts && (k == 0 || !s[k - 1].is_ascii_alphanumeric() && s[k - 1] != b'"') {
            let b = k;
            k += 1;
            while k < s.len() && (s[k].is_ascii_digit() || b".eE+-".contains(&s[k])) {
                k += 1;
            }
            out.push((b, k));
        } else {
            k += 1;
        }
    }
    out
}

fn apply(text: &str, damages: &[Damage]) -> String {
    let mut b = text.as_bytes().to_vec();
    let at = |b: &Vec<u8>, p: f64| ((b.len() as f64 * p) as usize).min(b.len());
    for d in damages {
        match *d {
            Damage::Truncate(p) => b.truncate(at(&b, p)),
            Damage::FlipBit(p, bit) => {
                let k = at(&b, p);
                if k < b.len() {
                    b[k] ^= 1 << bit;
                }
            }
            Damage::Delete(p, n) => {
                let k = at(&b, p);
                b.drain(k..(k + n).min(b.len()));
            }
            Damage::Duplicate(p, n) => {
                let k = at(&b, p);
                let piece: Vec<u8> = b[k..(k + n).min(b.len())].to_vec();
                b.splice(k..k, piece);
            }
            Damage::Insert(p, c) => {
                let k = at(&b, p);
                b.insert(k, c as u8);
            }
            Damage::Quote(k) => {
                let nums = numbers(&b);
                if !nums.is_empty() {
                    let (s, e) = nums[k % nums.len()];
                    b.insert(e, b'"');
                    b.insert(s, b'"');
                }
            }
            Damage::Renumber(k, x) => {
                let nums = numbers(&b);
                if !nums.is_empty() {
                    let (s, e) = nums[k % nums.len()];
                    b.splice(s..e, format!("{x}").into_bytes());
                }
            }
        }
    }
    // A flipped bit can make the text invalid UTF-8; the readers take &str.
    String::from_utf8_lossy(&b).into_owned()
}

/// Read an egg text as `load_egg` does, and use the membrane if it is valid.
fn read_egg(text: &str, periodic: bool) {
    if let Ok(egg) = parse_egg(text) {
        let box_ = periodic.then_some((4.8, 4.0));
        if let Ok(m) = membrane_from_egg(&egg, box_) {
            // What the loader accepts is a valid mesh whose kept totals are
            // its geometry's (a damaged egg must be refused, not half-read).
            m.mesh()
                .validate()
                .unwrap_or_else(|e| panic!("load_egg accepted an invalid mesh: {e}"));
            let (kept, fresh) = (*m.totals(), m.totals_from_scratch());
            assert!(
                kept.area.to_bits() == fresh.area.to_bits()
                    && kept.volume.to_bits() == fresh.volume.to_bits(),
                "load_egg: kept totals {kept:?} differ from scratch {fresh:?}"
            );
        }
    }
}

/// Read a checkpoint text as `--resume` does: parse, rebuild the membrane,
/// restore an updater.
fn read_checkpoint(text: &str) {
    let Ok(ck) = Checkpoint::parse(text) else {
        return;
    };
    let Ok(m) = ck.membrane() else { return };
    m.mesh()
        .validate()
        .unwrap_or_else(|e| panic!("a checkpoint rebuilt an invalid mesh: {e}"));
    if let Ok(mut upd) = Updater::new(&m, ck.energy.clone(), ck.updater.params.clone()) {
        let _ = upd.restore(&m, ck.updater.clone());
    }
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn damaged_eggs_never_panic(which in 0usize..2, periodic in prop::bool::weighted(0.2), damages in prop::collection::vec(damage(), 1..5)) {
        let text = apply(&valid_eggs()[which], &damages);
        read_egg(&text, periodic);
    }

    #[test]
    fn damaged_checkpoints_never_panic(damages in prop::collection::vec(damage(), 1..5)) {
        thread_local!(static CK: String = valid_checkpoint());
        let text = CK.with(|ck| apply(ck, &damages));
        read_checkpoint(&text);
    }
}

/// The undamaged originals are read successfully, so the damage tests
/// exercise the readers beyond their first check.
#[test]
fn undamaged_originals_are_read() {
    for text in valid_eggs() {
        let egg = parse_egg(&text).unwrap();
        membrane_from_egg(&egg, None).unwrap();
    }
    let ck = Checkpoint::parse(&valid_checkpoint()).unwrap();
    let m = ck.membrane().unwrap();
    let mut upd = Updater::new(&m, ck.energy.clone(), ck.updater.params.clone()).unwrap();
    upd.restore(&m, ck.updater.clone()).unwrap();
    assert_eq!(
        numbers(b"{\"0\": [1.5, -2e-3, 12]}"),
        vec![(7, 10), (12, 17), (19, 21)],
        "keys are not numbers"
    );
}
