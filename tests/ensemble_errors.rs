//! A seed ensemble's two error bars agree: the standard error of the grand
//! mean from the scatter of the members' means (across members) and from each
//! member's blocked error of its own correlated series (within members, as
//! `summary.csv` gives them). `scripts/seed_ensemble.rhai` on a 92-node
//! vesicle held at its sphere's volume (one shape branch, so every member
//! samples the same state), 24 members of 4000 samples 2 sweeps apart (real
//! `flippy ensemble` child process). Measured on two base seeds: r = 1.20 and
//! 1.20 for E, 1.18 and 1.38 for v (so the blocked errors may be some 20 %
//! small, within the test's bounds); unblocked errors give r = 3.0
//! for E and 4.3–4.7 for v. Deflated (DEFLATION = 0.8, 20000 sweeps to
//! equilibrate) the members' means scatter 2.4× their blocked errors: slow
//! shape changes that one member's series does not resolve. There the
//! across-member error is the one to quote.
//!
//! If every blocked error is right, r² = s²_across / mean(err²) is distributed
//! as χ²(M − 1)/(M − 1) (the means are independent, normal by the central limit
//! theorem); the test accepts r within that law's 3σ two-sided interval.
//! The samples are correlated enough that the plain standard error of a member's
//! series (no blocking) fails the same test, so it tells right errors from wrong.

mod common;

use common::{flippy, scratch_dir};
use std::path::Path;

/// Wilson–Hilferty: the quantile at `z` standard normal deviations of χ²(k)/k.
fn chi2_over_k(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    (1.0 - a + z * a.sqrt()).powi(3)
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn sample_var(x: &[f64]) -> f64 {
    let m = mean(x);
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() - 1) as f64
}

#[test]
fn across_member_error_agrees_with_the_blocked_errors_within_members() {
    let d = scratch_dir("ensemble_errors", "seeds");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/seed_ensemble.rhai");
    let members = 24;
    let o = flippy()
        .current_dir(&d)
        .arg("ensemble")
        .arg(&script)
        .args(["--seeds", &members.to_string(), "--out", "o", "--quiet"])
        .args(["--set", "N_TRIANG=2", "--set", "DEFLATION=1.0"])
        .args([
            "--set",
            "EQUIL=2000",
            "--set",
            "SAMPLES=4000",
            "--set",
            "EVERY=2",
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let summary = std::fs::read_to_string(d.join("o/summary.csv")).unwrap();
    let head: Vec<&str> = summary.lines().next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    for quantity in ["energy", "v"] {
        let (cm, ce, cn) = (
            col(&format!("{quantity}_mean")),
            col(&format!("{quantity}_err")),
            col(&format!("{quantity}_n")),
        );
        let rows: Vec<Vec<&str>> = summary
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect())
            .collect();
        assert_eq!(rows.len(), members);
        let means: Vec<f64> = rows.iter().map(|r| r[cm].parse().unwrap()).collect();
        let errs: Vec<f64> = rows.iter().map(|r| r[ce].parse().unwrap()).collect();
        assert!(rows.iter().all(|r| r[cn] == "4000"));
        let m = members as f64;
        let across = (sample_var(&means) / m).sqrt();
        let within = (errs.iter().map(|e| e * e).sum::<f64>() / m / m).sqrt();
        let r = across / within;
        let (lo, hi) = (
            chi2_over_k(m - 1.0, -3.0).sqrt(),
            chi2_over_k(m - 1.0, 3.0).sqrt(),
        );
        // The plain standard error of each member's series, as if its
        // samples were independent.
        let naive: Vec<f64> = rows
            .iter()
            .map(|r| {
                let report = d.join("o").join(r[0]).join("report.json");
                let j: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
                let xs: Vec<f64> = j[quantity]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                (sample_var(&xs) / xs.len() as f64).sqrt()
            })
            .collect();
        let within_naive = (naive.iter().map(|e| e * e).sum::<f64>() / m / m).sqrt();
        let r_naive = across / within_naive;
        eprintln!(
            "{quantity}: grand mean {:.6} ± {across:.3e} (across {members} members), ± {within:.3e} (blocked, within); r = {r:.3} in [{lo:.3}, {hi:.3}]; unblocked r = {r_naive:.3}",
            mean(&means)
        );
        assert!(
            (lo..=hi).contains(&r),
            "{quantity}: across-member error / blocked error = {r:.3}, outside [{lo:.3}, {hi:.3}]"
        );
        assert!(
            r_naive > hi,
            "{quantity}: the series are too weakly correlated for the test to tell blocked from unblocked errors (unblocked r = {r_naive:.3})"
        );
    }
}
