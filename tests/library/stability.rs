//! The stability suite's cases for the default (Meyer) scheme at the quick
//! size: no non-finite value, no spike beyond |K|·l_min = 10, no drift of the
//! kept sums beyond 1e-9 relative, node caches equal to a recompute, a valid
//! mesh, valences within the flip limits, and no self-intersection (found by
//! the independent triangle–triangle test) wherever the bond window is meant
//! to keep the membrane self-avoiding. The full-size runs are
//! `flippy chart stability` (docs/stability.md).

use flippy::analysis::stability::{run_case, Case, CaseReport, Size};
use flippy::energy::BendingScheme;

fn run(case: Case) -> CaseReport {
    let r = run_case(case, BendingScheme::Meyer, Size::Quick, 1).unwrap();
    println!(
        "{}: {} nodes, {} sweeps, spike {:.3}, min area {:.3e}, {} intersecting pairs, drift {:.1e}, valence {:?}, energy error {:?}",
        r.case, r.nodes, r.sweeps, r.spike, r.min_node_area, r.intersections, r.drift, r.valence, r.energy_error
    );
    r
}

fn assert_passes(case: Case) -> CaseReport {
    let r = run(case);
    assert!(r.passed(), "{}: {:?}", r.case, r.failures());
    r
}

#[test]
fn obtuse_jittered_sphere() {
    let r = assert_passes(Case::ObtuseJitter);
    assert!(r.min_node_area > 0.0);
    assert!(r.obtuse_fraction.unwrap() > 0.3, "{:?}", r.obtuse_fraction);
}

#[test]
fn obtuse_squashed_sphere() {
    let r = assert_passes(Case::ObtuseSquash);
    assert!(r.min_node_area > 0.0);
    // 28% of the triangles at 362 nodes, 30% at 642.
    assert!(r.obtuse_fraction.unwrap() > 0.25, "{:?}", r.obtuse_fraction);
}

/// κ = 0.25 kT at l_max = 1.7 l_min with strict self-avoidance (hard beads
/// alone let creases cross at this κ, see `floppy_vesicle_l_max_1_7_*`): no
/// NaN, spike, drift, broken mesh or self-intersection.
#[test]
fn high_kt_over_kappa() {
    let r = assert_passes(Case::HighKt);
    assert_eq!(r.intersections, 0);
}

#[test]
fn long_run_of_single_updates_does_not_drift() {
    let r = assert_passes(Case::LongRun);
    assert!(r.caches_match);
    assert!(r.drift < 1e-9);
    assert!(r.sweeps >= 500);
}

/// Flips with valence limits 4..8 never leave them (checked after every
/// flip sweep); κ = 0, so strict self-avoidance as for `high_kt_over_kappa`.
#[test]
fn flips_at_the_valence_limits() {
    let r = assert_passes(Case::ValenceLimit);
    assert!(r.valence.0 >= 4 && r.valence.1 <= 8, "{:?}", r.valence);
    // The limits are reached, so the check is not vacuous.
    assert_eq!(r.valence, (4, 8));
}

/// The lowest allowed minimum valence, 3: reached and never undercut.
#[test]
fn flips_down_to_valence_three() {
    let r = assert_passes(Case::ValenceThree);
    assert_eq!(r.valence.0, 3);
}

#[test]
fn stiff_vesicle_l_max_1_7_does_not_intersect() {
    let r = assert_passes(Case::StiffSqrt3);
    assert_eq!(r.intersections, 0);
}

#[test]
fn floppy_vesicle_l_max_1_4_does_not_intersect() {
    let r = assert_passes(Case::FloppySqrt2);
    assert_eq!(r.intersections, 0);
}

/// l_max = 2 l_min: every check but self-intersection must pass; the
/// intersections are the point of the case and are printed.
#[test]
fn l_max_2_may_intersect_but_nothing_else_breaks() {
    for case in [Case::StiffTwo, Case::FloppyTwo] {
        let r = assert_passes(case);
        println!("{}: {} intersecting pairs", r.case, r.intersections);
    }
    // On the floppy vesicle the membrane does pass through itself.
    assert!(run(Case::FloppyTwo).intersections > 0);
}

