// Area-difference elasticity (Miao, Seifert, Wortis, Döbereiner 1994): at
// reduced volume v ≈ 0.9, raising the preferred reduced area difference Δa₀
// turns a prolate vesicle into a pear and then into a budded shape (a bud on
// a neck), because the outer leaflet has more and more area to spend.
//
//   E = κ Σ ½A|K|² + K_A (A − A₀)²/A₀ + K_V (V − V_t)²/V_t + 2πᾱκ (M − M₀)²/A₀
//   M = ∮ H dA (edge form),  Δa = M / (4π R₀),  R₀ = √(A₀/4π),  M₀ = Δa₀ · 4π R₀
//
// The axisymmetric reference (docs/ade.md) at v = 0.9, ᾱ = 4: the prolate stays a local
// minimum up to Δa₀ ≈ 1.5 (its Δa hardly moves), a stable pear exists from Δa₀ ≈ 1.3
// (Δa = 1.17) and its neck nearly closes by Δa₀ = 1.4–1.49. The transition is first order,
// so the Monte Carlo needs to cross a barrier: on 642 nodes at kT = 1 (6000 sweeps per
// stage) the stages reached Δa = 1.04, 1.06, 1.16, 1.18, egg-shaped with single-node
// spikes, not a bud (docs/ade.md). Treat this script as a starting point, not a verified
// budding sequence.
//
// Units: lengths in l_min, energies in kT. For a quick check:
//   flippy run scripts/ade_pear.rhai --set SWEEPS_PER_STAGE=200
const N_TRIANG = 7;              // 642 nodes
const V_RED = 0.9;               // target reduced volume
const KAPPA = 10.0;
const ALPHA = 4.0;               // ᾱ: stiff enough that Δa follows Δa₀ closely
const K_A = 1000.0;
const K_V = 1000.0;
const DA0 = [1.05, 1.3, 1.4, 1.5];        // Δa₀ stages; see the note above
const STAGES = 4;                          // how many of them to run
const SWEEPS_PER_STAGE = 6000;
const KT = 1.0;
const SEED = 18;

let mesh = icosphere(N_TRIANG, icosphere_radius(N_TRIANG, 1.2));
let A0 = mesh.area;
let V0 = mesh.volume;             // sphere: v = 1, so V_RED · V0 has v = V_RED at area A0
mesh.scale(1.0, 1.0, 1.2);        // a slightly prolate start picks the prolate branch

for k in 0..STAGES {
    let da0 = DA0[k];
    let energy = helfrich(#{ kappa: KAPPA })
               + area_constraint(#{ k: K_A, target: A0 })
               + volume_constraint(#{ k: K_V, target: V_RED * V0 })
               + ade(#{ kappa: KAPPA, alpha: ALPHA, delta_a0: da0 });
    let mc = metropolis(mesh, energy, #{ kT: KT, l_min: 1.0, l_max: 1.7, step: 0.125, seed: SEED + k });
    mc.sweep(SWEEPS_PER_STAGE);
    print(`Δa₀ = ${da0}: Δa = ${mesh.delta_a}, v = ${mesh.reduced_volume}, E_bend/(8πκ) = ${mesh.unit_bending_energy / (8.0 * PI())}, E = ${mc.energy}`);
    render_png(mesh, `ade_pear_${k}.png`, #{ view: "side", title: `ADE, v = ${V_RED}, Δa₀ = ${da0}: Δa = ${mesh.delta_a}` });
}
save_egg(mesh, "ade_pear.json");
