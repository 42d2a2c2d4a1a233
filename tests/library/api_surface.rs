//! The values the script API returns, checked in process against exact
//! results: the regular icosahedron's geometry and discrete curvature, the
//! linear maps `scale` / `translate`, lattice patches, spontaneous-curvature
//! setters, analysis helpers on series with known statistics, updater
//! getters and counters, and file round trips through the library's readers.

use crate::common;

use flippy::io::csv::CsvTrace;
use flippy::script::{RunOptions, ScriptHost};
use rhai::{Array, Dynamic, Map, Scope};
use std::f64::consts::PI;
use std::path::PathBuf;

struct Host {
    host: ScriptHost,
    dir: common::Scratch,
}

impl Host {
    fn new(name: &str) -> Host {
        let dir = common::scratch_dir("api-surface", name);
        let host = ScriptHost::new(RunOptions {
            out_dir: dir.to_path_buf(),
            quiet: true,
            ..RunOptions::default()
        });
        Host { host, dir }
    }

    /// Evaluate a script and return its value (panics with the formatted error).
    fn eval<T: rhai::Variant + Clone>(&self, src: &str, scope: &mut Scope) -> T {
        self.host
            .engine
            .eval_with_scope::<T>(scope, src)
            .unwrap_or_else(|e| {
                panic!(
                    "{}",
                    flippy::script::describe_eval_error("test.rhai", src, &e)
                )
            })
    }

    fn map(&self, src: &str) -> Map {
        self.eval::<Map>(src, &mut Scope::new())
    }

