//! `flippy chart accuracy`: the relative bending-energy error of each bending scheme against
//! its cost, over icosphere meshes from 162 to 10242 nodes, written as CSV, SVG/PNG log–log
//! chart and a markdown table.
//!
//! Cases and their exact references:
//! * sphere: `½∮(2H)² dA = 8π` per unit κ, for any radius;
//! * prolate (c/a = 2) and oblate (c/a = 0.5) spheroids: the icosphere scaled along z, as
//!   in `tests/spheroid.rs`, against 1-D quadrature ([`spheroid_bending_energy`]);
//! * the deflated vesicle at reduced volume v = 0.6, relaxed at kT = 0 with area and volume
//!   constraints ([`relax()`], stopping rule in [`mod@flippy_core::mc::relax`]), against the oblate
//!   (discocyte) axisymmetric minimum ([`axisymmetric_reference`], e ≈ 1.95568 in units of
//!   8πκ). The constraints meet v only to about 1e-4, so the error is taken against the
//!   reference at the achieved v; the CSV also gives it against v = 0.6 exactly.
//!
//! The vesicle starts from the icosphere mapped onto the reference contour (equal-area in
//! the polar angle, so the triangles stay near-equilateral), then relaxes: the result is the
//! scheme's discrete minimum next to the continuum one, not a test of whether Monte Carlo
//! finds the discocyte from a sphere (the biconcave script and tests do that).
//!
//! Cost: wall-clock µs per sweep (a move per node, then as many flip attempts as bonds) of
//! the case's own scene at kT = 1, timed over a fixed number of sweeps on this machine
//! (200 at 2562 nodes, scaled as 1/N). The clock is the thread's on-CPU time where
//! Linux reports it (so a shared, overloaded machine does not inflate the cost), else the
//! wall clock; the markdown says which.

use flippy_analysis::axisymmetric::{axisymmetric_reference, Branch};
use flippy_analysis::spheroid::spheroid_bending_energy;
use flippy_core::energy::{
    bending_energy, kantor_nelson_continuum, BendingScheme, Constraint, Energy,
};
use flippy_core::geometry::Membrane;
use flippy_core::mc::{relax, McParams, RelaxOptions, Updater};
use flippy_core::mesh::{icosphere, icosphere_radius_for_bond, Vec3};
use flippy_plot::render::{LogLogPlot, Marker, XySeries};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Every scheme, one curve each, in legend order.
pub const SCHEMES: [BendingScheme; 4] = BendingScheme::ALL;

/// Bending energy per unit κ of the continuum surface as `scheme` discretises it, given the
/// Helfrich value `w = ½∮(2H)² dA` of a closed genus-0 surface: `w` itself, except for
/// Kantor–Nelson, whose continuum limit carries a Gaussian-curvature term
/// ([`kantor_nelson_continuum`]: `w − 16π/3`), so that its discretisation error is measured
/// against its own limit.
pub fn continuum_limit(scheme: BendingScheme, w: f64) -> f64 {
    match scheme {
        BendingScheme::KantorNelson => kantor_nelson_continuum(w, 2),
        _ => w,
    }
}

/// The shapes whose bending energy is charted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Case {
    /// Sphere (8π).
    Sphere,
    /// Prolate spheroid c/a = 2.
    Prolate,
    /// Oblate spheroid c/a = 0.5.
    Oblate,
    /// Vesicle at v = 0.6 relaxed at kT = 0 (discocyte).
    Vesicle,
}

impl Case {
    /// Every case, in chart order.
    pub const ALL: [Case; 4] = [Case::Sphere, Case::Prolate, Case::Oblate, Case::Vesicle];

    /// Name in files and legends.
    pub fn name(self) -> &'static str {
        match self {
            Case::Sphere => "sphere",
            Case::Prolate => "prolate c/a=2",
            Case::Oblate => "oblate c/a=0.5",
            Case::Vesicle => "vesicle v=0.6",
        }
    }
}

