// The flippy paper's experiment: a spherical vesicle deflated to 60 % of its
// volume relaxes into a biconcave (red-blood-cell) shape.
//
//   E = κ Σ ½A|K|² + K_A (A − A_t)²/A_t + K_V (V − V_t)²/V_t
//
// Units: lengths in l_min, energies in kT. Override any constant below with
// `flippy run scripts/biconcave.rhai --set SWEEPS=5000 --set KAPPA=20.0`.
const N_TRIANG = 7;        // icosphere level: 10(n+1)²+2 = 642 nodes
const SWEEPS = 60000;      // one sweep = a move per node, then as many flips as bonds
const L_MIN = 1.0;         // bond length window [L_MIN, L_MAX]; also the hard-bead diameter
const L_MAX = 1.7;         // ≤ √3·L_MIN: hard beads cannot slip through triangles.
                           // The paper used L_MAX = 2·L_MIN, which lets it pass through itself.
const BOND0 = 1.2;         // shortest initial bond: the mean bond then sits mid-window, so
                           // the membrane is fluid from the start rather than jammed at L_MIN
const KAPPA = 10.0;        // bending rigidity [kT]
const K_A = 1000.0;        // area constraint stiffness
const K_V = 1000.0;        // volume constraint stiffness (the paper: 100)
const DEFLATION = 0.6;     // target volume / initial sphere volume
const KT = 1.0;            // temperature (0 = pure energy descent)
const SEED = 42;
const EVERY = 1000;        // trace / report interval in sweeps
const FRAME_EVERY = 5000;  // sweeps between frames of the ParaView time series

let mesh = icosphere(N_TRIANG, icosphere_radius(N_TRIANG, BOND0 * L_MIN));
let A0 = mesh.area;
let V0 = mesh.volume;
mesh.scale(1.0, 1.0, 0.8);   // as in the paper: start from a slightly squashed sphere

let energy = helfrich(#{ kappa: KAPPA })
           + area_constraint(#{ k: K_A, target: A0 })
           + volume_constraint(#{ k: K_V, target: DEFLATION * V0 });

let mc = metropolis(mesh, energy, #{ kT: KT, l_min: L_MIN, l_max: L_MAX, step: L_MIN / 8.0, seed: SEED });
// biconcave_traj.pvd + biconcave_traj/*.vtu: open the .pvd in ParaView to play the run.
trajectory(mc, "biconcave_traj", #{ every: FRAME_EVERY });

mc.run(SWEEPS, EVERY, |mc| {
    let m = mc.mesh;
    print(`sweep ${mc.sweeps}  E = ${mc.energy}  v = ${m.reduced_volume}  acceptance: move ${mc.move_acceptance}, flip ${mc.flip_acceptance}`);
});

print(`final: reduced volume ${mesh.reduced_volume}, E/(8πκ) = ${mesh.unit_bending_energy / (8.0 * PI())}`);
save_egg(mesh, "biconcave.json");
save_vtk(mesh, "biconcave.vtk");
save_trace(mc, "biconcave_trace.csv");
plot_trace(mc, "biconcave_trace.svg", "biconcave vesicle: energy trace");
render_png(mesh, "biconcave.png", #{ title: "deflated vesicle, v = 0.6" });
render_png(mesh, "biconcave_side.png", #{ view: "side", title: "side view (edge-on)" });
cross_section(mesh, "biconcave_section.svg", #{ title: "cross-section through the symmetry axis" });