    fn file(&self, name: &str) -> Vec<u8> {
        std::fs::read(self.dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
    }
}

fn f(m: &Map, k: &str) -> f64 {
    let v = m.get(k).unwrap_or_else(|| panic!("no key `{k}`"));
    v.as_float()
        .or_else(|_| v.as_int().map(|i| i as f64))
        .unwrap_or_else(|t| panic!("`{k}` is {t}"))
}

fn i(m: &Map, k: &str) -> i64 {
    m.get(k)
        .unwrap()
        .as_int()
        .unwrap_or_else(|t| panic!("`{k}` is {t}"))
}

fn s(m: &Map, k: &str) -> String {
    m.get(k).unwrap().clone().into_string().unwrap()
}

fn floats(v: &Dynamic) -> Vec<f64> {
    v.clone()
        .into_array()
        .unwrap()
        .iter()
        .map(|x| x.as_float().unwrap())
        .collect()
}

fn ints(v: &Dynamic) -> Vec<i64> {
    v.clone()
        .into_array()
        .unwrap()
        .iter()
        .map(|x| x.as_int().unwrap())
        .collect()
}

fn close(a: f64, b: f64, rel: f64, what: &str) {
    assert!(
        (a - b).abs() <= rel * b.abs().max(1e-300),
        "{what}: {a} vs {b} (relative tolerance {rel})"
    );
}

/// Edge length of the regular icosahedron with circumradius `r`.
fn icosahedron_edge(r: f64) -> f64 {
    r / (2.0 * PI / 5.0).sin()
}

#[test]
fn icosahedron_globals_match_the_exact_solid() {
    let h = Host::new("icosahedron");
    let r = 2.0;
    let m = h.map(
        "let m = icosphere(0, 2.0);\n\
         #{ nodes: m.nodes, edges: m.edges, triangles: m.triangles, area: m.area, volume: m.volume,\n\
            v: m.reduced_volume, chi: m.euler_characteristic(), boundary: m.boundary,\n\
            bonds: m.bond_range(), valid: m.validate(), ube: m.unit_bending_energy,\n\
            helfrich: m.helfrich_sum, meyer: m.bending_energy(\"meyer\") }",
    );
    let a = icosahedron_edge(r);
    let area = 5.0 * 3f64.sqrt() * a * a;
    let volume = 5.0 / 12.0 * (3.0 + 5f64.sqrt()) * a.powi(3);
    assert_eq!(
        (
            i(&m, "nodes"),
            i(&m, "edges"),
            i(&m, "triangles"),
            i(&m, "chi")
        ),
        (12, 30, 20, 2)
    );
    assert_eq!(s(&m, "boundary"), "closed");
    assert!(m["valid"].as_bool().unwrap());
    close(f(&m, "area"), area, 1e-12, "area 5√3 a²");
    close(f(&m, "volume"), volume, 1e-12, "volume 5(3+√5)a³/12");
    close(
        f(&m, "v"),
        6.0 * PI.sqrt() * volume / area.powf(1.5),
        1e-12,
        "reduced volume",
    );
    let bonds = floats(&m["bonds"]);
    close(bonds[0], a, 1e-12, "shortest bond");
    close(bonds[1], a, 1e-12, "longest bond");
    // Cotangent formula on equilateral triangles: A_i = A/12 and
    // |K_i| = (1/2A_i) Σ_j 2 cot 60° (x_i − x_j)·n̂ = 5 (2/√3) r (1 − 1/√5) / (2 A_i).
    let a_i = area / 12.0;
    let k = 5.0 * (2.0 / 3f64.sqrt()) * r * (1.0 - 1.0 / 5f64.sqrt()) / (2.0 * a_i);
    let ube = 12.0 * 0.5 * a_i * k * k;
    close(f(&m, "ube"), ube, 1e-12, "unit bending energy");
    close(f(&m, "helfrich"), ube, 1e-12, "helfrich sum at c0 = 0");
    close(f(&m, "meyer"), ube, 1e-12, "bending_energy(\"meyer\")");
}

#[test]
fn icosahedron_node_views_match_the_exact_solid() {
    let h = Host::new("nodes");
    let r = 2.0;
    let a = icosahedron_edge(r);
    let a_i = 5.0 * 3f64.sqrt() * a * a / 12.0;
    let k = 5.0 * (2.0 / 3f64.sqrt()) * r * (1.0 - 1.0 / 5f64.sqrt()) / (2.0 * a_i);
    let volume = 5.0 / 12.0 * (3.0 + 5f64.sqrt()) * a.powi(3);
    let nodes: Array = h.eval(
        "let m = icosphere(0, 2.0);\n\
         let out = [];\n\
         for i in 0..m.nodes {\n\
           let n = m.node(i);\n\
           out.push(#{ id: n.id, pos: n.pos, x: n.x, y: n.y, z: n.z, area: n.area, volume: n.volume,\n\
                       curvature: n.curvature, normal: n.normal, h: n.mean_curvature,\n\
                       ube: n.unit_bending_energy, energy: n.energy, c0: n.c0, valence: n.valence,\n\
                       frame: n.frame, neighbours: n.neighbours, text: n.to_string() });\n\
         }\n\
         out",
        &mut Scope::new(),
    );
    assert_eq!(nodes.len(), 12);
    for (id, n) in nodes.iter().enumerate() {
        let n = n.clone().cast::<Map>();
        let what = |q: &str| format!("node {id} {q}");
        assert_eq!(i(&n, "id"), id as i64);
        let p = floats(&n["pos"]);
        assert_eq!(p, vec![f(&n, "x"), f(&n, "y"), f(&n, "z")]);
        close(
            p.iter().map(|c| c * c).sum::<f64>().sqrt(),
            r,
            1e-12,
            &what("|x|"),
        );
        let normal = floats(&n["normal"]);
        let curv = floats(&n["curvature"]);
        for c in 0..3 {
            assert!(
                (normal[c] - p[c] / r).abs() < 1e-12,
                "{}",
                what("normal x/r")
            );
            assert!(
                (curv[c] - k * p[c] / r).abs() < 1e-12 * k,
                "{}",
                what("K along n̂")
            );
        }
        close(f(&n, "area"), a_i, 1e-12, &what("area A/12"));
        close(f(&n, "volume"), volume / 12.0, 1e-12, &what("volume V/12"));
        close(f(&n, "h"), 0.5 * k, 1e-12, &what("H = |K|/2"));
        close(f(&n, "ube"), 0.5 * a_i * k * k, 1e-12, &what("½A|K|²"));
        assert_eq!(
            f(&n, "energy"),
            f(&n, "ube"),
            "{}",
            what("energy at c0 = 0")
        );
        assert_eq!(f(&n, "c0"), 0.0);
        assert_eq!(i(&n, "valence"), 5);
        assert!(!n["frame"].as_bool().unwrap());
        let ring = ints(&n["neighbours"]);
        assert_eq!(ring.len(), 5);
        assert!(ring.iter().all(|&j| j != id as i64 && (0..12).contains(&j)));
        let text = s(&n, "text");
        assert!(
            text.starts_with(&format!("Node {id} at (")) && text.ends_with("valence 5"),
            "{text}"
        );
    }
}

#[test]
fn scale_translate_copy_act_as_linear_maps() {
    let h = Host::new("maps");
    let m = h.map(
        "let m = icosphere(1, 1.0);\n\
         let c = m.copy();\n\
         let a0 = m.area; let v0 = m.volume; let p0 = m.node(7).pos;\n\
         m.scale(2.0);\n\
         let a1 = m.area; let v1 = m.volume;\n\
         m.scale(1, 1, 3);\n\
         let v2 = m.volume;\n\
         let before = m.area;\n\
         m.recompute();\n\
         let after = m.area;\n\
         m.translate(1, -2, 0.5);\n\
         let v3 = m.volume;\n\
         let p3 = m.node(7).pos;\n\
         m.set_position(3, [0.25, 0.5, 0.75]);\n\
         let ps = m.positions();\n\
         #{ a0: a0, v0: v0, a1: a1, v1: v1, v2: v2, v3: v3, before: before, after: after,\n\
            p0: p0, p3: p3, p_set: ps[3], n_pos: ps.len(), c_area: c.area, c_pos: c.node(7).pos,\n\
            text: m.to_string(), dbg: m.to_debug() }",
    );
    close(f(&m, "a1"), 4.0 * f(&m, "a0"), 1e-12, "area × 2²");
    close(f(&m, "v1"), 8.0 * f(&m, "v0"), 1e-12, "volume × 2³");
    close(
        f(&m, "v2"),
        3.0 * f(&m, "v1"),
        1e-12,
        "volume × det diag(1, 1, 3)",
    );
    close(
        f(&m, "v3"),
        f(&m, "v2"),
        1e-12,
        "closed volume is translation invariant",
    );
    assert_eq!(
        f(&m, "before"),
        f(&m, "after"),
        "recompute is bit-identical"
    );
    let (p0, p3) = (floats(&m["p0"]), floats(&m["p3"]));
    let want = [2.0 * p0[0] + 1.0, 2.0 * p0[1] - 2.0, 6.0 * p0[2] + 0.5];
    for c in 0..3 {
        assert!((p3[c] - want[c]).abs() < 1e-12, "{p3:?} vs {want:?}");
    }
    assert_eq!(floats(&m["p_set"]), vec![0.25, 0.5, 0.75]);
    assert_eq!(i(&m, "n_pos"), 42);
    // The copy is independent of the scaled original.
    assert_eq!(f(&m, "c_area"), f(&m, "a0"));
    assert_eq!(floats(&m["c_pos"]), p0);
    let text = s(&m, "text");
    assert!(text.starts_with("Mesh (closed): 42 nodes, area "), "{text}");
    assert_eq!(s(&m, "dbg"), "Mesh(42 nodes)");
}

#[test]
fn lattice_patches_have_their_topology_and_area() {
    let h = Host::new("patches");
    let m = h.map(
        "let p = planar_patch(5, 5, 1.0);\n\
         let t = periodic_patch(6, 4, 1.5);\n\
         #{ pb: p.boundary, pchi: p.euler_characteristic(), pframe: p.nodes_where(|n| n.frame).len(),\n\
            pnodes: p.nodes, tb: t.boundary, tchi: t.euler_characteristic(), tn: t.nodes,\n\
            te: t.edges, tt: t.triangles, ta: t.area, tv: t.volume, tvalence: t.nodes_where(|n| n.valence != 6).len() }",
    );
    assert_eq!(s(&m, "pb"), "frame");
    assert_eq!(i(&m, "pchi"), 1, "a disc");
    assert_eq!(i(&m, "pnodes"), 25);
    assert_eq!(i(&m, "pframe"), 16, "the rim of a 5 × 5 patch");
    assert_eq!(s(&m, "tb"), "periodic");
    assert_eq!(i(&m, "tchi"), 0, "a torus");
    assert_eq!((i(&m, "tn"), i(&m, "te"), i(&m, "tt")), (24, 72, 48));
    assert_eq!(i(&m, "tvalence"), 0, "a periodic lattice is all valence 6");
    // The box: 6 · 1.5 × 4 · 1.5 · √3/2.
    close(
        f(&m, "ta"),
        6.0 * 1.5 * 4.0 * 1.5 * 3f64.sqrt() / 2.0,
        1e-12,
        "box area",
    );
    assert_eq!(f(&m, "tv"), 0.0, "no cone volume in a periodic box");
}

#[test]
fn spontaneous_curvature_setters_reach_the_right_nodes() {
    let h = Host::new("c0");
    let m = h.map(
        "let m = icosphere(0, 1.0);\n\
         let n_up = m.set_c0_where(|n| n.z > 0.0, 0.5);\n\
         let up = m.nodes_where(|n| n.c0 > 0.0);\n\
         m.set_c0(3, -0.25);\n\
         let c3 = m.node(3).c0;\n\
         m.set_c0_fn(|n| n.x);\n\
         let follows = m.nodes_where(|n| n.c0 != n.x).len();\n\
         m.set_c0_all(0.75);\n\
         let n0 = m.node(0);\n\
         #{ n_up: n_up, up: up, c3: c3, follows: follows, c0s: m.nodes_where(|n| n.c0 != 0.75).len(),\n\
            energy: n0.energy, area: n0.area, h: n0.mean_curvature, sum: m.helfrich_sum }",
    );
    // The icosahedron's vertices with z > 0: (0, ∓1, φ) and (±φ, 0, 1).
    assert_eq!(i(&m, "n_up"), 4);
    assert_eq!(ints(&m["up"]), vec![4, 5, 9, 11]);
    assert_eq!(f(&m, "c3"), -0.25);
    assert_eq!(i(&m, "follows"), 0);
    assert_eq!(i(&m, "c0s"), 0);
    // K is parallel to n̂ on every node: ½A|K − c0 n̂|² = ½A(2H − c0)².
    let (a, h2) = (f(&m, "area"), 2.0 * f(&m, "h"));
    close(
        f(&m, "energy"),
        0.5 * a * (h2 - 0.75).powi(2),
        1e-12,
        "node Helfrich energy",
    );
    close(f(&m, "sum"), 12.0 * f(&m, "energy"), 1e-12, "helfrich_sum");
}

#[test]
fn energies_describe_their_terms() {
    let h = Host::new("describe");
    let text: String = h.eval(
        "let m = icosphere(1, 3.0);\n\
         let e = helfrich(#{ kappa: 2.0, scheme: \"julicher\" }) + area_constraint(#{ k: 1.0, target: 10.0 })\n\
           + volume_constraint(#{ k: 3.0, target: 4.0 }) + tension(#{ sigma: 0.5 }) + pressure(#{ dp: -0.1 })\n\
           + gravity(#{ g: 0.2 }) + elastic_region(m, #{ nodes: m.node(0).neighbours + [0], k: 5.0 }) + line_tension(m, #{ tau: 0.5, nodes: [0, 1] })\n\
           + particle(#{ center: [0, 0, 9], radius: 1.0, shell: 0.25, w: 2 })\n\
           + custom_energy(|node, mesh, p| 0.0, #{});\n\
         `${e}|${helfrich(#{ kappa: 0.0 }) + tension(#{ sigma: 0.0 }) + pressure(#{ dp: 0.0 }) + wall(#{ z: -1.0 })}|${e.to_debug()}`",
        &mut Scope::new(),
    );
    let parts: Vec<&str> = text.split('|').collect();
    let e = parts[0];
    for term in [
        "Energy: helfrich(kappa = 2)",
        "area_constraint(k = 1, target = 10)",
        "volume_constraint(k = 3, target = 4)",
        "tension(sigma = 0.5)",
        "pressure(dp = -0.1)",
        "Gravity { g: 0.2 }",
        // Node 0 (valence 5) and its ring: 5 spokes and 5 rim bonds.
        "elastic_region(k = 5, 6 nodes, 10 springs)",
        "line_tension(tau = 0.5, 2 nodes)",
        "particle(center = [0.0, 0.0, 9.0], radius = 1, w = 2, shell = 0.25, step = 0)",
        "script energy `anon$",
    ] {
        assert!(e.contains(term), "`{e}` lacks `{term}`");
    }
    assert!(
        parts[1].contains("Wall { z0: -1.0, k: 0.0 }"),
        "{}",
        parts[1]
    );
    assert_eq!(parts[2], e, "to_debug is the description");
}

/// A reproducible standard-normal series (Box–Muller on a 64-bit LCG).
fn normal_series(n: usize, mut state: u64) -> Vec<f64> {
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| (-2.0 * uniform().ln()).sqrt() * (2.0 * PI * uniform()).cos())
        .collect()
}

