// The height spectrum of an imposed sinusoid h = ε cos(2π·2x/lx) on a flat
// periodic patch is exact: h_q = ε/2 at (nx, ny) = (±2, 0), so the bin at
// q = 4π/lx holds lx·ly·ε²/4 and every other bin holds nothing (to rounding).
// A frame-tension updater's box and box moves are reported, and a mesh without
// a box is refused.
let nx = 12;
let a = 1.0;
let mesh = periodic_patch(nx, 12, a);
let lx = nx * a;
let ly = 12.0 * a * sqrt(3.0) / 2.0;
let eps = 0.05;
let pi = 3.141592653589793;
for i in 0..mesh.nodes {
    let p = mesh.node(i).pos;
    mesh.set_position(i, [p[0], p[1], eps * cos(2.0 * pi * 2.0 * p[0] / lx)]);
}
let spec = height_spectrum(#{ n_max: 3 });
spec.add(mesh);
spec.add(mesh);
assert(spec.snapshots == 2, "two snapshots");
let q2 = 4.0 * pi / lx;
let found = false;
for b in spec.bins {
    if abs(b.q - q2) < 1e-9 {
        assert_near(b.mean, lx * ly * eps * eps / 4.0, 1e-9 * lx * ly * eps * eps, "power of the imposed mode");
        found = true;
    } else {
        assert(b.mean < 1e-20, `bin at q = ${b.q} should be empty, holds ${b.mean}`);
    }
}
assert(found, "the bin of the imposed mode exists");

let box_mc = metropolis(periodic_patch(8, 8, 1.3), helfrich(#{ kappa: 10.0 }), #{ l_min: 1.0, l_max: 1.7, seed: 2, frame_tension: 0.0, box_step: 0.005 });
let b0 = box_mc.box;
assert_near(b0[0], 8.0 * 1.3, 1e-12, "box width of the 8 × 8 patch at spacing 1.3");
box_mc.run(100, 0, |mc| {});
assert(box_mc.stats.boxes.attempts == 100, "one box move per sweep");
assert(box_mc.box_acceptance > 0.0, "some box moves are accepted");

// Without a bin width the bins are exact |q| values: a box that moved is refused.
let moving = height_spectrum();
moving.add(box_mc.mesh);
box_mc.run(200, 0, |mc| {});
let refused = false;
try { moving.add(box_mc.mesh); } catch (e) { refused = `${e}`.contains("give height_spectrum a bin_width"); }
assert(refused, "a changed box without bin_width must be refused");
let binned = height_spectrum(#{ bin_width: 0.01 });
binned.add(box_mc.mesh);
box_mc.run(300, 0, |mc| {});
binned.add(box_mc.mesh);
assert(binned.snapshots == 2, "with a bin width a breathing box is fine");
