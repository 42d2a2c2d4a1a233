//! Wrapping of an adhesive colloid by a tensionless membrane (Deserno 2004,
//! Phys. Rev. E 69, 031903). With the free membrane flat, the energy of
//! wrapped fraction z is E(z) = 4π a² [(2κ/a² − w) z + σ z²]; at σ = 0 the
//! particle stays unwrapped below w̃ = w a²/(2κ) = 1 and is fully wrapped
//! above it. We take a = a_core + shell/2.
//!
//! Scene: a fixed-frame patch of 40 × 38 nodes at bond length 1.25 (inside
//! [1, 1.6], so moves and flips are possible) bent isometrically into an arch
//! z = h sin(πx/L_x) whose span is 0.8 of its flat length: membrane area 1976
//! over a frame of 1582, an excess of 394 ≈ 1.14 × the full-wrap area
//! 4π a_eff² = 346. The frame fixes the projected area, so wrapping draws on
//! this reservoir instead of stretching the membrane (a flat patch at its
//! relaxed spacing would have none and turn tense). A buckled sheet carries
//! the Euler stress σ ≈ −κ (π/L_x)², i.e. σ̃ = σ a²/κ = −(π a/L_x)² ≈ −0.17
//! (L_x = 39.5): E(z)/(8πκ) = z (1 − w̃) + σ̃ z²/2 is then > 0 for all z at
//! w̃ = 0.5 and decreasing at w̃ = 2, so neither test point changes side (the
//! transition moves to w̃ = 1 + σ̃/2 ≈ 0.92). κ = 20, kT = 1, a = 5 l_min,
//! shell 0.5; the particle starts under the top of the arch, touching it,
//! and moves along z only (it stays under the same point; the membrane sees
//! no other force).
//!
//! Tolerances, on the mean over the last quarter of 6·10⁴ sweeps: at w̃ = 0.5
//! the membrane still touches the particle in a cap — a flat membrane
//! tangent to the core already has a disc of radius √((a+δ)² − a²) = 2.3 in
//! the shell (fraction 0.05), and thermal roughness binds more — so "small"
//! is < 0.25 (a cap of polar angle below 60°); at w̃ = 2 "mostly wrapped"
//! is above 0.5 (more than a hemisphere; it is still growing at the end).
//! Measured: 0.18 and 0.61 in 175 s on two threads. The scan below gives
//! 0.23, 0.39, 0.46, 0.49 at w̃ = 0.75, 1, 1.25, 1.5: a smooth crossover whose
//! steepest rise is between w̃ = 0.75 and 1, not the sharp jump of the
//! T = 0 theory (thermal contact and finite runs: the fractions above w̃ = 1
//! are still growing after 6·10⁴ sweeps).
//!
//! Long (3 minutes): run with
//! `cargo test --release -p flippy-core --test core colloid_wrapping:: -- --ignored --nocapture`.

use flippy_core::energy::{Energy, Particle, ParticleAxes};
use flippy_core::geometry::Membrane;
use flippy_core::mc::{McParams, Updater};
use flippy_core::mesh::{periodic_patch, planar_patch, Boundary, Mesh, Vec3};

const KAPPA: f64 = 20.0;
const CORE: f64 = 5.0;
const SHELL: f64 = 0.5;
const NX: usize = 40;
const NY: usize = 38;
const SQUEEZE: f64 = 0.8;

/// A fixed-frame patch of `nx × ny` nodes at bond length `l`, bent into an
/// arch z = h sin(πx/L_x) whose span L_x is `squeeze` × its flat length; the
/// bend is along x only, so it is an isometry (bonds keep their length up to
/// the chord-versus-arc difference). Returns the mesh, L_x, L_y and h.
fn arched_patch(nx: usize, ny: usize, l: f64, squeeze: f64) -> (Mesh, f64, f64, f64) {
    let flat = planar_patch(nx, ny, l).unwrap();
    let l0 = (nx as f64 - 0.5) * l;
    let ly = (ny - 1) as f64 * l * 3f64.sqrt() / 2.0;
    let lx = squeeze * l0;
    let k = std::f64::consts::PI / lx;
    // Arc length of h sin(kx) over [0, L_x] by the trapezoid rule.
    let steps = 4000;
    let dx = lx / steps as f64;
    let arc_table = |h: f64| {
        let mut s = vec![0.0; steps + 1];
        let f = |x: f64| (1.0 + (h * k * (k * x).cos()).powi(2)).sqrt();
        for n in 0..steps {
            let x = n as f64 * dx;
            s[n + 1] = s[n] + 0.5 * dx * (f(x) + f(x + dx));
        }
        s
    };
    let (mut lo, mut hi) = (0.0, lx);
    for _ in 0..60 {
        let h = 0.5 * (lo + hi);
        if arc_table(h)[steps] < l0 {
            lo = h;
        } else {
            hi = h;
        }
    }
    let h = 0.5 * (lo + hi);
    let s = arc_table(h);
    let pos: Vec<Vec3> = (0..flat.n_nodes())
        .map(|i| {
            let p = flat.position(i);
            // Invert the arc length: the x whose arc from 0 equals p.x.
            let n = s.partition_point(|&v| v <= p.x).clamp(1, steps);
            let t = (p.x - s[n - 1]) / (s[n] - s[n - 1]);
            let x = (n as f64 - 1.0 + t) * dx;
            Vec3::new(x, p.y, h * (k * x).sin())
        })
        .collect();
    let rings = (0..flat.n_nodes()).map(|i| flat.ring(i).to_vec()).collect();
    let frame = (0..flat.n_nodes()).map(|i| flat.is_frame(i)).collect();
    let mesh = Mesh::from_rings(pos, rings, frame, Boundary::Frame).unwrap();
    (mesh, lx, ly, h)
}

