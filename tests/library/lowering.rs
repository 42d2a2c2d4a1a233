//! Lowering user energy functions to the native evaluator: lowered and
//! interpreted evaluations agree bit for bit, unsupported functions fall back
//! to the interpreter with a reason, and a whole run is identical either way.

use flippy::cli::bench::run_demo_script;
use flippy::mc::{UserEnergy, UserEnergyForm};
use flippy::script::handles::{MeshHandle, UserSpec};
use flippy::script::lower::{lower_user_energy, LoweredEnergy};
use flippy::script::user::InterpretedEnergy;
use flippy::script::{RunOptions, ScriptHost};
use rhai::{Dynamic, FnPtr, Map, NativeCallContext, Scope, INT};

fn host() -> ScriptHost {
    let mut host = ScriptHost::new(RunOptions {
        quiet: true,
        ..RunOptions::default()
    });
    // `__compare(f, params, mesh, per_node)`: lower `f` and evaluate it for
    // every node both natively and through the interpreter.
    host.engine.register_fn(
        "__compare",
        |ctx: NativeCallContext,
         f: FnPtr,
         params: Dynamic,
         mesh: MeshHandle,
         per_node: bool|
         -> Map {
            let form = if per_node {
                UserEnergyForm::PerNode
            } else {
                UserEnergyForm::Updated
            };
            let spec = UserSpec {
                fnptr: f,
                params,
                form,
            };
            let mut out = Map::new();
            let mut lowered = match lower_user_energy(&ctx, &spec) {
                Ok(l) => l,
                Err(why) => {
                    out.insert("lowered".into(), false.into());
                    out.insert("reason".into(), why.into());
                    return out;
                }
            };
            assert_eq!(lowered.form(), form);
            let mut interp = InterpretedEnergy::new(&ctx, &spec);
            let m = mesh.0.borrow();
            let (mut mismatches, mut max_diff, mut errors, mut error_mismatches) =
                (0 as INT, 0.0f64, 0 as INT, 0 as INT);
            let mut first_error = String::new();
            for i in 0..m.n_nodes() {
                match (lowered.node_energy(i, &m), interp.node_energy(i, &m)) {
                    (Ok(a), Ok(b)) => {
                        if a.to_bits() != b.to_bits() && !(a.is_nan() && b.is_nan()) {
                            mismatches += 1;
                            max_diff = max_diff.max((a - b).abs());
                        }
                    }
                    (Err(e), Err(_)) => {
                        errors += 1;
                        if first_error.is_empty() {
                            first_error = e;
                        }
                    }
                    _ => error_mismatches += 1,
                }
            }
            out.insert("lowered".into(), true.into());
            out.insert("mismatches".into(), mismatches.into());
            out.insert("max_diff".into(), max_diff.into());
            out.insert("errors".into(), errors.into());
            out.insert("error_mismatches".into(), error_mismatches.into());
            out.insert("first_error".into(), first_error.into());
            out
        },
    );
    host
}