fn array(xs: &[f64]) -> Array {
    xs.iter().map(|&x| Dynamic::from_float(x)).collect()
}

#[test]
fn series_statistics_match_known_processes() {
    let h = Host::new("stats");
    let noise = normal_series(16384, 7);
    // AR(1) with φ = 1/2: τ_int = ½ + φ/(1 − φ) = 3/2.
    let mut ar = vec![0.0; noise.len()];
    for t in 1..ar.len() {
        ar[t] = 0.5 * ar[t - 1] + noise[t];
    }
    // A relaxation from 20 with time constant 10 samples, then noise.
    let relax: Vec<f64> = (0..4000)
        .map(|t| 20.0 * (-(t as f64) / 10.0).exp() + noise[t])
        .collect();
    let mut scope = Scope::new();
    scope.push("noise", array(&noise));
    scope.push("ar", array(&ar));
    scope.push("relax", array(&relax));
    let m: Map = h.eval(
        "let b = block_average(noise);\n\
         #{ mean: mean([1, 2.5, 4]), tau_noise: autocorrelation_time(noise), tau_ar: autocorrelation_time(ar),\n\
            b_mean: b.mean, b_err: b.std_error, b_conv: b.converged, b_n: b.n_blocks, b_size: b.block_size,\n\
            eq: equilibration_index(relax), sq: sqr(1.5), dot: dot([1, 2, 3], [4, -5, 6]),\n\
            cross: cross([1, 0, 0], [0, 1, 0]), norm: norm([3, 4, 12]) }",
        &mut scope,
    );
    close(f(&m, "mean"), 2.5, 1e-15, "mean");
    assert!(
        (f(&m, "tau_noise") - 0.5).abs() < 0.1,
        "white noise τ_int = {}",
        f(&m, "tau_noise")
    );
    assert!(
        (f(&m, "tau_ar") - 1.5).abs() < 0.25,
        "AR(1) τ_int = {}",
        f(&m, "tau_ar")
    );
    let mean = noise.iter().sum::<f64>() / noise.len() as f64;
    close(f(&m, "b_mean"), mean, 1e-12, "block mean");
    // Independent unit-variance samples: standard error 1/√N.
    let se = 1.0 / (noise.len() as f64).sqrt();
    assert!(
        (f(&m, "b_err") / se - 1.0).abs() < 0.2,
        "block error {} vs {se}",
        f(&m, "b_err")
    );
    assert!(m["b_conv"].as_bool().unwrap());
    assert_eq!(i(&m, "b_n") * i(&m, "b_size"), noise.len() as i64);
    // The transient (20 e^{-t/10} > noise for t < 30) is cut, not much more.
    let eq = i(&m, "eq");
    assert!((30..=600).contains(&eq), "equilibration index {eq}");
    assert_eq!(f(&m, "sq"), 2.25);
    assert_eq!(f(&m, "dot"), 12.0);
    assert_eq!(floats(&m["cross"]), vec![0.0, 0.0, 1.0]);
    assert_eq!(f(&m, "norm"), 13.0);
}