/// What to measure and where to write it.
#[derive(Debug, Clone)]
pub struct AccuracyOptions {
    /// Output directory (created if missing).
    pub out: PathBuf,
    /// Icosphere levels `n_triang` (nodes 10(n+1)² + 2).
    pub levels: Vec<usize>,
    /// Schemes, one curve each.
    pub schemes: Vec<BendingScheme>,
    /// Cases to measure.
    pub cases: Vec<Case>,
    /// Sweeps timed per point (cost) at 2562 nodes; scaled as 2562/N at other sizes (so
    /// every point times about the same work), at least 10.
    pub timing_sweeps: u64,
    /// Relaxation protocol of the vesicle; above 2562 nodes its sweep cap is scaled down
    /// as 2562/N (the sweeps cost ∝ N, and the start is already close to the minimum).
    pub relax: RelaxOptions,
    /// Descent cap for schemes that start from Meyer's relaxed mesh (no ramp for them),
    /// scaled like `relax.max_sweeps`: the start is already near their minimum, and the
    /// alternative schemes cost 3–30 times more per sweep.
    pub follow_sweeps: u64,
    /// RNG seed of every updater.
    pub seed: u64,
    /// Print progress to stderr.
    pub verbose: bool,
}

impl AccuracyOptions {
    /// The full chart: 162 to 10242 nodes, every scheme and case.
    pub fn full(out: PathBuf) -> AccuracyOptions {
        AccuracyOptions {
            out,
            levels: vec![3, 7, 15, 31],
            schemes: SCHEMES.to_vec(),
            cases: Case::ALL.to_vec(),
            timing_sweeps: 200,
            relax: vesicle_relax_options(),
            follow_sweeps: 2000,
            seed: 1,
            verbose: true,
        }
    }

    /// `--quick`: stops at 2562 nodes, and caps the descent at 10000 sweeps (at 2562 nodes
    /// the Meyer vesicle then reads −0.609 %, against −0.615 % when the full chart's
    /// stopping rule is met after 15000 sweeps).
    pub fn quick(out: PathBuf) -> AccuracyOptions {
        let full = AccuracyOptions::full(out);
        AccuracyOptions {
            levels: vec![3, 7, 15],
            relax: RelaxOptions {
                max_sweeps: 10_000,
                ..full.relax
            },
            ..full
        }
    }
}

/// The vesicle's relaxation protocol: kT = 0 descent from the start on the reference
/// contour (no temperature ramp: the start is already next to the minimum, and a ramp's
/// thermal roughness, ~kT per node, is more than the descent removes within the cap on big
/// meshes: with a ramp from kT = 0.1 the 10242-node Meyer vesicle ended 0.1 % above the
/// reference), until the energy changes by less than 1e-5 per 1000 sweeps, capped at 20000
/// sweeps. (At 2562 nodes the change per 1000 sweeps falls to ~1e-5 after ~30000 sweeps
/// and creeps on: 1e-6 would cost minutes per point for a shift of ~0.05 % in e, well below
/// the mesh's own error.)
pub fn vesicle_relax_options() -> RelaxOptions {
    RelaxOptions {
        anneal_kt: 0.0,
        anneal_sweeps: 0,
        block: 1000,
        tolerance: 1e-5,
        max_sweeps: 20_000,
        min_acceptance: 0.01,
        shrink: 0.7,
        min_step: 1e-4,
    }
}

/// Vesicle-only figures of a [`Row`].
#[derive(Debug, Clone, PartialEq)]
pub struct VesicleFigures {
    /// Achieved reduced volume.
    pub v: f64,
    /// Achieved area / target area.
    pub area_ratio: f64,
    /// Reference e at the achieved v (the scheme's continuum limit, as `Row::e_ref`).
    pub e_ref_at_v: f64,
    /// Relative error against the reference at v = 0.6 exactly.
    pub error_at_target_v: f64,
    /// Relaxation sweeps (ramp + descent).
    pub relax_sweeps: u64,
    /// Relaxation wall time.
    pub relax_seconds: f64,
    /// The stopping rule was met (false: sweep cap).
    pub converged: bool,
    /// Relative energy change over the last block.
    pub last_change: f64,
}

/// One measured point.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Scheme.
    pub scheme: BendingScheme,
    /// Case.
    pub case: Case,
    /// Icosphere level.
    pub n_triang: usize,
    /// Nodes.
    pub nodes: usize,
    /// Measured bending energy in units of 8πκ.
    pub e: f64,
    /// Exact value in units of 8πκ: the Helfrich energy, or for Kantor–Nelson its own
    /// continuum limit ([`continuum_limit`]).
    pub e_ref: f64,
    /// Signed relative error e / e_ref − 1.
    pub error: f64,
    /// Wall-clock µs per sweep of the case's scene.
    pub us_per_sweep: f64,
    /// Sweeps timed.
    pub timed_sweeps: u64,
    /// Vesicle figures (vesicle case only).
    pub vesicle: Option<VesicleFigures>,
}

