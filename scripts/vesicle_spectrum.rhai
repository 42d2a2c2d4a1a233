// Thermal shape fluctuations of a quasi-spherical vesicle and the
// Milner–Safran fit: ⟨|u_lm|²⟩ = kT / (κ (L−2)(L + σ̄)), with u_lm the
// spherical-harmonic amplitudes of r(θ, φ)/R − 1, σ̄ = σR²/κ the reduced
// tension that the area and volume constraints impose, and L the mesh's
// Laplacian eigenvalue for l (→ l(l+1) at small l; at 642 nodes the mode
// energy factor (L−2)L is 36 % below the continuum's at l = 12, which a fit
// in l(l+1) reads as a much smaller κ).
// The fitted κ is the macroscopic one, about 1.35 kT below the input
// (docs/apparent_kappa.md).
const KAPPA = 10.0;
const N_TRIANG = 7;        // 642 nodes
const EQUIL = 5000;
const SAMPLES = 5000;
const EVERY = 20;
const L_MAX = 12;
const L_FIT = 12;          // fit l = 2..L_FIT
const SEED = 5;
// Volume target / icosphere volume. The excess area this leaves is what the
// thermal modes fill: 0.97 leaves about as much as they take at zero tension
// (σ̄ ≈ 15); 0.993 makes the vesicle tense (σ̄ ≈ 150) and κ hard to separate.
const DEFLATE = 0.97;

let mesh = icosphere(N_TRIANG, icosphere_radius(N_TRIANG, 1.2));
let A0 = mesh.area; let V0 = mesh.volume;
let energy = helfrich(#{ kappa: KAPPA })
           + area_constraint(#{ k: 1000.0, target: A0 })
           + volume_constraint(#{ k: 1000.0, target: DEFLATE * V0 });
let mc = metropolis(mesh, energy, #{ kT: 1.0, l_min: 1.0, l_max: 1.7, seed: SEED });
mc.run(EQUIL, 1000, |mc| print(`equilibration ${mc.sweeps}: v = ${mc.mesh.reduced_volume}`));
let sums = [];
for l in 0..=L_MAX { sums.push(0.0); }
for s in 0..SAMPLES {
    mc.sweep(EVERY);
    let u = vesicle_modes(mesh, L_MAX);
    for l in 0..=L_MAX { sums[l] += u[l]; }
}
let means = sums.map(|x| x / SAMPLES);
let fit = milner_safran_fit(means, #{ kT: 1.0, l_lo: 2, l_hi: L_FIT, nodes: mesh.nodes });
let plain = milner_safran_fit(means, 1.0, 2, L_FIT);
print(`input κ = ${KAPPA}: fitted κ = ${fit.kappa}, σ̄ = ${fit.sigma_bar} (l = 2..${L_FIT}, lattice eigenvalue)`);
print(`  the same fit in l(l+1): κ = ${plain.kappa}, σ̄ = ${plain.sigma_bar}`);
let ls = []; let data = []; let model = []; let model_plain = [];
let ratio = []; let ratio_plain = []; let one = [];
for l in 2..=L_MAX {
    ls.push(l);
    data.push(means[l].log());
    model.push(fit.model[l].log());
    model_plain.push(plain.model[l].log());
    ratio.push(means[l] / fit.model[l]);
    ratio_plain.push(means[l] / plain.model[l]);
    one.push(1.0);
}
let k2 = (fit.kappa * 100.0).round() / 100.0;
plot_series("vesicle_spectrum.svg", #{ x: ls, x_label: "l", layout: "shared",
            series: #{ "log10 <|u_lm|^2> measured": data,
                       "log10 fit, lattice eigenvalue": model,
                       "log10 fit in l(l+1)": model_plain },
            title: `quasi-spherical vesicle, input κ = ${KAPPA}: fitted κ = ${k2}` });
// The residuals tell the two fits apart: measured over fitted, per l.
plot_series("vesicle_spectrum_ratio.svg", #{ x: ls, x_label: "l", layout: "shared",
            series: #{ "measured / fit, lattice eigenvalue": ratio,
                       "measured / fit in l(l+1)": ratio_plain, "1": one },
            title: "quasi-spherical vesicle: measured over fitted <|u_lm|^2>" });
let rows = [];
for l in 2..=L_MAX { rows.push([l, means[l], fit.model[l], plain.model[l]]); }
save_csv("vesicle_spectrum.csv", ["l", "measured", "fit", "fit_continuum"], rows);
