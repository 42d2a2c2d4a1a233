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

mod barostat;
pub mod layout;
mod params;
mod particles;
pub mod relax;
mod stats;
mod strict;

pub use params::{BondRule, FlipMode, McParams, MoveShape};
pub use relax::{relax, RelaxOptions, RelaxReport};
pub use stats::{KindStats, Stats};

use crate::energy::{local_bending, Energy};
use crate::geometry::mean_curvature;
use crate::geometry::{FlipPreview, Membrane, MovePreview, MoveUndo};
use crate::mesh::{FlipTopology, Mesh, Vec3};
use crate::spatial::CellList;
use rand::{Rng, SeedableRng};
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
    ade: AdeTrack,
}

/// The updater's running integrated mean curvature for the ADE term, in the
/// fixed point of [`mean_curvature`]: exact, so it always equals the
/// from-scratch sum of the current mesh (a resumed run recomputes the same
/// bits; nothing is checkpointed). Touched only when the energy has ADE.
#[derive(Debug, Clone, Copy, Default)]
struct AdeTrack {
    /// Membrane generation at which `q` was last known to be current.
    token: Option<u64>,
    /// M in fixed point.
    q: mean_curvature::FixedM,
    /// ΔM of the attempt in progress (added if it is accepted).
    pending: Option<mean_curvature::FixedM>,
}