const L_MIN: f64 = 1.0;
const KAPPA: f64 = 10.0;
/// Constraint stiffness (units of kT per unit area or volume): A and v to ~1e-4.
const K_CONSTRAINT: f64 = 1000.0;
const V_TARGET: f64 = 0.6;

/// An icosphere of level `n` whose shortest bond is 1.2 l_min (the bonds sit inside the
/// window [l_min, 1.7 l_min]), as a membrane.
fn sphere_membrane(n: usize) -> Result<Membrane, String> {
    let r = icosphere_radius_for_bond(n, 1.2 * L_MIN);
    Ok(Membrane::new(icosphere(n, r).map_err(|e| e.to_string())?))
}

fn mc_params(m: &Membrane, seed: u64) -> McParams {
    // The window holds every initial bond, so the timed scene is fluid.
    let (lo, hi) = m.mesh().bond_length_range();
    let l_min = L_MIN.min(0.95 * lo);
    McParams {
        kt: 1.0,
        l_min,
        l_max: (1.7 * l_min).max(1.05 * hi),
        step: l_min / 8.0,
        seed,
        ..McParams::default()
    }
}

/// Seconds this thread has run on a CPU (Linux: `/proc/thread-self/schedstat`, in ns), so
/// that time spent waiting for a core on a shared machine does not count as cost.
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(1e-9 * ns)
}

/// A clock for the cost: on-CPU time of this thread where the system reports it, else
/// wall-clock time. Returns the reading and whether it is CPU time.
fn cost_clock() -> (f64, bool) {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    match thread_cpu_seconds() {
        Some(t) => (t, true),
        None => (
            START.get_or_init(Instant::now).elapsed().as_secs_f64(),
            false,
        ),
    }
}

/// µs per sweep of `m` (a copy) with `energy` at kT = 1, over `sweeps` sweeps on
/// [`cost_clock`] (whose CPU reading advances in scheduler ticks of a few ms: the callers
/// time ≥ ~0.1 s).
fn time_sweeps(m: &Membrane, energy: Energy, seed: u64, sweeps: u64) -> Result<f64, String> {
    let mut m = m.clone();
    let mut mc = Updater::new(&m, energy, mc_params(&m, seed))?;
    mc.sweep(&mut m)?; // warm-up: cell list and edge list
    let t0 = cost_clock().0;
    for _ in 0..sweeps {
        mc.sweep(&mut m)?;
    }
    Ok(1e6 * (cost_clock().0 - t0) / sweeps as f64)
}

fn constrained(scheme: BendingScheme, area: f64, volume: f64) -> Energy {
    Energy {
        area: Some(Constraint {
            k: K_CONSTRAINT,
            target: area,
        }),
        volume: Some(Constraint {
            k: K_CONSTRAINT,
            target: volume,
        }),
        kappa: Some(KAPPA),
        scheme,
        ..Energy::default()
    }
}

