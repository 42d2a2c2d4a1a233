//! Ignored tests that print the figures quoted in the documentation.

use super::*;

/// Prints the table quoted in the documentation:
/// `cargo test --release -- --ignored --nocapture print_reference_table`.
#[test]
#[ignore]
fn print_reference_table() {
    for b in Branch::ALL {
        for v in [0.9, 0.8, 0.7, 0.65, 0.6, 0.5, 0.4, 0.3, 0.2] {
            let t = std::time::Instant::now();
            let spectral = axisymmetric_reference(v, b);
            let ts = t.elapsed();
            let t = std::time::Instant::now();
            let polygon = axisymmetric_reference_with(v, b, 400, Parametrization::Polygon);
            let tp = t.elapsed();
            match (spectral, polygon) {
                (Ok(a), Ok(p)) => eprintln!(
                    "{b:<11} v = {v:.2}: e = {:.9} ({ts:.2?}), polygon {:.9} ({tp:.2?})",
                    a.reduced_energy, p.reduced_energy
                ),
                (a, p) => eprintln!(
                    "{b:<11} v = {v:.2}: {}",
                    a.err()
                        .or(p.err())
                        .map(|e| e.to_string())
                        .unwrap_or_default()
                ),
            }
        }
    }
    let pairs = [
        (Branch::Prolate, Branch::Oblate, 0.62, 0.68),
        (Branch::Stomatocyte, Branch::Oblate, 0.56, 0.62),
    ];
    for (a, b, lo, hi) in pairs {
        eprintln!("{a}/{b} crossing: {:?}", branch_crossing(a, b, lo, hi, 48));
    }
}
