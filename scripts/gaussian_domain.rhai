// Gaussian rigidity per phase: a domain (polar cap) whose κ_G differs from the
// rest. By Gauss–Bonnet a single κ_G only adds the constant 4πκ_G to a closed
// vesicle; a difference κ_G,cap − κ_G,rest costs (κ_G,cap − κ_G,rest)·∫_cap K dA,
// and ∫_cap K dA = 2π(1 − cos θ) for a spherical cap, tending to 4π as the
// cap closes into a complete bud. A *negative* difference therefore favours
// budding, a positive one flattens the domain. This script runs a vesicle with
// such a domain (held together by line tension) and prints its energy.
//
//   flippy run scripts/gaussian_domain.rhai --set SWEEPS=2000
const N_TRIANG = 7;          // 642 nodes
const SWEEPS = 20000;
const KAPPA = 10.0;
const KAPPA_G_CAP = -10.0;   // [kT]
const KAPPA_G_REST = 0.0;
const TAU = 4.0;
const Z_CUT = 0.5;
const SEED = 3;

let R = icosphere_radius(N_TRIANG, 1.2);
let mesh = icosphere(N_TRIANG, R);
let A0 = mesh.area;
let V0 = mesh.volume;
let cap = mesh.nodes_where(|node| node.z > Z_CUT * R);
let gauss = gaussian(mesh, #{ kappa_g: KAPPA_G_CAP, nodes: cap, kappa_g_other: KAPPA_G_REST });
let energy = helfrich(#{ kappa: KAPPA }) + area_constraint(#{ k: 1000.0, target: A0 })
           + volume_constraint(#{ k: 1000.0, target: 0.8 * V0 })
           + line_tension(mesh, #{ tau: TAU, nodes: cap }) + gauss;
let mc = metropolis(mesh, energy, #{ kT: 1.0, l_min: 1.0, l_max: 1.7, step: 0.15, seed: SEED });
print(`start: E = ${mc.energy}, cap ${cap.len()} nodes`);
mc.run(SWEEPS, SWEEPS / 10, |mc| {
    print(`sweep ${mc.sweeps}  E = ${mc.energy}  boundary ${mc.line_length}  v = ${mc.mesh.reduced_volume}`);
});
render_png(mesh, "gaussian_domain.png", #{ view: "side", title: `κ_G cap ${KAPPA_G_CAP}, rest ${KAPPA_G_REST}` });