/// The icosphere of level `n` mapped onto the surface of revolution of `contour` (r, z from
/// pole to pole) by equal area: a node at polar angle θ goes where the surface's area
/// fraction from the north pole is (1 − cos θ)/2, at its own azimuth; scaled to `area`.
pub fn map_onto_contour(n: usize, contour: &[[f64; 2]], area: f64) -> Result<Membrane, String> {
    if contour.len() < 2 {
        return Err("contour needs at least two points".into());
    }
    let mut cum = vec![0.0];
    for w in contour.windows(2) {
        let ds = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        cum.push(cum[cum.len() - 1] + PI * (w[0][0] + w[1][0]) * ds);
    }
    let total = cum[cum.len() - 1];
    let scale = (area / total).sqrt();
    let mut m = Membrane::new(icosphere(n, 1.0).map_err(|e| e.to_string())?);
    let pos: Vec<Vec3> = m
        .mesh()
        .positions()
        .iter()
        .map(|p| {
            let f = 0.5 * (1.0 - p.z.clamp(-1.0, 1.0)) * total;
            let k = cum.partition_point(|&c| c < f).clamp(1, contour.len() - 1);
            let t =
                ((f - cum[k - 1]) / (cum[k] - cum[k - 1]).max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
            let (a, b) = (contour[k - 1], contour[k]);
            let r = a[0] + t * (b[0] - a[0]);
            let z = a[1] + t * (b[1] - a[1]);
            let rho = p.x.hypot(p.y);
            let (c, s) = if rho > 0.0 {
                (p.x / rho, p.y / rho)
            } else {
                (1.0, 0.0)
            };
            Vec3::new(scale * r * c, scale * r * s, scale * z)
        })
        .collect();
    m.set_positions(pos);
    Ok(m)
}

/// Measures every (scheme, case, level) of `o` and writes `accuracy.csv`, `accuracy.md`,
/// `accuracy.svg` and `accuracy.png` under `o.out`. Returns the rows.
pub fn accuracy_chart(o: &AccuracyOptions) -> Result<Vec<Row>, String> {
    if o.levels.is_empty() || o.schemes.is_empty() || o.cases.is_empty() {
        return Err("chart accuracy: needs at least one level, scheme and case".into());
    }
    if o.timing_sweeps == 0 {
        return Err("chart accuracy: timing_sweeps must be ≥ 1".into());
    }
    std::fs::create_dir_all(&o.out)
        .map_err(|e| format!("cannot create output directory {}: {e}", o.out.display()))?;
    let t_all = Instant::now();
    let reference = if o.cases.contains(&Case::Vesicle) {
        Some(axisymmetric_reference(V_TARGET, Branch::Oblate).map_err(|e| e.to_string())?)
    } else {
        None
    };
    let mut rows = Vec::new();
    let mut starts = HashMap::new();
    for &scheme in &o.schemes {
        for &case in &o.cases {
            for &n in &o.levels {
                let row = measure(o, scheme, case, n, reference.as_ref(), &mut starts)?;
                if o.verbose {
                    eprintln!(
                        "{:>8} {:<15} {:>6} nodes: error {:+.4}%, {:.1} µs/sweep{}",
                        scheme.name(),
                        case.name(),
                        row.nodes,
                        100.0 * row.error,
                        row.us_per_sweep,
                        row.vesicle.as_ref().map_or(String::new(), |v| format!(
                            " (v = {:.5}, {} relaxation sweeps in {:.1} s{})",
                            v.v,
                            v.relax_sweeps,
                            v.relax_seconds,
                            if v.converged { "" } else { ", sweep cap" }
                        ))
                    );
                }
                rows.push(row);
            }
        }
    }
    let seconds = t_all.elapsed().as_secs_f64();
    write_outputs(o, &rows, seconds)?;
    if o.verbose {
        eprintln!(
            "wrote accuracy.csv, accuracy.md, accuracy.svg, accuracy.png to {} ({seconds:.0} s)",
            o.out.display()
        );
    }
    Ok(rows)
}

fn timed(o: &AccuracyOptions, nodes: usize) -> u64 {
    (o.timing_sweeps * 2562 / nodes.max(1) as u64).max(10)
}

fn measure(
    o: &AccuracyOptions,
    scheme: BendingScheme,
    case: Case,
    n: usize,
    reference: Option<&flippy_analysis::axisymmetric::AxisymmetricShape>,
    starts: &mut HashMap<usize, Membrane>,
) -> Result<Row, String> {
    let e8 = 8.0 * PI;
    // Exact value in units of 8πκ for this scheme, from the Helfrich value in those units.
    let limit = |e_helfrich: f64| continuum_limit(scheme, e8 * e_helfrich) / e8;
    let (membrane, e_ref, vesicle) = match case {
        Case::Sphere => (sphere_membrane(n)?, limit(1.0), None),
        Case::Prolate | Case::Oblate => {
            let c = if case == Case::Prolate { 2.0 } else { 0.5 };
            let mut m = sphere_membrane(n)?;
            m.scale(Vec3::new(1.0, 1.0, c));
            (m, limit(spheroid_bending_energy(1.0, c) / e8), None)
        }
        Case::Vesicle => {
            let shape = reference.ok_or("vesicle case without its reference")?;
            let r0 = icosphere_radius_for_bond(n, 1.2 * L_MIN);
            let (area, volume) = (4.0 * PI * r0 * r0, V_TARGET * 4.0 * PI * r0.powi(3) / 3.0);
            // Meyer (first in the list) starts on the reference contour; the other schemes
            // start from Meyer's relaxed mesh of the same level, which is close to theirs.
            let (mut m, mut ro) = match starts.get(&n) {
                Some(m) => (
                    m.clone(),
                    RelaxOptions {
                        anneal_kt: 0.0,
                        max_sweeps: o.follow_sweeps,
                        ..o.relax.clone()
                    },
                ),
                None => (map_onto_contour(n, &shape.contour, area)?, o.relax.clone()),
            };
            let params = McParams {
                kt: 1.0,
                l_min: L_MIN,
                l_max: 1.7 * L_MIN,
                step: L_MIN / 8.0,
                seed: o.seed,
                ..McParams::default()
            };
            let mut mc = Updater::new(&m, constrained(scheme, area, volume), params)?;
            ro.max_sweeps = (ro.max_sweeps * 2562 / m.n_nodes().max(2562) as u64).max(ro.block);
            let rep = relax(&mut mc, &mut m, &ro)?;
            if scheme == BendingScheme::Meyer {
                starts.insert(n, m.clone());
            }
            let v = m.reduced_volume();
            let e_v = limit(
                axisymmetric_reference(v, Branch::Oblate)
                    .map_err(|e| e.to_string())?
                    .reduced_energy,
            );
            let e = bending_energy(&m, scheme) / e8;
            let fig = VesicleFigures {
                v,
                area_ratio: m.area() / area,
                e_ref_at_v: e_v,
                error_at_target_v: e / limit(shape.reduced_energy) - 1.0,
                relax_sweeps: rep.anneal_sweeps + rep.descent_sweeps,
                relax_seconds: rep.seconds,
                converged: rep.converged,
                last_change: rep.last_change,
            };
            (m, e_v, Some(fig))
        }
    };
    let e = bending_energy(&membrane, scheme) / e8;
    let sweeps = timed(o, membrane.n_nodes());
    let energy = match case {
        Case::Vesicle => {
            let r0 = icosphere_radius_for_bond(n, 1.2 * L_MIN);
            constrained(
                scheme,
                4.0 * PI * r0 * r0,
                V_TARGET * 4.0 * PI * r0.powi(3) / 3.0,
            )
        }
        _ => constrained(scheme, membrane.area(), membrane.volume()),
    };
    let us = time_sweeps(&membrane, energy, o.seed, sweeps)?;
    Ok(Row {
        scheme,
        case,
        n_triang: n,
        nodes: membrane.n_nodes(),
        e,
        e_ref,
        error: e / e_ref - 1.0,
        us_per_sweep: us,
        timed_sweeps: sweeps,
        vesicle,
    })
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), String> {
    flippy_io::atomic::write_atomic(path, bytes)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "scheme,case,n_triang,nodes,e,e_ref,rel_error,us_per_sweep,timed_sweeps,v,area_ratio,rel_error_at_v_0.6,relax_sweeps,relax_seconds,converged,last_rel_change\n",
    );
    for r in rows {
        let _ = write!(
            s,
            "{},{},{},{},{:.9},{:.9},{:.6e},{:.3},{}",
            r.scheme.name(),
            r.case.name(),
            r.n_triang,
            r.nodes,
            r.e,
            r.e_ref,
            r.error,
            r.us_per_sweep,
            r.timed_sweeps
        );
        match &r.vesicle {
            Some(v) => {
                let _ = writeln!(
                    s,
                    ",{:.6},{:.6},{:.6e},{},{:.2},{},{:.2e}",
                    v.v,
                    v.area_ratio,
                    v.error_at_target_v,
                    v.relax_sweeps,
                    v.relax_seconds,
                    v.converged,
                    v.last_change
                );
            }
            None => s.push_str(",,,,,,,\n"),
        }
    }
    s
}

