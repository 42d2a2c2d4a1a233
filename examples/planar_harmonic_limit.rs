//! Is the thermal height spectrum the model's harmonic limit? Runs the periodic
//! patch (24 × 24, spacing `A`, bond window [1, `L_MAX`]) and compares, per q·a
//! bin of width 0.1, the measured κq⁴·lx·ly·⟨|h_q|²⟩/kT with the exact harmonic
//! value of the frozen lattice (`analysis::quenched`), averaged over flattened
//! snapshots of the same run taken every `FEVERY` sweeps. On a flat mesh the
//! energy is ½hᵀM(u)h + O(h⁴), so as κ/kT grows the measured column must
//! approach the frozen one if the sampler is right; what remains at finite κ is
//! the anharmonic (kT-scale) part of the model. See docs/apparent_kappa.md.
//!
//! Env: KAPPA, A, L_MAX, STEP, SEED, EQUIL, SWEEPS, EVERY, FEVERY,
//! MODE (fluid = moves + flips, xyz = moves only).
use flippy::analysis::planar_run::HeightWeights;
use flippy::analysis::quenched::{flat_positions, quenched_height_spectrum};
use flippy::analysis::stats::TimeSeries;
mod common;
use common::{bending_patch, env, push_scaled_spectrum};
fn main() {
    let a: f64 = env("A", 1.3);
    let kappa: f64 = env("KAPPA", 20.0);
    let n_max = 5;
    let mode: String = env("MODE", "fluid".to_string());
    let (mut m, mut mc, lx, ly) =
        bending_patch(24, a, kappa, env("STEP", 0.3), 7, env("EQUIL", 10000));
    let sweeps: u64 = env("SWEEPS", 100000);
    let every: u64 = env("EVERY", 10);
    let fevery: u64 = env("FEVERY", 5000);
    let bin_of = |q: f64| ((q * a) / 0.1) as usize;
    let n_bins = 25;
    let mut series: Vec<TimeSeries> = (0..n_bins).map(|_| TimeSeries::new()).collect();
    let mut fsum = vec![(0.0, 0usize); n_bins];
    let mut fsnap = vec![Vec::new(); n_bins];
    for s in 0..sweeps {
        if mode == "xyz" {
            mc.move_sweep(&mut m).unwrap();
        } else {
            mc.sweep(&mut m).unwrap();
        }
        if s % every == 0 {
            push_scaled_spectrum(m.mesh(), kappa, n_max, bin_of, &mut series);
        }
        if s % fevery == fevery - 1 {
            let mut f = m.clone();
            f.set_positions(flat_positions(f.mesh()));
            let fr =
                quenched_height_spectrum(&f, kappa, n_max, HeightWeights::ProjectedArea).unwrap();
            let mut snap = vec![(0.0, 0usize); n_bins];
            for md in &fr {
                let b = bin_of(md.q);
                if b < n_bins {
                    snap[b].0 += kappa * md.q.powi(4) * lx * ly * md.variance;
                    snap[b].1 += 1;
                }
            }
            for b in 0..n_bins {
                if snap[b].1 > 0 {
                    let v = snap[b].0 / snap[b].1 as f64;
                    fsum[b].0 += v;
                    fsum[b].1 += 1;
                    fsnap[b].push(v);
                }
            }
        }
    }
    println!("mode {mode} kappa {kappa}: qa-bin measured ± err | frozen avg (min..max over {} snapshots) | ratio", fsum[5].1);
    for b in 0..n_bins {
        if series[b].is_empty() || fsum[b].1 == 0 {
            continue;
        }
        let ba = series[b].block_average();
        let fr = fsum[b].0 / fsum[b].1 as f64;
        let mn = fsnap[b].iter().cloned().fold(f64::MAX, f64::min);
        let mx = fsnap[b].iter().cloned().fold(f64::MIN, f64::max);
        println!(
            "  {:.2}  {:.3} ± {:.3} | {fr:.3} ({mn:.3}..{mx:.3}) | {:.3}",
            (b as f64 + 0.5) * 0.1,
            ba.mean,
            ba.std_error,
            ba.mean / fr
        );
    }
}