#[test]
fn shape_references_match_exact_values() {
    let h = Host::new("shapes");
    let m = h.map(
        "let s = icosphere(3, 2.0);\n\
         let pa = principal_axes(icosphere(0, 2.0));\n\
         let round = vesicle_modes(s, 6);\n\
         s.scale(1, 1, 1.2);\n\
         let long = vesicle_modes(s, 6);\n\
         let pb = principal_axes(s);\n\
         let ref = axisymmetric_reference(0.9, \"prolate\");\n\
         #{ sphere: spheroid_bending_energy(1.5, 1.5), a_sphere: pa.asphericity, centroid: pa.centroid,\n\
            moments: pa.moments, axes: pa.axes.len(), a_long: pb.asphericity, long_axis: pb.axes[2],\n\
            round: round, long: long, rv: ref.v, rb: ref.branch, re: ref.reduced_energy, ra: ref.area,\n\
            rvol: ref.volume, first: ref.contour[0], last: ref.contour[ref.contour.len() - 1] }",
    );
    close(f(&m, "sphere"), 8.0 * PI, 1e-12, "sphere bending energy 8π");
    // The icosahedron's gyration tensor is isotropic (any tensor invariant
    // under its symmetry group is).
    assert!(
        f(&m, "a_sphere").abs() < 1e-12,
        "icosahedron asphericity {}",
        f(&m, "a_sphere")
    );
    assert!(floats(&m["centroid"]).iter().all(|c| c.abs() < 1e-12));
    let mo = floats(&m["moments"]);
    close(mo[0], mo[2], 1e-12, "isotropic moments");
    assert_eq!(i(&m, "axes"), 3);
    assert!(f(&m, "a_long") > 1e-3);
    let z = floats(&m["long_axis"]);
    assert!(z[2].abs() > 1.0 - 1e-9, "the stretched axis is z: {z:?}");
    // Every node lies on the sphere: no shape mode, and l = 1 only from the
    // area-weighted centre being a hair off the sphere's (the geodesic
    // subdivision is not exactly centrally symmetric).
    let round = floats(&m["round"]);
    assert_eq!(round.len(), 7);
    assert!(round[0] < 1e-24 && round[1] < 1e-7, "{round:?}");
    assert!(round[2..].iter().all(|u| *u < 1e-12), "{round:?}");
    // A spheroid stretched by 1 + ε: r/r̄ − 1 ≈ (2ε/3) P2(cos θ), so l = 2
    // dominates (l = 4 is O(ε²) smaller, odd l vanish up to the mesh's asymmetry).
    let long = floats(&m["long"]);
    assert!(long[2] > 1e-3, "{long:?}");
    assert!(long[3..].iter().all(|u| *u < 0.05 * long[2]), "{long:?}");
    // The reference shape: its own v from area and volume, area 4π.
    assert_eq!(f(&m, "rv"), 0.9);
    assert_eq!(s(&m, "rb"), "prolate");
    close(f(&m, "ra"), 4.0 * PI, 1e-3, "reference area");
    close(
        6.0 * PI.sqrt() * f(&m, "rvol") / f(&m, "ra").powf(1.5),
        0.9,
        1e-3,
        "reference v",
    );
    assert!(
        f(&m, "re") > 1.0 && f(&m, "re") < 1.5,
        "W/8π = {}",
        f(&m, "re")
    );
    assert!(floats(&m["first"])[0].abs() < 1e-9 && floats(&m["last"])[0].abs() < 1e-9);
}