fn markdown(o: &AccuracyOptions, rows: &[Row], seconds: f64) -> String {
    let mut s = String::from("# Bending-energy accuracy against cost\n\n");
    let _ = writeln!(
        s,
        "Written by `flippy chart accuracy` in {seconds:.0} s. Error: signed relative error of the bending energy against the exact value (sphere 8π, spheroids by quadrature, vesicle: axisymmetric oblate minimum at the achieved reduced volume). Cost: µs per sweep (moves + flips) of the same scene at kT = 1 on the machine that ran it (`timed_sweeps` in the CSV), measured as {}.\n",
        if cost_clock().1 {
            "on-CPU time of the timing thread (Linux schedstat), so waiting for a core on a shared machine does not count"
        } else {
            "wall-clock time"
        }
    );
    let _ = writeln!(
        s,
        "Vesicle relaxation (κ = {KAPPA} kT, K_A = K_V = {K_CONSTRAINT}, l_min = {L_MIN}, l_max = {}; Meyer starts on the reference contour, the other schemes from Meyer's relaxed mesh of the same level, without the ramp and with the descent capped at {} sweeps; above 2562 nodes the sweep cap is scaled by 2562/N): {}.\n",
        1.7 * L_MIN,
        o.follow_sweeps,
        o.relax.describe()
    );
    s.push_str(&guide(o, rows));
    s.push_str("\n## All points\n\n");
    s.push_str("| scheme | case | nodes | e / e_ref − 1 | µs/sweep | notes |\n");
    s.push_str("| --- | --- | ---: | ---: | ---: | --- |\n");
    for r in rows {
        let note = r.vesicle.as_ref().map_or(String::new(), |v| {
            format!(
                "v = {:.5}; vs e(0.6): {:+.3}%; {} sweeps{}",
                v.v,
                100.0 * v.error_at_target_v,
                v.relax_sweeps,
                if v.converged { "" } else { " (cap)" }
            )
        });
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:+.3}% | {:.0} | {} |",
            r.scheme.name(),
            r.case.name(),
            r.nodes,
            100.0 * r.error,
            r.us_per_sweep,
            note
        );
    }
    s
}

