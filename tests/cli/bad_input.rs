//! A catalogue of malformed inputs and the error each must produce: scripts,
//! egg files, checkpoints, OBJ / PLY meshes and command-line flags.
//!
//! Every case runs the real `flippy` binary in its own temporary directory with
//! `--out` pointing inside it (or calls the library where that is the natural
//! interface) and must
//! * fail (non-zero exit code, the one the CLI documents: 1 for a script error,
//!   2 for a bad command line),
//! * say what is wrong: the output contains every expected fragment,
//! * not panic (no "panicked" on stderr, no exit code 101),
//! * leave no partial output: the output directory holds only the files the
//!   script legitimately wrote before failing, and no `*.tmp.*` file anywhere.
//!
//! The inputs are derived from valid ones built with the library (a 42-node
//! icosphere, its egg, a checkpoint of a short run), and a control test checks
//! that the valid originals are accepted, so each bad case fails for the reason
//! it is named after.

use flippy::energy::Energy;
use flippy::geometry::Membrane;
use flippy::io::checkpoint::{
    membrane_to_egg, script_hash, Checkpoint, RunCheckpoint, RunIdentity, UpdaterOrigin,
    UpdaterRecord, RUN_CHECKPOINT_FORMAT, RUN_CHECKPOINT_VERSION,
};
use flippy::io::egg::egg_to_json;
use flippy::mc::McParams;
use flippy::mesh::{icosphere, icosphere_radius_for_bond};
use flippy::script::{RunOptions, ScriptHost};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common;
use common::checkpoint_after;

/// Exit code of a script that fails (syntax or runtime error).
const SCRIPT_ERROR: i32 = 1;
/// Exit code of a bad command line (clap's, and flippy's own argument checks).
const USAGE_ERROR: i32 = 2;

/// The script that the checkpoint cases resume: the same scene, energy and
/// parameters as [`checkpoint`] captures.
const RESUME_SCRIPT: &str = r#"
let m = icosphere(1, icosphere_radius(1, 1.1));
let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, seed: 3 });
mc.run(4, 2);
save_egg(m, "final.json");
"#;

/// One malformed input and what flippy must say about it.
struct Case {
    name: &'static str,
    /// Written to `DIR/case.rhai`; `{in}` is replaced by the input directory.
    script: Option<String>,
    /// Input files written to `DIR/in/`.
    inputs: Vec<(&'static str, Vec<u8>)>,
    /// Command line; `{script}`, `{in}` and `{out}` are substituted.
    args: Vec<String>,
    /// Fragments the combined stdout + stderr must contain.
    expect: Vec<&'static str>,
    /// Expected exit code.
    code: i32,
    /// Files (relative to the output directory) the script writes before it fails.
    leaves: Vec<&'static str>,
}

impl Case {
    /// A script run with the default command line.
    fn script(name: &'static str, script: &str, expect: &[&'static str]) -> Case {
        Case {
            name,
            script: Some(script.to_string()),
            inputs: Vec::new(),
            args: ["run", "{script}", "--out", "{out}", "--quiet"]
                .map(String::from)
                .to_vec(),
            expect: expect.to_vec(),
            code: SCRIPT_ERROR,
            leaves: Vec::new(),
        }
    }

    /// A script that loads one input file, `{in}/NAME`, with `loader`.
    fn load(
        name: &'static str,
        file: &'static str,
        bytes: Vec<u8>,
        loader: &str,
        expect: &[&'static str],
    ) -> Case {
        let script = format!("let m = {loader}(\"{{in}}/{file}\");\nprint(m.nodes);\n");
        Case::script(name, &script, expect).input(file, bytes)
    }

    /// The resume script run with `--resume {in}/ck.json` of a checkpoint.
    fn resume(name: &'static str, ck: Vec<u8>, expect: &[&'static str]) -> Case {
        let mut c = Case::script(name, RESUME_SCRIPT, expect).input("ck.json", ck);
        c.args
            .extend(["--resume".to_string(), "{in}/ck.json".to_string()]);
        c
    }

    /// A bare command line (with a small valid script at `{script}`).
    fn cli(name: &'static str, args: &[&str], expect: &[&'static str]) -> Case {
        Case {
            name,
            script: Some("const N = 3;\nprint(N);\n".to_string()),
            inputs: Vec::new(),
            args: args.iter().map(|s| s.to_string()).collect(),
            expect: expect.to_vec(),
            code: USAGE_ERROR,
            leaves: Vec::new(),
        }
    }

    fn input(mut self, name: &'static str, bytes: Vec<u8>) -> Case {
        self.inputs.push((name, bytes));
        self
    }

    fn code(mut self, code: i32) -> Case {
        self.code = code;
        self
    }

    fn leaves(mut self, files: &[&'static str]) -> Case {
        self.leaves = files.to_vec();
        self
    }

    fn args(mut self, extra: &[&str]) -> Case {
        self.args.extend(extra.iter().map(|s| s.to_string()));
        self
    }
}

/// The valid 42-node icosphere every egg case starts from (bonds ≥ 1.1).
fn membrane() -> Membrane {
    Membrane::new(icosphere(1, icosphere_radius_for_bond(1, 1.1)).unwrap())
}

/// Its egg as a JSON value, to be edited by the cases.
fn egg() -> Value {
    serde_json::from_str(&egg_to_json(&membrane_to_egg(&membrane()))).unwrap()
}

fn bytes(v: &Value) -> Vec<u8> {
    serde_json::to_vec_pretty(v).unwrap()
}

/// A copy of the egg with `f` applied.
fn egg_with(f: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut e = egg();
    f(&mut e);
    bytes(&e)
}

