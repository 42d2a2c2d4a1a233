//! The stability suite's tables: the verdict of a report, all reports as CSV,
//! and the markdown grid of verdicts with the measured figures below it.

use super::{CaseReport, CASES, SCHEMES};

/// The verdict of one report in a table cell: "ok" or its failures.
pub fn verdict(r: &CaseReport) -> String {
    let f = r.failures();
    let mut s = if f.is_empty() {
        "ok".to_string()
    } else {
        f.join("; ")
    };
    if !r.must_not_intersect && r.intersections > 0 {
        s.push_str(&format!(
            " (intersects: {} pairs, first at sweep {})",
            r.intersections,
            r.first_intersection.unwrap_or(0)
        ));
    }
    s
}

/// The reports as CSV, one row per (case, scheme).
pub fn csv(reports: &[CaseReport]) -> String {
    let mut s = String::from(
        "case,scheme,nodes,sweeps,checks,non_finite,spike,spike_start,spike_exact,min_node_area,intersections,\
         first_intersection,drift,caches_match,invalid,valence_min,valence_max,energy_error,obtuse_fraction,\
         move_acceptance,flip_acceptance,reduced_volume,seconds,passed,strict_move_rejections,strict_flip_rejections\n",
    );
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.6e}")).unwrap_or_default();
    for r in reports {
        s.push_str(&format!(
            "{},{},{},{},{},{},{:.6},{},{},{:.6e},{},{},{:.3e},{},\"{}\",{},{},{},{},{:.4},{:.4},{:.4},{:.2},{},{},{}\n",
            r.case,
            r.scheme,
            r.nodes,
            r.sweeps,
            r.checks,
            r.non_finite,
            r.spike,
            opt(r.spike_start.map(|x| x.0)),
            opt(r.spike_start.map(|x| x.1)),
            r.min_node_area,
            r.intersections,
            r.first_intersection.map(|x| x.to_string()).unwrap_or_default(),
            r.drift,
            r.caches_match,
            r.invalid.clone().unwrap_or_default().replace('"', "'"),
            r.valence.0,
            r.valence.1,
            opt(r.energy_error),
            opt(r.obtuse_fraction),
            r.acceptance.0,
            r.acceptance.1,
            r.reduced_volume,
            r.seconds,
            r.passed(),
            r.strict_rejections.0,
            r.strict_rejections.1
        ));
    }
    s
}

/// The reports as a markdown table: one row per case, one column per scheme
/// (the verdict), then the measured figures per (case, scheme).
pub fn markdown(reports: &[CaseReport]) -> String {
    let mut s = String::new();
    s.push_str("| case | condition |");
    for sc in SCHEMES {
        s.push_str(&format!(" {} |", sc.name()));
    }
    s.push_str("\n| --- | --- |");
    for _ in SCHEMES {
        s.push_str(" --- |");
    }
    s.push('\n');
    for &case in CASES {
        s.push_str(&format!("| {} | {} |", case.name(), case.description()));
        for sc in SCHEMES {
            let cell = reports
                .iter()
                .find(|r| r.case == case.name() && r.scheme == sc.name())
                .map(verdict)
                .unwrap_or_else(|| "—".into());
            s.push_str(&format!(" {cell} |"));
        }
        s.push('\n');
    }
    s.push_str(
        "\n| case | scheme | nodes | sweeps | max \\|K\\|·l_min (start; exact) | min node area | E/E_exact − 1 | \
         intersecting pairs (first sweep) | drift | valence | acc. move / flip | v | s |\n",
    );
    s.push_str("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for r in reports {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.3}{} | {:.3e} | {} | {}{} | {:.1e} | {}..{} | {:.2} / {:.3} | {:.3} | {:.1} |\n",
            r.case,
            r.scheme,
            r.nodes,
            r.sweeps,
            r.spike,
            r.spike_start
                .map(|(a, b)| format!(" ({a:.3}; {b:.3})"))
                .unwrap_or_default(),
            r.min_node_area,
            r.energy_error
                .map(|e| format!(
                    "{:+.2}% ({:.0}% obtuse)",
                    100.0 * e,
                    100.0 * r.obtuse_fraction.unwrap_or(0.0)
                ))
                .unwrap_or_else(|| "—".into()),
            r.intersections,
            r.first_intersection.map(|x| format!(" ({x})")).unwrap_or_default(),
            r.drift,
            r.valence.0,
            r.valence.1,
            r.acceptance.0,
            r.acceptance.1,
            r.reduced_volume,
            r.seconds
        ));
    }
    s
}