/// The serializable state of an updater (for checkpoints).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct UpdaterState {
    /// Parameters.
    pub params: McParams,
    /// RNG state.
    pub rng: Xoshiro256PlusPlus,
    /// Edge list used by the uniform-edge flip mode (its order matters).
    pub edges: Vec<[u32; 2]>,
    /// Statistics so far.
    pub stats: Stats,
    /// Completed sweeps.
    pub sweeps: u64,
    /// The edge list is out of date (single-edge flips leave it so) and is
    /// rebuilt in canonical order before the next uniform-edge use.
    #[serde(default)]
    pub edges_stale: bool,
    /// The visit layout (node ids along the Morton curve of the positions
    /// when the updater was built); empty in checkpoints written before it
    /// existed, then recomputed from the checkpointed positions.
    #[serde(default)]
    pub layout: Vec<u32>,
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
            ade: AdeTrack::default(),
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

    /// Snapshot of the state for checkpoints.
    pub fn state(&self) -> UpdaterState {
        UpdaterState {
            params: self.params.clone(),
            rng: self.rng.clone(),
            // A stale list is rebuilt on restore, as the uninterrupted run
            // would rebuild it before its next use: nothing to store.
            edges: if self.edges_stale {
                Vec::new()
            } else {
                self.edges.clone()
            },
            stats: self.stats.clone(),
            sweeps: self.sweeps,
            edges_stale: self.edges_stale,
            layout: self.layout.clone(),
        }
    }

    /// Restore a checkpointed state (the membrane must be the checkpointed one).
    pub fn restore(&mut self, m: &Membrane, s: UpdaterState) -> Result<(), String> {
        s.params.validate()?;
        if s.params.strict_self_avoidance {
            strict::check_mesh(m.mesh())?;
            self.strict.reset(m.mesh());
        }
        barostat::check_scene(m, &s.params)?;
        self.params = s.params;
        self.rng = s.rng;
        self.stats = s.stats;
        self.sweeps = s.sweeps;
        self.cells = Some(CellList::new(m.mesh(), self.params.l_min));
        if s.edges_stale {
            // The uninterrupted run would rebuild it in canonical order before use.
            canonical_edges_into(m.mesh(), &mut self.edges);
        } else {
            let mut canon = s.edges.clone();
            canon.iter_mut().for_each(|e| e.sort_unstable());
            canon.sort_unstable();
            let mut bonds = m.mesh().edges();
            bonds.sort_unstable();
            if canon != bonds {
                return Err("checkpoint edge list does not match the mesh's bonds".into());
            }
            self.edges = s.edges;
        }
        self.edges_stale = false;
        if s.layout.is_empty() {
            self.layout = layout::morton_layout(m.mesh().positions());
        } else if layout::is_permutation(&s.layout, m.n_nodes()) {
            self.layout = s.layout;
        } else {
            return Err(format!(
                "checkpoint visit layout is not a permutation of the mesh's {} nodes",
                m.n_nodes()
            ));
        }
        self.synced = m.generation();
        Ok(())
    }

    /// Nodes per visit block of node-ordered sweeps (default
    /// [`layout::VISIT_BLOCK`]; `usize::MAX` or any size ≥ the node count
    /// gives one fully shuffled order, the sweep before blocks existed). For
    /// measurements: it changes the trajectory, and checkpoints do not carry it.
    pub fn set_visit_block(&mut self, nodes: usize) {
        self.visit_block = nodes.max(1);
    }

    /// Rebuild cell list and edge list if the membrane changed behind our back.
    fn sync(&mut self, m: &Membrane) {
        if self.synced != m.generation() {
            if self.params.hard_core || self.params.strict_self_avoidance {
                self.cells = Some(CellList::new(m.mesh(), self.params.l_min));
            }
            if self.params.strict_self_avoidance {
                self.strict.reset(m.mesh());
            }
            self.edges_stale = true;
            // Edits that keep the node count keep the layout: any
            // permutation is a valid one, and the chain's definition stays fixed.
            if self.layout.len() != m.n_nodes() {
                self.layout = layout::morton_layout(m.mesh().positions());
            }
            self.synced = m.generation();
        }
    }

    /// The edge list for uniform-edge proposals, rebuilt in canonical order if
    /// stale (only this mode reads it, so other updates never pay for it).
    fn fresh_edges(&mut self, m: &Membrane) {
        if self.edges_stale {
            canonical_edges_into(m.mesh(), &mut self.edges);
            self.edges_stale = false;
        }
    }

    /// Metropolis test with an optional Hastings ratio.
    #[inline]
    fn metropolis(&mut self, de: f64, hastings: f64) -> bool {
        if de.is_nan() {
            return false;
        }
        let kt = self.params.kt;
        if kt == 0.0 {
            return de <= 0.0;
        }
        if de <= 0.0 && hastings >= 1.0 {
            // Then w = exp(−ΔE/kT)·h ≥ 1 (kT is finite and > 0): accepted with
            // no uniform drawn, exactly as below, without the call to exp.
            return true;
        }
        let w = (-de / kt).exp() * hastings;
        w >= 1.0 || self.rng.gen::<f64>() < w
    }

    /// Random displacement in a cube of half-width δ (or a ball of radius δ).
    #[inline]
    fn displacement(&mut self) -> Vec3 {
        let s = self.params.step;
        loop {
            let d = Vec3::new(
                self.rng.gen_range(-s..s),
                self.rng.gen_range(-s..s),
                self.rng.gen_range(-s..s),
            );
            if self.params.move_shape == MoveShape::Cube || d.norm_squared() <= s * s {
                return d;
            }
        }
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

    /// Attempt to move node `i` by a random displacement.
    pub fn move_node(&mut self, m: &mut Membrane, i: usize) -> Result<Outcome, String> {
        self.with_own_user(|s, u| s.move_node_with(m, i, u))
    }

    /// [`Updater::move_node`] with a borrowed user energy (e.g. a script function).
    pub fn move_node_with(
        &mut self,
        m: &mut Membrane,
        i: usize,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        self.check_node(m, i)?;
        self.sync(m);
        let d = self.displacement();
        let out = self.try_move(m, i, d, u);
        self.synced = m.generation();
        out
    }

    /// Attempt to move node `i` by the displacement `d`.
    pub fn move_node_by(&mut self, m: &mut Membrane, i: usize, d: Vec3) -> Result<Outcome, String> {
        self.check_node(m, i)?;
        self.sync(m);
        let out = self.with_own_user(|s, u| s.try_move(m, i, d, u));
        self.synced = m.generation();
        out
    }

    fn check_node(&self, m: &Membrane, i: usize) -> Result<(), String> {
        if i >= m.n_nodes() {
            return Err(format!(
                "node {i} does not exist (the mesh has {} nodes)",
                m.n_nodes()
            ));
        }
        Ok(())
    }

    fn try_move(
        &mut self,
        m: &mut Membrane,
        i: usize,
        d: Vec3,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        let out = self.try_move_inner(m, i, d, u)?;
        self.ade_settle(m, out);
        self.stats.moves.record(out);
        Ok(out)
    }

    fn try_move_inner(
        &mut self,
        m: &mut Membrane,
        i: usize,
        d: Vec3,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        if m.mesh().is_frame(i) {
            return Ok(Outcome::Topology);
        }
        let old = m.mesh().position(i);
        let p = old + d;
        if self.bond_violated(m, i, &old, &p) {
            return Ok(Outcome::BondLength);
        }
        let mut de_ext = 0.0;
        if self.energy.has_external() {
            let u_new = self.energy.node_potential(i, &p);
            if u_new == f64::INFINITY {
                return Ok(Outcome::Wall);
            }
            de_ext = u_new - self.energy.node_potential(i, &old);
        }
        if self.energy.has_local_terms() {
            // Springs, line tension and particle cores (position-only terms).
            let d = self.energy.position_delta(m.mesh(), i, &old, &p);
            if d == f64::INFINITY {
                return Ok(Outcome::Wall);
            }
            de_ext += d;
        }
        if self.energy.ade.is_some() {
            de_ext += self.ade_delta(m, |mesh| {
                mean_curvature::move_delta_fixed(mesh, i, &mesh.wrap(p))
            });
        }
        if self.light(u) {
            let p = m.mesh().wrap(p);
            let d = m.light_move_delta(i, &p);
            let de = self.energy.delta_global(m.totals(), &d) + de_ext;
            if !self.metropolis(de, 1.0) {
                return Ok(Outcome::Metropolis);
            }
            if let Some(o) = self.move_collides(m, i, &p) {
                return Ok(o);
            }
            m.light_commit_move(i, p, &d);
        } else if u.is_none() {
            m.refresh();
            m.preview_move(i, &p, &mut self.move_preview);
            let mut de = self
                .energy
                .delta_global(m.totals(), &self.move_preview.delta)
                + de_ext
                + self.energy.adhesion_move_delta(m, &self.move_preview);
            if let Some((k, scheme)) = self.energy.local_scheme() {
                // An alternative bending scheme: the values of the moved node
                // and its ring, after minus before.
                self.set_touched_by_move(m, i);
                let at = self.move_preview.position();
                let after = local_bending(m, scheme, &self.touched, Some((i, &at)));
                de += k * (after - local_bending(m, scheme, &self.touched, None));
            }
            if !self.metropolis(de, 1.0) {
                return Ok(Outcome::Metropolis);
            }
            if let Some(o) = self.move_collides(m, i, &p) {
                return Ok(o);
            }
            m.commit_move(&self.move_preview);
        } else {
            self.set_touched_by_move(m, i);
            let before = self.local_energy(m, i, u)?;
            let adhesion_before = self.energy.adhesion_of_nodes(m, &self.touched);
            let mut undo = std::mem::take(&mut self.undo);
            m.apply_move(i, p, &mut undo);
            let after = self.local_energy(m, i, u);
            let de = self.energy.delta_global(undo.old_totals(), &undo.delta)
                + de_ext
                + (self.energy.adhesion_of_nodes(m, &self.touched) - adhesion_before);
            let after = match after {
                Ok(a) => a,
                Err(e) => {
                    m.revert(&undo);
                    self.undo = undo;
                    return Err(e);
                }
            };
            let de = de + (after - before);
            let ok = self.metropolis(de, 1.0);
            let out = if !ok {
                Outcome::Metropolis
            } else {
                self.move_collides(m, i, &p).unwrap_or(Outcome::Accepted)
            };
            if out != Outcome::Accepted {
                m.revert(&undo);
            }
            self.undo = undo;
            if out != Outcome::Accepted {
                return Ok(out);
            }
        }
        if let Some(c) = &mut self.cells {
            c.update(m.mesh(), i);
        }
        Ok(Outcome::Accepted)
    }

    /// The hard constraints on node `i` at `p`: the hard core, then strict
    /// self-avoidance. Being hard, they are exact when tested after the
    /// (cheaper on average) Metropolis test, which saves time.
    #[inline]
    fn move_collides(&mut self, m: &Membrane, i: usize, p: &Vec3) -> Option<Outcome> {
        if self.hard_core_violated(m, i, p) {
            Some(Outcome::HardCore)
        } else if self.params.strict_self_avoidance && !self.strict_move_clear(m, i, p) {
            Some(Outcome::SelfIntersection)
        } else {
            None
        }
    }

    /// Whether moving node `i` from `old` to `p` takes a bond across l_min or
    /// l_max, or (rule `Toward`) moves a bond that starts outside the window
    /// further out. (A branch-free version that checks every bond is slower:
    /// most moves that fail, fail on an early bond.)
    #[inline]
    fn bond_violated(&self, m: &Membrane, i: usize, old: &Vec3, p: &Vec3) -> bool {
        let mesh = m.mesh();
        let (lo2, hi2) = (self.params.l_min.powi(2), self.params.l_max.powi(2));
        for &j in mesh.ring(i) {
            let xj = mesh.position(j as usize);
            let new2 = mesh.min_image(xj - p).norm_squared();
            // The old length is needed only for a bond that ends outside.
            if new2 < lo2 || new2 > hi2 {
                let old2 = mesh.min_image(xj - old).norm_squared();
                if self.params.bond_rule.rejects(old2, new2, lo2, hi2) {
                    return true;
                }
            }
        }
        false
    }

    /// Re-sum the global quantities at the end of a sweep, the way the
    /// sweep's updates kept them.
    fn resum(&self, m: &mut Membrane, u: &UserRef) {
        if self.light(u) {
            m.resum_light();
        } else {
            m.resum();
        }
    }

    /// The moved node and its ring: the nodes whose values a move changes.
    fn set_touched_by_move(&mut self, m: &Membrane, i: usize) {
        self.touched.clear();
        self.touched.push(i);
        self.touched
            .extend(m.mesh().ring(i).iter().map(|&j| j as usize));
    }

    /// The energy terms evaluated on the touched nodes of an applied update:
    /// an alternative bending scheme and the user term.
    fn local_energy(&self, m: &Membrane, i: usize, u: &mut UserRef) -> Result<f64, String> {
        let mut e = 0.0;
        if let Some((k, scheme)) = self.energy.local_scheme() {
            e += k * local_bending(m, scheme, &self.touched, None);
        }
        if u.is_some() {
            e += self.user_energy(m, i, u)?;
        }
        Ok(e)
    }

    fn user_energy(&self, m: &Membrane, i: usize, u: &mut UserRef) -> Result<f64, String> {
        let u = u.as_deref_mut().expect("user energy present");
        match u.form() {
            UserEnergyForm::Updated => u.node_energy(i, m),
            UserEnergyForm::PerNode => {
                let mut s = 0.0;
                for &n in &self.touched {
                    s += u.node_energy(n, m)?;
                }
                Ok(s)
            }
        }
    }

    #[inline]
    fn hard_core_violated(&self, m: &Membrane, i: usize, p: &Vec3) -> bool {
        match &self.cells {
            Some(c) if self.params.hard_core => {
                let ring = m.mesh().ring(i);
                c.any_within(m.mesh(), p, self.params.l_min.powi(2), |j| {
                    j as usize == i || ring.contains(&j)
                })
            }
            _ => false,
        }
    }

    /// Strict self-avoidance of moving node `i` to `p` (before or after the
    /// move is applied: faces of `i` read `p`, the rings are the same).
    #[cold]
    fn strict_move_clear(&mut self, m: &Membrane, i: usize, p: &Vec3) -> bool {
        let p = m.mesh().wrap(*p);
        let cells = self.cells.as_ref().expect("strict mode keeps a cell list");
        self.strict.move_clear(m.mesh(), cells, i, &p)
    }

    /// Strict self-avoidance of flip `t` (before it is applied).
    #[cold]
    fn strict_flip_clear(&mut self, m: &Membrane, t: FlipTopology) -> bool {
        let cells = self.cells.as_ref().expect("strict mode keeps a cell list");
        self.strict.flip_clear(m.mesh(), cells, t)
    }

    /// Check the validity of flipping edge i–j; returns the flip quadrilateral.
    fn flip_check(&self, m: &Membrane, i: usize, j: usize) -> Result<FlipTopology, Outcome> {
        let mesh = m.mesh();
        if mesh.is_frame(i) || mesh.is_frame(j) {
            return Err(Outcome::Topology);
        }
        let t = mesh.flip_topology(i, j).ok_or(Outcome::Topology)?;
        // The preview reads these four nodes' data; start the loads now.
        m.prefetch_flip(&t);
        let (k, l) = (t.k, t.l);
        // All topological rejections give the same outcome, so the cheapest
        // come first: valences of i and j (their rings are loaded), and the
        // ring search of `bonded` last.
        let p = &self.params;
        if mesh.valence(i) <= p.min_valence || mesh.valence(j) <= p.min_valence {
            return Err(Outcome::Topology);
        }
        // Edges touching the frame are never flipped, so a new edge k–l on a
        // frame node could never be flipped back: forbid it (reversibility).
        if k == l || mesh.is_frame(k) || mesh.is_frame(l) {
            return Err(Outcome::Topology);
        }
        if let Some(maxv) = p.max_valence {
            if mesh.valence(k) >= maxv || mesh.valence(l) >= maxv {
                return Err(Outcome::Topology);
            }
        }
        if mesh.bonded(k, l) {
            return Err(Outcome::Topology);
        }
        // `Mesh::delta`, written out so that it inlines into this hot path.
        let (pos, xi) = (mesh.positions(), mesh.position(i));
        let dj = mesh.min_image(pos[j] - xi);
        let dk = mesh.min_image(pos[k] - xi);
        let dl = mesh.min_image(pos[l] - xi);
        let kl2 = (dl - dk).norm_squared();
        if kl2 < p.l_min * p.l_min || kl2 > p.l_max * p.l_max {
            return Err(Outcome::BondLength);
        }
        // i and j stop being bonded: they must respect the hard core.
        if p.hard_core && dj.norm_squared() < p.l_min * p.l_min {
            return Err(Outcome::HardCore);
        }
        // Fold-over: the new triangles (i, l, k) and (j, k, l) must face the
        // same side as each other and as the old pair. The old pair (i, j, k),
        // (i, l, j) must pass the same test, because the reverse flip checks it:
        // otherwise a flip out of a sharp fold could never be undone.
        let n_new1 = dl.cross(&dk);
        let n_new2 = (dk - dj).cross(&(dl - dj));
        let n_old1 = dj.cross(&dk);
        let n_old2 = dl.cross(&dj);
        let n_old = n_old1 + n_old2;
        if n_new1.dot(&n_new2) <= 0.0
            || n_old1.dot(&n_old2) <= 0.0
            || n_new1.dot(&n_old) <= 0.0
            || n_new2.dot(&n_old) <= 0.0
        {
            return Err(Outcome::Topology);
        }
        if !self.energy.flip_allowed(&t) {
            // An elastic region keeps its bonds.
            return Err(Outcome::Topology);
        }
        Ok(t)
    }

    /// [`Updater::try_flip_inner`], then the ADE bookkeeping of its outcome.
    fn try_flip(
        &mut self,
        m: &mut Membrane,
        i: usize,
        j: usize,
        mode: FlipMode,
        u: &mut UserRef,
    ) -> Result<(Outcome, Option<FlipTopology>), String> {
        let r = self.try_flip_inner(m, i, j, mode, u)?;
        self.ade_settle(m, r.0);
        Ok(r)
    }

    /// The ADE change of an attempt whose fixed-point ΔM `dq` computes
    /// (brings the running M up to date first if the membrane changed
    /// outside the updater's moves and flips); remembered until
    /// [`Updater::ade_settle`].
    fn ade_delta(&mut self, m: &Membrane, dq: impl FnOnce(&Mesh) -> i64) -> f64 {
        let Some((a, a0)) = self.energy.ade_with_area() else {
            return 0.0;
        };
        let a = *a;
        if self.ade.token != Some(m.generation()) {
            self.ade.q = mean_curvature::total_fixed(m.mesh());
            self.ade.token = Some(m.generation());
        }
        let dq = dq(m.mesh());
        self.ade.pending = Some(dq);
        a.delta(
            a0,
            mean_curvature::fixed_to_m(self.ade.q),
            mean_curvature::fixed_to_m(dq),
        )
    }

    /// After an attempt whose ΔM was computed: add it if accepted, and mark
    /// the running M current for the membrane as it is now (a rejection
    /// leaves the mesh as it was, though its generation may have moved on).
    #[inline]
    fn ade_settle(&mut self, m: &Membrane, out: Outcome) {
        if let Some(dq) = self.ade.pending.take() {
            if out == Outcome::Accepted {
                self.ade.q += dq;
            }
            self.ade.token = Some(m.generation());
        }
    }

    /// The running integrated mean curvature M the ADE term reads (from
    /// scratch when no attempt has kept it yet).
    pub fn ade_mean_curvature(&self, m: &Membrane) -> f64 {
        if self.ade.token == Some(m.generation()) {
            mean_curvature::fixed_to_m(self.ade.q)
        } else {
            mean_curvature::integrated_mean_curvature(m.mesh())
        }
    }

    /// Attempt to flip edge i–j with Hastings factor `hastings` (1 when the
    /// proposal is symmetric).
    fn try_flip_inner(
        &mut self,
        m: &mut Membrane,
        i: usize,
        j: usize,
        mode: FlipMode,
        u: &mut UserRef,
    ) -> Result<(Outcome, Option<FlipTopology>), String> {
        let t = match self.flip_check(m, i, j) {
            Ok(t) => t,
            Err(o) => return Ok((o, None)),
        };
        let hastings = if mode == FlipMode::RandomNeighbour {
            let mesh = m.mesh();
            let (vi, vj, vk, vl) = (
                mesh.valence(i) as f64,
                mesh.valence(j) as f64,
                mesh.valence(t.k) as f64,
                mesh.valence(t.l) as f64,
            );
            (1.0 / (vk + 1.0) + 1.0 / (vl + 1.0)) / (1.0 / vi + 1.0 / vj)
        } else {
            1.0
        };
        // Position-only terms of the flip (line tension), the same in every path.
        let mut de_local = self.energy.flip_position_delta(m.mesh(), &t);
        if self.energy.ade.is_some() {
            de_local += self.ade_delta(m, |mesh| mean_curvature::flip_delta_fixed(mesh, &t));
        }
        if self.light(u) {
            let d = m.light_flip_delta(t);
            if !self.metropolis(
                self.energy.delta_global(m.totals(), &d) + de_local,
                hastings,
            ) {
                return Ok((Outcome::Metropolis, None));
            }
            if self.params.strict_self_avoidance && !self.strict_flip_clear(m, t) {
                return Ok((Outcome::SelfIntersection, None));
            }
            m.light_commit_flip(t, &d);
            return Ok((Outcome::Accepted, Some(t)));
        }
        m.refresh();
        if u.is_none() && self.energy.local_scheme().is_none() {
            // Native energy: compute the flip's effect without applying it, so
            // a rejected flip (most of them) costs no ring edits.
            m.preview_flip(t, &mut self.flip_preview);
            let de = self
                .energy
                .delta_global(m.totals(), &self.flip_preview.delta)
                + self.energy.adhesion_flip_delta(m, &self.flip_preview)
                + de_local;
            if !self.metropolis(de, hastings) {
                return Ok((Outcome::Metropolis, None));
            }
            if self.params.strict_self_avoidance && !self.strict_flip_clear(m, t) {
                return Ok((Outcome::SelfIntersection, None));
            }
            m.commit_flip(&self.flip_preview);
            return Ok((Outcome::Accepted, Some(t)));
        }
        // A user energy or an alternative bending scheme reads the changed
        // rings, so the flip is applied for real.
        self.touched.clear();
        self.touched.extend([t.i, t.j, t.k, t.l]);
        let before = self.local_energy(m, i, u)?;
        let adhesion_before = self.energy.adhesion_of_nodes(m, &self.touched);
        // Decided on the unflipped mesh, reported after the Metropolis test
        // as on the other paths.
        let clear = !self.params.strict_self_avoidance || self.strict_flip_clear(m, t);
        let mut undo = std::mem::take(&mut self.undo);
        let old_totals = *m.totals();
        m.apply_flip(t, &mut undo);
        let mut de = self.energy.delta_global(&old_totals, &undo.delta)
            + (self.energy.adhesion_of_nodes(m, &self.touched) - adhesion_before)
            + de_local;
        match self.local_energy(m, i, u) {
            Ok(a) => de += a - before,
            Err(e) => {
                m.revert(&undo);
                self.undo = undo;
                return Err(e);
            }
        }
        let out = if !self.metropolis(de, hastings) {
            Outcome::Metropolis
        } else if !clear {
            Outcome::SelfIntersection
        } else {
            Outcome::Accepted
        };
        if out != Outcome::Accepted {
            m.revert(&undo);
        }
        self.undo = undo;
        Ok(if out == Outcome::Accepted {
            (out, Some(t))
        } else {
            (out, None)
        })
    }

    /// Attempt to flip the bond between `i` and `j` (plain Metropolis; the
    /// caller is responsible for a symmetric proposal).
    pub fn flip_edge(&mut self, m: &mut Membrane, i: usize, j: usize) -> Result<Outcome, String> {
        self.with_own_user(|s, u| s.flip_edge_with(m, i, j, u))
    }

    /// [`Updater::flip_edge`] with a borrowed user energy.
    pub fn flip_edge_with(
        &mut self,
        m: &mut Membrane,
        i: usize,
        j: usize,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        self.check_node(m, i)?;
        self.check_node(m, j)?;
        self.sync(m);
        if !m.mesh().bonded(i, j) {
            return Err(format!("nodes {i} and {j} are not bonded"));
        }
        let (o, _) = self.try_flip(m, i, j, FlipMode::UniformEdge, u)?;
        Ok(self.single_flip_done(m, o))
    }

    /// Book-keeping after a flip attempted on its own (not in a sweep).
    fn single_flip_done(&mut self, m: &Membrane, o: Outcome) -> Outcome {
        self.stats.flips.record(o);
        // A flip moves no node, so the cell list stays valid; only the edge
        // list is out of date, and it is rebuilt lazily before its next use.
        self.edges_stale |= o == Outcome::Accepted;
        self.synced = m.generation();
        o
    }

    /// Attempt to flip a random bond of node `i` (the C++ flippy's
    /// `flip_MC_updater(node)`; uncorrected proposal).
    pub fn flip_node(&mut self, m: &mut Membrane, i: usize) -> Result<Outcome, String> {
        self.with_own_user(|s, u| s.flip_node_with(m, i, u))
    }

    /// [`Updater::flip_node`] with a borrowed user energy.
    pub fn flip_node_with(
        &mut self,
        m: &mut Membrane,
        i: usize,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        self.check_node(m, i)?;
        self.sync(m);
        let j = self.random_neighbour(m, i);
        let (o, _) = self.try_flip(m, i, j, FlipMode::CppUncorrected, u)?;
        Ok(self.single_flip_done(m, o))
    }

    /// One move sweep: one attempt per mobile node, in a freshly shuffled order.
    pub fn move_sweep(&mut self, m: &mut Membrane) -> Result<(), String> {
        self.with_own_user(|s, u| s.move_sweep_with(m, u))
    }

    /// [`Updater::move_sweep`] with a borrowed user energy.
    pub fn move_sweep_with(&mut self, m: &mut Membrane, u: &mut UserRef) -> Result<(), String> {
        self.sync(m);
        self.shuffle_order(|i| !m.mesh().is_frame(i as usize));
        self.visit_order(m, |s, m, i| {
            let d = s.displacement();
            s.try_move(m, i, d, u).map(drop)
        })?;
        self.end_sweep(m, u);
        Ok(())
    }

    /// The nodes that pass `keep`, in a freshly drawn order, as `self.order`:
    /// the visits of a sweep. The kept nodes are taken along the layout and
    /// cut into blocks of `visit_block`; the blocks come in a shuffled order,
    /// each block's nodes shuffled. With one block this is one Fisher–Yates
    /// shuffle of the kept nodes.
    fn shuffle_order(&mut self, keep: impl Fn(u32) -> bool) {
        let b = self.visit_block;
        if self.layout.len() <= b {
            // One block: the whole-membrane shuffle, in id order as before
            // blocks existed (so small membranes keep their trajectories).
            self.order.clear();
            self.order
                .extend((0..self.layout.len() as u32).filter(|&i| keep(i)));
            shuffle(&mut self.order, &mut self.rng);
            return;
        }
        self.blocks.clear();
        self.blocks
            .extend(self.layout.iter().copied().filter(|&i| keep(i)));
        let n = self.blocks.len();
        let nb = n.div_ceil(b);
        // Block k is blocks[k b .. (k+1) b]; draw the block order, then
        // write each block, shuffled, into the visit order.
        let mut which: Vec<u32> = (0..nb as u32).collect();
        shuffle(&mut which, &mut self.rng);
        self.order.clear();
        for &k in &which {
            let s = k as usize * b;
            let e = (s + b).min(n);
            let at = self.order.len();
            self.order.extend_from_slice(&self.blocks[s..e]);
            shuffle(&mut self.order[at..], &mut self.rng);
        }
    }

    /// Run `visit` on each node of `self.order` in turn.
    #[inline]
    fn visit_order(
        &mut self,
        m: &mut Membrane,
        mut visit: impl FnMut(&mut Self, &mut Membrane, usize) -> Result<(), String>,
    ) -> Result<(), String> {
        for k in 0..self.order.len() {
            let i = self.order[k] as usize;
            // The next node's ring and position load while this one is updated.
            if let Some(&next) = self.order.get(k + 1) {
                m.prefetch_node(next as usize);
            }
            visit(self, m, i)?;
        }
        Ok(())
    }

    /// A uniformly drawn bond partner of node `i`.
    #[inline]
    fn random_neighbour(&mut self, m: &Membrane, i: usize) -> usize {
        let v = m.mesh().valence(i);
        m.mesh().ring(i)[self.rng.gen_range(0..v)] as usize
    }

    /// The end of a sweep: the global quantities re-summed, the membrane's
    /// state marked as the one the caches describe.
    fn end_sweep(&mut self, m: &mut Membrane, u: &UserRef) {
        self.resum(m, u);
        self.synced = m.generation();
    }

    /// One flip sweep in the configured mode: as many attempts as edges
    /// (uniform edge, random neighbour), or one per node (C++ protocol).
    pub fn flip_sweep(&mut self, m: &mut Membrane) -> Result<(), String> {
        self.with_own_user(|s, u| s.flip_sweep_with(m, u))
    }

    /// [`Updater::flip_sweep`] with a borrowed user energy.
    pub fn flip_sweep_with(&mut self, m: &mut Membrane, u: &mut UserRef) -> Result<(), String> {
        self.sync(m);
        match self.params.flip_mode {
            FlipMode::UniformEdge => {
                self.fresh_edges(m);
                let ne = self.edges.len();
                for _ in 0..ne {
                    let e = self.rng.gen_range(0..ne);
                    let [i, j] = self.edges[e];
                    let (o, t) =
                        self.try_flip(m, i as usize, j as usize, FlipMode::UniformEdge, u)?;
                    self.stats.flips.record(o);
                    if let Some(t) = t {
                        // The flipped edge takes the old one's slot: the list stays a
                        // list of all edges without a rebuild.
                        self.edges[e] = [t.k as u32, t.l as u32];
                    }
                }
            }
            FlipMode::RandomNeighbour => {
                let n = m.n_nodes();
                // Only the number of bonds, which flips keep.
                for _ in 0..m.mesh().n_edges() {
                    let i = self.rng.gen_range(0..n);
                    let j = self.random_neighbour(m, i);
                    let (o, _) = self.try_flip(m, i, j, FlipMode::RandomNeighbour, u)?;
                    self.stats.flips.record(o);
                }
            }
            FlipMode::CppUncorrected => {
                self.shuffle_order(|_| true);
                self.visit_order(m, |s, m, i| {
                    let j = s.random_neighbour(m, i);
                    let (o, _) = s.try_flip(m, i, j, FlipMode::CppUncorrected, u)?;
                    s.stats.flips.record(o);
                    Ok(())
                })?;
            }
        }
        if self.params.flip_mode != FlipMode::UniformEdge {
            // Node-based modes do not keep the edge list in step. It is rebuilt
            // in canonical order only when a uniform-edge sweep needs it (a
            // rebuild every sweep cost ~3 % of the C++ protocol's time), so the
            // state at a sweep boundary stays reproducible.
            self.edges_stale = true;
        }
        self.end_sweep(m, u);
        Ok(())
    }

    /// One full sweep: a move sweep followed by a flip sweep. Each re-sums the
    /// global quantities from the node caches at its end, so round-off of the
    /// incremental sums never accumulates.
    pub fn sweep(&mut self, m: &mut Membrane) -> Result<(), String> {
        self.with_own_user(|s, u| s.sweep_with(m, u))
    }

    /// [`Updater::sweep`] with a borrowed user energy.
    pub fn sweep_with(&mut self, m: &mut Membrane, u: &mut UserRef) -> Result<(), String> {
        self.move_sweep_with(m, u)?;
        self.flip_sweep_with(m, u)?;
        self.particle_sweep(m);
        if self.params.frame_tension.is_some() {
            self.box_move_with(m, u)?;
        }
        self.sweeps += 1;
        Ok(())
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

/// [`Mesh::edges`] written into an existing list: the same canonical order,
/// without allocating a new list every flip sweep.
fn canonical_edges_into(mesh: &Mesh, edges: &mut Vec<[u32; 2]>) {
    // Branch-free: write every bond, keep it only from its lower end (a
    // filter's branch is a coin flip per bond, mispredicted half the time).
    edges.clear();
    edges.reserve(2 * mesh.n_edges());
    let spare = edges.spare_capacity_mut();
    let mut len = 0;
    for i in 0..mesh.n_nodes() {
        let me = i as u32;
        for &j in mesh.ring(i) {
            spare[len].write([me, j]);
            len += (me < j) as usize;
        }
    }
    // SAFETY: `len` ≤ the capacity (every write indexed `spare[len]`, a
    // bounds-checked index that panics rather than overrun), and the first
    // `len` slots are initialised: `len` grows only just after slot `len`
    // was written. `[u32; 2]` has no drop, so overwritten slots leak nothing.
    unsafe { edges.set_len(len) };
    debug_assert!(*edges == mesh.edges());
}

/// Fisher–Yates shuffle driven by our RNG (so the order is part of the
/// reproducible stream).
fn shuffle(v: &mut [u32], rng: &mut Xoshiro256PlusPlus) {
    for k in (1..v.len()).rev() {
        let j = rng.gen_range(0..=k);
        v.swap(k, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::{Constraint, Energy};
    use crate::mesh::{icosphere, icosphere_radius_for_bond};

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
