//! Mean bending energy of the periodic patch against equipartition: for an
//! energy ½hᵀM(u)h (the flat mesh's harmonic limit) ⟨E⟩ = ½kT(N − 1) exactly,
//! whatever the lattice; the excess ⟨E⟩/(½kT(N − 1)) − 1 measures the
//! anharmonic part of the model, which should fall like kT/κ.
//! Env: KAPPA, A, L_MAX, SEED, SWEEPS (a fifth discarded), FLIPS (1 = one flip
//! sweep every four move sweeps, 0 = none).
mod common;
use common::{bending_patch, env};
fn main() {
    let kappa: f64 = env("KAPPA", 20.0);
    let sweeps: usize = env("SWEEPS", 20000);
    let flips: bool = env("FLIPS", 1) == 1;
    let (mut m, mut mc, _, _) = bending_patch(24, env("A", 1.3), kappa, 0.3, 3, 0);
    let n = m.n_nodes() as f64;
    let (mut s, mut c, mut a) = (0.0, 0usize, 0.0);
    for k in 0..sweeps {
        mc.move_sweep(&mut m).unwrap();
        if flips && k % 4 == 0 {
            mc.flip_sweep(&mut m).unwrap();
        }
        if k >= sweeps / 5 {
            s += kappa * m.unit_bending_energy();
            a += m.area();
            c += 1;
        }
    }
    let e = s / c as f64;
    println!(
        "kappa {kappa} flips {flips}: <E>/(N-1)/2 = {:.4}  <A>/N = {:.4}",
        e / (0.5 * (n - 1.0)),
        a / c as f64 / n
    );
}