#[test]
fn milner_safran_fit_recovers_its_model() {
    use flippy::analysis::spectrum::{milner_safran_variance, sphere_lattice_spacing, Wavenumber};
    let h = Host::new("ms");
    let (kappa, sigma) = (12.0, 7.0);
    let lattice = Wavenumber::TriangularLattice {
        spacing: sphere_lattice_spacing(642),
    };
    // The positional form fits in l(l+1); the map form defaults to the
    // lattice eigenvalue of a mesh with `nodes` nodes.
    for (w, call) in [
        (
            Wavenumber::Continuum,
            "milner_safran_fit(means, 1.0, 2, 15)",
        ),
        (
            Wavenumber::Continuum,
            "milner_safran_fit(means, #{ l_hi: 15, wavenumber: \"continuum\" })",
        ),
        (
            lattice,
            "milner_safran_fit(means, #{ kT: 1.0, l_lo: 2, l_hi: 15, nodes: 642 })",
        ),
    ] {
        let means: Vec<f64> = (0..16)
            .map(|l| {
                if l < 2 {
                    0.0
                } else {
                    milner_safran_variance(l, kappa, sigma, 1.0, w)
                }
            })
            .collect();
        let mut scope = Scope::new();
        scope.push("means", array(&means));
        let m: Map = h.eval(call, &mut scope);
        close(f(&m, "kappa"), kappa, 1e-3, &format!("fitted κ, {call}"));
        assert!(
            (f(&m, "sigma_bar") - sigma).abs() < 0.05,
            "fitted σ̄ {}, {call}",
            f(&m, "sigma_bar")
        );
        let model = floats(&m["model"]);
        assert_eq!(model.len(), 16);
        assert_eq!(&model[..2], &[0.0, 0.0]);
        for l in 2..16 {
            close(
                model[l],
                means[l],
                1e-3,
                &format!("model at l = {l}, {call}"),
            );
        }
    }
}

#[test]
fn updater_getters_setters_and_counters() {
    let h = Host::new("updater");
    let m = h.map(
        "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, seed: 7, kT: 0.5,\n\
             step: 0.05, flip_mode: \"neighbour\", move_shape: \"ball\", bond_rule: \"across\", max_valence: 9 });\n\
         let g = #{ seed: mc.seed, kT: mc.kT, step: mc.step, l_min: mc.l_min, l_max: mc.l_max,\n\
                    flip_mode: mc.flip_mode, lowered: mc.lowered, sweeps0: mc.sweeps,\n\
                    e0: mc.energy, h0: m.helfrich_sum, text: mc.to_string() };\n\
         mc.kT = 2; mc.step = 1; g.kT_int = mc.kT; g.step_int = mc.step;\n\
         mc.kT = 0.25; mc.step = 0.1; g.kT_f = mc.kT; g.step_f = mc.step;\n\
         mc.move_sweep();\n\
         g.after_moves = mc.stats; g.sweeps_moves = mc.sweeps;\n\
         mc.flip_sweep();\n\
         g.after_flips = mc.stats; g.sweeps_flips = mc.sweeps;\n\
         g.acc = [mc.move_acceptance, mc.flip_acceptance];\n\
         mc.sweep(3);\n\
         g.sweeps_more = mc.sweeps;\n\
         mc.reset_stats();\n\
         g.reset = mc.stats;\n\
         mc.record();\n\
         g.trace = mc.trace;\n\
         mc.mesh.set_c0(0, 0.5);\n\
         g.c0_seen = m.node(0).c0;\n\
         g.e1 = mc.energy; g.h1 = m.helfrich_sum;\n\
         g",
    );
    assert_eq!(i(&m, "seed"), 7);
    assert_eq!((f(&m, "kT"), f(&m, "step")), (0.5, 0.05));
    assert_eq!((f(&m, "l_min"), f(&m, "l_max")), (1.0, 1.6));
    assert_eq!(s(&m, "flip_mode"), "neighbour");
    assert!(!m["lowered"].as_bool().unwrap());
    assert_eq!(i(&m, "sweeps0"), 0);
    // κ = 1 and nothing else: the energy is the Helfrich sum.
    close(f(&m, "e0"), f(&m, "h0"), 1e-12, "energy at the start");
    close(
        f(&m, "e1"),
        f(&m, "h1"),
        1e-12,
        "energy after c0 changed through mc.mesh",
    );
    assert_eq!(f(&m, "c0_seen"), 0.5, "mc.mesh is the script's mesh");
    assert_eq!(
        s(&m, "text"),
        "Updater: 0 sweeps, kT 0.5, step 0.05, l_min 1, l_max 1.6, flips \"neighbour\", move acceptance 0.000, flip acceptance 0.000"
    );
    assert_eq!((f(&m, "kT_int"), f(&m, "step_int")), (2.0, 1.0));
    assert_eq!((f(&m, "kT_f"), f(&m, "step_f")), (0.25, 0.1));
    let kind = |k: &str, part: &str| m[k].clone().cast::<Map>()[part].clone().cast::<Map>();
    // A move sweep tries every node once; a flip sweep as many edges as there are (120).
    let moves = kind("after_moves", "moves");
    assert_eq!(i(&moves, "attempts"), 42);
    let rejected = ["bond_length", "hard_core", "topology", "wall", "metropolis"]
        .iter()
        .map(|k| i(&moves, k))
        .sum::<i64>();
    assert_eq!(
        i(&moves, "accepted") + rejected,
        42,
        "every attempt has one outcome"
    );
    close(
        f(&moves, "acceptance"),
        i(&moves, "accepted") as f64 / 42.0,
        1e-15,
        "acceptance",
    );
    assert_eq!(i(&kind("after_moves", "flips"), "attempts"), 0);
    assert_eq!(
        i(&m, "sweeps_moves"),
        0,
        "a move sweep alone is not a sweep"
    );
    assert_eq!(i(&kind("after_flips", "flips"), "attempts"), 120);
    assert_eq!(i(&kind("after_flips", "particles"), "attempts"), 0);
    assert_eq!(
        i(&m, "sweeps_flips"),
        1,
        "moves then flips count as one sweep"
    );
    let acc = floats(&m["acc"]);
    close(acc[0], f(&moves, "acceptance"), 1e-15, "move_acceptance");
    let flips = kind("after_flips", "flips");
    close(acc[1], f(&flips, "acceptance"), 1e-15, "flip_acceptance");
    assert_eq!(i(&m, "sweeps_more"), 4);
    for part in ["moves", "flips", "particles"] {
        assert_eq!(i(&kind("reset", part), "attempts"), 0, "{part} reset");
    }
    let trace = m["trace"].clone().into_array().unwrap();
    assert_eq!(trace.len(), 1);
    let row = trace[0].clone().cast::<Map>();
    assert_eq!(i(&row, "sweep"), 4);
    assert_eq!(
        (f(&row, "move_acceptance"), f(&row, "flip_acceptance")),
        (0.0, 0.0)
    );
    for k in [
        "energy",
        "area",
        "volume",
        "reduced_volume",
        "unit_bending_energy",
    ] {
        assert!(f(&row, k) > 0.0, "trace row {k}");
    }
}

