//! Metropolis updaters: node moves and bond flips with every validity check,
//! sweeps, temperature, step size, acceptance statistics and the RNG.
//!
//! Detailed balance: a move sweep visits the mobile nodes in a freshly drawn
//! order — blocks of nearby nodes in random order, each block shuffled
//! ([`layout`] says why that keeps the sweep exact and the data in cache) —
//! and each move is its own reverse. The default flip mode picks an edge
//! uniformly at random, with replacement, for every attempt; the
//! random-neighbour mode picks a random node and a random neighbour and carries
//! the Hastings factor; the C++ flippy's protocol (shuffled nodes, random
//! neighbour, no correction) is kept only for comparisons and the benchmark.
//!
//! This file owns the [`Updater`] itself (its fields, construction, settings
//! and the total energy), the user-energy interface and [`Outcome`]; the
//! updates live in submodules by concept: `node_move`, `flip`, `sweep`,
//! `metropolis` (the acceptance test and the local energy terms), `ade`
//! (the running mean curvature of the ADE term), `state` (what the updater
//! keeps in step with the membrane, and its checkpoint), `barostat` (box
//! moves), `particles`, `strict` (self-avoidance), [`layout`] and [`mod@relax`].

mod ade;
mod barostat;
mod flip;
pub mod layout;
#[cfg(test)]
mod local_delta_tests;
mod metropolis;
mod node_move;
mod parallel;
mod params;
mod particles;
pub mod relax;
mod state;
mod stats;
mod strict;
mod swap;
mod sweep;

pub use params::{BondRule, FlipMode, McParams, MoveShape};
pub use relax::{relax, RelaxOptions, RelaxReport};
pub use state::UpdaterState;
pub use stats::{KindStats, Stats};
pub use swap::SpeciesMoves;

use crate::energy::Energy;
use crate::geometry::{FlipPreview, Membrane, MovePreview, MoveUndo};
use crate::spatial::CellList;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// How a user-written energy is evaluated around an update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UserEnergyForm {
    /// The C++ flippy's form f(node, mesh, params): ΔE = f(i) after − f(i) before,
    /// with `i` the moved node (or the first node of a flipped edge).
    Updated,
    /// A per-node energy: ΔE = Σ over the touched nodes of (after − before).
    PerNode,
}

/// A user-written energy term (e.g. a Rhai function), evaluated for one node
/// with the membrane in its current state.
pub trait UserEnergy {
    /// Energy contribution for `node`.
    fn node_energy(&mut self, node: usize, m: &Membrane) -> Result<f64, String>;
    /// Which form the term takes.
    fn form(&self) -> UserEnergyForm;
}

/// A borrowed user energy, lent to one updater call.
pub type UserRef<'a> = Option<&'a mut dyn UserEnergy>;

/// The Metropolis updater for one membrane.
pub struct Updater {
    /// Native energy terms.
    pub energy: Energy,
    /// Optional user-written energy term, added to the native terms. `Send`
    /// so that an updater can sweep on another thread (replica exchange):
    /// native and lowered energies are; the Rhai interpreter's adapter is
    /// lent per call instead ([`UserRef`]) and never stored here.
    pub user: Option<Box<dyn UserEnergy + Send>>,
    params: McParams,
    rng: Xoshiro256PlusPlus,
    cells: Option<CellList>,
    edges: Vec<[u32; 2]>,
    synced: u64,
    edges_stale: bool,
    stats: Stats,
    sweeps: u64,
    order: Vec<u32>,
    /// Scratch for the block order of a sweep.
    blocks: Vec<u32>,
    /// Nodes along a Morton curve over the positions at creation (see [`layout`]).
    layout: Vec<u32>,
    /// Nodes per visit block ([`layout::VISIT_BLOCK`]).
    visit_block: usize,
    undo: MoveUndo,
    move_preview: MovePreview,
    flip_preview: FlipPreview,
    touched: Vec<usize>,
    minimal_geometry: bool,
    strict: strict::Strict,
    ade: ade::AdeTrack,
    /// Species moves per sweep ([`swap`]).
    species_moves: SpeciesMoves,
    /// The parallel move sweep's state (`domains` ≥ 2, see [`parallel`]).
    parallel: Option<Box<parallel::Parallel>>,
}