/// A node not bonded to node 0.
fn non_neighbour_of_0(e: &Value) -> usize {
    let ring: Vec<u64> = e["0"]["nn_ids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    (1..42).find(|j| !ring.contains(&(*j as u64))).unwrap()
}

/// A checkpoint of 4 sweeps of [`RESUME_SCRIPT`]'s scene, as JSON.
fn checkpoint() -> Value {
    let mut m = membrane();
    let energy = Energy {
        kappa: Some(1.0),
        ..Energy::default()
    };
    let params = McParams {
        l_min: 1.0,
        l_max: 1.6,
        step: 1.0 / 8.0,
        seed: 3,
        ..McParams::default()
    };
    let state = checkpoint_after(&mut m, &energy, params, 4);
    // `--resume` takes a run checkpoint: this state as the only updater of a
    // run of RESUME_SCRIPT with no options.
    let run = RunCheckpoint {
        format: RUN_CHECKPOINT_FORMAT.into(),
        version: RUN_CHECKPOINT_VERSION,
        run: RunIdentity {
            script: "case.rhai".into(),
            script_hash: script_hash(RESUME_SCRIPT),
            checkpoint: "checkpoint.json".into(),
            ..RunIdentity::default()
        },
        writer: 0,
        updaters: vec![UpdaterRecord {
            origin: UpdaterOrigin::of_checkpoint(&state),
            sweeps: 4,
            changes: Vec::new(),
            state: Some(state),
        }],
        ladders: Vec::new(),
        writer_ladder: None,
    };
    serde_json::to_value(run).unwrap()
}

/// The checkpoint with `f` applied to its updater's state.
fn ck_with(f: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut c = checkpoint();
    f(&mut c["updaters"][0]["state"]);
    serde_json::to_vec(&c).unwrap()
}

/// The checkpoint's one updater state alone (what `checkpoint(mc, path)`
/// writes and `resume(mesh, energy, path)` reads), with `f` applied.
fn state_with(f: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut c = checkpoint()["updaters"][0]["state"].clone();
    f(&mut c);
    serde_json::to_vec(&c).unwrap()
}

/// The checkpoint with `f` applied to the run checkpoint itself.
fn run_ck_with(f: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut c = checkpoint();
    f(&mut c);
    serde_json::to_vec(&c).unwrap()
}

/// A node's neighbour list in an egg value.
fn ring<'a>(e: &'a mut Value, node: &str) -> &'a mut Vec<Value> {
    e[node]["nn_ids"].as_array_mut().unwrap()
}

/// Two disjoint tetrahedra in one egg: every ring is fine, but the surface
/// is not one sphere (Euler characteristic 4).
fn two_tetrahedra() -> Vec<u8> {
    let tet = |o: u32, x: f64| {
        vec![
            (vec![x, 0.0, 1.0], vec![o + 1, o + 2, o + 3]),
            (vec![x + 1.0, 0.0, 0.0], vec![o, o + 3, o + 2]),
            (vec![x, 1.0, 0.0], vec![o, o + 1, o + 3]),
            (vec![x, 0.0, 0.0], vec![o, o + 2, o + 1]),
        ]
    };
    let mut e = serde_json::Map::new();
    for (k, (pos, nn)) in tet(0, 0.0).into_iter().chain(tet(4, 5.0)).enumerate() {
        e.insert(k.to_string(), json!({ "pos": pos, "nn_ids": nn }));
    }
    bytes(&Value::Object(e))
}

/// Two tetrahedra sharing node 0 (a bow tie): node 0's ring has to list both
/// fans as one cycle, so two of its "triangles" exist nowhere else.
fn pinched_vertex() -> Vec<u8> {
    let nodes = [
        ([0.0, 0.0, 1.0], vec![1, 2, 3, 4, 5, 6]),
        ([1.0, 0.0, 0.0], vec![0, 3, 2]),
        ([0.0, 1.0, 0.0], vec![0, 1, 3]),
        ([0.0, 0.0, 0.0], vec![0, 2, 1]),
        ([1.0, 0.0, 2.0], vec![0, 6, 5]),
        ([0.0, 1.0, 2.0], vec![0, 4, 6]),
        ([0.0, 0.0, 2.0], vec![0, 5, 4]),
    ];
    let mut e = serde_json::Map::new();
    for (k, (pos, nn)) in nodes.into_iter().enumerate() {
        e.insert(k.to_string(), json!({ "pos": pos, "nn_ids": nn }));
    }
    bytes(&Value::Object(e))
}

const PLY_HEADER: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                          element face 1\nproperty list uchar int vertex_indices\nend_header\n";

/// A binary little-endian PLY of one triangle (with bytes that are not UTF-8).
fn binary_ply() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                  property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        .to_vec();
    for x in [0.0f32, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0] {
        b.extend(x.to_le_bytes());
    }
    b.push(3);
    for i in [0i32, 1, 2] {
        b.extend(i.to_le_bytes());
    }
    b.push(0xff);
    b
}

/// An energy that is the only changing part of a case script.
fn with_energy(energy_fn: &str, energy: &str) -> String {
    format!(
        "{energy_fn}\nlet m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let mc = metropolis(m, {energy}, #{{ l_min: 1.0, l_max: 1.6 }});\nmc.sweep();\n"
    )
}

/// `metropolis` on the valid icosphere with the given parameter map.
fn with_params(params: &str) -> String {
    format!(
        "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let mc = metropolis(m, helfrich(#{{ kappa: 1.0 }}), #{{ {params} }});\n"
    )
}