#[test]
fn run_records_every_interval_and_traces_round_trip() {
    let h = Host::new("trace");
    let m = h.map(
        "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, seed: 3 });\n\
         let calls = [];\n\
         mc.run(6, 2, |u| calls.push(u.sweeps));\n\
         save_trace(mc, \"trace.csv\");\n\
         plot_trace(mc, \"trace.svg\");\n\
         plot_trace(mc, \"trace.png\", \"a title\");\n\
         #{ calls: calls, sweep: trace_column(mc, \"sweep\"), energy: trace_column(mc, \"energy\"),\n\
            area: trace_column(mc, \"area\"), v: trace_column(mc, \"reduced_volume\"),\n\
            volume: trace_column(mc, \"volume\"), ube: trace_column(mc, \"unit_bending_energy\"),\n\
            ma: trace_column(mc, \"move_acceptance\"), fa: trace_column(mc, \"flip_acceptance\"),\n\
            trace: mc.trace, out: out_dir() }",
    );
    // The callback runs after the first row and after every recorded one.
    assert_eq!(ints(&m["calls"]), vec![0, 2, 4, 6]);
    assert_eq!(floats(&m["sweep"]), vec![0.0, 2.0, 4.0, 6.0]);
    let trace = m["trace"].clone().into_array().unwrap();
    let csv = CsvTrace::parse(&String::from_utf8(h.file("trace.csv")).unwrap()).unwrap();
    assert_eq!(csv.len(), 4);
    for (col, key) in [
        ("sweep", "sweep"),
        ("energy", "energy"),
        ("area", "area"),
        ("volume", "volume"),
        ("reduced_volume", "v"),
        ("unit_bending_energy", "ube"),
        ("move_acceptance", "ma"),
        ("flip_acceptance", "fa"),
    ] {
        let from_script = floats(&m[key]);
        assert_eq!(csv.column(col).unwrap(), from_script, "CSV column {col}");
        let from_trace: Vec<f64> = trace
            .iter()
            .map(|r| f(&r.clone().cast::<Map>(), col))
            .collect();
        assert_eq!(from_trace, from_script, "mc.trace column {col}");
    }
    assert!(String::from_utf8(h.file("trace.svg"))
        .unwrap()
        .contains("<svg"));
    assert_eq!(&h.file("trace.png")[..4], b"\x89PNG");
    assert_eq!(PathBuf::from(s(&m, "out")), h.dir.path());
}

#[test]
fn checkpoint_and_resume_continue_the_same_chain() {
    let h = Host::new("resume");
    let m = h.map(
        "fn scene() { icosphere(1, icosphere_radius(1, 1.1)) }\n\
         let e = helfrich(#{ kappa: 1.0 }) + volume_constraint(#{ k: 1.0, target: 9.0 });\n\
         let p = #{ l_min: 1.0, l_max: 1.6, seed: 11 };\n\
         let a = scene();\n\
         let mc = metropolis(a, e, p);\n\
         mc.run(4, 2);\n\
         mc.checkpoint(\"ck.json\");\n\
         mc.sweep(3);\n\
         let b = scene();\n\
         let r = resume(b, e, \"ck.json\");\n\
         let at = r.sweeps;\n\
         let rows = r.trace.len();\n\
         r.sweep(3);\n\
         #{ at: at, rows: rows, e_a: mc.energy, e_b: r.energy, pos_a: a.node(17).pos, pos_b: b.node(17).pos }",
    );
    assert_eq!(i(&m, "at"), 4);
    assert_eq!(i(&m, "rows"), 3, "the trace travels with the checkpoint");
    assert_eq!(f(&m, "e_a"), f(&m, "e_b"), "bit-identical continuation");
    assert_eq!(floats(&m["pos_a"]), floats(&m["pos_b"]));
}

