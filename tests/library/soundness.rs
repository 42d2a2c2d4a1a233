//! Values a script can keep past the moment they are valid. The `mesh`
//! argument of an energy function reads the updater's membrane in place;
//! a closure can store it in a captured variable and read it after the
//! membrane has been freed. That read must be a script error (before the
//! fix it read freed memory).

use crate::common;

use flippy::script::{RunOptions, ScriptHost};

fn run(name: &str, src: &str) -> Result<(), String> {
    let dir = common::scratch_dir("soundness", name);
    let host = ScriptHost::new(RunOptions {
        out_dir: dir.to_path_buf(),
        quiet: true,
        ..RunOptions::default()
    });
    host.run_source("case.rhai", src, &mut rhai::Scope::new())
}

/// A view kept by a closure, read after its mesh and updater are dropped.
#[test]
fn a_kept_energy_mesh_view_is_an_error_not_a_dangling_read() {
    let src = r#"
let kept = ();
{
    let m = icosphere(1, icosphere_radius(1, 1.1));
    let mc = metropolis(m, custom_energy(|node, mesh, p| { kept = mesh; 0.0 }, #{}),
                        #{ l_min: 1.0, l_max: 1.6 });
    mc.sweep();
}
let n = kept.nodes;
print(`read ${n} nodes through a view of a freed mesh`);
"#;
    let e = run("kept_view", src).expect_err("reading a kept view must fail");
    assert!(
        e.contains("valid only during that call") && e.contains("case.rhai:9:"),
        "{e}"
    );
}

/// The same view works during the call (the energy reads the mesh).
#[test]
fn the_energy_mesh_view_reads_the_mesh_during_the_call() {
    let src = r#"
let m = icosphere(1, icosphere_radius(1, 1.1));
let seen = [];
let mc = metropolis(m, custom_energy(|node, mesh, p| { seen.push(mesh.nodes); 0.0 }, #{}),
                    #{ l_min: 1.0, l_max: 1.6 });
mc.sweep();
if seen.len() == 0 || seen.some(|n| n != 42) { throw `saw ${seen}`; }
"#;
    run("view_in_call", src).unwrap();
}