fn catalogue() -> Vec<Case> {
    let mc = "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
              let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 });\n";
    vec![
        // ---- scripts: syntax, types, keys ----
        Case::script("syntax_error", "let a = 1;\nlet b = (a + ;\n", &["case.rhai:2:14", "syntax error", "let b = (a + ;"]),
        Case::script("unknown_function", "let m = icosfere(2, 3.0);\n", &["case.rhai:1:", "Function not found: icosfere"]),
        Case::script("string_for_count", "let m = icosphere(\"two\", 3.0);\n", &["Function not found: icosphere"]),
        Case::script("string_for_radius", "let m = icosphere(2, \"three\");\n", &["icosphere: radius must be a number, got string"]),
        Case::script("string_for_l_min", &with_params("l_min: \"one\", l_max: 1.6"), &["metropolis: `l_min` must be a number, got string"]),
        Case::script("bool_for_seed", &with_params("l_min: 1.0, l_max: 1.6, seed: true"), &["`seed` must be an integer"]),
        Case::script(
            "misspelled_metropolis_key",
            &with_params("l_mni: 1.0, l_max: 1.6"),
            &["case.rhai:2:", "`l_mni`", "did you mean `l_min`?", "valid keys: kT, seed, l_min, l_max, step"],
        ),
        Case::script(
            "misspelled_helfrich_key",
            "let m = icosphere(1, 3.0);\nlet e = helfrich(#{ kapa: 10.0 });\n",
            &["case.rhai:2:", "helfrich: unknown parameter `kapa`", "valid keys: kappa"],
        ),
        Case::script(
            "unknown_render_option",
            "let m = icosphere(1, 3.0);\nrender_png(m, \"m.png\", #{ colour: false });\n",
            &["case.rhai:2:", "render_png: unknown parameter `colour`", "valid keys: view, title, color"],
        ),
        Case::script("missing_required_key", &with_params("l_max: 1.6"), &["metropolis: missing required parameter `l_min`"]),
        Case::script(
            "string_for_strict_self_avoidance",
            &with_params("l_min: 1.0, l_max: 1.6, strict_self_avoidance: \"yes\""),
            &["case.rhai:2:", "metropolis: `strict_self_avoidance` must be true or false"],
        ),
        Case::script(
            "strict_self_avoidance_on_a_periodic_patch",
            "let m = periodic_patch(6, 6, 1.2);\n\
             let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, strict_self_avoidance: true });\n",
            &["case.rhai:2:", "metropolis: strict_self_avoidance", "periodic meshes are not supported"],
        ),
        Case::script(
            "strict_self_avoidance_from_an_intersecting_start",
            "let m = icosphere(2, icosphere_radius(2, 1.1));\nlet p = m.node(0);\n\
             m.set_position(0, [-1.5 * p.x, -1.5 * p.y, -1.5 * p.z]);\n\
             let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, hard_core: false, strict_self_avoidance: true });\n",
            &["case.rhai:4:", "metropolis: strict_self_avoidance: the starting mesh already intersects itself", "triangle pairs"],
        ),
        // ---- scripts: impossible numbers ----
        Case::script("nan_kappa", "let e = helfrich(#{ kappa: 0.0 / 0.0 });\n", &["helfrich: `kappa` must be a finite number, got NaN"]),
        Case::script("inf_l_max", &with_params("l_min: 1.0, l_max: 1.0 / 0.0"), &["metropolis: `l_max` must be a finite number, got inf"]),
        Case::script("negative_kappa", "let e = helfrich(#{ kappa: -1.0 });\n", &["helfrich: `kappa` must be ≥ 0, got -1"]),
        Case::script("l_max_below_l_min", &with_params("l_min: 1.0, l_max: 0.9"), &["l_max must be finite and larger than l_min = 1, got 0.9"]),
        Case::script("l_max_equal_l_min", &with_params("l_min: 1.0, l_max: 1.0"), &["l_max must be finite and larger than l_min = 1, got 1"]),
        Case::script("zero_step", &with_params("l_min: 1.0, l_max: 1.6, step: 0.0"), &["metropolis: `step` must be > 0, got 0"]),
        Case::script("negative_step", &with_params("l_min: 1.0, l_max: 1.6, step: -0.1"), &["metropolis: `step` must be > 0, got -0.1"]),
        Case::script("negative_kT", &with_params("l_min: 1.0, l_max: 1.6, kT: -1.0"), &["metropolis: `kT` must be ≥ 0, got -1"]),
        Case::script("negative_kT_later", &format!("{mc}mc.kT = -2.0;\n"), &["case.rhai:3:", "kT must be a finite number ≥ 0, got -2"]),
        // An integer literal used to find no setter ("No writable property").
        Case::script("zero_step_later_int", &format!("{mc}mc.step = 0;\n"), &["case.rhai:3:", "step must be a positive finite number, got 0"]),
        Case::script("nan_c0", "let m = icosphere(1, 3.0);\nm.set_c0(0, 0.0 / 0.0);\n", &["set_c0: c0 must be a finite number"]),
        Case::script("min_valence_too_small", &with_params("l_min: 1.0, l_max: 1.6, min_valence: 2"), &["min_valence must be ≥ 3, got 2"]),
        Case::script("unknown_flip_mode", &with_params("l_min: 1.0, l_max: 1.6, flip_mode: \"random\""), &["unknown flip mode \"random\""]),
        // ---- scripts: impossible meshes and nodes ----
        Case::script("icosphere_negative_radius", "let m = icosphere(2, -3.0);\n", &["icosphere radius must be a positive finite number, got -3"]),
        Case::script("icosphere_too_fine", "let m = icosphere(201, 3.0);\n", &["n_triang = 201 is too large (at most 200, i.e. 404,012 nodes)"]),
        Case::script(
            "custom_energy_params_typo",
            "fn e(node, mesh, params) { params.kapa * node.area }\nlet m = icosphere(1, icosphere_radius(1, 1.1));\nlet en = custom_energy(Fn(\"e\"), #{ kappa: 1.0 });\n",
            &["case.rhai:3:", "custom_energy: energy function `e`", "line 1: `params.kapa`", "no key `kapa`", "valid keys: kappa"],
        ),
        Case::script("icosphere_negative_level", "let m = icosphere(-1, 3.0);\n", &["icosphere: n_triang must be ≥ 0, got -1"]),
        Case::script("planar_patch_2x2", "let m = planar_patch(2, 2, 1.0);\n", &["planar patch needs at least 3 × 3 nodes, got 2 × 2"]),
        Case::script("periodic_patch_odd_ny", "let m = periodic_patch(6, 5, 1.0);\n", &["periodic patch needs nx ≥ 4 and an even ny ≥ 4, got 6 × 5"]),
        // Used to overflow `nx * ny` (a panic) or abort on a failed allocation.
        Case::script("planar_patch_huge", "let m = planar_patch(3000000000, 3000000000, 1.0);\n", &["planar patch of 3000000000 × 3000000000 nodes is too large"]),
        Case::script("periodic_patch_huge", "let m = periodic_patch(100000, 100000, 1.0);\n", &["periodic patch of 100000 × 100000 nodes is too large"]),
        Case::script("node_out_of_range", "let m = icosphere(1, 3.0);\nprint(m.node(99999));\n", &["case.rhai:2:", "node 99999 does not exist (the mesh has 42 nodes: 0..41)"]),
        Case::script("set_c0_out_of_range", "let m = icosphere(1, 3.0);\nm.set_c0(99999, 0.1);\n", &["node 99999 does not exist"]),
        Case::script("set_c0_negative_node", "let m = icosphere(1, 3.0);\nm.set_c0(-1, 0.1);\n", &["node -1 does not exist"]),
        Case::script("move_node_out_of_range", &format!("{mc}mc.move_node(99999);\n"), &["node 99999 does not exist (the mesh has 42 nodes)"]),
        Case::script(
            "trap_node_out_of_range",
            "let m = icosphere(1, 3.0);\nlet e = trap(m, #{ nodes: [1, 999], k: 1.0 });\n",
            &["trap: `nodes`: node 999 does not exist (the mesh has 42 nodes)"],
        ),
        // ---- scripts: energies ----
        Case::script(
            "energy_returns_string",
            &with_energy("fn e(node, mesh, p) { \"hello\" }", "helfrich(#{ kappa: 1.0 }) + custom_energy(Fn(\"e\"), #{})"),
            &["case.rhai:4:", "energy function `e` must return a number, returned string"],
        ),
        Case::script(
            "energy_throws",
            &with_energy("fn e(node, mesh, p) { throw \"boom\" }", "helfrich(#{ kappa: 1.0 }) + custom_energy(Fn(\"e\"), #{})"),
            &["in energy function `e`", "boom"],
        ),
        Case::script(
            "energy_missing_function",
            &with_energy("", "custom_energy(Fn(\"nope\"), #{})"),
            &["Function not found: nope"],
        ),
        Case::script(
            "two_script_energies",
            "fn e(node, mesh, p) { 0.0 }\nfn f(node, mesh, p) { 0.0 }\nlet x = custom_energy(Fn(\"e\"), #{}) + node_energy(Fn(\"f\"), #{});\n",
            &["case.rhai:3:", "an energy can hold only one script-written term"],
        ),
        Case::script(
            "same_native_term_twice",
            "let x = helfrich(#{ kappa: 1.0 }) + helfrich(#{ kappa: 2.0 });\n",
            &["case.rhai:1:", "already has a bending (helfrich) term"],
        ),
        // Reaching the script's mesh from inside an energy function used to
        // panic ("RefCell already mutably borrowed").
        Case::script(
            "energy_reads_script_mesh",
            &with_energy("fn e(node, mesh, p) { p.m.area }", "helfrich(#{ kappa: 1.0 }) + custom_energy(Fn(\"e\"), #{ m: m })"),
            &["the mesh is in use by a running updater", "through its `mesh` argument"],
        ),
        Case::script(
            "energy_changes_script_mesh",
            "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
             let e = custom_energy(|node, mesh, p| { m.set_c0(0, 1.0); 0.0 }, #{});\n\
             let mc = metropolis(m, helfrich(#{ kappa: 1.0 }) + e, #{ l_min: 1.0, l_max: 1.6 });\nmc.sweep();\n",
            &["the mesh is in use by a running updater"],
        ),
        Case::script(
            "energy_uses_its_updater",
            "let m = icosphere(1, icosphere_radius(1, 1.1));\nlet mc = ();\n\
             let e = custom_energy(|node, mesh, p| { mc.energy }, #{});\n\
             mc = metropolis(m, helfrich(#{ kappa: 1.0 }) + e, #{ l_min: 1.0, l_max: 1.6 });\nlet h = mc;\nh.sweep();\n",
            &["the updater is running"],
        ),
        // A failing run with periodic checkpoints writes none: an error is not an interrupt.
        Case::script(
            "energy_throws_with_checkpoints",
            &with_energy("fn e(node, mesh, p) { throw \"boom\" }", "custom_energy(Fn(\"e\"), #{})"),
            &["boom"],
        )
        .args(&["--checkpoint-every", "1"]),
        // ---- scripts: overlapping start ----
        Case::script(
            "overlapping_start",
            "let m = load_egg(\"{in}/overlap.json\");\nm.validate();\n\
             let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 });\n",
            &["case.rhai:3:", "metropolis: nodes 0 and ", "are not bonded but only 0.000000 apart", "closer than l_min = 1", "hard_core: false"],
        )
        .input(
            "overlap.json",
            egg_with(|e| {
                let j = non_neighbour_of_0(e).to_string();
                e[&j]["pos"] = e["0"]["pos"].clone();
            }),
        ),
        // ---- scripts: outputs ----
        Case::script(
            "save_onto_a_directory",
            "let m = icosphere(1, 3.0);\nsave_egg(m, \"sub/x.json\");\nsave_egg(m, \"sub\");\n",
            &["case.rhai:3:", "cannot write", "sub"],
        )
        .leaves(&["sub/x.json"]),
        // ---- scripts: property typos name the user's kind of value and its properties ----
        Case::script("mesh_property_typo", "let m = icosphere(1, 3.0);\nprint(m.nodez);\n", &["case.rhai:2:", "a mesh has no property `nodez` (did you mean `nodes`?); its properties are: area, boundary,"]),
        Case::script("node_property_typo", "let m = icosphere(1, 3.0);\nlet n = m.node(0);\nprint(n.positon);\n", &["case.rhai:3:", "a node has no property `positon`; its properties are: ", "neighbours", "pos,"]),
        Case::script("updater_property_typo", "let m = icosphere(1, 3.0);\nlet mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 });\nprint(mc.sweepz);\n", &["case.rhai:3:", "an updater has no property `sweepz` (did you mean `sweeps`?); its properties are: ", "move_acceptance"]),
        Case::script("energy_property_typo", "let e = helfrich(#{ kappa: 1.0 });\nprint(e.kappa);\n", &["case.rhai:2:", "an energy has no property `kappa`"]),
        Case::script("custom_energy_mesh_typo", &with_energy("fn e(node, mesh, p) { mesh.nodez * 0.0 }", "helfrich(#{ kappa: 1.0 }) + custom_energy(Fn(\"e\"), #{})"), &["a mesh has no property `nodez` (did you mean `nodes`?)"]),
        Case::script("updater_setter_typo", "let m = icosphere(1, 3.0);\nlet mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 });\nmc.kt = 0.5;\n", &["case.rhai:3:", "an updater has no property `kt` that a script can set (did you mean `kT`?); the ones it can set are: kT, step"]),
        Case::script("mesh_setter", "let m = icosphere(1, 3.0);\nm.nodes = 3;\n", &["case.rhai:2:", "a mesh has no property `nodes` that a script can set (no property of a mesh can be set)"]),
        Case::script("save_to_an_empty_name", "let m = icosphere(1, 3.0);\nsave_egg(m, \"\");\n", &["case.rhai:2:", "save_egg: the file name is empty"]),
        Case::script(
            "error_after_a_save",
            "let m = icosphere(1, 3.0);\nsave_egg(m, \"before.json\");\nm.set_c0(42, 0.0);\nsave_egg(m, \"after.json\");\n",
            &["case.rhai:3:", "node 42 does not exist"],
        )
        .leaves(&["before.json"]),
        Case::script("plot_empty_trace", &format!("{mc}plot_trace(mc, \"t.svg\");\n"), &["plot_trace: the trace is empty"]),
        // ---- egg files ----
        Case::script("egg_missing_file", "let m = load_egg(\"{in}/none.json\");\n", &["cannot read", "none.json"]),
        Case::load("egg_truncated", "e.json", {
            let t = bytes(&egg());
            t[..t.len() / 2].to_vec()
        }, "load_egg", &["e.json", "truncated egg", "the file looks truncated"]),
        Case::load("egg_empty", "e.json", Vec::new(), "load_egg", &["truncated egg"]),
        Case::load("egg_not_json", "e.json", b"{ \"0\": { pos: [1, 2, 3] } }".to_vec(), "load_egg", &["JSON syntax error"]),
        Case::load("egg_top_level_array", "e.json", b"[1, 2]".to_vec(), "load_egg", &["the top level must be a JSON object keyed by node id"]),
        Case::load("egg_wrong_type", "e.json", egg_with(|e| e["3"]["pos"] = json!("abc")), "load_egg", &["node 3, field `pos`", "expected an array of 3 numbers, found the string \"abc\""]),
        Case::load("egg_quoted_number", "e.json", egg_with(|e| e["3"]["pos"][1] = json!("1.5")), "load_egg", &["node 3, field `pos`", "found the string \"1.5\"", "numbers must not be quoted"]),
        Case::load("egg_null_number", "e.json", egg_with(|e| e["3"]["area"] = Value::Null), "load_egg", &["node 3, field `area`", "found null"]),
        Case::load("egg_float_id", "e.json", egg_with(|e| ring(e, "3")[0] = json!(1.5)), "load_egg", &["node 3, field `nn_ids`", "expected an integer node id, found the number 1.5"]),
        Case::load("egg_id_out_of_range", "e.json", egg_with(|e| ring(e, "3").push(json!(99))), "load_egg", &["neighbour 99 is out of range: the egg has 42 nodes (ids 0..41)"]),
        Case::load("egg_unknown_field", "e.json", egg_with(|e| e["3"]["colour"] = json!(1)), "load_egg", &["node 3, field `colour`", "unknown field", "valid fields are pos, nn_ids"]),
        Case::load("egg_missing_field", "e.json", egg_with(|e| {
            e["3"].as_object_mut().unwrap().remove("pos");
        }), "load_egg", &["node 3, field `pos`", "missing required field"]),
        Case::load("egg_ids_not_contiguous", "e.json", egg_with(|e| {
            let o = e.as_object_mut().unwrap();
            let n3 = o.remove("3").unwrap();
            o.insert("50".into(), n3);
        }), "load_egg", &["node 3 is missing", "node 50"]),
        Case::load("egg_asymmetric_ring", "e.json", egg_with(|e| {
            ring(e, "3").pop();
        }), "load_egg", &["lists node 3 as a neighbour, but node 3 does not list node"]),
        Case::load("egg_broken_ring_order", "e.json", egg_with(|e| ring(e, "5").swap(0, 1)), "load_egg", &["e.json: invalid mesh: node", "is not seen with the same orientation", "load_egg(path, #{ repair: true })", "flippy render --repair"]),
        // The cause, not the symptom ("node 11 lists node 6, but node 6 does not list node 11").
        Case::load("egg_valence_two", "e.json", egg_with(|e| {
            ring(e, "6").truncate(2);
        }), "load_egg", &["node 6, field `nn_ids`", "only 2 neighbours", "at least 3"]),
        // A finite but non-physical coordinate: its square overflows, so areas
        // and curvatures would be inf/NaN; refused naming the node and key.
        Case::load("egg_node_at_1e300", "e.json", egg_with(|e| e["3"]["pos"][2] = json!(1e300)), "load_egg", &["node 3, field `pos`", "z = 1e300 is beyond ±1e50"]),
        Case::script("set_position_at_1e300", "let m = icosphere(1, 3.0);\nm.set_position(0, [0.0, 0.0, 1e300]);\n", &["set_position: node 0:", "z = 1e300 is beyond ±1e50"]),
        Case::script("scale_beyond_range", "let m = icosphere(1, 3.0);\nm.scale(1e299);\n", &["scale: node 0:", "is beyond ±1e50"]),
        Case::script("translate_beyond_range", "let m = icosphere(1, 3.0);\nm.translate(-1e300, 0.0, 0.0);\n", &["translate: node 0:", "x = -1e300 is beyond ±1e50"]),
        // JSON has no NaN: the syntax error names the node and key it is in.
        Case::load("egg_nan_position", "e.json", String::from_utf8(egg_with(|e| e["3"]["pos"][0] = json!("@NAN@"))).unwrap().replace("\"@NAN@\"", "NaN").into_bytes(), "load_egg", &["node 3, field `pos`", "`NaN` is not valid JSON"]),
        // A repair that would have to guess is refused.
        Case::script(
            "egg_repair_pinched_vertex",
            "let m = load_egg(\"{in}/e.json\", #{ repair: true });\n",
            &["case.rhai:1:", "cannot repair", "more than one cycle"],
        )
        .input("e.json", pinched_vertex()),
        Case::script("egg_repair_option_typo", "let m = load_egg(\"{in}/e.json\", #{ repiar: true });\n", &["load_egg: unknown parameter `repiar`", "valid keys: repair"]).input("e.json", bytes(&egg())),
        Case::load("egg_inward", "e.json", egg_with(|e| {
            for node in e.as_object_mut().unwrap().values_mut() {
                node["nn_ids"].as_array_mut().unwrap().reverse();
            }
        }), "load_egg", &["the closed surface is oriented inward"]),
        Case::load(
            "egg_pinched_vertex",
            "e.json",
            pinched_vertex(),
            "load_egg",
            &["e.json: invalid mesh: node", "is not seen with the same orientation"],
        ),
        Case::load("egg_two_spheres", "e.json", two_tetrahedra(), "load_egg", &["Euler characteristic V − E + F = 4, expected 2"]),
        // ---- checkpoints (through --resume) ----
        Case::resume("ck_truncated", {
            let t = serde_json::to_vec(&checkpoint()).unwrap();
            t[..t.len() / 3].to_vec()
        }, &["ck.json", "truncated checkpoint"]),
        Case::resume("ck_not_json", b"checkpoint".to_vec(), &["ck.json", "corrupt checkpoint"]),
        Case::resume("ck_wrong_format", run_ck_with(|c| c["format"] = json!("flippy-egg")), &["ck.json", "not a flippy checkpoint (format `flippy-egg`)"]),
        Case::resume("ck_wrong_version", run_ck_with(|c| c["version"] = json!(99)), &["ck.json", "checkpoint version 99 is not supported"]),
        Case::resume("ck_missing_updater", ck_with(|c| {
            c.as_object_mut().unwrap().remove("updater");
        }), &["ck.json", "missing field `updater`"]),
        Case::resume("ck_edges_not_matching", ck_with(|c| c["updater"]["edges"][0] = json!([0, 1])), &["ck.json", "checkpoint edge list does not match the mesh's bonds"]),
        Case::resume("ck_edge_missing", ck_with(|c| {
            c["updater"]["edges"].as_array_mut().unwrap().pop();
        }), &["ck.json", "checkpoint edge list does not match"]),
        Case::resume("ck_c0_count", ck_with(|c| {
            c["c0"].as_array_mut().unwrap().pop();
        }), &["ck.json", "checkpoint has 41 c0 values for 42 nodes"]),
        Case::resume("ck_other_energy", ck_with(|c| c["energy"]["kappa"] = json!(2.0)), &["ck.json", "different energy than this script builds: energy.kappa: 2.0 in the checkpoint, 1.0 now"]),
        Case::resume("ck_other_energy_term", ck_with(|c| c["energy"]["tension"] = json!(0.5)), &["ck.json", "different energy than this script builds: energy.tension: 0.5 in the checkpoint, absent now"]),
        // The `resume(mesh, energy, path)` script function reads a single updater's checkpoint.
        Case::script("resume_fn_other_energy", "let m = icosphere(1, icosphere_radius(1, 1.1));\nlet mc = resume(m, helfrich(#{ kappa: 1.0 }), \"{in}/state.json\");\n", &["case.rhai:2:", "state.json: the checkpoint was written with a different energy than this script builds: kappa: 2.0 in the checkpoint, 1.0 now"]).input("state.json", state_with(|c| c["energy"]["kappa"] = json!(2.0))),
        Case::script("resume_fn_extra_term", "let m = icosphere(1, icosphere_radius(1, 1.1));\nlet mc = resume(m, helfrich(#{ kappa: 1.0 }) + tension(#{ sigma: 0.5 }), \"{in}/state.json\");\n", &["case.rhai:2:", "different energy than this script builds: tension: absent in the checkpoint, 0.5 now"]).input("state.json", state_with(|_| ())),
        Case::resume("ck_boundary_mismatch", ck_with(|c| c["boundary"] = json!("Frame")), &["ck.json", "checkpoint says the surface is Frame"]),
        Case::resume("ck_broken_egg", ck_with(|c| {
            c["egg"]["3"]["nn_ids"].as_array_mut().unwrap().pop();
        }), &["ck.json", "checkpoint egg: node", "but node 3 does not list node"]),
        Case::resume("ck_bad_params", ck_with(|c| c["updater"]["params"]["l_max"] = json!(0.5)), &["ck.json", "l_max must be finite and larger than l_min"]),
        // ---- OBJ / PLY ----
        Case::load("obj_quad", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n".to_vec(), "load_obj", &["m.obj: line 5: face has 4 vertices; only triangles are supported"]),
        Case::load("obj_index_out_of_range", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n".to_vec(), "load_obj", &["line 4: face vertex index 7 is out of range"]),
        Case::load("obj_index_zero", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n".to_vec(), "load_obj", &["line 4: face vertex index 0 is invalid: OBJ indices start at 1"]),
        Case::load(
            "obj_non_manifold_edge",
            "m.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 1 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n".to_vec(),
            "load_obj",
            &["not an oriented manifold", "non-manifold"],
        ),
        Case::load("ply_quad", "m.ply", format!("{PLY_HEADER}0 0 0\n1 0 0\n0 1 0\n1 1 0\n4 0 1 3 2\n").into_bytes(), "load_ply", &["m.ply: line 14: face 0 has 4 vertices"]),
        Case::load("ply_index_out_of_range", "m.ply", format!("{PLY_HEADER}0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 9\n").into_bytes(), "load_ply", &["face 0 refers to vertex 9, but there are only 4 vertices"]),
        // Used to fail on reading the file ("stream did not contain valid UTF-8").
        Case::load("ply_binary", "m.ply", binary_ply(), "load_ply", &["m.ply: 1 byte of unexpected data after the last element"]),
        // ---- command line ----
        Case::cli("unknown_flag", &["run", "{script}", "--frobnicate"], &["unexpected argument '--frobnicate'"]),
        Case::cli("set_without_equals", &["run", "{script}", "--set", "N", "--out", "{out}"], &["expected NAME=VALUE, got `N`"]),
        Case::cli("set_empty_name", &["run", "{script}", "--set", "=3", "--out", "{out}"], &["expected NAME=VALUE, got `=3`"]),
        Case::cli("set_undeclared", &["run", "{script}", "--set", "M=4", "--out", "{out}"], &["--set M: the script declares no top-level `const M`; its constants are: N"]),
        Case::cli("set_wrong_kind", &["run", "{script}", "--set", "N=abc", "--out", "{out}"], &["--set N=abc", "expected an integer, got `abc`"]),
        Case::cli("negative_seed", &["run", "{script}", "--seed", "-3", "--out", "{out}"], &["'-3'"]),
        Case::cli("missing_script", &["run", "{in}/nope.rhai", "--out", "{out}"], &["cannot read script", "nope.rhai"]),
        Case::cli("resume_missing_file", &["run", "{script}", "--resume", "{in}/nope.json", "--out", "{out}"], &["checkpoint", "nope.json does not exist"]),
        Case::cli("check_missing_path", &["check", "{in}/nope_dir", "--out", "{out}"], &["nope_dir does not exist"]),
        Case::cli("check_nothing_to_run", &["check", "{in}", "--out", "{out}"], &["no check scripts found", "holds no .rhai files"]).code(1),
        Case::cli("render_unknown_view", &["render", "{in}/e.json", "--view", "bogus", "--out", "{out}"], &["unknown view 'bogus'", "oblique", "-x", "1,0.5,0.2"]).input("e.json", bytes(&egg())),
        Case::cli("run_out_is_a_file", &["run", "{script}", "--out", "{in}/afile"], &["--out", "afile names a file, but --out must be a directory"]).input("afile", b"x".to_vec()),
        Case::cli("render_out_is_a_file", &["render", "{in}/e.json", "--out", "{in}/e.json"], &["is a file", "--out names the output directory"]).input("e.json", bytes(&egg())),
        Case::cli("render_broken_ring_order", &["render", "{in}/e.json", "--out", "{out}"], &["is not seen with the same orientation", "--repair"]).input("e.json", egg_with(|e| ring(e, "5").swap(0, 1))).code(SCRIPT_ERROR),
        Case::script("max_operations", "let x = 0;\nwhile true { x += 1; }\n", &["case.rhai:2:", "more than 1000 operations", "--max-operations 10000", "--max-operations 0"]).args(&["--max-operations", "1000"]),
        Case::cli("no_subcommand", &[], &["Usage: flippy <COMMAND>"]),
        Case::cli("unknown_bench", &["bench", "spherical"], &["invalid value 'spherical'"]),
    ]
}

/// Every file below `dir`, relative to it, with `/` separators.
fn files_below(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(
                    p.strip_prefix(dir)
                        .unwrap()
                        .to_string_lossy()
                        .replace('\\', "/"),
                );
            }
        }
    }
    out.sort();
    out
}

/// A fresh directory for one case, `flippy-bad-input-{pid}-{name}` directly
/// under the system's temporary directory. The cases run in parallel, so no
/// two of them share a directory that either removes: a shared parent that
/// the last finishing case removed could vanish between another case's
/// creating it and creating its own directory inside it (a flaky
/// `No such file or directory` in a full run).
fn case_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flippy-bad-input-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("in")).unwrap();
    d
}

