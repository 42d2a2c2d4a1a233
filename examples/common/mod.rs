//! Helpers shared by the examples (not an example itself: Cargo only builds
//! `examples/*.rs` and `examples/*/main.rs`).

/// The environment variable `k` parsed as `T`, or `d` when it is unset or
/// does not parse: the examples take their settings from the environment.
pub fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(d)
}

/// The thermal scene of the planar examples: an `n` × `n` periodic patch at
/// spacing `a` under Meyer bending κ alone, node step `step`, bond window
/// [1, `L_MAX`] (env, default 1.7) and seed `SEED` (env, default `seed`),
/// equilibrated by `equil` standard sweeps. Returns the membrane, its updater
/// and the box sides.
#[allow(dead_code)]
pub fn bending_patch(
    n: usize,
    a: f64,
    kappa: f64,
    step: f64,
    seed: u64,
    equil: u64,
) -> (flippy::geometry::Membrane, flippy::mc::Updater, f64, f64) {
    use flippy::energy::Energy;
    use flippy::mc::{McParams, Updater};
    let mut m = flippy::geometry::Membrane::new(flippy::mesh::periodic_patch(n, n, a).unwrap());
    let flippy::mesh::Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
        unreachable!("periodic_patch has a box")
    };
    let energy = Energy {
        kappa: Some(kappa),
        ..Energy::default()
    };
    let params = McParams {
        step,
        l_max: env("L_MAX", 1.7),
        seed: env("SEED", seed),
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params).unwrap();
    for _ in 0..equil {
        mc.sweep(&mut m).unwrap();
    }
    (m, mc, lx, ly)
}

/// Add one snapshot of a periodic patch's height spectrum to per-bin series
/// of κq⁴·lx·ly·|h_q|²/kT at kT = 1 (1 = the continuum at `kappa`), bin `b`
/// holding the modes with `bin_of(q) == b`; each series gets the mean over
/// its bin's modes. Used by the examples that compare a thermal spectrum
/// with the frozen lattice's, bin by bin.
#[allow(dead_code)]
pub fn push_scaled_spectrum(
    mesh: &flippy::mesh::Mesh,
    kappa: f64,
    n_max: usize,
    bin_of: impl Fn(f64) -> usize,
    series: &mut [flippy::analysis::stats::TimeSeries],
) {
    use flippy::analysis::planar_run::{mesh_height_spectrum, HeightWeights};
    let flippy::mesh::Boundary::Periodic { lx, ly } = mesh.boundary() else {
        panic!("push_scaled_spectrum: needs a periodic patch")
    };
    let modes = mesh_height_spectrum(mesh, HeightWeights::ProjectedArea, n_max).unwrap();
    let mut sum = vec![(0.0, 0usize); series.len()];
    for md in modes.iter().filter(|md| md.is_independent()) {
        if let Some(s) = sum.get_mut(bin_of(md.q)) {
            s.0 += kappa * md.q.powi(4) * lx * ly * md.power;
            s.1 += 1;
        }
    }
    for (ts, (x, c)) in series.iter_mut().zip(sum) {
        if c > 0 {
            ts.push(x / c as f64);
        }
    }
}
