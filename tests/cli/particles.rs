//! Particles and elastic regions in full runs: no node ever enters a core
//! (fixed or moving particle), a scene with both resumes from a checkpoint
//! bit-identically (particle centres and springs are in the checkpoint), and
//! bad parameters are clear errors.

use crate::common;
use flippy::energy::{Energy, Particle, ParticleAxes};
use flippy::geometry::Membrane;
use flippy::mc::{McParams, Updater};
use flippy::mesh::{icosphere, icosphere_radius_for_bond, Vec3};

use common::{resume_round_trip, run_quiet as run, scratch_dir, write_script, Scratch};

#[test]
fn no_node_enters_a_core_and_a_mobile_particle_keeps_contact() {
    let r = icosphere_radius_for_bond(5, 1.15);
    let mut m = Membrane::new(icosphere(5, r).unwrap());
    let reach = m
        .mesh()
        .positions()
        .iter()
        .map(|p| p.norm())
        .fold(0.0, f64::max);
    let a = 3.0;
    let energy = Energy {
        kappa: Some(10.0),
        particles: vec![
            Particle {
                center: [0.0, 0.0, reach + a + 0.2],
                radius: a,
                w: 4.0,
                shell: 0.5,
                step: 0.1,
                axes: ParticleAxes::Xyz,
            },
            // A fixed particle on the other side.
            Particle {
                center: [0.0, 0.0, -(reach + 2.2)],
                radius: 2.0,
                w: 0.0,
                shell: 0.3,
                step: 0.0,
                axes: ParticleAxes::Xyz,
            },
        ],
        ..Energy::default()
    };
    let params = McParams {
        l_min: 1.0,
        l_max: 1.6,
        seed: 2,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params).unwrap();
    for _ in 0..2000 {
        mc.sweep(&mut m).unwrap();
        for q in &mc.energy.particles {
            let c = Vec3::from(q.center);
            assert!(q.first_node_in_core(m.mesh(), &c).is_none());
        }
    }
    let s = mc.stats();
    assert!(s.particles.accepted > 100, "{:?}", s.particles);
    assert!(s.moves.wall > 0, "no move ever hit a core");
    // The sticky particle stays bound (w = 4 per unit area ≫ kT per node area).
    assert!(mc.energy.particles[0].adhered_area(&m) > 5.0);
    assert_eq!(mc.energy.particles[1].center, [0.0, 0.0, -(reach + 2.2)]);
}

#[test]
fn a_node_inside_a_core_at_the_start_is_an_error_naming_it() {
    let m = Membrane::new(icosphere(2, 3.0).unwrap());
    let energy = Energy {
        particles: vec![Particle {
            center: [0.0, 0.0, 3.0],
            radius: 1.0,
            w: 1.0,
            shell: 0.5,
            step: 0.0,
            axes: ParticleAxes::Xyz,
        }],
        ..Energy::default()
    };
    let e = Updater::new(&m, energy, McParams::default()).err().unwrap();
    assert!(
        e.contains("particle 0: node") && e.contains("inside its core"),
        "{e}"
    );
}

fn tmp(name: &str) -> Scratch {
    scratch_dir("particles", name)
}

const SCRIPT: &str = r#"
const SWEEPS = 300;
let R = icosphere_radius(4, 1.15);
let mesh = icosphere(4, R);
let cap = mesh.nodes_where(|n| n.z < -0.3 * R);
let e = helfrich(#{ kappa: 10.0 })
      + elastic_region(mesh, #{ k: 30.0, nodes: cap })
      + particle(#{ center: [0.0, 0.0, R + 2.7], radius: 2.5, w: 3.0, shell: 0.5, step: 0.1 });
let mc = metropolis(mesh, e, #{ l_min: 1.0, l_max: 1.6, seed: 3 });
let rows = [];
mc.run(SWEEPS, 50, |mc| rows.push([mc.sweeps, mc.wrapped_fraction(0), mc.spring_energy]));
save_egg(mesh, "final.json");
save_trace(mc, "trace.csv");
print(`${mc.particles[0].center} ${mc.adhered_area(0)}`);
"#;

#[test]
fn resume_with_a_mobile_particle_and_an_elastic_region_is_bit_identical() {
    let d = tmp("resume");
    let s = write_script(&d, "run.rhai", SCRIPT);
    let rt = resume_round_trip(&s, &d, &["final.json", "trace.csv"]);
    // Same final particle centre and adhered area, printed by both runs.
    assert_eq!(rt.first.stdout, rt.resumed.stdout);
    // The checkpoint carries the moved centre (it is not the start).
    let text = std::fs::read_to_string(&rt.checkpoint).unwrap();
    assert!(text.contains("\"particles\"") && text.contains("\"springs\""));
}

#[test]
fn bad_particle_and_region_parameters_are_clear_errors() {
    let d = tmp("bad");
    for (body, want) in [
        ("particle(#{ center: [0.0, 0.0, 9.0], radius: 1.0, shell: 0.5, wide: 1 })", "unknown parameter `wide`"),
        ("particle(#{ center: [0.0, 0.0, 9.0], radius: -1.0, shell: 0.5 })", "radius"),
        ("particle(#{ center: [0.0, 0.0, 9.0], radius: 1.0, shell: 0.5, axes: \"y\" })", "`axes` must be"),
        ("elastic_region(icosphere(2, 3.0), #{ k: 1.0, nodes: [0, 999] })", "node 999 does not exist"),
        ("helfrich(#{kappa: 1.0}) + elastic_region(icosphere(2, 3.0), #{ k: 1.0, nodes: [0] }) + elastic_region(icosphere(2, 3.0), #{ k: 1.0, nodes: [1] })", "only once"),
    ] {
        let s = d.join("bad.rhai");
        std::fs::write(&s, format!("let e = {body};\n")).unwrap();
        let r = run(&s, &d.join("out"), &[]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success() && err.contains(want), "{body}: {err}");
    }
}