/// A slightly irregular closed membrane with some spontaneous curvature.
const SCENE: &str = r#"
let l_min = 1.0;
let mesh = icosphere(2, icosphere_radius(2, l_min));
mesh.scale(1.0, 1.1, 1.2);
for i in 0..mesh.nodes { if i % 5 == 0 { mesh.set_c0(i, 0.3); } }
let shaker = metropolis(mesh, helfrich(#{kappa: 1.0}), #{l_min: l_min, l_max: 1.7 * l_min, seed: 3});
shaker.sweep(20);
"#;

/// Compare function `name` (defined in `defs`) on the scene.
fn compare(defs: &str, name: &str, params: &str, per_node: bool) -> Map {
    let host = host();
    let src =
        format!("{defs}\n{SCENE}\nlet r = __compare(Fn(\"{name}\"), {params}, mesh, {per_node});");
    let mut scope = Scope::new();
    host.run_source("<test>", &src, &mut scope)
        .unwrap_or_else(|e| panic!("{e}"));
    scope.get_value::<Map>("r").expect("result map")
}

fn get_bool(m: &Map, k: &str) -> bool {
    m.get(k).and_then(|v| v.as_bool().ok()).unwrap_or(false)
}
fn get_int(m: &Map, k: &str) -> INT {
    m.get(k).and_then(|v| v.as_int().ok()).unwrap_or(-1)
}
fn get_str(m: &Map, k: &str) -> String {
    m.get(k).map(|v| v.to_string()).unwrap_or_default()
}

/// [`compare`] for a function that must lower, with both sides failing on
/// the same nodes (every check the other assertions start from).
fn compare_lowered(defs: &str, name: &str, params: &str, per_node: bool) -> Map {
    let r = compare(defs, name, params, per_node);
    assert!(
        get_bool(&r, "lowered"),
        "`{name}` did not lower: {}",
        get_str(&r, "reason")
    );
    assert_eq!(
        get_int(&r, "error_mismatches"),
        0,
        "`{name}`: one side failed where the other did not"
    );
    r
}

/// The function lowers and agrees bit for bit with the interpreter on every node.
fn assert_agrees(defs: &str, name: &str, params: &str, per_node: bool) {
    let r = compare_lowered(defs, name, params, per_node);
    assert_eq!(
        get_int(&r, "errors"),
        0,
        "`{name}`: evaluation failed: {}",
        get_str(&r, "first_error")
    );
    let max_diff = r
        .get("max_diff")
        .and_then(|v| v.as_float().ok())
        .unwrap_or(f64::NAN);
    assert!(max_diff <= 1e-12, "`{name}`: max difference {max_diff}");
    assert_eq!(
        get_int(&r, "mismatches"),
        0,
        "`{name}`: results are not bit-identical (max diff {max_diff})"
    );
}

/// The function does not lower; the reason contains `needle`.
fn assert_rejected(defs: &str, name: &str, params: &str, needle: &str) -> String {
    let r = compare(defs, name, params, true);
    assert!(
        !get_bool(&r, "lowered"),
        "`{name}` lowered but should not have"
    );
    let why = get_str(&r, "reason");
    assert!(
        why.contains(needle),
        "reason for `{name}` should mention {needle:?}: {why}"
    );
    why
}

#[test]
fn lowered_and_interpreted_demo_runs_are_identical() {
    let lowered = run_demo_script(3, 200, 1, false).expect("lowered run");
    let interpreted = run_demo_script(3, 200, 1, true).expect("interpreted run");
    assert_eq!(lowered.area.to_bits(), interpreted.area.to_bits(), "area");
    assert_eq!(
        lowered.volume.to_bits(),
        interpreted.volume.to_bits(),
        "volume"
    );
    assert_eq!(
        lowered.unit_bending_energy.to_bits(),
        interpreted.unit_bending_energy.to_bits(),
        "bending"
    );
    assert_eq!(lowered.move_acceptance, interpreted.move_acceptance);
    assert_eq!(lowered.flip_acceptance, interpreted.flip_acceptance);
}

#[test]
fn paper_energy_agrees_on_every_node() {
    assert_agrees(
        flippy::cli::bench::PAPER_ENERGY_RHAI,
        "surface_energy",
        "#{kappa: 10.0, K_A: 1000.0, A_t: 120.0, K_V: 100.0, V_t: 70.0}",
        false,
    );
}

#[test]
fn node_properties_agree() {
    let defs = r#"
fn f(node, mesh, p) {
    let h = node.mean_curvature - p.c0;
    p.kappa * h * h * node.area + node.energy - node.unit_bending_energy + node.c0 * node.volume
        + node.x * 1e-3 - node.y / 7.0 + node.z % 0.3 + node.valence + node.id * 1e-4
}
fn g(n, m, p) {
    n.pos[0] * n.normal[1] - n.curvature[2] + n.pos[-1] + n.normal[-3] + if n.frame { 1.0 } else { 0.0 }
}
"#;
    assert_agrees(defs, "f", "#{kappa: 2.5, c0: 0.1}", true);
    assert_agrees(defs, "g", "#{}", true);
}

#[test]
fn control_flow_agrees() {
    let defs = r#"
fn f(n, m, p) {
    if n.z > 0.0 {
        n.energy * 2.0
    } else if n.z < -1.0 {
        n.unit_bending_energy
    } else {
        -n.area
    }
}
fn g(n, m, p) {
    let h = n.mean_curvature;
    if h > 0.05 && !(n.valence != 6) || n.id % 7 == 0 {
        return h * 10.0;
    }
    let r = if n.valence >= 6 { 1.5 } else { 2.0 };
    {
        let r = r * 3.0;
        h = h + r;
    }
    if h < 0.0 { return -h; }
    const C = 0.25;
    r * h + C + { let t = n.area; t * t }
}
fn k(n, m, p) {
    let s = 0;
    if n.valence == 6 { s = 1; } else { s = n.valence * 2 - 7; }
    let odd = n.id.is_odd || n.valence.is_even && !n.x.is_nan;
    let b = (n.x > 0.0) ^ (n.y > 0.0) | odd & true;
    if b == true { s } else { s + 100 }
}
"#;
    assert_agrees(defs, "f", "#{}", true);
    assert_agrees(defs, "g", "#{}", true);
    assert_agrees(defs, "k", "#{}", true);
}

#[test]
fn math_functions_agree() {
    let defs = r#"
fn f(n, m, p) {
    let a = n.area;
    sqrt(a) + a.sqrt() + exp(-n.z / 10.0) + ln(a) + log(a) + log(a, 2.0) + sin(n.x) * cos(n.y) + tan(0.1 * n.z)
        + abs(n.x) + n.y.abs() + min(n.x, n.y) + max(n.x, 1) + min(2, n.y) + max(3, 4) + floor(n.x) + n.y.ceiling
        + PI() + E() + hypot(n.x, n.y) + atan(n.y, n.x) + atan(n.z) + round(n.x) + n.y.int + fraction(n.z)
        + asin(n.normal[0]) + acos(n.normal[1]) + sinh(0.1 * n.x) + cosh(0.1 * n.y) + tanh(n.z)
        + asinh(n.x) + acosh(1.0 + a) + atanh(0.5 * n.normal[2]) + to_radians(n.x) + n.y.to_degrees()
        + sqr(n.x) + to_float(n.valence) + n.x.to_int() + sign(n.y) + sign(-3) + abs(-4) + n.x.max(n.y)
}
"#;
    assert_agrees(defs, "f", "#{}", true);
}

#[test]
fn powers_integers_and_op_assignment_agree() {
    let defs = r#"
fn f(n, m, p) {
    n.x ** 2 + n.y ** 2.0 + 2 ** 3 + n.valence ** 2 + n.pos[2] ** n.valence + 2 ** n.z + (-n.x).abs() ** 0.5
}
fn g(n, m, p) {
    let v = n.valence;
    v / 2 + v % 4 + 7 / 2 - (-7) % 3 + v * v - m.nodes / v
}
fn h(n, m, p) {
    let x = 1.0;
    x += n.x; x *= 2; x -= n.y; x /= 3.0; x %= 5.0; x **= 2;
    let k = 2;
    k *= n.valence; k += 1; k -= 3; k /= 2; k %= 5; k **= 2;
    let q = 1.5 - 1 + 2 * 0.5 - 3 / 2 + 7 % 2;
    x + k + q
}
"#;
    assert_agrees(defs, "f", "#{}", true);
    assert_agrees(defs, "g", "#{}", true);
    assert_agrees(defs, "h", "#{}", true);
}

#[test]
fn comparisons_use_rhai_float_semantics() {
    // Rhai compares floats relative to their magnitude (|a − b| / max ≤ ε).
    let defs = r#"
fn f(n, m, p) {
    let a = n.x;
    let b = a * (1.0 + 1e-17);
    let c = 0.1 + 0.2;
    (if a == b { 1.0 } else { 0.0 }) + (if c == 0.3 { 2.0 } else { 0.0 }) + (if c > 0.3 { 4.0 } else { 0.0 })
        + (if 1 < 2.0 { 8.0 } else { 0.0 }) + (if a >= b { 16.0 } else { 0.0 }) + (if a != b { 32.0 } else { 0.0 })
        + (if n.valence == 6.0 { 64.0 } else { 0.0 }) + (if 0.0 <= a { 128.0 } else { 0.0 })
}
"#;
    assert_agrees(defs, "f", "#{}", true);
}

#[test]
fn params_values_are_constants() {
    let defs = r#"
fn f(n, m, p) {
    m.area * p.k + m.volume / m.nodes + m.reduced_volume * m.helfrich_sum - m.unit_bending_energy
        + p["k"] + p.inner.a * p["inner"]["b"] + p.count + (if p.flag { 1.0 } else { 2.0 })
}
"#;
    assert_agrees(
        defs,
        "f",
        "#{k: 0.5, inner: #{a: 2.0, b: 3}, count: 7, flag: true}",
        false,
    );
}

#[test]
fn integer_errors_happen_on_both_sides() {
    let defs = r#"
fn f(n, m, p) { let z = n.valence - n.valence; n.valence / z }
"#;
    let r = compare(defs, "f", "#{}", true);
    assert!(get_bool(&r, "lowered"), "{}", get_str(&r, "reason"));
    assert_eq!(get_int(&r, "error_mismatches"), 0);
    assert!(get_int(&r, "errors") > 0);
    assert!(
        get_str(&r, "first_error").contains("division by zero"),
        "{}",
        get_str(&r, "first_error")
    );
}

#[test]
fn unsupported_constructs_are_rejected_with_a_reason() {
    let why = assert_rejected(
        "fn f(n, m, p) {\n    let s = 0.0;\n    for i in 0..3 { s += 1.0; }\n    s\n}",
        "f",
        "#{}",
        "`for` loops are not supported",
    );
    assert!(why.starts_with("line 3:"), "{why}");
    assert_rejected(
        "fn f(n, m, p) { m.node(0).area }",
        "f",
        "#{}",
        "mesh.node(j)",
    );
    assert_rejected(
        "fn g(x) { x }\nfn f(n, m, p) { g(n.area) }",
        "f",
        "#{}",
        "other script functions (`g`)",
    );
    assert_rejected(
        "fn f(n, m, p) { print(n.area); n.area }",
        "f",
        "#{}",
        "`print`",
    );
    assert_rejected(
        "let K = 2.0;\nfn f(n, m, p) { K * n.area }",
        "f",
        "#{}",
        "`K` is not defined",
    );
    assert_rejected(
        "fn f(n, m, p) { let s = \"a\"; n.area }",
        "f",
        "#{}",
        "strings",
    );
    assert_rejected(
        "fn f(n, m, p) { let x = 0; x = n.area; x }",
        "f",
        "#{}",
        "changing the type of `x`",
    );
    assert_rejected("fn f(n, m, p) { sqrt(4) }", "f", "#{}", "needs a float");
    assert_rejected(
        "fn f(n, m, p) { let s = 0.0; while s < 1.0 { s += 0.5; } s }",
        "f",
        "#{}",
        "`while` loops",
    );
    assert_rejected(
        "fn f(n, m, p) { if n.x > 0.0 { 1.0 } }",
        "f",
        "#{}",
        "without `else`",
    );
    assert_rejected(
        "fn f(n, m, p) { n.neighbours.len() }",
        "f",
        "#{}",
        "neighbours",
    );
    assert_rejected(
        "fn f(n, m, p) { let v = [1.0]; v[0] }",
        "f",
        "#{}",
        "arrays",
    );
    assert_rejected(
        "fn f(n, m, p) { switch n.valence { 6 => 1.0, _ => 0.0 } }",
        "f",
        "#{}",
        "`switch`",
    );
    assert_rejected(
        "fn f(n, m, p) { n.x > 0.0 }",
        "f",
        "#{}",
        "must return a number",
    );
}

#[test]
fn missing_params_key_is_named() {
    let why = assert_rejected(
        PAPER,
        "surface_energy",
        "#{kappa: 1.0, K_V: 1.0, V_t: 1.0, A_t: 1.0}",
        "`K_A`",
    );
    assert!(
        why.contains("the energy's params have no key `K_A`"),
        "{why}"
    );
    assert!(why.contains("valid keys: "), "{why}");
    // A real run fails where the energy is built (it used to print a notice,
    // fall back to the interpreter and fail later, mid-run, at the sweep).
    let host = host();
    let src = format!(
        "{PAPER}\n{SCENE}\nlet mc = metropolis(mesh, custom_energy(Fn(\"surface_energy\"), #{{kappa: 1.0, K_V: 1.0, V_t: 1.0, A_t: 1.0}}), #{{l_min: 1.0, l_max: 1.7}});\nmc.sweep(1);"
    );
    let err = host
        .run_source("<test>", &src, &mut Scope::new())
        .expect_err("the run must fail");
    assert!(
        err.contains("custom_energy: energy function `surface_energy`"),
        "{err}"
    );
    assert!(err.contains("no key `K_A`"), "{err}");
    assert!(!err.contains("mc.sweep"), "{err}");
}

const PAPER: &str = flippy::cli::bench::PAPER_ENERGY_RHAI;

#[test]
fn metropolis_lowers_or_falls_back() {
    let host = host();
    let src = format!(
        r#"
{PAPER}
fn looping(node, mesh, p) {{
    let s = 0.0;
    for i in 0..2 {{ s += mesh.area; }}
    p.k * s
}}
fn per_node(node, mesh, p) {{ let h = node.mean_curvature; p.k * h * h * node.area }}
{SCENE}
let params = #{{kappa: 1.0, K_A: 10.0, A_t: mesh.area, K_V: 10.0, V_t: mesh.volume}};
let mc = metropolis(mesh, custom_energy(Fn("surface_energy"), params), #{{l_min: 1.0, l_max: 1.7, seed: 5}});
let lowered = mc.lowered;
mc.sweep(5);
let e1 = mc.energy;
let slow = metropolis(mesh.copy(), custom_energy(Fn("looping"), #{{k: 0.01}}), #{{l_min: 1.0, l_max: 1.7}});
let slow_lowered = slow.lowered;
slow.sweep(2);
let slow_sweeps = slow.sweeps;
let pn = metropolis(mesh.copy(), node_energy(Fn("per_node"), #{{k: 2.0}}), #{{l_min: 1.0, l_max: 1.7}});
let pn_lowered = pn.lowered;
pn.sweep(2);
let pn_energy = pn.energy;
let anon = metropolis(mesh.copy(), custom_energy(|n, m, p| p.k * m.area, #{{k: 0.1}}), #{{l_min: 1.0, l_max: 1.7}});
let anon_lowered = anon.lowered;
anon.sweep(1);
// The native terms on the same shapes (c0 = 0: the paper energy reads the
// unit bending energy, without spontaneous curvature).
let flat_c0 = |m| {{ let c = m.copy(); for i in 0..c.nodes {{ c.set_c0(i, 0.0); }} c }};
let native = metropolis(flat_c0.call(mesh), helfrich(#{{kappa: 1.0}})
    + area_constraint(#{{k: 10.0, target: params.A_t}}) + volume_constraint(#{{k: 10.0, target: params.V_t}}),
    #{{l_min: 1.0, l_max: 1.7}});
let e1_native = native.energy;
// The per-node form's total is the function summed over the nodes, called here by the interpreter.
let pn_sum = 0.0;
let pm = pn.mesh;
for i in 0..pm.nodes {{ pn_sum += per_node(pm.node(i), pm, #{{k: 2.0}}); }}
"#
    );
    let mut scope = Scope::new();
    host.run_source("<test>", &src, &mut scope)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        scope.get_value::<bool>("lowered").unwrap(),
        "the paper energy lowers"
    );
    // The lowered paper energy is the native helfrich + area + volume constraints.
    let (e1, e1_native) = (
        scope.get_value::<f64>("e1").unwrap(),
        scope.get_value::<f64>("e1_native").unwrap(),
    );
    assert!(
        ((e1 - e1_native) / e1_native).abs() < 1e-10,
        "paper energy {e1}, native terms {e1_native}"
    );
    assert!(
        !scope.get_value::<bool>("slow_lowered").unwrap(),
        "a loop falls back to the interpreter"
    );
    assert_eq!(
        scope.get_value::<INT>("slow_sweeps").unwrap(),
        2,
        "the fallback still runs"
    );
    assert!(
        scope.get_value::<bool>("pn_lowered").unwrap(),
        "node_energy form lowers"
    );
    let (pn_e, pn_sum) = (
        scope.get_value::<f64>("pn_energy").unwrap(),
        scope.get_value::<f64>("pn_sum").unwrap(),
    );
    assert!(
        pn_sum > 0.0 && ((pn_e - pn_sum) / pn_sum).abs() < 1e-10,
        "per-node energy {pn_e}, the function summed over the nodes {pn_sum}"
    );
    assert!(
        scope.get_value::<bool>("anon_lowered").unwrap(),
        "an anonymous function without captures lowers"
    );
}

#[test]
fn per_node_runs_match_the_interpreter() {
    // The same node_energy run, lowered and forced through the interpreter
    // (the `looping` twin has the same value but cannot be lowered).
    let host = host();
    let src = r#"
fn fast(node, mesh, p) { let h = node.mean_curvature - p.c; p.k * h * h * node.area }
fn slow(node, mesh, p) {
    let e = 0.0;
    for i in 0..1 { let h = node.mean_curvature - p.c; e = p.k * h * h * node.area; }
    e
}
let l_min = 1.0;
let a = icosphere(2, icosphere_radius(2, l_min));
let b = a.copy();
let p = #{k: 5.0, c: 0.2};
let ma = metropolis(a, node_energy(Fn("fast"), p), #{l_min: l_min, l_max: 1.7, seed: 9});
let mb = metropolis(b, node_energy(Fn("slow"), p), #{l_min: l_min, l_max: 1.7, seed: 9});
ma.sweep(10);
mb.sweep(10);
let lowered = [ma.lowered, mb.lowered];
let same = a.area == b.area && a.volume == b.volume && a.unit_bending_energy == b.unit_bending_energy;
let bits = [a.area, b.area, a.unit_bending_energy, b.unit_bending_energy];
"#;
    let mut scope = Scope::new();
    host.run_source("<test>", src, &mut scope)
        .unwrap_or_else(|e| panic!("{e}"));
    let lowered = scope.get_value::<rhai::Array>("lowered").unwrap();
    assert!(lowered[0].as_bool().unwrap() && !lowered[1].as_bool().unwrap());
    let bits = scope.get_value::<rhai::Array>("bits").unwrap();
    let v: Vec<f64> = bits.iter().map(|x| x.as_float().unwrap()).collect();
    assert_eq!(v[0].to_bits(), v[1].to_bits(), "area");
    assert_eq!(v[2].to_bits(), v[3].to_bits(), "bending");
    assert!(scope.get_value::<bool>("same").unwrap());
}

#[test]
fn assignments_reading_their_target_agree() {
    let defs = r#"
fn f(n, m, p) {
    let x = n.x;
    x = x * 2.0 + x;
    x = if x > 1.0 { x - 1.0 } else { x + 1.0 };
    x = { x = x * 0.5; x + n.y };
    let b = n.x > 0.0;
    b = n.y > 0.0 && b;
    b = b || n.z > 0.0;
    let c = !b;
    c = c == b || !c;
    let k = n.valence;
    k = k * k - k;
    k = if k > 20 { k - n.valence } else { k + 1 };
    x + k + (if b { 1.0 } else { 0.0 }) + (if c { 10.0 } else { 0.0 })
}
"#;
    assert_agrees(defs, "f", "#{}", true);
}

#[test]
fn the_paper_energy_lowers_to_a_short_program() {
    // The interpreter needs ~3 µs per call. Speed is not asserted here (shared,
    // noisy machines: `flippy bench` measures it); the deterministic check is
    // the length of the lowered program. The time is printed for information.
    let mut host = host();
    host.engine.register_fn(
        "__time",
        |ctx: NativeCallContext, f: FnPtr, params: Dynamic, mesh: MeshHandle| -> f64 {
            let spec = UserSpec {
                fnptr: f,
                params,
                form: UserEnergyForm::Updated,
            };
            let mut lowered = LoweredEnergy::compile(&ctx, &spec).expect("lowers");
            // Three mesh reads, ten arithmetic operations, one return.
            assert!(
                lowered.program_len() <= 16,
                "{} instructions",
                lowered.program_len()
            );
            let m = mesh.0.borrow();
            let n = 200_000;
            let t0 = std::time::Instant::now();
            let mut s = 0.0;
            for k in 0..n {
                s += lowered.node_energy(k % m.n_nodes(), &m).unwrap();
            }
            assert!(s.is_finite());
            t0.elapsed().as_secs_f64() / n as f64
        },
    );
    let src = format!(
        "{PAPER}\n{SCENE}\nlet t = __time(Fn(\"surface_energy\"), #{{kappa: 10.0, K_A: 1000.0, A_t: 120.0, K_V: 100.0, V_t: 70.0}}, mesh);"
    );
    let mut scope = Scope::new();
    host.run_source("<test>", &src, &mut scope)
        .unwrap_or_else(|e| panic!("{e}"));
    let t = scope.get_value::<f64>("t").unwrap();
    eprintln!("lowered paper energy: {:.1} ns per evaluation", t * 1e9);
    assert!(t.is_finite() && t > 0.0);
}

/// The function lowers and fails on every node on both sides; the native error names `needle`.
fn assert_both_fail(defs: &str, name: &str, needle: &str) {
    let r = compare_lowered(defs, name, "#{}", true);
    assert!(get_int(&r, "errors") > 0, "`{name}` did not fail");
    let e = get_str(&r, "first_error");
    assert!(
        e.contains(needle),
        "`{name}` error should mention {needle:?}: {e}"
    );
}

#[test]
fn integer_operators_and_predicates_agree() {
    let defs = r#"
fn f(n, m, p) {
    let v = n.valence;
    let w = -v + (v & 3) + (v | 8) + (v ^ 5) + min(v, 6) + max(v, 5) + (+v);
    let c = (if v < 6 { 1 } else { 0 }) + (if v <= 5 { 2 } else { 0 }) + (if 6 > v { 4 } else { 0 })
        + (if v.is_zero() { 8 } else { 0 }) + (if is_odd(v) { 16 } else { 0 }) + (if v.is_even { 32 } else { 0 });
    let b = { let t = n.x; t > 0.0 };
    let q = if n.y > 0.0 { true } else { n.z > 0.0 };
    let k = { let a = v * 2; a - 1 };
    (w + c + k).to_float() + (if b { 0.5 } else { 0.25 }) + (if q { 0.125 } else { 0.0 })
}
fn g(n, m, p) {
    let a = n.area;
    let s = (if a.is_finite() { 1.0 } else { 0.0 }) + (if is_infinite(a) { 2.0 } else { 0.0 })
        + (if a.is_zero() { 4.0 } else { 0.0 }) + (if is_nan(a) { 8.0 } else { 0.0 });
    n.x + 1.0;
    n.valence + 1;
    n.y > 0.0;
    s + m.area + m.volume + m.unit_bending_energy + sign(n.x) + sign(0.0)
}
fn h(n, m, p) {
    let x = p.a / p.b + p.a % p.b + p.a ** p.b + sqrt(p.a) + hypot(p.a, p.b) + p.a.to_int() + sign(p.b)
        + (-p.a) + (if !p.t { 1.0 } else { 0.0 }) + (if p.i < 3 { 1.0 } else { 0.0 }) + (if p.t == true { 1.0 } else { 0.0 })
        + (if p.a > p.b { 1.0 } else { 0.0 }) + (-p.i) + (p.i & 1) + (p.i | 2) + (p.i ^ 7);
    if p.t { x + n.area } else { x - n.area }
}
"#;
    assert_agrees(defs, "f", "#{}", true);
    assert_agrees(defs, "g", "#{}", true);
    assert_agrees(defs, "h", "#{a: 7.5, b: 2.0, i: 5, t: true}", true);
    assert_agrees(defs, "h", "#{a: 7.5, b: 2.0, i: 5, t: false}", false);
}

#[test]
fn checked_integer_and_conversion_errors_happen_on_both_sides() {
    assert_both_fail(
        "fn f(n, m, p) { (n.valence ** 40).to_float() }",
        "f",
        "exponential overflow",
    );
    assert_both_fail(
        "fn f(n, m, p) { (2 ** (n.valence - 20)).to_float() }",
        "f",
        "negative power",
    );
    assert_both_fail(
        "fn f(n, m, p) { (n.area * 1e30).to_int().to_float() }",
        "f",
        "to_int",
    );
    assert_both_fail(
        "fn f(n, m, p) { sign(sqrt(-n.area)).to_float() }",
        "f",
        "NaN",
    );
}

#[test]
fn unsupported_statements_are_rejected_with_a_reason() {
    let mut wrong = Vec::new();
    for (defs, needle) in [
        (
            "fn f(n, m, p) { let x = 1.0; do { x += 1.0; } while x < 3.0; x }",
            "`do` loops",
        ),
        ("fn f(n, m, p) { loop { break; } n.area }", "`loop` loops"),
        (
            "fn f(n, m, p) { try { n.area } catch { 0.0 } }",
            "`try`/`catch`",
        ),
        (
            "fn f(n, m, p) { if n.x > 0.0 { throw \"no\"; } n.area }",
            "`throw`",
        ),
        ("fn f(n, m, p) { let x = 1.0; x }\n", ""),
        (
            "fn f(n, m, p) { n = 1.0; n.area }",
            "assigning to the argument `n`",
        ),
        (
            "fn f(n, m, p) { const C = 1.0; let c = if n.x > 0.0 { C } else { return 2.0; }; c }",
            "`return` inside an expression",
        ),
        (
            "fn f(n, m, p) { if n.x > 0.0 { return; } n.area }",
            "`return` without a value",
        ),
        ("fn f(n, m, p) { let x = n.area; }", "ends with a statement"),
        (
            "fn f(n, m, p) { let x = n.area; x = 2.0 }",
            "ends with an assignment",
        ),
        ("fn f(n, m, p) { let x = p; n.area }", "storing the map"),
        ("fn f(n, m, p) { let x = 1.0; x = p; x }", "storing the map"),
        ("fn f(n, m, p) { let x = (); n.area }", "without a value"),
        ("fn f(n, m, p) { { } }", "empty"),
        ("fn f(n, m, p) { }", "empty"),
        ("fn f(n, m, p) { n.area ?? 1.0 }", "`??`"),
        ("fn f(n, m, p) { let s = `x${n.area}`; n.area }", "strings"),
        (
            "fn f(n, m, p) { let q = #{a: 1.0}; n.area }",
            "an object map",
        ),
        ("fn f(n, m, p) { let q = this; n.area }", "`this`"),
        ("fn f(n, m, p) { n.flavour }", "no property `flavour`"),
        ("fn f(n, m, p) { m.flavour }", "no property `flavour`"),
        ("fn f(n, m, p) { m.edges }", "`mesh.edges`"),
        ("fn f(n, m, p) { n.pos[3] }", "out of bounds"),
        ("fn f(n, m, p) { n.pos[n.valence] }", "computed index"),
        ("fn f(n, m, p) { p[n.id] }", "computed key"),
        ("fn f(n, m, p) { n.x.flavour }", "float property `flavour`"),
        (
            "fn f(n, m, p) { n.valence.flavour.to_float() }",
            "int property `flavour`",
        ),
        ("fn f(n, m, p) { n.x[0] }", "indexing a float"),
        ("fn f(n, m, p) { n?.x }", "`?.`"),
        ("fn f(n, m, p) { n.area.sqrt(2.0) }", "one argument"),
        (
            "fn f(n, m, p) { let x = if n.x > 0.0 { 1.0 } else { 2 }; x }",
            "different types (a float and an int)",
        ),
        ("fn f(n, m, p) { (n.x > 0.0) + 1.0 }", "`+` on a bool"),
        ("fn f(n, m, p) { (n.x & 1).to_float() }", "`&` on a float"),
        ("fn f(n, m, p) { -(n.x > 0.0); n.area }", "the operator `-`"),
        ("fn f(n, m, p) { is_odd(n.x); n.area }", "on a float"),
        (
            "fn f(n, m, p) { let g = |x| x + n.area; n.area }",
            "closures",
        ),
    ] {
        if needle.is_empty() {
            assert_agrees(defs, "f", "#{}", true);
            continue;
        }
        let r = compare(defs, "f", "#{}", true);
        let why = get_str(&r, "reason");
        if get_bool(&r, "lowered") || !why.contains(needle) || !why.starts_with("line ") {
            wrong.push(format!("{defs}\n  expected {needle:?}, got: {why:?}"));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn params_that_are_not_a_map_are_named() {
    assert_rejected("fn f(n, m, p) { p.k }", "f", "2.0", "not an object map");
    assert_rejected(
        "fn f(n, m, p) { p.k.x }",
        "f",
        "#{k: 1.0}",
        "float property `x`",
    );
    assert_rejected("fn f(n, m, p) { p.s }", "f", "#{s: \"a\"}", "a string");
    assert_rejected("fn f(n, m, p) { p.s }", "f", "#{s: ()}", "()");
}

#[test]
fn mean_curvature_reads_agree() {
    // `mesh.integrated_mean_curvature` and `mesh.delta_a` inside a lowered energy: the
    // edge-form M from scratch, as the interpreter's property computes it.
    let defs = r#"
fn f(node, mesh, p) {
    let d = mesh.integrated_mean_curvature - p.m0;
    2.0 * PI() * p.alpha * p.kappa * d * d / p.a0 + node.area * mesh.delta_a
}
"#;
    assert_agrees(
        defs,
        "f",
        "#{kappa: 10.0, alpha: 2.0, m0: 30.0, a0: 50.0}",
        false,
    );
}

#[test]
fn a_lowered_ade_energy_is_the_native_ade_term() {
    // The same vesicle twice, one with the native `ade` term, one with the same
    // 2πᾱκ(M − M₀)²/A₀ written as a script energy (lowered); C++ form, so ΔE = f after −
    // f before is the exact change of the global term. Same seed: the energies agree to
    // rounding at the start, and both runs end on the same mesh.
    let src = r#"
fn ade_user(node, mesh, p) {
    let d = mesh.integrated_mean_curvature - p.m0;
    2.0 * PI() * p.alpha * p.kappa * d * d / p.a0
}
let a = icosphere(4, icosphere_radius(4, 1.2));
a.scale(1.0, 1.0, 1.3);
let b = a.copy();
let a0 = a.area;
let da0 = 1.15;
let m0 = da0 * 2.0 * sqrt(PI() * a0);
fn base(a0, v0) {
    helfrich(#{kappa: 10.0}) + area_constraint(#{k: 1000.0, target: a0})
        + volume_constraint(#{k: 1000.0, target: 0.9 * v0})
}
let v0 = a.volume;
let native = metropolis(a, base(a0, v0) + ade(#{kappa: 10.0, alpha: 2.0, delta_a0: da0, area: a0}),
                        #{l_min: 1.0, l_max: 1.7, seed: 11});
let user = metropolis(b, base(a0, v0)
                        + custom_energy(Fn("ade_user"), #{kappa: 10.0, alpha: 2.0, m0: m0, a0: a0}),
                      #{l_min: 1.0, l_max: 1.7, seed: 11});
let lowered = user.lowered;
let e_start = [native.energy, user.energy];
native.sweep(40);
user.sweep(40);
let r = #{
    lowered: lowered,
    e_native_0: e_start[0], e_user_0: e_start[1],
    e_native: native.energy, e_user: user.energy,
    m_native: a.integrated_mean_curvature, m_user: b.integrated_mean_curvature,
    da: a.delta_a,
    area_native: a.area, area_user: b.area,
};
"#;
    let host = host();
    let mut scope = Scope::new();
    host.run_source("<test>", src, &mut scope)
        .unwrap_or_else(|e| panic!("{e}"));
    let r = scope.get_value::<Map>("r").expect("result map");
    let f = |k: &str| r.get(k).and_then(|v| v.as_float().ok()).unwrap();
    assert!(
        get_bool(&r, "lowered"),
        "the ADE script energy did not lower"
    );
    let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(b.abs());
    assert!(
        rel(f("e_native_0"), f("e_user_0")) < 1e-12,
        "start: native {} vs lowered {}",
        f("e_native_0"),
        f("e_user_0")
    );
    assert_eq!(
        f("m_native").to_bits(),
        f("m_user").to_bits(),
        "the runs parted: M {} vs {}",
        f("m_native"),
        f("m_user")
    );
    assert_eq!(f("area_native").to_bits(), f("area_user").to_bits());
    assert!(rel(f("e_native"), f("e_user")) < 1e-12);
    // The ADE term did work: Δa moved from the start's towards Δa₀ = 1.15.
    eprintln!("Δa after 40 sweeps: {}", f("da"));
}