#[test]
fn native_terms_report_their_state() {
    let h = Host::new("terms");
    let m = h.map(
        "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let x0 = m.node(0).pos;\n\
         let anchor = [x0[0] + 0.1, x0[1], x0[2] - 0.2];\n\
         let e = helfrich(#{ kappa: 1.0 }) + trap(m, #{ nodes: [0], k: 2.0, anchor: anchor })\n\
           + elastic_region(m, #{ nodes: [0, 1, 2, 3], k: 4.0 })\n\
           + particle(#{ center: [0.0, 0.0, 20.0], radius: 1.0, shell: 0.3, w: 1.5, axes: \"z\" });\n\
         let mc = metropolis(m, e, #{ l_min: 1.0, l_max: 1.6 });\n\
         let f0 = mc.trap_force();\n\
         mc.shift_traps([0.0, 0.0, 1.0]);\n\
         let f1 = mc.trap_force();\n\
         let springs0 = mc.spring_energy;\n\
         let q = mc.particles[0];\n\
         #{ f0: f0, f1: f1, springs0: springs0, q: q, n_particles: mc.particles.len(),\n\
            wrapped: mc.wrapped_fraction(0), adhered: mc.adhered_area(0), adhesion: mc.adhesion_energy }",
    );
    let (f0, f1) = (floats(&m["f0"]), floats(&m["f1"]));
    // F = k (anchor − x): (0.2, 0, −0.4), then the anchor moved up by 1.
    let want0 = [0.2, 0.0, -0.4];
    for c in 0..3 {
        assert!((f0[c] - want0[c]).abs() < 1e-12, "{f0:?}");
    }
    assert!((f1[2] - f0[2] - 2.0).abs() < 1e-12, "{f1:?}");
    assert_eq!(
        f(&m, "springs0"),
        0.0,
        "rest lengths are the lengths when tagged"
    );
    assert_eq!(i(&m, "n_particles"), 1);
    let q = m["q"].clone().cast::<Map>();
    assert_eq!(floats(&q["center"]), vec![0.0, 0.0, 20.0]);
    assert_eq!(
        (f(&q, "radius"), f(&q, "w"), f(&q, "shell")),
        (1.0, 1.5, 0.3)
    );
    assert_eq!(
        f(&q, "effective_radius"),
        1.0 + 0.5 * 0.3,
        "radius + shell / 2"
    );
    // Far from the membrane: nothing adheres.
    assert_eq!(
        (f(&q, "adhered_area"), f(&q, "wrapped_fraction")),
        (0.0, 0.0)
    );
    assert_eq!(
        (f(&m, "wrapped"), f(&m, "adhered"), f(&m, "adhesion")),
        (0.0, 0.0, 0.0)
    );
}

#[test]
fn mesh_files_round_trip_through_the_readers() {
    let h = Host::new("files");
    let d = h.dir.display().to_string();
    let m = h.map(&format!(
        "let m = icosphere(2, 1.5);\n\
         m.translate(0.1, 0.2, 0.3);\n\
         save_ply(m, \"m.ply\"); save_obj(m, \"m.obj\"); save_vtk(m, \"m.vtk\");\n\
         let p = load_ply(\"{d}/m.ply\");\n\
         let o = load_obj(\"{d}/m.obj\");\n\
         let patch = planar_patch(4, 4, 1.0);\n\
         save_obj(patch, \"patch.obj\");\n\
         let q = load_obj(\"{d}/patch.obj\");\n\
         #{{ n: [m.nodes, p.nodes, o.nodes], area: [m.area, p.area, o.area], volume: [m.volume, p.volume, o.volume],\n\
            b: [p.boundary, o.boundary, q.boundary], q_area: q.area, patch_area: patch.area, pos: [m.node(9).pos, p.node(9).pos] }}"
    ));
    assert_eq!(ints(&m["n"]), vec![92, 92, 92]);
    let (area, volume) = (floats(&m["area"]), floats(&m["volume"]));
    // PLY and OBJ keep every digit, and the rings are rebuilt in the same order.
    assert_eq!(area[1], area[0]);
    assert_eq!(area[2], area[0]);
    assert_eq!(volume[1], volume[0]);
    assert_eq!(volume[2], volume[0]);
    let pos = m["pos"].clone().into_array().unwrap();
    assert_eq!(floats(&pos[0]), floats(&pos[1]));
    let b: Vec<String> = m["b"]
        .clone()
        .into_array()
        .unwrap()
        .into_iter()
        .map(|x| x.into_string().unwrap())
        .collect();
    assert_eq!(b, ["closed", "closed", "frame"]);
    assert_eq!(f(&m, "q_area"), f(&m, "patch_area"));
    let vtk = String::from_utf8(h.file("m.vtk")).unwrap();
    for field in [
        "POINTS 92",
        "mean_curvature",
        "unit_bending_energy",
        "c0",
        "frame",
        "curvature_vector",
    ] {
        assert!(vtk.contains(field), "VTK file lacks {field}");
    }
}

