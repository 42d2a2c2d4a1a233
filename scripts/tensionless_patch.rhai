// A tensionless periodic membrane: the box (projected area) is sampled by box
// moves at frame tension τ = 0, and the height spectrum is fitted to
// kT / (κk⁴ + σk²) in the lattice's wavenumber k. The fitted σ is the
// fluctuation tension, which need not equal the frame tension; the fitted κ is
// the model's macroscopic rigidity, a kT or two below the input.
// Measured (4.5·10⁵ sweeps, 4 min): box 2.0 % larger than the lattice's,
// κ = 17.8 ± 0.5, σ = 0.37 ± 0.11, χ²/dof 3.8 (the longest modes' errors are
// still under-estimated); in q² the same bins give κ = 16.3 ± 0.5
// (docs/apparent_kappa.md).
const N = 24;
const KAPPA = 20.0;
const TAU = 0.0;
const EQUIL = 50000;
const SWEEPS = 400000;
const EVERY = 10;
const SEED = 5;

let mesh = periodic_patch(N, N, 1.3);
let mc = metropolis(mesh, helfrich(#{ kappa: KAPPA }),
    #{ l_min: 1.0, l_max: 1.7, step: 0.3, seed: SEED, frame_tension: TAU, box_step: 0.002 });
let box0 = mc.box;
mc.run(EQUIL, 1000);
// Bins narrower than the gaps between distinct |q| (≈ 0.03 here) but wider
// than the drift of one mode's q as the box breathes (≈ 0.002).
let spec = height_spectrum(#{ n_max: 5, bin_width: 0.005 });
let areas = [];
mc.run(EQUIL + SWEEPS, EVERY, |mc| {
    spec.add(mc.mesh);
    let b = mc.box;
    areas.push(b[0] * b[1]);
});
let a = block_average(areas);
let q_max = 0.8 / 1.3;
print(`box ${box0} -> ${mc.box}; projected area ${a.mean} ± ${a.std_error} (start ${box0[0] * box0[1]}); box acceptance ${mc.box_acceptance}`);
// The default fit uses the lattice's own wavenumber (it removes the (q·a)²/8
// discretisation bias); "continuum" fits in q² for comparison.
for wavenumber in ["lattice", "continuum"] {
    let f = spec.fit(#{ kT: 1.0, q_max: q_max, wavenumber: wavenumber });
    print(`fit q < ${q_max} (${wavenumber}): kappa = ${f.kappa} ± ${f.kappa_err}, sigma = ${f.sigma} ± ${f.sigma_err}, chi2/dof ${f.chi2_red} (${f.bins} bins); input kappa ${KAPPA}`);
}
let q = []; let measured = []; let continuum = [];
for b in spec.bins {
    if b.q < 1.0 {
        q.push(b.q);
        measured.push(b.mean * KAPPA * b.q ** 4);
        continuum.push(1.0);
    }
}
save_csv("tensionless_spectrum.csv", ["q", "kappa_q4_A_h2"], q.map(|x, i| [x, measured[i]]));
plot_series("tensionless_spectrum.svg", #{ x: q, series: #{ "κ_input q⁴ A⟨|h_q|²⟩ / kT": measured, "continuum at κ_input": continuum },
    x_label: "q", title: `tensionless periodic patch ${N}×${N}, κ = ${KAPPA}, τ = ${TAU}` });
save_trace(mc, "tensionless_trace.csv");