/// The updater of a wrapping run: κ = KAPPA, a particle of core CORE and
/// shell SHELL at reduced adhesion `w_tilde` centred at `(x, y)` a distance
/// a + shell/2 below the membrane height `z_top` there (touching it from
/// below), moving along z only; bond window [1, 1.6]. `frame_tension` adds
/// box moves (|ln s| ≤ 0.002; a periodic patch only).
fn wrapping_updater(
    m: &Membrane,
    [x, y, z_top]: [f64; 3],
    w_tilde: f64,
    frame_tension: Option<f64>,
    seed: u64,
) -> Updater {
    let a_eff = CORE + 0.5 * SHELL;
    let particle = Particle {
        center: [x, y, z_top - a_eff],
        radius: CORE,
        w: 2.0 * KAPPA * w_tilde / (a_eff * a_eff),
        shell: SHELL,
        step: 0.05,
        axes: ParticleAxes::Z,
    };
    let energy = Energy {
        kappa: Some(KAPPA),
        particles: vec![particle],
        ..Energy::default()
    };
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.6,
        step: 0.15,
        frame_tension,
        box_step: 0.002,
        seed,
        ..McParams::default()
    };
    Updater::new(m, energy, params).unwrap()
}

/// Wrapped-fraction series (one value per `every` sweeps) at reduced
/// adhesion `w_tilde`.
fn wrapping_series(w_tilde: f64, sweeps: u64, every: u64, seed: u64) -> Vec<f64> {
    let (mesh, lx, ly, h) = arched_patch(NX, NY, 1.25, SQUEEZE);
    let mut m = Membrane::new(mesh);
    // Under the top of the arch, touching it from below.
    let mut mc = wrapping_updater(&m, [0.5 * lx, 0.5 * ly, h], w_tilde, None, seed);
    let mut out = Vec::new();
    for n in 0..sweeps / every {
        for _ in 0..every {
            mc.sweep(&mut m).unwrap();
        }
        let f = mc.energy.particles[0].wrapped_fraction(&m);
        if n % 8 == 7 {
            eprintln!(
                "w̃ = {w_tilde}: sweep {} wrapped fraction {f:.3} (z_c = {:.2}, membrane area {:.1} over {:.1}, acceptance moves {:.3} flips {:.3} particle {:.3})",
                mc.sweeps(),
                mc.energy.particles[0].center[2],
                m.area(),
                lx * ly,
                mc.stats().moves.acceptance(),
                mc.stats().flips.acceptance(),
                mc.stats().particles.acceptance(),
            );
        }
        out.push(f);
    }
    out
}

/// The two test points' tolerances (see the module doc): at w̃ = 0.5 the
/// wrapped fraction stays below 0.25, at w̃ = 2 it is above 0.5.
fn assert_test_points(means: &[f64]) {
    assert!(
        means[0] < 0.25,
        "w̃ = 0.5 should stay (nearly) unwrapped, got {:.3}",
        means[0]
    );
    assert!(
        means[1] > 0.5,
        "w̃ = 2 should be mostly wrapped, got {:.3}",
        means[1]
    );
}

/// Mean of the last quarter of a series.
fn late_mean(s: &[f64]) -> f64 {
    let tail = &s[3 * s.len() / 4..];
    tail.iter().sum::<f64>() / tail.len() as f64
}

#[test]
#[ignore]
fn wrapping_transition_sits_at_reduced_adhesion_one() {
    let start = std::time::Instant::now();
    let sweeps = 60_000;
    let runs: Vec<_> = [0.5, 2.0]
        .into_iter()
        .map(|wt| std::thread::spawn(move || (wt, wrapping_series(wt, sweeps, 500, 11))))
        .collect();
    let mut means = Vec::new();
    for r in runs {
        let (wt, s) = r.join().unwrap();
        let f = late_mean(&s);
        eprintln!("w̃ = {wt}: wrapped fraction over the last quarter {f:.3}");
        means.push(f);
    }
    eprintln!("runtime {:.0} s", start.elapsed().as_secs_f64());
    assert_test_points(&means);
}

