//! Script-level misuse that `tests/cli/bad_input.rs` does not cover, run in
//! process through the library's script engine: every case must fail with a
//! message that names the function and the parameter, node or value at fault
//! (not a Rhai type error, not a panic), with the script line it happened on.

use crate::common;

use flippy::script::{RunOptions, ScriptHost};

/// A 42-node icosphere whose shortest bond is 1.1.
const M: &str = "let m = icosphere(1, icosphere_radius(1, 1.1));\n";
/// `M` plus an updater on it.
const MC: &str = "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
                  let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 });\n";

fn out_dir(name: &str) -> common::Scratch {
    common::scratch_dir("script-errors", name)
}

/// Run `body` (after `prefix`) and return the error message, or `Err` if it ran.
fn error_of(name: &str, prefix: &str, body: &str) -> Result<String, String> {
    let dir = out_dir(name);
    let host = ScriptHost::new(RunOptions {
        out_dir: dir.to_path_buf(),
        quiet: true,
        ..RunOptions::default()
    });
    let src = format!("{prefix}{body}\n");
    let r = host.run_source("case.rhai", &src, &mut rhai::Scope::new());
    match r {
        Ok(()) => Err(format!("{name}: the script ran without an error:\n{src}")),
        Err(e) => Ok(e),
    }
}

/// (name, prefix, failing line, fragments the message must contain). The
/// failing line is the last one, so every message must also point at it.
type Case = (
    &'static str,
    &'static str,
    &'static str,
    &'static [&'static str],
);

