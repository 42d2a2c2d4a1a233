// A seed ensemble of the thermal biconcave vesicle (the scene of biconcave.rhai, kT = 1):
// each member equilibrates, then samples the energy E and the reduced volume v every EVERY
// sweeps and reports both series, so summary.csv gets each member's blocked mean and error.
//
//   flippy ensemble scripts/seed_ensemble.rhai --seeds 8 --out seeds
//
// Across members the means scatter by the standard error; within a member the blocked error
// (Flyvbjerg–Petersen) estimates the same thing from one correlated series (docs/running.md).
const N_TRIANG = 7;        // icosphere level: 642 nodes
const DEFLATION = 0.6;     // target volume / initial sphere volume
const KAPPA = 10.0;        // bending rigidity [kT]
const EQUIL = 30000;       // sweeps discarded: the deflation from the sphere relaxes
const SAMPLES = 2000;      // samples per member after EQUIL
const EVERY = 10;          // sweeps between samples

let mesh = icosphere(N_TRIANG, icosphere_radius(N_TRIANG, 1.2));
let A0 = mesh.area;
let V0 = mesh.volume;
mesh.scale(1.0, 1.0, 0.8);

let energy = helfrich(#{ kappa: KAPPA })
           + area_constraint(#{ k: 1000.0, target: A0 })
           + volume_constraint(#{ k: 1000.0, target: DEFLATION * V0 });
let mc = metropolis(mesh, energy, #{ kT: 1.0, l_min: 1.0, l_max: 1.7, step: 0.125 });

mc.sweep(EQUIL);
let e = [];
let v = [];
for i in 0..SAMPLES {
    mc.sweep(EVERY);
    e.push(mc.energy);
    v.push(mesh.reduced_volume);
}
print(`E = ${mc.energy}, v = ${mesh.reduced_volume} after ${mc.sweeps} sweeps`);
report(#{ energy: e, v: v });