/// Error targets of the guide table.
const TARGETS: [f64; 4] = [0.03, 0.01, 0.003, 0.001];

/// For each case and error target, the cheapest measured (scheme, nodes) that meets it.
fn guide(o: &AccuracyOptions, rows: &[Row]) -> String {
    let mut s = String::from(
        "## Cheapest scheme and mesh for an accuracy\n\nFor each case, the measured point with the lowest cost whose |error| is below the target (— : no measured point reaches it).\n\n| case |",
    );
    for t in TARGETS {
        let _ = write!(s, " ≤ {}% |", 100.0 * t);
    }
    s.push_str("\n| --- |");
    s.push_str(&" --- |".repeat(TARGETS.len()));
    s.push('\n');
    for &case in &o.cases {
        let _ = write!(s, "| {} |", case.name());
        for t in TARGETS {
            let best = rows
                .iter()
                .filter(|r| r.case == case && r.error.abs() <= t)
                .min_by(|a, b| a.us_per_sweep.total_cmp(&b.us_per_sweep));
            match best {
                Some(r) => {
                    let _ = write!(
                        s,
                        " {} {} ({:.0} µs) |",
                        r.scheme.name(),
                        r.nodes,
                        r.us_per_sweep
                    );
                }
                None => s.push_str(" — |"),
            }
        }
        s.push('\n');
    }
    s
}

fn write_outputs(o: &AccuracyOptions, rows: &[Row], seconds: f64) -> Result<(), String> {
    write_file(&o.out.join("accuracy.csv"), csv(rows).as_bytes())?;
    write_file(
        &o.out.join("accuracy.md"),
        markdown(o, rows, seconds).as_bytes(),
    )?;
    let mut names = Vec::new();
    let mut points = Vec::new();
    let mut style = Vec::new();
    for (si, &scheme) in o.schemes.iter().enumerate() {
        for (ci, &case) in o.cases.iter().enumerate() {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.scheme == scheme && r.case == case)
                .map(|r| (r.us_per_sweep, r.error.abs()))
                .collect();
            names.push(format!("{} {}", scheme.name(), case.name()));
            points.push(pts);
            style.push((si, Marker::ALL[ci % Marker::ALL.len()]));
        }
    }
    let series: Vec<XySeries> = names
        .iter()
        .zip(&points)
        .zip(&style)
        .map(|((name, pts), &(color, marker))| XySeries {
            name,
            points: pts,
            color,
            marker,
        })
        .collect();
    let plot = LogLogPlot {
        series: &series,
        x_label: "cost: us per sweep (moves + flips), this machine",
        y_label: "|relative bending-energy error|",
        title: "bending schemes: accuracy against cost",
    };
    write_file(&o.out.join("accuracy.svg"), plot.svg()?.as_bytes())?;
    write_file(&o.out.join("accuracy.png"), &plot.png(1200, 800)?)?;
    Ok(())
}

/// `flippy chart accuracy --out DIR [--quick]`.
pub fn accuracy_command(out: PathBuf, quick: bool) -> i32 {
    let o = if quick {
        AccuracyOptions::quick(out)
    } else {
        AccuracyOptions::full(out)
    };
    match accuracy_chart(&o) {
        Ok(_) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            1
        }
    }
}
