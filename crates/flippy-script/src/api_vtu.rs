//! Script functions for VTK XML output: `save_vtu` (one frame) and
//! `trajectory` (a `.pvd` time series written while an updater sweeps), plus
//! the per-node arrays every VTK writer of a membrane shares.
//!
//! A trajectory writes a frame every `every` sweeps from the sweep hook of the
//! updater (`after_sweep`, called by `mc.sweep`, `mc.flip_sweep` and `mc.run`),
//! then rewrites the `.pvd` atomically, so the collection on disk is valid after
//! every frame and an interrupted run is still viewable. Writing reads the
//! membrane only: it never draws a random number or changes the state, so a run
//! with a trajectory is bit-identical to one without.

use super::convert::{err, lift, Params, SResult};
use super::handles::{McHandle, McState, MeshHandle};
use super::Ctx;
use flippy_core::geometry::Membrane;
use flippy_io::atomic::write_atomic;
use flippy_io::vtu::{parse_pvd, pvd_string, vtu_string, PvdEntry};
use rhai::{Engine, Map};
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::{Rc, Weak};

/// The per-node arrays written with a membrane: scalars (mean curvature, area,
/// ½A|K|², c0, rim flag) and the curvature vector.
pub struct NodeFields {
    scalars: Vec<(&'static str, Vec<f64>)>,
    vectors: Vec<(&'static str, Vec<[f64; 3]>)>,
}

impl NodeFields {
    /// The arrays of `m` as it is now.
    pub fn of(m: &Membrane) -> NodeFields {
        let n = m.n_nodes();
        let per_node = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
        NodeFields {
            scalars: vec![
                (
                    "mean_curvature",
                    per_node(&|i| 0.5 * m.node(i).mean_curvature2()),
                ),
                ("area", per_node(&|i| m.node(i).area)),
                ("unit_bending_energy", per_node(&|i| m.node(i).unit_bending)),
                ("c0", m.c0_all().to_vec()),
                (
                    "frame",
                    per_node(&|i| f64::from(u8::from(m.mesh().is_frame(i)))),
                ),
            ],
            vectors: vec![(
                "curvature_vector",
                (0..n).map(|i| m.node(i).curvature.into()).collect(),
            )],
        }
    }

    /// The scalar arrays as the writers take them.
    pub fn scalars(&self) -> Vec<(&str, &[f64])> {
        self.scalars
            .iter()
            .map(|(k, v)| (*k, v.as_slice()))
            .collect()
    }

    /// The vector arrays as the writers take them.
    pub fn vectors(&self) -> Vec<(&str, &[[f64; 3]])> {
        self.vectors
            .iter()
            .map(|(k, v)| (*k, v.as_slice()))
            .collect()
    }
}

/// The `.vtu` text of a membrane, with `time` as its `TimeValue` if given.
pub fn vtu_of(m: &Membrane, time: Option<f64>) -> Result<String, String> {
    let (pos, tris) = super::api_io::plain(m);
    let f = NodeFields::of(m);
    vtu_string(&pos, &tris, &f.scalars(), &f.vectors(), time).map_err(|e| e.to_string())
}

/// Writes a membrane as a `.vtu`, atomically.
pub fn save_vtu(m: &Membrane, path: &Path, time: Option<f64>) -> Result<(), String> {
    let text = vtu_of(m, time)?;
    write_atomic(path, text.as_bytes()).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// A `.pvd` time series that follows one updater.
pub struct Trajectory {
    /// The updater whose sweeps it follows.
    owner: Weak<RefCell<McState>>,
    /// The collection file.
    pvd: PathBuf,
    /// The file stem: frames go to `<stem>/<stem>_<sweep>.vtu` beside the `.pvd`.
    stem: String,
    /// Sweeps between frames.
    every: u64,
    /// The frames listed so far, in sweep order.
    frames: Vec<PvdEntry>,
}

impl Trajectory {
    /// Whether this trajectory follows `mc`.
    fn follows(&self, mc: &McHandle) -> bool {
        std::ptr::eq(self.owner.as_ptr(), Rc::as_ptr(&mc.0))
    }

    /// The sweep of the last frame listed.
    fn last(&self) -> Option<f64> {
        self.frames.last().map(|f| f.time)
    }

    /// Writes the frame of sweep `sweep`, then the collection listing it.
    fn write_frame(&mut self, m: &Membrane, sweep: u64) -> Result<(), String> {
        let file = format!("{0}/{0}_{sweep:09}.vtu", self.stem);
        let dir = self.pvd.parent().unwrap_or(Path::new(""));
        // Frame first: the collection never lists a file that is not complete.
        save_vtu(m, &dir.join(&file), Some(sweep as f64))?;
        self.frames.push(PvdEntry {
            time: sweep as f64,
            file,
        });
        self.write_pvd()
    }

    fn write_pvd(&self) -> Result<(), String> {
        let text = pvd_string(&self.frames).map_err(|e| e.to_string())?;
        write_atomic(&self.pvd, text.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", self.pvd.display()))
    }
}

/// Frames due after a sweep of `mc` (called by the updater's sweep hook before
/// its checkpoint, so a checkpoint at sweep n implies frame n is on disk).
pub fn after_sweep(ctx: &Ctx, mc: &McHandle) -> SResult<()> {
    let mut trajectories = ctx.trajectories.borrow_mut();
    if trajectories.is_empty() {
        return Ok(());
    }
    let st = mc.read()?;
    let n = st.updater.sweeps();
    for t in trajectories.iter_mut().filter(|t| t.follows(mc)) {
        // Each frame once, even if a script calls the hook twice at one count.
        if n.is_multiple_of(t.every) && t.last().is_none_or(|last| (n as f64) > last) {
            let m = MeshHandle(st.mesh.clone());
            lift(t.write_frame(&*m.read()?, n))?;
        }
    }
    Ok(())
}

/// `trajectory(mc, path, #{ every })`: start (at sweep 0) or continue (a
/// resumed run) the collection `path` (`.pvd` added if missing).
fn start_trajectory(ctx: &Ctx, mc: &McHandle, path: &str, opts: Map) -> SResult<()> {
    let p = Params::new("trajectory", opts, &["every"])?;
    let every = match p.opt_uint("every")? {
        Some(k) if k > 0 => k,
        Some(_) => return err("trajectory: `every` must be at least 1 sweep, got 0"),
        None => return err("trajectory: `every` (sweeps between frames) is required"),
    };
    let with_ext = if path.ends_with(".pvd") {
        path.to_string()
    } else {
        format!("{path}.pvd")
    };
    let pvd = ctx.out_path(&with_ext);
    let stem = match pvd.file_stem().and_then(|s| s.to_str()) {
        Some(s) if !s.is_empty() && !path.ends_with('/') => s.to_string(),
        _ => return err(format!("trajectory: `{path}` does not name a file")),
    };
    // A resumed run replays the script: this updater is then still on its
    // way to the checkpoint's sweep, whose frames the first run wrote.
    let resume_at = ctx.run.borrow().resume_target(mc);
    let start = resume_at.unwrap_or(mc.read()?.updater.sweeps());
    let mut frames = Vec::new();
    if start > 0 && pvd.exists() {
        // A resumed run: keep the frames up to the resume point, then append.
        let text = std::fs::read_to_string(&pvd)
            .or_else(|e| err(format!("trajectory: cannot read {}: {e}", pvd.display())))?;
        let listed = lift(parse_pvd(&text).map_err(|e| {
            format!(
                "trajectory: cannot continue {}: {e} (remove it to start a new collection)",
                pvd.display()
            )
        }))?;
        let dir = pvd.parent().unwrap_or(Path::new(""));
        frames = listed
            .into_iter()
            .filter(|f| f.time <= start as f64 && dir.join(&f.file).exists())
            .collect();
    }
    let mut t = Trajectory {
        owner: Rc::downgrade(&mc.0),
        pvd,
        stem,
        every,
        frames,
    };
    if resume_at.is_some() {
        // Nothing to write until the run is back at its checkpoint.
    } else if start.is_multiple_of(every) && t.last() != Some(start as f64) {
        let st = mc.read()?;
        let m = MeshHandle(st.mesh.clone());
        lift(t.write_frame(&*m.read()?, start))?;
    } else {
        lift(t.write_pvd())?;
    }
    ctx.trajectories.borrow_mut().push(t);
    Ok(())
}

/// Register `save_vtu` and `trajectory`.
pub fn register(engine: &mut Engine, ctx: &Rc<Ctx>) {
    let c = ctx.clone();
    engine.register_fn(
        "save_vtu",
        move |m: MeshHandle, path: &str| -> SResult<()> {
            lift(save_vtu(&*m.read()?, &c.out_path(path), None))
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "trajectory",
        move |mc: McHandle, path: &str, opts: Map| -> SResult<()> {
            start_trajectory(&c, &mc, path, opts)
        },
    );
}