fn check(cases: &[Case]) {
    let mut failures = Vec::new();
    for &(name, prefix, body, expect) in cases {
        let line = prefix.lines().count() + body.lines().count();
        match error_of(name, prefix, body) {
            Err(e) => failures.push(e),
            Ok(msg) => {
                let at = format!("case.rhai:{line}:");
                for f in expect.iter().copied().chain([at.as_str()]) {
                    if !msg.contains(f) {
                        failures.push(format!("{name}: `{msg}` lacks `{f}`"));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// The checked parameter maps (`convert::Params`) and value readers.
#[test]
fn parameter_maps_name_the_key_and_the_problem() {
    check(&[
        ("unknown_key_no_hint", "", "helfrich(#{ zzz: 1.0 })", &["helfrich: unknown parameter `zzz`; valid keys: kappa, scheme"]),
        ("missing_f64", "", "tension(#{})", &["tension: missing required parameter `sigma`"]),
        ("missing_positive", "", "area_constraint(#{ k: 1.0 })", &["area_constraint: missing required parameter `target`"]),
        ("zero_positive", "", "volume_constraint(#{ k: 1.0, target: 0 })", &["volume_constraint: `target` must be > 0, got 0"]),
        ("missing_non_negative", "", "helfrich(#{})", &["helfrich: missing required parameter `kappa`"]),
        ("negative_non_negative", "", "area_constraint(#{ k: -2.0, target: 1.0 })", &["area_constraint: `k` must be ≥ 0, got -2"]),
        ("string_for_number", "", "pressure(#{ dp: \"high\" })", &["pressure: `dp` must be a number, got string"]),
        ("negative_uint", M, "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, seed: -4 })", &["metropolis: `seed` must be ≥ 0, got -4"]),
        ("number_for_bool", M, "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, hard_core: 1 })", &["metropolis: `hard_core` must be true or false"]),
        ("number_for_string", "", "helfrich(#{ kappa: 1.0, scheme: 3 })", &["helfrich: `scheme` must be a string"]),
        ("unknown_scheme", "", "helfrich(#{ kappa: 1.0, scheme: \"voronoi\" })", &["helfrich: unknown bending scheme \"voronoi\"", "\"kantor_nelson\""]),
        ("unknown_move_shape", M, "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, move_shape: \"sphere\" })", &["metropolis: unknown move_shape \"sphere\"; valid: \"cube\", \"ball\""]),
        ("unknown_bond_rule", M, "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, bond_rule: \"along\" })", &["unknown bond rule \"along\""]),
        ("nodes_not_array", M, "trap(m, #{ nodes: 3, k: 1.0 })", &["trap: `nodes` must be an array of node ids"]),
        ("nodes_float", M, "trap(m, #{ nodes: [1, 2.5], k: 1.0 })", &["trap: `nodes` must contain integers"]),
        ("nodes_negative", M, "elastic_region(m, #{ nodes: [0, -1], k: 1.0 })", &["elastic_region: `nodes`: node -1 does not exist (the mesh has 42 nodes)"]),
        ("vec3_short", M, "force(m, #{ nodes: [0], f: [1.0, 2.0] })", &["force: `f` must be an array of 3 numbers"]),
        ("vec3_string_entry", M, "force(m, #{ nodes: [0], f: [1.0, \"up\", 2.0] })", &["force: `f` must be a number, got string"]),
        // Handles are named as scripts know them, not by their Rust paths.
        ("mesh_for_number", M, "icosphere(2, m)", &["icosphere: radius must be a number, got Mesh"]),
        ("mesh_for_integer", M, "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, seed: m })", &["metropolis: `seed` must be an integer, got Mesh"]),
        ("energy_for_bool", M, "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, hard_core: helfrich(#{ kappa: 1.0 }) })", &["`hard_core` must be true or false, got Energy"]),
        ("node_for_string", M, "helfrich(#{ kappa: 1.0, scheme: m.node(0) })", &["helfrich: `scheme` must be a string, got Node"]),
        ("mesh_in_node_list", M, "trap(m, #{ nodes: [0, m], k: 1.0 })", &["trap: `nodes` must contain integers, got Mesh"]),
        ("energy_returns_view", M, "let mc = metropolis(m, custom_energy(|node, mesh, p| mesh, #{}), #{ l_min: 1.0, l_max: 1.6 });\nmc.sweep()", &["must return a number, returned MeshView"]),
        ("vec3_not_array", M, "trap(m, #{ nodes: [0], k: 1.0, anchor: 5 })", &["trap: `anchor` must be an array of 3 numbers"]),
    ]);
}

/// Energy constructors: required parts and impossible combinations.
#[test]
fn energy_constructors_refuse_incomplete_terms() {
    check(&[
        ("trap_no_nodes", M, "trap(m, #{ k: 1.0 })", &["trap: missing required parameter `nodes`"]),
        ("force_no_nodes", M, "force(m, #{ f: [0.0, 0.0, 1.0] })", &["force: missing required parameter `nodes`"]),
        ("force_no_f", M, "force(m, #{ nodes: [1] })", &["force: missing required parameter `f`"]),
        ("elastic_no_nodes", M, "elastic_region(m, #{ k: 1.0 })", &["elastic_region: missing required parameter `nodes`"]),
        (
            "line_no_nodes",
            M,
            "line_tension(m, #{ tau: 1.0 })",
            &["line_tension: missing required parameter `nodes`"],
        ),
        (
            "line_negative_tau",
            M,
            "line_tension(m, #{ tau: -1.0, nodes: [0] })",
            &["line_tension: `tau` must be ≥ 0, got -1"],
        ),
        ("particle_no_center", "", "particle(#{ radius: 1.0, shell: 0.2 })", &["particle: missing required parameter `center`"]),
        ("particle_bad_axes", "", "particle(#{ center: [0, 0, 0], radius: 1.0, shell: 0.2, axes: \"xy\" })", &["particle: `axes` must be \"xyz\" or \"z\", got \"xy\""]),
        ("particle_no_shell", "", "particle(#{ center: [0, 0, 0], radius: 1.0 })", &["particle: missing required parameter `shell`"]),
        ("gravity_no_g", "", "gravity(#{})", &["gravity: missing required parameter `g`"]),
        ("wall_negative_k", "", "wall(#{ z: 0.0, k: -1.0 })", &["wall: `k` must be ≥ 0, got -1"]),
        ("two_traps", M, "trap(m, #{ nodes: [0], k: 1.0 }) + tension(#{ sigma: 1.0 }) + pressure(#{ dp: 0.1 }) + area_constraint(#{ k: 1.0, target: 10.0 }) + area_constraint(#{ k: 2.0, target: 10.0 })", &["already has a", "add it only once"]),
    ]);
}

/// Mesh functions: arguments that cannot describe a mesh or a node.
#[test]
fn mesh_functions_name_the_bad_argument() {
    check(&[
        (
            "radius_zero_l_min",
            "",
            "icosphere_radius(2, 0.0)",
            &["icosphere_radius: l_min must be > 0, got 0"],
        ),
        (
            "radius_negative_level",
            "",
            "icosphere_radius(-2, 1.0)",
            &["icosphere_radius: n_triang must be ≥ 0, got -2"],
        ),
        (
            "patch_negative_nx",
            "",
            "planar_patch(-3, 4, 1.0)",
            &["nx must be ≥ 0, got -3"],
        ),
        (
            "patch_string_spacing",
            "",
            "periodic_patch(4, 4, \"wide\")",
            &["periodic_patch: spacing must be a number, got string"],
        ),
        (
            "patch_zero_spacing",
            "",
            "planar_patch(4, 4, 0.0)",
            &["planar patch spacing must be positive and finite, got 0"],
        ),
        (
            "scale_axes_zero",
            M,
            "m.scale(1.0, 0.0, 1.0)",
            &["scale: factors must be > 0"],
        ),
        (
            "scale_axes_string",
            M,
            "m.scale(1.0, 1.0, \"z\")",
            &["scale: z must be a number, got string"],
        ),
        (
            "scale_negative",
            M,
            "m.scale(-2.0)",
            &["scale: factor must be > 0"],
        ),
        (
            "translate_nan",
            M,
            "m.translate(0.0, 0.0 / 0.0, 0.0)",
            &["translate: y must be a finite number, got NaN"],
        ),
        (
            "set_position_short",
            M,
            "m.set_position(3, [1.0, 2.0])",
            &["set_position: position must be an array of 3 numbers"],
        ),
        (
            "set_position_out_of_range",
            M,
            "m.set_position(42, [1.0, 2.0, 3.0])",
            &["node 42 does not exist (the mesh has 42 nodes: 0..41)"],
        ),
        (
            "set_c0_all_string",
            M,
            "m.set_c0_all(\"flat\")",
            &["set_c0_all: c0 must be a number, got string"],
        ),
        (
            "set_c0_where_string",
            M,
            "m.set_c0_where(|n| n.z > 0.0, \"x\")",
            &["set_c0_where: c0 must be a number, got string"],
        ),
        (
            "set_c0_fn_returns_string",
            M,
            "m.set_c0_fn(|n| \"curved\")",
            &["set_c0_fn: returned c0 must be a number, got string"],
        ),
        (
            "bending_unknown_scheme",
            M,
            "m.bending_energy(\"gauss\")",
            &["bending_energy: unknown bending scheme \"gauss\""],
        ),
        (
            "view_node_out_of_range",
            "",
            "let mm = icosphere(1, icosphere_radius(1, 1.1));\n\
          let e = custom_energy(|node, mesh, p| mesh.node(500).area, #{});\n\
          let mc = metropolis(mm, helfrich(#{ kappa: 1.0 }) + e, #{ l_min: 1.0, l_max: 1.6 });\n\
          print(mc.energy);",
            &[
                "in energy function `anon$",
                "node 500 does not exist (the mesh has 42 nodes: 0..41)",
            ],
        ),
    ]);
}

/// Analysis, assertion and vector helpers.
#[test]
fn analysis_and_helpers_refuse_unusable_data() {
    check(&[
        ("mean_empty", "", "mean([])", &["mean of an empty array"]),
        ("mean_string", "", "mean([1.0, \"two\"])", &["mean must be a number, got string"]),
        ("block_average_one_value", "", "block_average([1.0])", &["block_average needs at least 2 values"]),
        ("autocorrelation_string", "", "autocorrelation_time([1.0, ()])", &["autocorrelation_time must be a number, got ()"]),
        ("equilibration_string", "", "equilibration_index([true])", &["equilibration_index must be a number, got bool"]),
        ("modes_l_max_small", M, "vesicle_modes(m, 1)", &["vesicle_modes: l_max must be 2..=40, got 1"]),
        ("modes_planar", "", "vesicle_modes(planar_patch(5, 5, 1.0), 4)", &["vesicle_modes: needs a closed (vesicle) mesh"]),
        ("milner_safran_range", "", "milner_safran_fit([0.0, 0.0, 1.0, 0.5], 1.0, 3, 3)", &["milner_safran_fit: the l range must satisfy 2 <= l_lo < l_hi, got 3..3"]),
        ("milner_safran_string", "", "milner_safran_fit([0.0, \"x\"], 1.0, 2, 5)", &["milner_safran_fit: means must be a number, got string"]),
        ("milner_safran_no_nodes", "", "milner_safran_fit([0.0, 0.0, 1.0, 0.5], #{ l_hi: 3 })", &["milner_safran_fit: the lattice wavenumber needs `nodes: mesh.nodes`"]),
        ("milner_safran_unresolved", "", "milner_safran_fit([0.0, 0.0, 1.0, 0.5], #{ l_hi: 30, nodes: 162 })", &["milner_safran_fit: l_hi = 30 is finer than the mesh resolves", "lower l_hi"]),
        ("milner_safran_no_l_hi", "", "milner_safran_fit([0.0, 0.0, 1.0, 0.5], #{ nodes: 642 })", &["milner_safran_fit: `l_hi` is required"]),
        ("milner_safran_key", "", "milner_safran_fit([0.0, 0.0, 1.0, 0.5], #{ l_hi: 3, nodes: 642, kt: 1.0 })", &["milner_safran_fit", "kt"]),
        ("milner_safran_wavenumber", "", "milner_safran_fit([0.0, 0.0, 1.0, 0.5], #{ l_hi: 3, nodes: 642, wavenumber: \"lat\" })", &["`wavenumber` must be \"lattice\" or \"continuum\", got \"lat\""]),
        ("trace_column_unknown", MC, "mc.run(2, 1);\ntrace_column(mc, \"pressure\")", &["trace_column: unknown column `pressure`; valid: sweep, energy"]),
        ("spheroid_zero_axis", "", "spheroid_bending_energy(1.0, 0)", &["spheroid_bending_energy: semi-axes must be > 0"]),
        ("spheroid_string_axis", "", "spheroid_bending_energy(\"a\", 1.0)", &["spheroid_bending_energy: a must be a number, got string"]),
        ("axisymmetric_bad_branch", "", "axisymmetric_reference(0.9, \"discocyte\")", &["axisymmetric_reference: unknown vesicle branch 'discocyte' (valid: prolate, oblate, stomatocyte)"]),
        ("axisymmetric_bad_v", "", "axisymmetric_reference(1.5, \"prolate\")", &["axisymmetric_reference:", "1.5"]),
        ("assert_plain", "", "assert(1 > 2)", &["assertion failed"]),
        ("assert_message", "", "assert(1 > 2, \"one exceeds two\")", &["assertion failed: one exceeds two"]),
        ("assert_near_plain", "", "assert_near(1.0, 1.5, 0.1)", &["assertion failed: |1e0 − 1.5e0| = 5e-1 > tolerance 1e-1"]),
        ("assert_near_message", "", "assert_near(2, 3, 0, \"area\")", &["assertion failed: area: |2e0 − 3e0| = 1e0 > tolerance 0e0"]),
        ("assert_near_string", "", "assert_near(1.0, \"b\", 0.1)", &["assert_near: b must be a number, got string"]),
        ("dot_short", "", "dot([1.0, 2.0], [1.0, 2.0, 3.0])", &["dot: a must be an array of 3 numbers"]),
        ("cross_string", "", "cross([1.0, 2.0, 3.0], [1.0, \"y\", 3.0])", &["cross: b must be a number, got string"]),
        ("norm_long", "", "norm([1.0, 2.0, 3.0, 4.0])", &["norm must be an array of 3 numbers"]),
    ]);
}

/// Updater functions: impossible arguments and terms that are not there.
#[test]
fn updater_functions_refuse_impossible_requests() {
    check(&[
        (
            "run_negative_total",
            MC,
            "mc.run(-5, 1)",
            &["run: total (-5) and every (1) must be ≥ 0"],
        ),
        (
            "run_negative_every",
            MC,
            "mc.run(5, -1, |u| 0)",
            &["run: total (5) and every (-1) must be ≥ 0"],
        ),
        (
            "flip_node_negative",
            MC,
            "mc.flip_node(-3)",
            &["node -3 does not exist"],
        ),
        ("flip_edge_not_bonded", MC, "mc.flip_edge(0, 41)", &["flip_edge", "nodes 0 and 41 are not bonded"]),
        ("elastic_bad_k", M, "elastic_region(m, #{ nodes: [0, 1], k: -1.0 })", &["elastic_region", "-1"]),
        ("kappa_negative_total", M, "metropolis(m, helfrich(#{ kappa: 1.0 }) + helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 })", &["helfrich"]),
        ("valence_window", M, "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, min_valence: 6, max_valence: 5 })", &["max_valence (5) must be larger than min_valence (6)"]),
        ("l_min_zero", M, "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 0.0, l_max: 1.6 })", &["l_min"]),
        // Above 2000 nodes the overlap is found through the cell list.
        ("big_mesh_overlap", "let m = icosphere(15, icosphere_radius(15, 1.0));\nlet p = m.node(2000).pos;\nm.set_position(0, [0.99 * p[0], 0.99 * p[1], 0.99 * p[2]]);\n", "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 })", &["metropolis: nodes 0 and 2000 are not bonded but only", "closer than l_min = 1"]),
        (
            "flip_edge_negative",
            MC,
            "mc.flip_edge(0, -1)",
            &["node ids must be ≥ 0"],
        ),
        (
            "move_node_negative",
            MC,
            "mc.move_node(-1)",
            &["node -1 does not exist"],
        ),
        (
            "kT_int_negative",
            MC,
            "mc.kT = -1",
            &["kT must be a finite number ≥ 0, got -1"],
        ),
        (
            "step_float_negative",
            MC,
            "mc.step = -0.5",
            &["step must be a positive finite number, got -0.5"],
        ),
        (
            "shift_without_trap",
            MC,
            "mc.shift_traps([0.0, 0.0, 1.0])",
            &["shift_traps: the updater's energy has no trap"],
        ),
        (
            "shift_short",
            MC,
            "mc.shift_traps([0.0, 1.0])",
            &["shift_traps: the shift must be an array of 3 numbers"],
        ),
        (
            "particle_index",
            MC,
            "mc.wrapped_fraction(0)",
            &["particle 0 does not exist (the scene has 0 particles)"],
        ),
        (
            "adhered_area_index",
            MC,
            "mc.adhered_area(-1)",
            &["particle -1 does not exist (the scene has 0 particles)"],
        ),
        (
            "resume_missing",
            M,
            "resume(m, helfrich(#{ kappa: 1.0 }), \"nowhere/ck.json\")",
            &["nowhere/ck.json"],
        ),
        (
            "checkpoint_onto_directory",
            MC,
            "mc.checkpoint(\".\")",
            &["cannot write"],
        ),
        (
            "checkpoint_to_an_empty_name",
            MC,
            "mc.checkpoint(\"\")",
            &["checkpoint: the file name is empty"],
        ),
    ]);
}

/// File functions: unreadable inputs and tables that do not fit together.
#[test]
fn file_functions_name_the_file_row_or_series() {
    check(&[
        ("load_obj_missing", "", "load_obj(\"/nonexistent/m.obj\")", &["cannot read /nonexistent/m.obj"]),
        ("load_ply_missing", "", "load_ply(\"/nonexistent/m.ply\")", &["cannot read /nonexistent/m.ply"]),
        ("csv_header_number", "", "save_csv(\"t.csv\", [\"a\", 2], [])", &["save_csv: column names must be strings"]),
        ("csv_header_twice", "", "save_csv(\"t.csv\", [\"a\", \"a\"], [])", &["save_csv: column `a` appears twice"]),
        ("csv_header_empty", "", "save_csv(\"t.csv\", [], [])", &["save_csv: a trace needs at least one column"]),
        ("csv_row_not_array", "", "save_csv(\"t.csv\", [\"a\"], [[1.0], 2.0])", &["save_csv: row 1 must be an array"]),
        ("csv_row_string", "", "save_csv(\"t.csv\", [\"a\", \"b\"], [[1.0, \"x\"]])", &["save_csv: row 0 must be a number, got string"]),
        ("csv_row_length", "", "save_csv(\"t.csv\", [\"a\", \"b\"], [[1.0, 2.0], [3.0]])", &["save_csv: row 1:"]),
        ("series_no_x", "", "plot_series(\"p.svg\", #{ series: #{ e: [1.0] } })", &["plot_series: `x` must be an array of numbers"]),
        ("series_x_string", "", "plot_series(\"p.svg\", #{ x: [1.0, \"b\"], series: #{ e: [1.0, 2.0] } })", &["plot_series: x[1] must be a number, got string"]),
        ("series_not_map", "", "plot_series(\"p.svg\", #{ x: [1.0], series: [1.0] })", &["plot_series: `series` must be a map of name: [numbers]"]),
        ("series_entry_not_array", "", "plot_series(\"p.svg\", #{ x: [1.0], series: #{ e: 1.0 } })", &["plot_series: series `e` must be an array of numbers"]),
        ("series_entry_string", "", "plot_series(\"p.svg\", #{ x: [1.0], series: #{ e: [\"q\"] } })", &["plot_series: series `e`[0] must be a number, got string"]),
        ("series_length", "", "plot_series(\"p.svg\", #{ x: [1.0, 2.0, 3.0], series: #{ e: [1.0, 2.0] } })", &["plot_series: series `e` has 2 values but x has 3"]),
        ("series_layout", "", "plot_series(\"p.svg\", #{ x: [1.0], series: #{ e: [1.0] }, layout: \"overlay\" })", &["plot_series: `layout` must be \"panels\" or \"shared\", got \"overlay\""]),
        ("series_empty", "", "plot_series(\"p.svg\", #{ x: [1.0, 2.0], series: #{} })", &["plot_series: no series to plot"]),
        ("series_unknown_key", "", "plot_series(\"p.svg\", #{ x: [1.0], y: [2.0] })", &["plot_series: unknown parameter `y`"]),
        ("render_values_not_array", M, "render_png(m, \"m.png\", #{ values: 3.0 })", &["render_png: `values` must be an array of numbers"]),
        ("render_values_length", M, "render_png(m, \"m.png\", #{ values: [1.0, 2.0] })", &["render_png: `values` has 2 entries but the mesh has 42 nodes"]),
        ("render_values_string", M, "let v = []; for i in 0..42 { v.push(\"h\"); }\nrender_png(m, \"m.png\", #{ values: v })", &["render_png: `values` must be a number, got string"]),
        ("render_particles_not_updater", M, "render_png(m, \"m.png\", #{ particles: m })", &["render_png: `particles` must be an updater (its particles are drawn), got Mesh"]),
        ("render_unknown_view", M, "render_png(m, \"m.png\", #{ view: \"behind\" })", &["render_png: unknown view 'behind'", "(or \"side\", \"top\")"]),
        ("render_title_number", M, "render_png(m, \"m.png\", #{ title: 3 })", &["render_png: `title` must be a string"]),
        ("render_color_string", M, "render_png(m, \"m.png\", #{ color: \"yes\" })", &["render_png: `color` must be true or false"]),
        ("cross_section_normal", M, "cross_section(m, \"c.svg\", #{ normal: [0.0, 1.0] })", &["cross_section: `normal` must be an array of 3 numbers"]),
        ("cross_section_zero_normal", M, "cross_section(m, \"c.svg\", #{ normal: [0, 0, 0] })", &["plane normal [0.0, 0.0, 0.0] has no usable length"]),
        ("cross_section_offset", M, "cross_section(m, \"c.svg\", #{ offset: \"mid\" })", &["cross_section: `offset` must be a number, got string"]),
    ]);
}

/// Frame tension (box moves) and the height spectrum: a mesh without a box
/// is refused by name, bad values name the key.
#[test]
fn box_moves_and_height_spectra_name_what_is_wrong() {
    const P: &str = "let p = periodic_patch(6, 6, 1.3);\n";
    check(&[
        ("tau_on_sphere", M, "metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, frame_tension: 0.0 })", &["frame_tension: box moves need a periodic patch"]),
        ("tau_string", P, "metropolis(p, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.7, frame_tension: \"zero\" })", &["metropolis: `frame_tension` must be a number, got string"]),
        ("box_step_large", P, "metropolis(p, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.7, frame_tension: 0.0, box_step: 2.0 })", &["box_step must be a number in (0, 1)"]),
        ("box_move_without_tau", P, "let mc = metropolis(p, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.7 });\nmc.box_move()", &["box move: set frame_tension"]),
        ("box_of_sphere", MC, "mc.box", &["mc.box: only a periodic patch has a box"]),
        ("spectrum_unknown_key", "", "height_spectrum(#{ nmax: 3 })", &["height_spectrum: unknown parameter `nmax`", "n_max"]),
        ("spectrum_bad_n_max", "", "height_spectrum(#{ n_max: 0 })", &["height_spectrum: n_max must be 1..=64, got 0"]),
        ("spectrum_bad_bin", "", "height_spectrum(#{ bin_width: -0.1 })", &["height_spectrum: `bin_width`"]),
        ("spectrum_of_sphere", M, "let s = height_spectrum();\ns.add(m)", &["height_spectrum.add: needs a periodic patch"]),
        ("spectrum_fit_early", P, "let s = height_spectrum();\ns.add(p);\ns.fit(#{ q_max: 1.0 })", &["height_spectrum.fit: needs at least 2 snapshots, has 1"]),
        ("spectrum_fit_no_q_max", P, "let s = height_spectrum();\ns.add(p);\ns.add(p);\ns.fit(#{})", &["height_spectrum.fit: missing required parameter `q_max`"]),
        ("spectrum_fit_bad_wavenumber", P, "let s = height_spectrum();\ns.add(p);\ns.add(p);\ns.fit(#{ q_max: 1.0, wavenumber: \"grid\" })", &["height_spectrum.fit: `wavenumber` must be \"lattice\" or \"continuum\", got \"grid\""]),
    ]);
}