/// The wrapped fraction across the transition (a measurement for the
/// record; it asserts only that the fraction rises from the first point to
/// the last). Run with
/// `cargo test --release -p flippy-core --test core scan -- --ignored --nocapture`.
#[test]
#[ignore]
fn scan_of_the_wrapped_fraction_across_the_transition() {
    let start = std::time::Instant::now();
    let points = [0.75, 1.0, 1.25, 1.5];
    let runs: Vec<_> = points
        .into_iter()
        .map(|wt| {
            std::thread::spawn(move || (wt, late_mean(&wrapping_series(wt, 60_000, 500, 11))))
        })
        .collect();
    let fs: Vec<(f64, f64)> = runs.into_iter().map(|r| r.join().unwrap()).collect();
    for (wt, f) in &fs {
        eprintln!("w̃ = {wt}: wrapped fraction over the last quarter {f:.3}");
    }
    eprintln!("runtime {:.0} s", start.elapsed().as_secs_f64());
    assert!(fs[3].1 > fs[0].1);
}

/// Wrapped-fraction series on a truly tensionless membrane: a periodic patch
/// whose box is sampled at frame tension τ = 0 (box moves), so the area the
/// particle takes comes from the box shrinking, with no frame and no arch.
/// The particle starts under the flat membrane, touching it, and moves along z.
fn tensionless_series(w_tilde: f64, sweeps: u64, every: u64, seed: u64) -> Vec<(f64, f64)> {
    let mut m = Membrane::new(periodic_patch(NX, NY, 1.25).unwrap());
    let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
        unreachable!()
    };
    let mut mc = wrapping_updater(&m, [0.5 * lx, 0.5 * ly, 0.0], w_tilde, Some(0.0), seed);
    let mut out = Vec::new();
    for n in 0..sweeps / every {
        for _ in 0..every {
            mc.sweep(&mut m).unwrap();
        }
        let f = mc.energy.particles[0].wrapped_fraction(&m);
        let Boundary::Periodic { lx: bx, ly: by } = m.mesh().boundary() else {
            unreachable!()
        };
        if n % 8 == 7 {
            eprintln!(
                "tensionless w̃ = {w_tilde}: sweep {} wrapped fraction {f:.3} (z_c = {:.2}, box {bx:.2} × {by:.2} from {lx:.2} × {ly:.2}, acceptance moves {:.3} box {:.3} particle {:.3})",
                mc.sweeps(),
                mc.energy.particles[0].center[2],
                mc.stats().moves.acceptance(),
                mc.stats().boxes.acceptance(),
                mc.stats().particles.acceptance(),
            );
        }
        out.push((f, bx * by));
    }
    out
}

/// The same two test points on the tensionless periodic patch (box moves at
/// τ = 0): below w̃ = 1 the particle stays nearly unwrapped, above it mostly
/// wrapped, with the tolerances of `wrapping_transition_sits_at_reduced_adhesion_one`.
/// The box relaxes slowly (affine scaling soon meets the bond window: 4 % of
/// box moves accepted at |ln s| ≤ 0.002), so the runs are 1.5·10⁵ sweeps.
/// Measured 2026-12-15: 0.108 at w̃ = 0.5 and 0.604 at w̃ = 2 (projected area
/// 2118 and 2043 from 2057; at 6·10⁴ sweeps w̃ = 2 had reached only 0.45),
/// 803 s on the shared 2 cores.
/// Long: `cargo test --release -p flippy-core --test core tensionless -- --ignored --nocapture`
/// (`WRAP_SWEEPS=N` changes the length).
#[test]
#[ignore]
fn wrapping_on_a_tensionless_periodic_membrane() {
    let start = std::time::Instant::now();
    let sweeps: u64 = std::env::var("WRAP_SWEEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(150_000);
    let runs: Vec<_> = [0.5, 2.0]
        .into_iter()
        .map(|wt| std::thread::spawn(move || (wt, tensionless_series(wt, sweeps, 500, 11))))
        .collect();
    let mut means = Vec::new();
    for r in runs {
        let (wt, s) = r.join().unwrap();
        let f: Vec<f64> = s.iter().map(|x| x.0).collect();
        let f = late_mean(&f);
        let a = late_mean(&s.iter().map(|x| x.1).collect::<Vec<_>>());
        eprintln!("tensionless w̃ = {wt}: wrapped fraction over the last quarter {f:.3}, projected area {a:.1}");
        means.push(f);
    }
    eprintln!("runtime {:.0} s", start.elapsed().as_secs_f64());
    assert_test_points(&means);
}
