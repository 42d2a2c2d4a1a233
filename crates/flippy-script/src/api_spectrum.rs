//! Script access to the height-fluctuation spectrum of a periodic patch
//! (DESIGN.md §6): an accumulator that takes snapshots of a mesh, bins
//! lx·ly·|h_q|² radially and fits κ and σ to kT/(κk⁴ + σk²), with k² the
//! triangular lattice's own wavenumber (default) or the continuum's q².
//!
//! Each snapshot is scaled by its own projected area lx·ly, so the
//! accumulator also serves a fluctuating box (frame tension): there the q of a
//! mode changes from snapshot to snapshot, and a `bin_width` groups them.
//! Every bin keeps the time series of its per-snapshot mean, and its error is
//! the block-averaged one (Flyvbjerg–Petersen): long wavelengths stay
//! correlated over thousands of sweeps, and a naive error would claim too much.

use super::convert::{err, Params, SResult};
use super::handles::MeshHandle;
use flippy_analysis::spectrum::{fit_kappa_sigma, mean_lattice_spacing, RadialBin, Wavenumber};
use flippy_analysis::stats::{block_average, integrated_autocorrelation_time};
use flippy_core::mesh::Boundary;
use flippy_experiments::planar_run::{mesh_height_spectrum, HeightWeights};
use rhai::{Array, Dynamic, Engine, Map, INT};
use std::cell::RefCell;
use std::rc::Rc;

/// The script's height-spectrum accumulator.
#[derive(Clone)]
pub struct SpectrumHandle(Rc<RefCell<Spectrum>>);

/// Accumulated snapshots and how to take them.
struct Spectrum {
    n_max: usize,
    bin_width: Option<f64>,
    /// The box of the first snapshot: without a bin width, bins are exact
    /// |q| values, which only a fixed box keeps.
    first_box: Option<(f64, f64)>,
    snapshots: usize,
    /// Σ over snapshots of the mean lattice spacing √(2·lx·ly/(√3·N)); a box
    /// move scales q and the spacing inversely, so q·a of a mode is fixed and
    /// the mean spacing serves every snapshot's lattice wavenumber.
    spacing_sum: f64,
    /// Bins sorted by key: (key, Σq over entries, entries, per-snapshot means).
    bins: Vec<(i64, f64, usize, Vec<f64>)>,
}

impl Spectrum {
    /// The bin key of wave number `q`: its bin index, or q itself to 1e-9
    /// (a fixed box: every mode of one |q| in one bin).
    fn key(&self, q: f64) -> i64 {
        match self.bin_width {
            Some(w) => (q / w).floor() as i64,
            None => (q * 1e9).round() as i64,
        }
    }

    /// Radial bins: mean q, mean power, block-averaged error, mode count per
    /// snapshot; bins missing from some snapshots are averaged over those
    /// they appear in.
    fn binned(&self) -> Vec<RadialBin> {
        self.bins
            .iter()
            .map(|(_, sum_q, count, series)| {
                let b = block_average(series);
                let se = if series.len() > 1 {
                    b.std_error
                } else {
                    b.mean
                };
                let per_snapshot = (*count as f64 / series.len() as f64).round() as usize;
                (sum_q / *count as f64, b.mean, se, per_snapshot.max(1))
            })
            .collect()
    }
}

fn new_spectrum(map: Map) -> SResult<SpectrumHandle> {
    let p = Params::new("height_spectrum", map, &["n_max", "bin_width"])?;
    let n_max = p.opt_uint("n_max")?.unwrap_or(4);
    if !(1..=64).contains(&n_max) {
        return err(format!(
            "height_spectrum: n_max must be 1..=64, got {n_max}"
        ));
    }
    let bin_width = match p.opt_f64("bin_width")? {
        Some(w) if w > 0.0 => Some(w),
        Some(w) => return err(format!("height_spectrum: `bin_width` must be > 0, got {w}")),
        None => None,
    };
    Ok(SpectrumHandle(Rc::new(RefCell::new(Spectrum {
        n_max: n_max as usize,
        bin_width,
        first_box: None,
        snapshots: 0,
        spacing_sum: 0.0,
        bins: Vec::new(),
    }))))
}

