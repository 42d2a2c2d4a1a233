// A floppy, deflated vesicle (κ = 0.5 kT, v → 0.5) with strict
// self-avoidance: hard beads alone let two long bonds cross at sharp creases
// (docs/stability.md); the strict check rejects every update after which two
// triangles would meet, so the surface never passes through itself.
const SWEEPS = 10000;
const N_TRIANG = 7;
const EVERY = 1000;
const SEED = 1;

let mesh = icosphere(N_TRIANG, icosphere_radius(N_TRIANG, 1.0));
let V0 = mesh.volume;
let energy = helfrich(#{ kappa: 0.5 }) + volume_constraint(#{ k: 10.0, target: 0.5 * V0 });
let mc = metropolis(mesh, energy, #{ kT: 1.0, l_min: 1.0, l_max: 1.7, step: 0.2, seed: SEED,
                                    strict_self_avoidance: true });
mc.run(SWEEPS, EVERY, |mc| print(`sweep ${mc.sweeps}  v = ${mc.mesh.reduced_volume}  intersecting pairs ${mc.mesh.self_intersections()}  strict rejections: ${mc.stats.moves.self_intersection} moves, ${mc.stats.flips.self_intersection} flips`));
if mesh.self_intersections() != 0 { throw "the surface passed through itself"; }
render_png(mesh, "floppy_strict.png", #{ title: "floppy vesicle, strict self-avoidance" });
save_egg(mesh, "floppy_strict.json");
save_trace(mc, "floppy_strict_trace.csv");