#[test]
fn pictures_and_tables_are_written() {
    let h = Host::new("pictures");
    h.map(
        "let m = icosphere(2, 1.5);\n\
         m.scale(1, 1, 0.6);\n\
         let mc = metropolis(m, helfrich(#{ kappa: 1.0 }) + particle(#{ center: [0, 0, 3], radius: 0.5, shell: 0.2 }),\n\
             #{ l_min: 0.3, l_max: 1.0, hard_core: false });\n\
         render_png(m, \"plain.png\");\n\
         render_png(m, \"side.png\", #{ view: \"side\", title: \"side\", color: false });\n\
         render_png(m, \"top.png\", #{ view: \"top\", particles: mc });\n\
         let v = []; for i in 0..m.nodes { v.push(i); }\n\
         render_png(m, \"values.png\", #{ view: \"-z\", values: v });\n\
         render_png(m, \"dir.png\", #{ view: \"(1, 2, 3)\" });\n\
         cross_section(m, \"cut.svg\", #{});\n\
         cross_section(m, \"cut.png\", #{ normal: [1, 0, 0], offset: 0.1, title: \"x = 0.1\" });\n\
         save_csv(\"t.csv\", [\"l\", \"value\"], [[2, 0.5], [3, 1e-20]]);\n\
         plot_series(\"s.svg\", #{ x: [1, 2, 3], series: #{ a: [1, 4, 9], b: [0.5, 0.25, 0.125] }, x_label: \"n\", title: \"squares\" });\n\
         plot_series(\"s.png\", #{ x: [1, 2], series: #{ a: [1, 4] } });\n\
         plot_series(\"shared.svg\", #{ x: [1, 2, 3], series: #{ a: [1, 4, 9], b: [1, 2, 3] }, layout: \"shared\" });\n\
         #{}",
    );
    for png in [
        "plain.png",
        "side.png",
        "top.png",
        "values.png",
        "dir.png",
        "cut.png",
        "s.png",
    ] {
        assert_eq!(&h.file(png)[..8], b"\x89PNG\r\n\x1a\n", "{png}");
    }
    let cut = String::from_utf8(h.file("cut.svg")).unwrap();
    assert!(
        cut.contains("<svg") && cut.contains("cross-section"),
        "default title"
    );
    let series = String::from_utf8(h.file("s.svg")).unwrap();
    assert!(
        series.contains("squares") && series.contains(">n<"),
        "title and x label"
    );
    // Two series: two stacked panels, or one shared set of axes (shorter).
    let height = |svg: &str| -> f64 {
        let tail = &svg[svg.find("height=\"").expect("svg height") + 8..];
        tail[..tail.find('"').unwrap()].parse().unwrap()
    };
    let shared = String::from_utf8(h.file("shared.svg")).unwrap();
    assert!(
        height(&shared) < height(&series),
        "shared axes: {} vs panels {}",
        height(&shared),
        height(&series)
    );
    let t = CsvTrace::parse(&String::from_utf8(h.file("t.csv")).unwrap()).unwrap();
    assert_eq!(t.columns(), ["l", "value"]);
    assert_eq!(t.rows(), [vec![2.0, 0.5], vec![3.0, 1e-20]]);
}

/// An interpreted energy function (`mesh.node(j)` keeps it from being
/// lowered) sees, through its `mesh` argument, the same global quantities as
/// the script's own mesh.
#[test]
fn energy_functions_see_the_mesh_through_their_view() {
    let h = Host::new("view");
    let m = h.map(
        "fn globals(mesh) {\n\
           mesh.area + 2.0 * mesh.volume + 3.0 * mesh.unit_bending_energy + 0.5 * mesh.helfrich_sum\n\
             + 7.0 * mesh.reduced_volume + mesh.nodes + 10 * mesh.edges + 100 * mesh.triangles + mesh.node(5).area\n\
         }\n\
         let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         m.set_c0_all(0.3);\n\
         let mc = metropolis(m, custom_energy(|n, mesh, p| globals(mesh), #{}), #{ l_min: 1.0, l_max: 1.6 });\n\
         #{ lowered: mc.lowered, through_view: mc.energy, direct: globals(m) }",
    );
    assert!(!m["lowered"].as_bool().unwrap());
    assert_eq!(f(&m, "through_view"), f(&m, "direct"));
    // 42 nodes, 120 edges, 80 triangles dominate: the terms were all there.
    assert!(f(&m, "direct") > 42.0 + 1200.0 + 8000.0);
}

/// `flip_edge` / `flip_node` report acceptance truthfully: with no energy an allowed flip is
/// accepted and the bond is gone afterwards; a refused one leaves it. Flip modes read back.
#[test]
fn flip_calls_report_acceptance_and_modes_read_back() {
    let h = Host::new("flips");
    let m = h.map(
        "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let mc = metropolis(m, helfrich(#{ kappa: 0.0 }), #{ l_min: 1.0, l_max: 1.6, flip_mode: \"edge\" });\n\
         let j = m.node(0).neighbours[0];\n\
         let ok = mc.flip_edge(0, j);\n\
         let still = m.node(0).neighbours.contains(j);\n\
         let by_node = mc.flip_node(5);\n\
         let cpp = metropolis(m, helfrich(#{ kappa: 0.0 }), #{ l_min: 1.0, l_max: 1.6, flip_mode: \"cpp\" });\n\
         #{ ok: ok, still: still, by_node: type_of(by_node), edge: mc.flip_mode, cpp: cpp.flip_mode }",
    );
    let b = |k: &str| m[k].as_bool().unwrap();
    let s = |k: &str| m[k].clone().into_string().unwrap();
    assert_ne!(
        b("ok"),
        b("still"),
        "accepted exactly when the bond is gone"
    );
    assert_eq!(s("by_node"), "bool");
    assert_eq!(s("edge"), "edge");
    assert_eq!(s("cpp"), "cpp");
}

/// Progress reporting (plain lines, or the bar when asked for one) only reports: the run
/// it watches ends in the bit-identical state of a quiet run.
#[test]
fn progress_reporting_does_not_change_the_run() {
    let src = "let m = icosphere(2, icosphere_radius(2, 1.0));\n\
               let mc = metropolis(m, helfrich(#{ kappa: 5.0 }), #{ l_min: 1.0, l_max: 1.6, seed: 4 });\n\
               mc.run(60, 5, |u| 0);\n\
               [mc.energy, mc.sweeps, m.area]";
    let run = |quiet: bool, progress_bar: bool| -> Vec<u64> {
        let dir = std::env::temp_dir().join(format!(
            "flippy-api-surface-{}-progress-{quiet}-{progress_bar}",
            std::process::id()
        ));
        let host = ScriptHost::new(RunOptions {
            out_dir: dir.clone(),
            quiet,
            progress_bar,
            ..RunOptions::default()
        });
        let out: Array = host.engine.eval(src).unwrap_or_else(|e| {
            panic!("{}", flippy::script::describe_eval_error("p.rhai", src, &e))
        });
        let _ = std::fs::remove_dir_all(&dir);
        out.iter()
            .map(|v| {
                v.as_float()
                    .map(f64::to_bits)
                    .unwrap_or_else(|_| v.as_int().unwrap() as u64)
            })
            .collect()
    };
    let quiet = run(true, false);
    assert_eq!(quiet[1], 60, "sweeps");
    assert_eq!(run(false, false), quiet, "plain progress lines");
    assert_eq!(run(false, true), quiet, "progress bar");
}
