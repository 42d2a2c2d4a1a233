//! The values a script holds: shared handles to a membrane and an updater,
//! copied node views, energies, and the temporary mesh view a user energy sees.

use super::convert::{err, SResult};
use flippy_core::energy::Energy;
use flippy_core::geometry::Membrane;
use flippy_core::mc::{Updater, UserEnergyForm};
use rhai::{Dynamic, FnPtr};
use std::cell::{Cell, Ref, RefCell, RefMut};
use std::rc::Rc;

/// A membrane shared between the script's `mesh` variable and its updaters.
pub type SharedMembrane = Rc<RefCell<Membrane>>;

/// The script's `mesh` value.
#[derive(Clone)]
pub struct MeshHandle(pub SharedMembrane);

/// Why a handle cannot be used right now: an updater holds it for the length
/// of a sweep or move, and a script energy function (or a callback it calls)
/// has reached the same mesh or updater through a parameter or a closure.
const IN_USE: &str =
    "an energy function must read the mesh through its `mesh` argument, and cannot use or change the script's mesh or updaters";

impl MeshHandle {
    /// Read access, or a script error instead of a `RefCell` panic while an
    /// updater is changing the membrane.
    pub fn read(&self) -> SResult<Ref<'_, Membrane>> {
        // Area/volume-only sweeps leave node caches stale; whoever reads
        // the mesh gets them brought up to date first (a no-op if fresh).
        if let Ok(mut m) = self.0.try_borrow_mut() {
            m.refresh();
        }
        self.0.try_borrow().or_else(|_| {
            err(format!(
                "the mesh is in use by a running updater ({IN_USE})"
            ))
        })
    }

    /// Write access, or a script error while anything else holds the membrane.
    pub fn write(&self) -> SResult<RefMut<'_, Membrane>> {
        let mut m = self.0.try_borrow_mut().or_else(|_| {
            err(format!(
                "the mesh is in use by a running updater ({IN_USE})"
            ))
        })?;
        m.refresh();
        Ok(m)
    }
}

/// A copy of one node's quantities (a snapshot; it does not follow later moves).
#[derive(Clone, Debug)]
pub struct NodeView {
    /// Node id.
    pub id: i64,
    /// Position.
    pub pos: [f64; 3],
    /// Mixed-Voronoi area.
    pub area: f64,
    /// Node volume share.
    pub volume: f64,
    /// Curvature vector K (outward on a sphere).
    pub curvature: [f64; 3],
    /// Outward unit normal.
    pub normal: [f64; 3],
    /// Signed mean curvature H = K·n̂ / 2.
    pub mean_curvature: f64,
    /// Unit bending energy ½A|K|².
    pub unit_bending_energy: f64,
    /// Spontaneous curvature c0.
    pub c0: f64,
    /// Helfrich energy per unit κ, ½A|K − c0 n̂|².
    pub energy: f64,
    /// Neighbour ids in ring order.
    pub neighbours: Vec<u32>,
    /// Whether it is a fixed frame node.
    pub frame: bool,
    /// Lipid species (0 when the mesh has none).
    pub species: i64,
}

impl NodeView {
    /// Snapshot of node `i`.
    pub fn of(m: &Membrane, i: usize) -> NodeView {
        let g = m.node(i);
        let p = m.mesh().position(i);
        let n = g.unit_normal();
        NodeView {
            id: i as i64,
            pos: [p.x, p.y, p.z],
            area: g.area,
            volume: g.volume,
            curvature: [g.curvature.x, g.curvature.y, g.curvature.z],
            normal: [n.x, n.y, n.z],
            mean_curvature: 0.5 * g.mean_curvature2(),
            unit_bending_energy: g.unit_bending,
            c0: m.c0(i),
            energy: m.node_helfrich(i),
            neighbours: m.mesh().ring(i).to_vec(),
            frame: m.mesh().is_frame(i),
            species: m.species(i) as i64,
        }
    }
}

/// The mesh as a user energy function sees it during one evaluation.
///
/// It reads the membrane the updater is working on, without a copy, and
/// only while that evaluation runs: [`MeshView::scoped`] makes it and
/// expires it (and every clone of it) when the call returns. A script can
/// keep a view (a closure can store its `mesh` argument in a captured
/// variable), so expiry is checked at each read: a kept view gives a script
/// error, never a read of a membrane that has since moved or been freed.
#[derive(Clone)]
pub struct MeshView {
    /// The membrane while the [`MeshView::scoped`] call that made this view
    /// runs; null once it has returned.
    slot: Rc<Cell<*const Membrane>>,
}

