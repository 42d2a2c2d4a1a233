// Domain-induced budding by demixing: a vesicle of two lipid species that
// starts well mixed. Species 1 (a quarter of the lipids) prefers to curve
// (c0 > 0) and every bond between unlike lipids costs J, so the species
// demix (Kawasaki swaps of neighbours, plus non-local swaps that speed up the
// coarsening), the domains coarsen, and their boundary (line tension
// τ ≈ 2J/l_min) and spontaneous curvature push them out of the surface (caps,
// the start of domain-induced budding; docs/conventions.md, Lipid species). The
// script traces the boundary length and the number of domains over sweeps
// (domain_budding.csv and .png) and draws the vesicle coloured by species.
//
//   flippy run scripts/domain_budding.rhai --set SWEEPS=2000
const N_TRIANG = 7;          // 642 nodes
const SWEEPS = 20000;
const EVERY = 250;
const KAPPA = 10.0;          // [kT], both species
const C0_DOMAIN = 0.8;       // species 1's c0 [1/l_min]
const J = 2.0;               // [kT] per unlike bond (τ ≈ 2J/l_min = 4 kT/l_min)
const FRACTION = 0.25;       // of species 1
const SEED = 5;

let R = icosphere_radius(N_TRIANG, 1.2);
let mesh = icosphere(N_TRIANG, R);
let A0 = mesh.area;
let V0 = mesh.volume;
mesh.set_species_random(#{ fractions: [1.0 - FRACTION, FRACTION], seed: SEED });
let energy = helfrich(#{ kappa: KAPPA })
           + species(#{ kappa: [KAPPA, KAPPA], c0: [0.0, C0_DOMAIN], j: J })
           + area_constraint(#{ k: 1000.0, target: A0 })
           + volume_constraint(#{ k: 1000.0, target: 0.85 * V0 });
let mc = metropolis(mesh, energy, #{ kT: 1.0, l_min: 1.0, l_max: 1.7, step: 0.15, seed: SEED,
                                     kawasaki: 1.0, swaps: 0.1 });
let sweeps = [];
let boundary = [];
let domains = [];
let unlike = [];
let record = |mc| {
    sweeps.push(mc.sweeps.to_float());
    boundary.push(mc.mesh.species_boundary_length);
    domains.push(mc.mesh.domains(1).to_float());
    unlike.push(mc.mesh.unlike_bonds.to_float());
};
record.call(mc);
print(`start: ${mesh.species_counts} nodes per species, boundary ${boundary[0]}, ${domains[0]} domains`);
mc.run(SWEEPS, EVERY, |mc| {
    record.call(mc);
    if mc.sweeps % (SWEEPS / 10) == 0 {
        print(`sweep ${mc.sweeps}  E = ${mc.energy}  boundary ${mc.mesh.species_boundary_length}  domains ${mc.mesh.domains(1)}  v = ${mc.mesh.reduced_volume}`);
    }
});
let rows = [];
for k in 0..sweeps.len() {
    rows.push([sweeps[k], boundary[k], domains[k], unlike[k]]);
}
save_csv("domain_budding.csv", ["sweep", "boundary_length", "domains", "unlike_bonds"], rows);
plot_series("domain_budding_trace.png", #{ x: sweeps, x_label: "sweep",
    series: #{ "boundary length [l_min]": boundary, "domains of species 1": domains },
    title: `two species, c0 = ${C0_DOMAIN} on a quarter, J = ${J} kT` });
let values = [];
for i in 0..mesh.nodes { values.push(mesh.node(i).species.to_float()); }
render_png(mesh, "domain_budding.png", #{ view: "side", values: values,
    title: `species 1 (c0 = ${C0_DOMAIN}) after ${SWEEPS} sweeps, J = ${J} kT` });
