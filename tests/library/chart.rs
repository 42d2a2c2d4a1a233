//! `flippy chart accuracy`: a tiny chart writes its four files with the DESIGN.md §6
//! sphere figure, and the relaxed v = 0.6 vesicle at 2562 nodes meets the 2 % target.

use flippy::cli::chart::{accuracy_chart, AccuracyOptions, Case};
use flippy::energy::BendingScheme as Scheme;
use flippy::mc::RelaxOptions;

fn tmp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("flippy-chart-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn tiny_chart_writes_files_and_meyer_sphere_error_is_design_value() {
    let out = tmp_dir("tiny");
    let mut o = AccuracyOptions::quick(out.clone());
    o.levels = vec![3];
    o.timing_sweeps = 10;
    o.verbose = false;
    o.relax = RelaxOptions {
        anneal_kt: 0.1,
        anneal_sweeps: 20,
        block: 100,
        tolerance: 1e-5,
        max_sweeps: 200,
        ..o.relax
    };
    let rows = accuracy_chart(&o).unwrap();
    for f in [
        "accuracy.csv",
        "accuracy.md",
        "accuracy.svg",
        "accuracy.png",
    ] {
        let len = std::fs::metadata(out.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 100, "{f} missing or empty ({len} bytes)");
    }
    let csv = std::fs::read_to_string(out.join("accuracy.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + rows.len());
    assert_eq!(rows.len(), o.schemes.len() * Case::ALL.len());
    // The Meyer scheme is −1.9 % low on the 162-node icosphere: this code's
    // figure, which tests/library/cpp_eggs.rs finds on the C++ flippy's own 162-node
    // sphere too (`cpp_sphere_meyer_energy_is_1_9_percent_low`, after
    // reproducing its stored Meyer energies to 1e-9).
    let sphere = rows
        .iter()
        .find(|r| r.scheme == Scheme::Meyer && r.case == Case::Sphere)
        .unwrap();
    assert_eq!(sphere.nodes, 162);
    assert!(
        (sphere.error + 0.019).abs() < 0.002,
        "Meyer sphere error at 162 nodes: {:+.4}%",
        100.0 * sphere.error
    );
    for r in &rows {
        assert!(r.error.is_finite() && r.us_per_sweep > 0.0, "{r:?}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Acceptance (flippy issue 5): the default scheme's relaxed v = 0.6 vesicle at 2562 nodes
/// is within 2 % of the axisymmetric reference (measured: −0.61 %, with the quick chart's
/// 10000-sweep cap; 15–30 s in release).
#[test]
fn relaxed_vesicle_at_2562_nodes_is_within_2_percent_of_the_discocyte() {
    let out = tmp_dir("vesicle");
    let mut o = AccuracyOptions::quick(out.clone());
    o.levels = vec![15];
    o.schemes = vec![Scheme::Meyer];
    o.cases = vec![Case::Vesicle];
    o.timing_sweeps = 10;
    let rows = accuracy_chart(&o).unwrap();
    let r = &rows[0];
    let v = r.vesicle.as_ref().unwrap();
    println!(
        "2562 nodes: e = {:.5}, reference at v = {:.5}: {:.5}, error {:+.3}% (vs e(0.6) = 1.95568: {:+.3}%)",
        r.e,
        v.v,
        r.e_ref,
        100.0 * r.error,
        100.0 * v.error_at_target_v
    );
    assert!((v.v - 0.6).abs() < 1e-3, "reduced volume {}", v.v);
    assert!(r.error.abs() < 0.02, "error {:+.3}%", 100.0 * r.error);
    assert!(v.error_at_target_v.abs() < 0.02);
    let _ = std::fs::remove_dir_all(&out);
}