impl MeshView {
    /// Call `f` with a view of `m`, valid until `f` returns.
    ///
    /// The view is a `'static` value (the script engine needs one), so it
    /// cannot carry `m`'s lifetime; instead this call bounds its validity:
    /// on every way out (return or unwinding) the view is expired.
    pub fn scoped<R>(m: &Membrane, f: impl FnOnce(&MeshView) -> R) -> R {
        /// Expires the view when dropped (a private local: it cannot be
        /// leaked, so it always runs before `scoped` returns).
        struct Expire<'s>(&'s Cell<*const Membrane>);
        impl Drop for Expire<'_> {
            fn drop(&mut self) {
                self.0.set(std::ptr::null());
            }
        }
        let view = MeshView {
            slot: Rc::new(Cell::new(m as *const Membrane)),
        };
        let _expire = Expire(&view.slot);
        f(&view)
    }

    /// `f` of the membrane, or `None` if the view has expired (it was kept
    /// past the energy call that received it).
    pub fn with<R>(&self, f: impl FnOnce(&Membrane) -> R) -> Option<R> {
        let p = self.slot.get();
        if p.is_null() {
            return None;
        }
        // SAFETY: the slot is non-null only while the `scoped` call that
        // made it runs (set from a live `&Membrane` there, nulled by its
        // guard on return or unwind). The view holds an `Rc`, so it is not
        // `Send`: this call runs on the thread of that `scoped` call, whose
        // frame is below this one on the stack and so outlives `f`. For all
        // of `f` the membrane is therefore alive and shared-borrowed (no
        // `&mut` to it can exist). The reference given to `f` cannot outlive
        // `f` (it has `f`'s own lifetime), which is why there is no `get()`
        // returning a reference tied only to the view.
        let m = unsafe { &*p };
        Some(f(m))
    }
}

/// A user-written energy: a script function and its parameters.
#[derive(Clone)]
pub struct UserSpec {
    /// The function.
    pub fnptr: FnPtr,
    /// Its third argument.
    pub params: Dynamic,
    /// How it is evaluated.
    pub form: UserEnergyForm,
}

/// An energy value in a script: native terms plus at most one user term.
#[derive(Clone)]
pub struct EnergySpec {
    /// Native terms.
    pub native: Energy,
    /// Optional user term.
    pub user: Option<UserSpec>,
}

/// One row of the standard trace.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct TraceRow {
    /// Completed sweeps.
    pub sweep: u64,
    /// Total energy.
    pub energy: f64,
    /// Area.
    pub area: f64,
    /// Volume.
    pub volume: f64,
    /// Reduced volume.
    pub reduced_volume: f64,
    /// Unit bending energy.
    pub unit_bending_energy: f64,
    /// Move acceptance since the previous row.
    pub move_acceptance: f64,
    /// Flip acceptance since the previous row.
    pub flip_acceptance: f64,
}

/// Everything an updater handle owns.
pub struct McState {
    /// The engine's updater.
    pub updater: Updater,
    /// The membrane it updates.
    pub mesh: SharedMembrane,
    /// User energy term, if any (interpreted when `lowered` is false).
    pub user: Option<UserSpec>,
    /// Whether the user term was lowered to a native evaluator (then it lives
    /// in `updater.user`).
    pub lowered: bool,
    /// Standard trace rows.
    pub trace: Vec<TraceRow>,
    /// Counters at the previous trace row (moves accepted/attempted, flips).
    pub last_counts: [u64; 4],
}

/// The script's updater value.
#[derive(Clone)]
pub struct McHandle(pub Rc<RefCell<McState>>);

impl McHandle {
    /// Read access, or a script error (not a panic) while this updater is
    /// running a sweep or move, i.e. when its own energy function reaches it.
    pub fn read(&self) -> SResult<Ref<'_, McState>> {
        self.0
            .try_borrow()
            .or_else(|_| err(format!("the updater is running ({IN_USE})")))
    }

    /// Write access, or a script error while the updater is in use.
    pub fn write(&self) -> SResult<RefMut<'_, McState>> {
        self.0
            .try_borrow_mut()
            .or_else(|_| err(format!("the updater is running ({IN_USE})")))
    }
}
