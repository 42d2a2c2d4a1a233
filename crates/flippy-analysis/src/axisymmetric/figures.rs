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

/// Prints the ADE and bilayer-couple table quoted in docs/ade.md:
/// `cargo test --release -p flippy-analysis -- --ignored --nocapture print_ade_table`.
#[test]
#[ignore]
fn print_ade_table() {
    let da0s: Vec<f64> = std::env::var("ADE_DA0")
        .map(|s| s.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![1.0, 1.05, 1.1, 1.2, 1.3, 1.4, 1.5]);
    let alphas: Vec<f64> = std::env::var("ADE_ALPHA")
        .map(|s| s.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![1.0, 2.0, 4.0]);
    let poly = std::env::var("ADE_POLYGON").is_ok();
    let vs: Vec<f64> = std::env::var("ADE_V")
        .map(|s| s.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![0.9, 0.8]);
    let branches: Vec<AdeBranch> = [AdeBranch::Oblate, AdeBranch::Prolate, AdeBranch::Pear]
        .into_iter()
        .filter(|b| std::env::var("ADE_BRANCHES").map_or(true, |s| s.contains(b.name())))
        .collect();
    if let Ok(das) = std::env::var("ADE_BC") {
        for &v in &vs {
            for da in das.split(',').map(|x| x.trim().parse::<f64>().unwrap()) {
                for &b in &branches {
                    match ade_reference(v, b, AreaDifference::Couple { delta_a: da }) {
                        Ok(s) => {
                            eprintln!("BC v = {v} da = {da} {b:<8}: e = {:.9}", s.reduced_energy)
                        }
                        Err(e) => eprintln!("BC v = {v} da = {da} {b:<8}: {e}"),
                    }
                }
            }
        }
        return;
    }
    for v in vs {
        for b in [Branch::Prolate, Branch::Oblate] {
            let s = axisymmetric_reference(v, b).unwrap();
            eprintln!(
                "bending {b} v = {v}: e = {:.9} da = {:.9}",
                s.reduced_energy, s.delta_a
            );
        }
        for &alpha in &alphas {
            for &delta_a0 in &da0s {
                for &b in &branches {
                    let term = AreaDifference::Elastic { alpha, delta_a0 };
                    let t = std::time::Instant::now();
                    match ade_reference(v, b, term) {
                        Ok(s) => {
                            let p = if poly {
                                ade_reference_with(v, b, term, 400, Parametrization::Polygon)
                                    .map(|p| {
                                        format!(" polygon {:.9} {:.9}", p.reduced_energy, p.delta_a)
                                    })
                                    .unwrap_or_else(|e| format!(" polygon: {e}"))
                            } else {
                                String::new()
                            };
                            eprintln!(
                                "ADE v = {v} alpha = {alpha} da0 = {delta_a0} {b:<8}: e = {:.9} e_b = {:.9} da = {:.9} ({:.2?}){p}",
                                s.reduced_energy, s.bending_energy, s.delta_a, t.elapsed()
                            )
                        }
                        Err(e) => {
                            eprintln!("ADE v = {v} alpha = {alpha} da0 = {delta_a0} {b:<8}: {e}")
                        }
                    }
                }
            }
        }
    }
}