/// Outcome of one attempted update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Accepted.
    Accepted,
    /// A bond would leave [l_min, l_max].
    BondLength,
    /// Two non-bonded nodes would come closer than l_min.
    HardCore,
    /// A moved or new triangle would meet another triangle (strict
    /// self-avoidance only).
    SelfIntersection,
    /// The flip is topologically invalid (valence, existing edge, fold-over, rim).
    Topology,
    /// A hard external wall or a particle's core forbids it.
    Wall,
    /// Rejected by the Metropolis test.
    Metropolis,
}

impl Updater {
    /// Create an updater for `m` with native energy `energy`.
    pub fn new(m: &Membrane, energy: Energy, params: McParams) -> Result<Updater, String> {
        params.validate()?;
        if params.strict_self_avoidance {
            strict::check_mesh(m.mesh())?;
        }
        energy.validate_for(m)?;
        energy.check_membrane(m)?;
        barostat::check_scene(m, &params)?;
        let mut u = Updater {
            energy,
            user: None,
            rng: Xoshiro256PlusPlus::seed_from_u64(params.seed),
            params,
            cells: None,
            edges: Vec::new(),
            synced: u64::MAX,
            edges_stale: false,
            stats: Stats::default(),
            sweeps: 0,
            order: Vec::new(),
            blocks: Vec::new(),
            layout: layout::morton_layout(m.mesh().positions()),
            visit_block: layout::VISIT_BLOCK,
            undo: MoveUndo::default(),
            move_preview: MovePreview::default(),
            flip_preview: FlipPreview::default(),
            touched: Vec::with_capacity(32),
            minimal_geometry: true,
            strict: strict::Strict::default(),
            ade: ade::AdeTrack::default(),
            species_moves: SpeciesMoves::default(),
            parallel: None,
        };
        u.sync(m);
        Ok(u)
    }

    /// Whether an update may compute only what the energy reads: with no
    /// bending term (and no user term), moves and flips update the area and
    /// volume from the touched triangles alone ([`Membrane::light_move_delta`]).
    /// On by default; off forces the full geometry (for benchmarks).
    pub fn set_minimal_geometry(&mut self, on: bool) {
        self.minimal_geometry = on;
    }

    /// Whether updates with user term `u` take the area/volume-only path.
    #[inline]
    fn light(&self, u: &UserRef) -> bool {
        self.minimal_geometry && u.is_none() && !self.energy.needs().node_geometry()
    }

    /// Parameters.
    pub fn params(&self) -> &McParams {
        &self.params
    }

    /// Change the temperature kT (≥ 0).
    pub fn set_kt(&mut self, kt: f64) -> Result<(), String> {
        let mut p = self.params.clone();
        p.kt = kt;
        p.validate()?;
        self.params = p;
        Ok(())
    }

    /// Change the move step δ (> 0).
    pub fn set_step(&mut self, step: f64) -> Result<(), String> {
        let mut p = self.params.clone();
        p.step = step;
        p.validate()?;
        self.params = p;
        Ok(())
    }

    /// Change the flip mode.
    pub fn set_flip_mode(&mut self, mode: FlipMode) {
        self.params.flip_mode = mode;
    }

    /// Acceptance statistics.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Reset the statistics.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// Completed sweeps.
    pub fn sweeps(&self) -> u64 {
        self.sweeps
    }

    /// Count how many bonds start outside [l_min, l_max] and the closest non-bonded
    /// distance (setup report).
    pub fn bonds_outside_window(&self, m: &Membrane) -> usize {
        let (lo2, hi2) = (self.params.l_min.powi(2), self.params.l_max.powi(2));
        m.mesh()
            .edges()
            .iter()
            .filter(|[i, j]| {
                let l2 = m.mesh().delta(*i as usize, *j as usize).norm_squared();
                l2 < lo2 || l2 > hi2
            })
            .count()
    }

    /// Nodes per visit block of node-ordered sweeps (default
    /// [`layout::VISIT_BLOCK`]; `usize::MAX` or any size ≥ the node count
    /// gives one fully shuffled order, the sweep before blocks existed). For
    /// measurements: it changes the trajectory, and checkpoints do not carry it.
    pub fn set_visit_block(&mut self, nodes: usize) {
        self.visit_block = nodes.max(1);
    }