/// Add one snapshot of a periodic patch: heights weighted by projected node
/// area, each mode's power times the current lx·ly.
fn add_snapshot(spec: &SpectrumHandle, mesh: &MeshHandle) -> SResult<()> {
    let m = mesh.read()?;
    let mut s = spec.0.borrow_mut();
    let modes = mesh_height_spectrum(m.mesh(), HeightWeights::ProjectedArea, s.n_max)
        .map_err(|e| format!("height_spectrum.add: {e}"))?;
    let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
        unreachable!("mesh_height_spectrum accepts periodic patches only")
    };
    let first = *s.first_box.get_or_insert((lx, ly));
    if s.bin_width.is_none() && first != (lx, ly) {
        return err(format!(
            "height_spectrum.add: the box changed from {:.6} × {:.6} to {lx:.6} × {ly:.6} (box moves?); \
             give height_spectrum a bin_width so that modes whose q drifts share a bin",
            first.0, first.1
        ));
    }
    // This snapshot's mean of lx·ly·|h_q|² per bin.
    let mut snap: Vec<(i64, f64, f64, usize)> = Vec::new();
    for md in modes.iter().filter(|md| md.is_independent()) {
        let k = s.key(md.q);
        match snap.iter_mut().find(|e| e.0 == k) {
            Some(e) => {
                e.1 += md.q;
                e.2 += lx * ly * md.power;
                e.3 += 1;
            }
            None => snap.push((k, md.q, lx * ly * md.power, 1)),
        }
    }
    for (k, sum_q, sum_p, c) in snap {
        let pos = s.bins.partition_point(|b| b.0 < k);
        if pos == s.bins.len() || s.bins[pos].0 != k {
            s.bins.insert(pos, (k, 0.0, 0, Vec::new()));
        }
        let b = &mut s.bins[pos];
        b.1 += sum_q;
        b.2 += c;
        b.3.push(sum_p / c as f64);
    }
    s.snapshots += 1;
    s.spacing_sum += mean_lattice_spacing(lx * ly, m.n_nodes());
    Ok(())
}

fn bins(spec: &SpectrumHandle) -> Array {
    let s = spec.0.borrow();
    // The autocorrelation time is for the reader; the fit does not need it.
    let taus = s.bins.iter().map(|b| integrated_autocorrelation_time(&b.3));
    s.binned()
        .into_iter()
        .zip(taus)
        .map(|((q, mean, se, count), tau)| {
            let mut b = Map::new();
            b.insert("q".into(), q.into());
            b.insert("mean".into(), mean.into());
            b.insert("std_error".into(), se.into());
            b.insert("modes".into(), (count as INT).into());
            b.insert("tau".into(), tau.into());
            Dynamic::from_map(b)
        })
        .collect()
}

fn fit(spec: &SpectrumHandle, map: Map) -> SResult<Map> {
    let p = Params::new("height_spectrum.fit", map, &["kT", "q_max", "wavenumber"])?;
    let kt = p.positive("kT", Some(1.0))?;
    let q_max = p.positive("q_max", None)?;
    let s = spec.0.borrow();
    if s.snapshots < 2 {
        return err(format!(
            "height_spectrum.fit: needs at least 2 snapshots, has {}",
            s.snapshots
        ));
    }
    let wavenumber = match p.opt_str("wavenumber")?.as_deref() {
        None | Some("lattice") => Wavenumber::TriangularLattice {
            spacing: s.spacing_sum / s.snapshots as f64,
        },
        Some("continuum") => Wavenumber::Continuum,
        Some(other) => {
            return err(format!(
                "height_spectrum.fit: `wavenumber` must be \"lattice\" or \"continuum\", got \"{other}\""
            ))
        }
    };
    // The bins already hold lx·ly·|h_q|²: fit with unit area.
    let f = fit_kappa_sigma(&s.binned(), kt, 1.0, q_max, wavenumber);
    if !f.kappa.is_finite() {
        return err(format!(
            "height_spectrum.fit: fewer than two usable bins below q_max = {q_max}"
        ));
    }
    let mut m = Map::new();
    m.insert("kappa".into(), f.kappa.into());
    m.insert("kappa_err".into(), f.kappa_err.into());
    m.insert("sigma".into(), f.sigma.into());
    m.insert("sigma_err".into(), f.sigma_err.into());
    m.insert("chi2_red".into(), f.chi2_red.into());
    m.insert("bins".into(), (f.n_points as INT).into());
    Ok(m)
}

/// Register the height-spectrum type and functions.
pub fn register(engine: &mut Engine) {
    engine.register_type_with_name::<SpectrumHandle>("HeightSpectrum");
    engine.register_fn("height_spectrum", new_spectrum);
    engine.register_fn("height_spectrum", || new_spectrum(Map::new()));
    engine.register_fn("add", |s: &mut SpectrumHandle, mesh: MeshHandle| {
        add_snapshot(s, &mesh)
    });
    engine.register_get("snapshots", |s: &mut SpectrumHandle| -> INT {
        s.0.borrow().snapshots as INT
    });
    engine.register_get("bins", |s: &mut SpectrumHandle| bins(s));
    engine.register_fn("fit", |s: &mut SpectrumHandle, map: Map| fit(s, map));
    engine.register_fn("to_string", |s: &mut SpectrumHandle| -> String {
        let s = s.0.borrow();
        format!(
            "HeightSpectrum(n_max {}, {} snapshots)",
            s.n_max, s.snapshots
        )
    });
}