/// Strict self-avoidance closes the gap that hard beads leave at
/// l_max = 1.7 l_min: the floppy vesicle that crosses itself without it (see
/// `floppy_vesicle_l_max_1_7_hard_beads_only`) shows no intersection at any
/// check of the same run, by the whole-mesh test, and the strict check did
/// reject updates (so the case tests something).
#[test]
fn floppy_vesicle_l_max_1_7_strict_does_not_intersect() {
    let r = assert_passes(Case::FloppySqrt3Strict);
    assert_eq!(r.intersections, 0);
    assert!(r.checks >= 40, "{} checks", r.checks);
    let (moves, flips) = r.strict_rejections;
    println!("strict rejections: {moves} moves, {flips} flips");
    assert!(moves + flips > 0, "strict mode never rejected an update");
}

/// The finding behind strict mode, kept visible: hard beads alone with
/// l_max = 1.7 l_min (≤ √3) do not keep a floppy vesicle (κ = 0.5 kT,
/// deflated) self-avoiding. Within ~100–300 sweeps two bonds longer than
/// √2 l_min cross at a sharp crease (all four end nodes stay ≥ l_min apart,
/// so neither the bond window nor the hard core objects). Every other check
/// passes.
#[test]
fn floppy_vesicle_l_max_1_7_hard_beads_only() {
    let r = assert_passes(Case::FloppySqrt3);
    assert!(r.intersections > 0, "the known crossing did not happen");
    assert_eq!(r.strict_rejections, (0, 0));
}

/// The chart's tables: every (case, scheme) report in the CSV with the same
/// columns as its header, and the markdown verdict grid with a dash for the
/// cases that were not run; case names round-trip through `case_by_name`.
#[test]
fn reports_tabulate_every_case_and_scheme() {
    use flippy::analysis::stability::{
        case_by_name, csv, markdown, run_all, verdict, CASES, SCHEMES,
    };
    for &c in CASES {
        assert_eq!(case_by_name(c.name()).unwrap().name(), c.name());
    }
    let e = case_by_name("wobbly").unwrap_err();
    assert!(
        e.starts_with("unknown stability case \"wobbly\"; valid: "),
        "{e}"
    );
    assert!(CASES.iter().all(|c| e.contains(c.name())), "{e}");

    let mut seen = Vec::new();
    let reports = run_all(&[Case::ObtuseJitter], Size::Quick, 1, |r| {
        seen.push(format!("{}/{}", r.case, r.scheme))
    })
    .unwrap();
    let names: Vec<String> = SCHEMES
        .iter()
        .map(|s| format!("obtuse_jitter/{}", s.name()))
        .collect();
    assert_eq!(seen, names, "progress is called once per report, in order");
    assert_eq!(reports.len(), SCHEMES.len());

    let table = csv(&reports);
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 1 + reports.len());
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[0], "case");
    let passed = header
        .iter()
        .position(|&h| h == "passed")
        .expect("a `passed` column");
    for (line, r) in lines[1..].iter().zip(&reports) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{line}");
        assert_eq!((cells[0], cells[1]), (r.case.as_str(), r.scheme.as_str()));
        assert_eq!(cells[2], r.nodes.to_string());
        assert_eq!(cells[passed], r.passed().to_string());
    }

    let md = markdown(&reports);
    for &c in CASES {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {} | {} |", c.name(), c.description())))
            .unwrap_or_else(|| panic!("no row for {}", c.name()));
        let cells: Vec<&str> = row.trim_matches('|').split(" | ").map(str::trim).collect();
        assert_eq!(cells.len(), 2 + SCHEMES.len(), "{row}");
        for (k, cell) in cells[2..].iter().enumerate() {
            if c == Case::ObtuseJitter {
                assert_eq!(*cell, verdict(&reports[k]).trim(), "{row}");
            } else {
                assert_eq!(*cell, "—", "{row}");
            }
        }
    }
    let detail_rows = md
        .lines()
        .filter(|l| l.starts_with("| obtuse_jitter | "))
        .count();
    assert_eq!(
        detail_rows,
        1 + reports.len(),
        "one grid row and one figure row per scheme"
    );
}