    /// Run `f` with the stored user energy (if any) lent out as a parameter.
    pub fn with_own_user<R>(&mut self, f: impl FnOnce(&mut Self, &mut UserRef) -> R) -> R {
        let mut boxed = self.user.take();
        // Shorten the trait object's lifetime explicitly: `Option` does not coerce.
        let mut u: UserRef = match boxed.as_mut() {
            Some(b) => Some(&mut **b as &mut dyn UserEnergy),
            None => None,
        };
        let r = f(self, &mut u);
        self.user = boxed;
        r
    }

    /// Total energy: native terms plus the user term summed as its form says
    /// (the `Updated` form is a global energy: evaluated once, for node 0).
    pub fn total_energy(&self, m: &Membrane, u: &mut UserRef) -> Result<f64, String> {
        let mut e = self.energy.total(m);
        if let Some(u) = u.as_deref_mut() {
            match u.form() {
                UserEnergyForm::Updated => e += u.node_energy(0, m)?,
                UserEnergyForm::PerNode => {
                    for i in 0..m.n_nodes() {
                        e += u.node_energy(i, m)?;
                    }
                }
            }
        }
        Ok(e)
    }

    /// Count one finished sweep made of separately called move and flip sweeps.
    pub fn count_sweep(&mut self) {
        self.sweeps += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::sweep::shuffle;
    use super::*;
    use crate::energy::{Constraint, Energy};
    use crate::mesh::{icosphere, icosphere_radius_for_bond, Vec3};

    /// The demo scene's membrane and updater (flippy-experiments' `demo_scene`,
    /// which this crate cannot depend on): a squashed icosphere, κ = 10, area
    /// and volume constraints, the C++ flip protocol.
    fn updater(n_triang: usize) -> (Membrane, Updater) {
        let l_min = 2.0;
        let r = icosphere_radius_for_bond(n_triang, l_min);
        let mut m = Membrane::new(icosphere(n_triang, r).unwrap());
        m.scale(Vec3::new(1.0, 1.0, 0.8));
        let energy = Energy {
            kappa: Some(10.0),
            area: Some(Constraint {
                k: 1000.0,
                target: 4.0 * std::f64::consts::PI * r * r,
            }),
            volume: Some(Constraint {
                k: 100.0,
                target: 0.6 * 4.0 * std::f64::consts::PI * r.powi(3) / 3.0,
            }),
            ..Energy::default()
        };
        let params = McParams {
            kt: 1.0,
            l_min,
            l_max: 2.0 * l_min,
            step: l_min / 8.0,
            move_shape: MoveShape::Cube,
            bond_rule: BondRule::Across,
            flip_mode: FlipMode::CppUncorrected,
            min_valence: 4,
            max_valence: None,
            hard_core: true,
            strict_self_avoidance: false,
            frame_tension: None,
            box_step: 0.01,
            seed: 3,
        };
        let mc = Updater::new(&m, energy, params).unwrap();
        (m, mc)
    }

    /// How often `metropolis(de, h)` accepts in `n` calls, and whether the
    /// calls that could not refuse left the RNG untouched.
    fn acceptance(mc: &mut Updater, de: f64, h: f64, n: u32) -> (f64, bool) {
        let mut hits = 0u32;
        let mut certain_drew = false;
        for _ in 0..n {
            let before = mc.rng.clone();
            let ok = mc.metropolis(de, h);
            hits += ok as u32;
            certain_drew |= ok && mc.rng != before && exact_p(mc.params.kt, de, h) >= 1.0;
        }
        (hits as f64 / n as f64, certain_drew)
    }

    /// The acceptance probability min(1, e^(−ΔE/kT)·h) of the Metropolis–
    /// Hastings rule, written out here independently of the updater.
    fn exact_p(kt: f64, de: f64, h: f64) -> f64 {
        if kt == 0.0 {
            return if de <= 0.0 { 1.0 } else { 0.0 };
        }
        (h * (-de / kt).exp()).min(1.0)
    }

    /// The acceptance rule itself against the exact probability at kT =
    /// 0.4, 1 and 2.5, uphill and downhill, with Hastings factors below and
    /// above 1 (RandomNeighbour flips carry them): 2·10⁵ calls per case, the
    /// frequency within 5 binomial standard errors (≤ 0.0056) of
    /// min(1, e^(−ΔE/kT)·h). Certain acceptances (w ≥ 1, including the fast
    /// path ΔE ≤ 0 with h ≥ 1) must accept every time and draw no uniform,
    /// so that trajectories do not depend on how the certainty was found.
    /// The cases are chosen so that −ΔE/kT and −ΔE·kT differ (a rule that
    /// drops or squares kT fails at 0.4 and 2.5), ΔE/kT differs from
    /// ΔE mod kT, and every factor h ≠ 1 changes the answer.
    #[test]
    fn metropolis_accepts_with_the_exact_probability() {
        let (_, mut mc) = updater(3);
        let n = 200_000;
        let cases = [
            (0.3, 1.0),
            (1.1, 1.0),
            (2.3, 1.0),
            (0.7, 0.5),
            (0.6, 1.7),
            (-0.2, 0.5),
            (0.0, 0.6),
            (-0.5, 0.3),
            (-0.3, 1.0),
            (-0.3, 1.5),
            (0.0, 1.0),
            (0.1, 2.5),
        ];
        for kt in [0.4, 1.0, 2.5] {
            mc.params.kt = kt;
            for &(de, h) in &cases {
                let p = exact_p(kt, de, h);
                let (f, drew) = acceptance(&mut mc, de, h, n);
                if p >= 1.0 {
                    assert_eq!(f, 1.0, "kT = {kt}, ΔE = {de}, h = {h}: p = 1");
                    assert!(
                        !drew,
                        "kT = {kt}, ΔE = {de}, h = {h}: a certain accept drew"
                    );
                } else {
                    let se = (p * (1.0 - p) / n as f64).sqrt();
                    assert!(
                        (f - p).abs() < 5.0 * se,
                        "kT = {kt}, ΔE = {de}, h = {h}: accepted {f}, exact {p} (±{se})"
                    );
                }
            }
        }
    }

    /// The comparison u < w is strict: u takes the values k·2⁻⁵³ in [0, 1),
    /// so P(u < w) = w exactly when w is on that grid, and a move whose ΔE
    /// is +∞ (w = 0) is refused even on a zero draw. The RNG is set to a
    /// state whose next output is known: Xoshiro256++ returns
    /// rotl(s₀ + s₃, 23) + s₀, which is 0 for s₀ = s₃ = 0 (u = 0) and 2⁶³ for
    /// s₀ = 0, s₃ = 2⁴⁰ (u = ½); s₁ = 1 keeps the state non-zero. A rule
    /// with u ≤ w accepts both (found by the mutation run: a
    /// frequency test cannot see a bias of 2⁻⁵³).
    #[test]
    fn metropolis_refuses_a_draw_equal_to_the_weight() {
        use rand::Rng;
        let (_, mut mc) = updater(3);
        mc.params.kt = 1.0;
        let state = |s3: u64| {
            let mut seed = [0u8; 32];
            seed[8..16].copy_from_slice(&1u64.to_le_bytes());
            seed[24..32].copy_from_slice(&s3.to_le_bytes());
            Xoshiro256PlusPlus::from_seed(seed)
        };
        let mut probe = state(0);
        assert_eq!(probe.gen::<f64>(), 0.0);
        let mut probe = state(1 << 40);
        assert_eq!(probe.gen::<f64>(), 0.5);
        mc.rng = state(0);
        assert!(
            !mc.metropolis(f64::INFINITY, 1.0),
            "ΔE = +∞ accepted on u = 0"
        );
        mc.rng = state(1 << 40);
        assert!(!mc.metropolis(0.0, 0.5), "w = ½ accepted on u = ½");
        mc.rng = state(1 << 40);
        assert!(
            mc.metropolis(0.0, 0.5 + f64::EPSILON),
            "w just above ½ refused on u = ½"
        );
    }

    /// At kT = 0 the rule is a zero-temperature descent: ΔE ≤ 0 accepted,
    /// anything uphill refused however small, with no draw and whatever the
    /// Hastings factor; a NaN ΔE is refused at every temperature.
    #[test]
    fn metropolis_at_zero_temperature_and_on_nan() {
        let (_, mut mc) = updater(3);
        mc.params.kt = 0.0;
        let start = mc.rng.clone();
        for (de, h, want) in [
            (-1.0, 1.0, true),
            (-1e-300, 0.2, true),
            (0.0, 0.5, true),
            (1e-300, 1.0, false),
            (1e-3, 50.0, false),
            (f64::INFINITY, 1.0, false),
        ] {
            assert_eq!(mc.metropolis(de, h), want, "kT = 0, ΔE = {de}, h = {h}");
        }
        assert!(mc.rng == start, "kT = 0 draws no uniform");
        for kt in [0.0, 0.4, 1.0] {
            mc.params.kt = kt;
            for h in [0.5, 1.0, 2.0] {
                assert!(!mc.metropolis(f64::NAN, h), "kT = {kt}: NaN accepted");
            }
        }
    }

    /// A sweep's order visits every kept node once, block by block: each
    /// run of `VISIT_BLOCK` visits is one chunk of the layout.
    #[test]
    fn block_order_visits_each_node_once_one_block_at_a_time() {
        let (m, mut mc) = updater(15);
        let n = m.n_nodes();
        assert!(n > 4 * layout::VISIT_BLOCK);
        for keep_odd in [false, true] {
            let keep = |i: u32| !keep_odd || i % 2 == 1;
            mc.shuffle_order(keep);
            let kept: Vec<u32> = mc.layout.iter().copied().filter(|&i| keep(i)).collect();
            let mut sorted = mc.order.clone();
            sorted.sort_unstable();
            let mut want = kept.clone();
            want.sort_unstable();
            assert_eq!(sorted, want, "every kept node exactly once");
            let chunks: Vec<Vec<u32>> = kept
                .chunks(layout::VISIT_BLOCK)
                .map(|c| {
                    let mut c = c.to_vec();
                    c.sort_unstable();
                    c
                })
                .collect();
            // Walk the order: each block is a whole layout chunk.
            let mut at = 0;
            let mut used = vec![false; chunks.len()];
            while at < mc.order.len() {
                let k = chunks
                    .iter()
                    .position(|c| c.binary_search(&mc.order[at]).is_ok())
                    .unwrap();
                let len = chunks[k].len();
                let mut got = mc.order[at..at + len].to_vec();
                got.sort_unstable();
                assert_eq!(got, chunks[k], "block {k} visited in one piece");
                assert!(!std::mem::replace(&mut used[k], true), "block {k} twice");
                at += len;
            }
            // And the order within blocks is shuffled, not the layout's.
            assert_ne!(&mc.order[..], &kept[..]);
        }
    }

    /// With one block (a block size ≥ the node count) the order is the
    /// fully shuffled sweep of before: the same draws from the same stream.
    #[test]
    fn one_block_is_the_whole_membrane_shuffle() {
        let (m, mut mc) = updater(7);
        mc.set_visit_block(usize::MAX);
        let mut rng = mc.rng.clone();
        mc.shuffle_order(|_| true);
        let mut want: Vec<u32> = (0..m.n_nodes() as u32).collect();
        shuffle(&mut want, &mut rng);
        assert_eq!(mc.order, want);
    }

    /// A checkpointed layout is restored; a missing one is recomputed from
    /// the positions; a layout that is not a permutation is refused.
    #[test]
    fn checkpoint_carries_the_layout() {
        let (mut m, mut mc) = updater(7);
        for _ in 0..3 {
            mc.sweep(&mut m).unwrap();
        }
        let st = mc.state();
        assert_eq!(st.layout, mc.layout);
        let (start, mut fresh) = updater(7);
        assert_ne!(
            layout::morton_layout(m.mesh().positions()),
            layout::morton_layout(start.mesh().positions()),
            "the membrane moved enough to change its Morton order"
        );
        fresh.restore(&m, st.clone()).unwrap();
        assert_eq!(fresh.layout, mc.layout);
        let mut old = st.clone();
        old.layout.clear();
        fresh.restore(&m, old).unwrap();
        assert_eq!(fresh.layout, layout::morton_layout(m.mesh().positions()));
        let mut bad = st;
        bad.layout[0] = bad.layout[1];
        let e = fresh.restore(&m, bad).unwrap_err();
        assert!(e.contains("not a permutation"), "{e}");
    }
}