/// Remove a passed case's directory, and nothing else.
fn finish_case(dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
}

/// Run one case; `Err` describes how it misbehaved.
fn run_case(c: &Case) -> Result<(), String> {
    let dir = case_dir(c.name);
    let (input, out, script) = (dir.join("in"), dir.join("out"), dir.join("case.rhai"));
    let subst = |s: &str| {
        s.replace("{in}", input.to_str().unwrap())
            .replace("{out}", out.to_str().unwrap())
            .replace("{script}", script.to_str().unwrap())
    };
    if let Some(s) = &c.script {
        std::fs::write(&script, subst(s)).unwrap();
    }
    for (name, bytes) in &c.inputs {
        std::fs::write(input.join(name), bytes).unwrap();
    }
    let output = Command::new(env!("CARGO_BIN_EXE_flippy"))
        .args(c.args.iter().map(|a| subst(a)))
        .current_dir(&dir)
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    let text = format!("{}{stderr}", String::from_utf8_lossy(&output.stdout));
    let mut problems = Vec::new();
    if stderr.contains("panicked") || output.status.code() == Some(101) {
        problems.push("panicked".to_string());
    }
    if output.status.code() != Some(c.code) {
        problems.push(format!(
            "exit code {:?}, expected {}",
            output.status.code(),
            c.code
        ));
    }
    for f in &c.expect {
        if !text.contains(f) {
            problems.push(format!("output lacks `{f}`"));
        }
    }
    let written = files_below(&out);
    let extra: Vec<&String> = written
        .iter()
        .filter(|f| !c.leaves.contains(&f.as_str()))
        .collect();
    if !extra.is_empty() {
        problems.push(format!("left files in the output directory: {extra:?}"));
    }
    let tmp: Vec<String> = files_below(&dir)
        .into_iter()
        .filter(|f| f.contains(".tmp."))
        .collect();
    if !tmp.is_empty() {
        problems.push(format!("left temporary files: {tmp:?}"));
    }
    if problems.is_empty() {
        finish_case(&dir);
        Ok(())
    } else {
        Err(format!(
            "{}: {}\n--- output ---\n{text}",
            c.name,
            problems.join("; ")
        ))
    }
}

