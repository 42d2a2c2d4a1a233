// A stripe domain of whole lattice rows on a periodic patch has two straight
// boundaries of the box width: L = 2 lx exactly, and τL its line energy. Descent
// at kT = 0 under line tension alone can only shorten the boundary.
let nx = 12;
let a = 1.0;
let mesh = periodic_patch(nx, 12, a);
let lx = nx * a;
let ly = 12.0 * a * sqrt(3.0) / 2.0;
let stripe = mesh.nodes_where(|node| node.y > 0.3 * ly && node.y < 0.7 * ly);
let mc = metropolis(mesh, line_tension(mesh, #{ tau: 2.0, nodes: stripe }), #{ kT: 0.0, l_min: 0.8, l_max: 1.3, seed: 1 });
assert_near(mc.line_length, 2.0 * lx, 1e-9, "stripe boundary length is twice the box width");
assert_near(mc.line_energy, 2.0 * mc.line_length, 1e-9, "line energy is tau times the length");
let l0 = mc.line_length;
mc.run(50, 0, |mc| {});
assert(mc.line_length <= l0 + 1e-9, `descent lengthened the boundary: ${l0} -> ${mc.line_length}`);
