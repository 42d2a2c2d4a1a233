//! Which part of the model softens the thermal spectrum? Equilibrate a fluid
//! periodic patch, flatten it, then sample its height spectrum in one of three
//! ways and compare each bin with the exact harmonic spectrum of the frozen,
//! flattened lattice (`analysis::quenched`):
//!
//! - `MODE=z`: nodes move only along z, no flips (in-plane positions frozen);
//! - `MODE=xyz`: full node moves, no flips;
//! - `MODE=fluid`: node moves and flips (the production model).
//!
//! Prints per q bin the measured κq⁴·lx·ly·⟨|h_q|²⟩/kT (1 = continuum at the
//! input κ) with its block error, and the frozen-lattice harmonic value.
//! Env: N, A, KAPPA, EQUIL, SWEEPS, EVERY, STEP, SEED, NMAX, L_MAX, MODE.
use flippy::analysis::planar_run::HeightWeights;
use flippy::analysis::quenched::{flat_positions, quenched_height_spectrum};
use flippy::analysis::stats::TimeSeries;
use flippy::mesh::Vec3;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

mod common;
use common::{bending_patch, env, push_scaled_spectrum};

fn main() {
    let n: usize = env("N", 24);
    let a: f64 = env("A", 1.3);
    let kappa: f64 = env("KAPPA", 20.0);
    let n_max: usize = env("NMAX", 5);
    let mode: String = env("MODE", "z".to_string());
    let step: f64 = env("STEP", 0.3);
    let (mut m, mut mc, lx, ly) = bending_patch(n, a, kappa, step, 7, env("EQUIL", 3000));
    m.set_positions(flat_positions(m.mesh()));
    let frozen = quenched_height_spectrum(&m, kappa, n_max, HeightWeights::ProjectedArea).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(env("SEED", 7u64) + 1000);
    let mut order: Vec<usize> = (0..m.n_nodes()).collect();
    // Re-equilibrate the heights from flat before sampling.
    let sweeps: u64 = env("SWEEPS", 20000);
    let every: u64 = env("EVERY", 10);
    let burn = sweeps / 10;
    let bin_of = |q: f64| ((q * a) / 0.1) as usize;
    let n_bins = bin_of(frozen.iter().map(|f| f.q).fold(0.0, f64::max)) + 1;
    let mut series: Vec<TimeSeries> = (0..n_bins).map(|_| TimeSeries::new()).collect();
    let mut accepted = 0u64;
    let mut tried = 0u64;
    for s in 0..burn + sweeps {
        match mode.as_str() {
            "z" => {
                for k in (1..order.len()).rev() {
                    order.swap(k, rng.gen_range(0..=k));
                }
                for &i in &order {
                    let d = Vec3::new(0.0, 0.0, step * (2.0 * rng.gen::<f64>() - 1.0));
                    tried += 1;
                    if mc.move_node_by(&mut m, i, d).unwrap() == flippy::mc::Outcome::Accepted {
                        accepted += 1;
                    }
                }
            }
            "xyz" => mc.move_sweep(&mut m).unwrap(),
            _ => mc.sweep(&mut m).unwrap(),
        }
        if s >= burn && (s - burn).is_multiple_of(every) {
            push_scaled_spectrum(m.mesh(), kappa, n_max, bin_of, &mut series);
        }
    }
    if tried > 0 {
        println!("z-move acceptance {:.3}", accepted as f64 / tried as f64);
    }
    println!("mode {mode}: qa  measured ± err  frozen-harmonic  measured/frozen");
    for (b, ts) in series.iter().enumerate() {
        if ts.is_empty() {
            continue;
        }
        let f: Vec<_> = frozen.iter().filter(|f| bin_of(f.q) == b).collect();
        let fr = f
            .iter()
            .map(|f| kappa * f.q.powi(4) * lx * ly * f.variance)
            .sum::<f64>()
            / f.len() as f64;
        let qa = f.iter().map(|f| f.q * a).sum::<f64>() / f.len() as f64;
        let ba = ts.block_average();
        println!(
            "  {qa:.3}  {:.3} ± {:.3}  {fr:.3}  {:.3}",
            ba.mean,
            ba.std_error,
            ba.mean / fr
        );
    }
}