/// Finishing a case removes its own directory and nothing above it, even
/// when it is the only case at that moment: the cases run on several
/// threads, and a parent removed by the last finishing case made a case that
/// was creating its directory inside it fail with "No such file or
/// directory". Another case's directory is untouched.
#[test]
fn a_finishing_case_leaves_the_others_alone() {
    let a = case_dir("isolation_a");
    finish_case(&a);
    assert!(!a.exists(), "the finished case's directory is removed");
    assert!(
        a.parent().unwrap().is_dir(),
        "the directory holding a case's directory outlives the case"
    );
    let (b, c) = (case_dir("isolation_b"), case_dir("isolation_c"));
    finish_case(&b);
    assert!(c.join("in").is_dir(), "the other case's directory stays");
    finish_case(&c);
}

#[test]
fn every_bad_input_fails_cleanly_with_its_message() {
    let cases = catalogue();
    assert!(cases.len() >= 30, "the catalogue has {} cases", cases.len());
    let mut names: Vec<&str> = cases.iter().map(|c| c.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(
        names.len(),
        cases.len(),
        "case names are unique (they name the directories)"
    );
    // The cases are independent processes: run them a few at a time.
    let threads = std::thread::available_parallelism()
        .map_or(4, |n| n.get())
        .min(8);
    let failures: Vec<String> = std::thread::scope(|s| {
        let chunks: Vec<_> = cases
            .chunks(cases.len().div_ceil(threads))
            .map(|chunk| {
                s.spawn(move || {
                    chunk
                        .iter()
                        .filter_map(|c| run_case(c).err())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        chunks.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert!(
        failures.is_empty(),
        "{} of {} cases misbehaved:\n\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n\n")
    );
}

/// Replay a script case through the library's script engine in this process,
/// with the run options its command line asks for; `None` for a case that is
/// about the command line itself.
fn run_case_in_process(c: &Case) -> Option<Result<(), String>> {
    let script = c.script.as_ref()?;
    if c.code != SCRIPT_ERROR || c.args.first().map(String::as_str) != Some("run") {
        return None;
    }
    let dir = case_dir(&format!("{}-in-process", c.name));
    let (input, out) = (dir.join("in"), dir.join("out"));
    let subst = |s: &str| s.replace("{in}", input.to_str().unwrap());
    for (name, bytes) in &c.inputs {
        std::fs::write(input.join(name), bytes).unwrap();
    }
    std::fs::create_dir_all(&out).unwrap();
    let mut opts = RunOptions {
        out_dir: out.clone(),
        quiet: true,
        ..RunOptions::default()
    };
    let mut args = c.args.iter().skip(2);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--quiet" => {}
            "--out" => {
                args.next();
            }
            "--resume" => opts.resume = Some(subst(args.next().unwrap()).into()),
            "--checkpoint-every" => opts.checkpoint_every = args.next().unwrap().parse().unwrap(),
            "--max-operations" => opts.max_operations = args.next().unwrap().parse().unwrap(),
            other => panic!("{}: cannot replay flag {other} in process", c.name),
        }
    }
    let host = ScriptHost::new(opts);
    let result = host.run_source("case.rhai", &subst(script), &mut rhai::Scope::new());
    let mut problems = Vec::new();
    let msg = match result {
        Ok(()) => {
            problems.push("the script ran without an error".to_string());
            String::new()
        }
        Err(m) => m,
    };
    for f in &c.expect {
        if !msg.contains(f) {
            problems.push(format!("error lacks `{f}`"));
        }
    }
    let extra: Vec<String> = files_below(&out)
        .into_iter()
        .filter(|f| !c.leaves.contains(&f.as_str()))
        .collect();
    if !extra.is_empty() {
        problems.push(format!("left files in the output directory: {extra:?}"));
    }
    Some(if problems.is_empty() {
        finish_case(&dir);
        Ok(())
    } else {
        Err(format!(
            "{}: {}\n--- error ---\n{msg}",
            c.name,
            problems.join("; ")
        ))
    })
}

/// The library's script engine, called directly (as an embedding program or
/// the REPL would), refuses every script case with the same message as the
/// binary and leaves the same output behind.
#[test]
fn every_script_case_fails_the_same_way_in_process() {
    let cases = catalogue();
    let results: Vec<Result<(), String>> = cases.iter().filter_map(run_case_in_process).collect();
    assert!(
        results.len() >= 60,
        "only {} cases were replayed in process",
        results.len()
    );
    let failures: Vec<String> = results.into_iter().filter_map(Result::err).collect();
    assert!(
        failures.is_empty(),
        "{} cases misbehaved in process:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

/// The valid originals the cases are derived from are accepted, so each bad
/// case fails because of its one defect.
#[test]
fn the_valid_originals_are_accepted() {
    let dir = case_dir("controls");
    let input = dir.join("in");
    std::fs::write(input.join("egg.json"), bytes(&egg())).unwrap();
    std::fs::write(
        input.join("ck.json"),
        serde_json::to_vec(&checkpoint()).unwrap(),
    )
    .unwrap();
    std::fs::write(
        input.join("m.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4\nf 1 4 3\n",
    )
    .unwrap();
    let two_faces = PLY_HEADER.replace("element face 1", "element face 2");
    std::fs::write(
        input.join("m.ply"),
        format!("{two_faces}0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 3\n3 0 3 2\n"),
    )
    .unwrap();
    // The overlapping egg runs when the hard core is off: the error is about beads.
    let mut overlap = egg();
    let j = non_neighbour_of_0(&overlap).to_string();
    overlap[&j]["pos"] = overlap["0"]["pos"].clone();
    std::fs::write(input.join("overlap.json"), bytes(&overlap)).unwrap();
    let script = format!(
        "let e = load_egg(\"{i}/egg.json\");\nlet o = load_obj(\"{i}/m.obj\");\nlet p = load_ply(\"{i}/m.ply\");\n\
         let v = load_egg(\"{i}/overlap.json\");\n\
         let mc = metropolis(v, helfrich(#{{ kappa: 1.0 }}), #{{ l_min: 1.0, l_max: 1.6, hard_core: false }});\nmc.sweep();\n\
         let ok = metropolis(e, helfrich(#{{ kappa: 1.0 }}), #{{ l_min: 1.0, l_max: 1.6 }});\nok.step = 1;\nok.sweep();\n",
        i = input.display()
    );
    let s = dir.join("controls.rhai");
    std::fs::write(&s, script).unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_flippy"))
            .args(args)
            .output()
            .unwrap()
    };
    let out = dir.join("out");
    let r = run(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let resume = dir.join("resume.rhai");
    std::fs::write(&resume, RESUME_SCRIPT).unwrap();
    let ck = input.join("ck.json");
    let r = run(&[
        "run",
        resume.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--resume",
        ck.to_str().unwrap(),
    ]);
    assert!(
        r.status.success(),
        "the unmodified checkpoint resumes: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The library entry points refuse the same inputs with `Err`, not a panic.
#[test]
fn library_readers_return_errors() {
    use flippy::io::{egg::parse_egg, obj::parse_obj, ply::parse_ply};
    let cases: Vec<(&str, String, &str)> = vec![
        ("egg", String::new(), "truncated egg"),
        ("egg", "{}".into(), "the egg has no nodes"),
        ("egg", "{\"0\": {\"pos\": [0, 0, 0], \"nn_ids\": [0, 1]}, \"1\": {\"pos\": [1, 0, 0], \"nn_ids\": [0]}}".into(), "lists itself"),
        ("egg", "{\"0\": {\"pos\": [0, 0, 1e999], \"nn_ids\": []}}".into(), "outside the range of a finite double"),
        ("checkpoint", "{}".into(), "missing field"),
        ("checkpoint", "{\"format\": 3}".into(), "corrupt checkpoint"),
        ("obj", "v 0 0\nf 1 1 1\n".into(), "line 1"),
        ("ply", "ply\nformat ascii 1.0\nend_header\n".into(), "vertex"),
    ];
    for (kind, text, fragment) in cases {
        let msg = match kind {
            "egg" => parse_egg(&text).err().map(|e| e.to_string()),
            "checkpoint" => Checkpoint::parse(&text).err().map(|e| e.to_string()),
            "obj" => parse_obj(&text).err().map(|e| e.to_string()),
            _ => parse_ply(&text).err().map(|e| e.to_string()),
        };
        let msg = msg.unwrap_or_else(|| panic!("{kind} {text:?} was accepted"));
        assert!(
            msg.contains(fragment),
            "{kind} {text:?}: `{msg}` lacks `{fragment}`"
        );
    }
}

/// A node moved absurdly far away gives at most an error, never a panic,
/// when an updater is made and run; a coordinate whose square overflows
/// (1e300) is refused where it is set, with exit 1, never run with exit 0.
#[test]
fn a_node_far_away_does_not_panic() {
    let dir = case_dir("far_node");
    for (k, p) in [
        "[0.0, 0.0, 1e300]",
        "[-1e300, 0.0, 0.0]",
        "[1e12, 1e12, 1e12]",
    ]
    .iter()
    .enumerate()
    {
        let s = dir.join(format!("far{k}.rhai"));
        let script = format!(
            "let m = icosphere(1, icosphere_radius(1, 1.1));\nm.set_position(0, {p});\n\
             let mc = metropolis(m, helfrich(#{{ kappa: 1.0 }}), #{{ l_min: 1.0, l_max: 1.6 }});\nmc.sweep();\n"
        );
        std::fs::write(&s, script).unwrap();
        let out = dir.join("out");
        let r = Command::new(env!("CARGO_BIN_EXE_flippy"))
            .args([
                "run",
                s.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--quiet",
            ])
            .env("RUST_BACKTRACE", "0")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(
            !stderr.contains("panicked") && matches!(r.status.code(), Some(0 | 1)),
            "node 0 at {p}: exit {:?}\n{stderr}",
            r.status.code()
        );
        if p.contains("1e300") {
            assert_eq!(r.status.code(), Some(1), "node 0 at {p} was accepted");
            assert!(
                stderr.contains("set_position: node 0:") && stderr.contains("is beyond ±1e50"),
                "node 0 at {p}: {stderr}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
