// Replica exchange across a barrier that plain Metropolis does not cross.
//
// The interior node of a 3 × 3 framed patch sits in an asymmetric double
// well along z, U = H((z/a)² − 1)² + s z/a (a = 0.5, s = 1, H = 26: the
// barrier is ≥ 25 kT from both wells at kT = 1), held near the axis by a stiff
// harmonic term in x and y. It starts in the upper, disfavoured well. A plain
// Metropolis chain at kT = 1 stays there for the whole run (P(z > 0) = 1),
// while the exact population of the upper well is 0.12. A ladder of seven
// temperatures up to kT = 16, where the barrier is low, carries the walkers
// over it: every rung's population agrees with the quadrature, and MBAR
// reweights the rungs' samples to temperatures in between.
//
// Outputs: rex/ (per-rung samples, swap acceptance, walker histories, round
// trips), replica_exchange.png (populations against the quadrature),
// replica_exchange_traces.png (z at kT = 1 for both chains), populations.csv.
// Runs in about 20 s of CPU;
// ROUNDS sets the length (tests/scripts_smoke.rs shortens it).
const ROUNDS = 40000;
const EVERY = 10;
const H = 26.0;

let mesh = planar_patch(3, 3, 1.0);
let c = mesh.nodes_where(|n| !n.frame)[0];
let x0 = mesh.node(c).pos;
mesh.set_position(c, [x0[0], x0[1], x0[2] + 0.5]);

fn well(node, mesh, p) {
    if node.id != p.c { return 0.0; }
    let dz = node.z - p.z0;
    let q = (dz / p.a) * (dz / p.a) - 1.0;
    let dx = node.x - p.x0;
    let dy = node.y - p.y0;
    p.H * q * q + p.tilt * dz / p.a + 0.5 * p.kxy * (dx * dx + dy * dy)
}
let params = #{ c: c, x0: x0[0], y0: x0[1], z0: x0[2], a: 0.5, H: H, tilt: 1.0, kxy: 1600.0 };
let energy = node_energy(Fn("well"), params);
let mc_params = #{ l_min: 0.3, l_max: 1.7, step: 0.1, seed: 11 };
let z0 = x0[2];

// The exact P(z > 0) at kT: Simpson's rule over z in [−1.2, 1.2].
fn exact_upper(kt, h) {
    let n = 4000;
    let dz = 2.4 / n;
    let up = 0.0;
    let all = 0.0;
    for k in 0..=n {
        let z = -1.2 + k * dz;
        let w = if k == 0 || k == n { 1.0 } else if k % 2 == 1 { 4.0 } else { 2.0 };
        let q = (z / 0.5) * (z / 0.5) - 1.0;
        let f = w * exp(-(h * q * q + z / 0.5) / kt);
        all += f;
        if z > 0.0 { up += f; }
    }
    up / all
}

// Plain Metropolis at each temperature, as long as one exchange walker.
let kts = [1.0, 1.6, 2.5, 4.0, 6.3, 10.0, 16.0];
let plain = [];
let plain_z = [];
for k in 0..kts.len() {
    let m = mesh.copy();
    let p = mc_params;
    p.kT = kts[k];
    let mc = metropolis(m, energy, p);
    let up = 0;
    for i in 0..ROUNDS {
        for s in 0..EVERY { mc.move_sweep(); }
        let z = m.node(c).z - z0;
        if z > 0.0 { up += 1; }
        if k == 0 && i % 10 == 0 { plain_z.push(z); }
    }
    plain.push(up / ROUNDS.to_float());
}

// The ladder: node moves only (there is nothing to flip in this patch).
let mc = metropolis(mesh, energy, mc_params);
let rex = replica_exchange(mc, #{
    ladder: #{ kT: kts },
    exchange_every: EVERY,
    flips: false,
    observe: |m| #{ z: m.node(c).z - z0 },
});
rex.run(ROUNDS);
rex.write("rex");
print(rex);

let exact = [];
let exchange = [];
for k in 0..kts.len() {
    exact.push(exact_upper(kts[k], H));
    exchange.push(rex.samples(k, "z").filter(|z| z > 0.0).len() / ROUNDS.to_float());
    print(`kT ${kts[k]}: P(z>0) exact ${exact[k]}, replica exchange ${exchange[k]}, plain Metropolis ${plain[k]}`);
}
for kt in [2.0, 3.2] {
    let r = rex.reweight(kt);
    print(`reweighted to kT ${kt}: mean z = ${r.z} (from ${r.effective_samples} effective samples)`);
}
let rows = [];
for k in 0..kts.len() { rows.push([kts[k], exact[k], exchange[k], plain[k]]); }
save_csv("populations.csv", ["kT", "exact", "replica_exchange", "plain_metropolis"], rows);

let z_rex = [];
let zs = rex.samples(0, "z");
for i in 0..zs.len() { if i % 10 == 0 { z_rex.push(zs[i]); } }
let t = [];
for i in 0..z_rex.len() { t.push(i * 10 * EVERY); }
plot_series("replica_exchange.png", #{
    x: kts,
    series: #{ "exact (quadrature)": exact, "replica exchange": exchange, "plain Metropolis": plain },
    x_label: "kT",
    title: "P(z > 0), upper well: exchange recovers the exact populations",
    layout: "shared",
});
plot_series("replica_exchange_traces.png", #{
    x: t,
    series: #{ "z at kT = 1, replica exchange": z_rex, "z at kT = 1, plain Metropolis": plain_z },
    x_label: "sweeps",
    title: "the node's height at the coldest rung",
});
