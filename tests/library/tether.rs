//! A tether pulled out of a tense membrane: held at a fixed extension by a
//! stiff trap, its mean force approaches f0 = 2π√(2σκ) (Derényi, Jülicher &
//! Prost 2002), with the tether radius R_t = √(κ/2σ).
//!
//! Long (~3 min on an idle 2-core machine, 7 min loaded):
//! `cargo test --release --test library tether:: -- --ignored --nocapture`
//! (env T_KAPPA, T_SIGMA, T_N, T_H, T_A, T_RAMP, T_EQUIL, T_SAMPLES, T_SEED).
//!
//! Scene: a framed 50 × 50 patch (spacing 1.25 l_min), κ = 10, σ = 0.5 (a σA
//! term, no area penalty), kT = 1; the node nearest the centre and its ring
//! are held by a stiff trap (k = 100 per node) whose height is ramped to 14
//! (L/R_t = 4.4, past the ~13 % overshoot at the tether's birth) over 8000
//! sweeps, then 12000 sweeps of equilibration and 20000 of sampling.
//! Measured: f = 22.6 ± 1.5 (seed 11) and 18.2 ± 1.2 (seed 12) against
//! f0 = 19.87: ratios 1.14 ± 0.07 and 0.92 ± 0.06, mean 1.03 (150–420 s).
//! The two seeds differ by more than their block-average error bars, which
//! therefore understate the error. The tolerance is 25 %, for three reasons
//! that bias the force or make it noisy: the frame fixes the projected area,
//! so the tether's ~280 l_min² of
//! area stretches the flat part and raises its tension above σ (a 30 × 30
//! patch at σ = 1 gave 1.37, a 50 × 50 one 1.22); the tether radius is only
//! 2.5 bond lengths; and the force's autocorrelation time is long (thousands
//! of sweeps), so the error bar is itself uncertain. A coarser tether
//! (σ = 1, R_t = 1.8 bonds at spacing 1.25) fails: 0.69.

use flippy::analysis::stats::block_average;
use flippy::energy::{Energy, External};
use flippy::geometry::Membrane;
use flippy::mc::{McParams, Updater};
use flippy::mesh::planar_patch;

fn env(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[test]
#[ignore]
fn tether_force_matches_theory() {
    let kappa = env("T_KAPPA", 10.0);
    let sigma = env("T_SIGMA", 0.5);
    let n = env("T_N", 50.0) as usize;
    let height = env("T_H", 14.0);
    let ramp = env("T_RAMP", 8000.0) as u64;
    let equil = env("T_EQUIL", 12000.0) as u64;
    let samples = env("T_SAMPLES", 20000.0) as u64;
    let k_trap = env("T_KTRAP", 100.0);
    let spacing = env("T_A", 1.25);
    let mut m = Membrane::new(planar_patch(n, n, spacing).unwrap());
    // The trapped cap: the node nearest the centre and its ring.
    let c = m
        .mesh()
        .positions()
        .iter()
        .fold(flippy::mesh::Vec3::zeros(), |s, p| s + p)
        / m.n_nodes() as f64;
    let centre = (0..m.n_nodes())
        .min_by(|&a, &b| {
            let da = (m.mesh().position(a) - c).norm();
            let db = (m.mesh().position(b) - c).norm();
            da.partial_cmp(&db).unwrap()
        })
        .unwrap();
    let mut cap: Vec<u32> = vec![centre as u32];
    cap.extend(m.mesh().ring(centre));
    cap.sort();
    let energy = Energy {
        kappa: Some(kappa),
        tension: Some(sigma),
        external: vec![External::Trap {
            nodes: cap.clone(),
            anchors: vec![[0.0; 3]; cap.len()],
            k: k_trap,
        }],
        ..Energy::default()
    };
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.7,
        step: 0.15,
        seed: env("T_SEED", 11.0) as u64,
        ..McParams::default()
    };
    let xy0: Vec<[f64; 2]> = cap
        .iter()
        .map(|&i| {
            let p = m.mesh().position(i as usize);
            [p.x, p.y]
        })
        .collect();
    let set_h = |mc: &mut Updater, h: f64| {
        mc.energy.external[0] = External::Trap {
            nodes: cap.clone(),
            anchors: xy0.iter().map(|p| [p[0], p[1], h]).collect(),
            k: k_trap,
        };
    };
    let mut mc = Updater::new(&m, energy, params).unwrap();
    let t0 = std::time::Instant::now();
    for s in 0..ramp {
        set_h(&mut mc, height * (s + 1) as f64 / ramp as f64);
        mc.sweep(&mut m).unwrap();
    }
    let force = |m: &Membrane| -> f64 {
        cap.iter()
            .map(|&i| k_trap * (height - m.mesh().position(i as usize).z))
            .sum()
    };
    let mut trace = Vec::new();
    for s in 0..equil + samples {
        mc.sweep(&mut m).unwrap();
        if s % 5 == 0 {
            trace.push(force(&m));
        }
        if s % 1000 == 0 {
            eprintln!("sweep {s}: force {:.3}  area {:.1}", force(&m), m.area());
        }
    }
    let prod = &trace[(equil / 5) as usize..];
    let b = block_average(prod);
    let f0 = 2.0 * std::f64::consts::PI * (2.0 * sigma * kappa).sqrt();
    eprintln!(
        "κ {kappa}, σ {sigma}: mean force {:.3} ± {:.3}, theory {f0:.3}, ratio {:.3} ({:.0} s)",
        b.mean,
        b.std_error,
        b.mean / f0,
        t0.elapsed().as_secs_f64()
    );
    assert!(
        ((b.mean - f0) / f0).abs() < 0.25,
        "force {} vs {f0}",
        b.mean
    );
}
