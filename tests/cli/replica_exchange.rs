//! Replica exchange through the script function `replica_exchange`, with the
//! `flippy` binary as a child process: the one-node double well of
//! tests/exchange.rs over a temperature ladder and over a ladder of barrier
//! heights, each rung against its quadrature, MBAR reweighting to
//! temperatures between the rungs against the quadrature; the 162-node
//! vesicle's ⟨E⟩ and Var E at each rung against independent plain runs;
//! byte-identical outputs on 1 and 2 threads; a resumed ladder (from a
//! periodic checkpoint, and after SIGINT) byte-identical to the
//! uninterrupted one; and the refusals (kT = 0, state-changing ladder keys).

use crate::common;

use common::{blocked_mean, run_command, run_quiet, scratch_dir, write_script, Scratch};
use flippy::analysis::reweight::Mbar;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

fn tmp(name: &str) -> Scratch {
    scratch_dir("rex", name)
}

const A: f64 = 0.5;
const TILT: f64 = 1.0;

fn u_z(h: f64, z: f64) -> f64 {
    let q = (z / A) * (z / A) - 1.0;
    h * q * q + TILT * z / A
}

/// P(z > 0) = ∫₀ e^{−U/kT} / ∫ e^{−U/kT} by Simpson's rule on [−1.2, 1.2]
/// (beyond, the weight is below e^{−20}).
fn exact_upper(kt: f64, h: f64) -> f64 {
    let n = 24_000;
    let (lo, hi) = (-1.2, 1.2);
    let dz = (hi - lo) / n as f64;
    let (mut up, mut all) = (0.0, 0.0);
    for k in 0..=n {
        let z: f64 = lo + k as f64 * dz;
        let w = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let f = w * (-u_z(h, z) / kt).exp();
        all += f;
        if z > 0.0 {
            up += f;
        } else if z == 0.0 {
            up += 0.5 * f;
        }
    }
    up / all
}

/// The double-well script: the interior node of a 3 × 3 framed patch in
/// U = H((z/a)² − 1)² + s z/a + k_xy/2 (x² + y²), a = 0.5, s = 1, started in
/// the upper (disfavoured) well; `ladder` and `opts` are Rhai map bodies.
fn well_script(h: f64, k_xy: f64, ladder: &str, opts: &str, rounds: u64, tail: &str) -> String {
    format!(
        r#"
const ROUNDS = {rounds};
let mesh = planar_patch(3, 3, 1.0);
let c = mesh.nodes_where(|n| !n.frame)[0];
let x0 = mesh.node(c).pos;
mesh.set_position(c, [x0[0], x0[1], x0[2] + 0.5]);
fn well(node, mesh, p) {{
    if node.id != p.c {{ return 0.0; }}
    let dz = node.z - p.z0;
    let q = (dz / p.a) * (dz / p.a) - 1.0;
    let dx = node.x - p.x0;
    let dy = node.y - p.y0;
    p.H * q * q + p.tilt * dz / p.a + 0.5 * p.kxy * (dx * dx + dy * dy)
}}
let e = node_energy(Fn("well"), #{{ c: c, x0: x0[0], y0: x0[1], z0: x0[2], a: 0.5, H: {h:?}, tilt: 1.0, kxy: {k_xy:?} }});
let mc = metropolis(mesh, e, #{{ l_min: 0.3, l_max: 1.7, step: 0.1, seed: 11 }});
if !mc.lowered {{ throw "the well did not lower"; }}
let z0 = x0[2];
let rex = replica_exchange(mc, #{{ ladder: #{{ {ladder} }}, flips: false, observe: |m| #{{ up: if m.node(c).z > z0 {{ 1.0 }} else {{ 0.0 }} }}, {opts} }});
rex.run(ROUNDS / 20);
let warm = rex.rounds;
rex.run(ROUNDS);
rex.write("rex");
{tail}
"#
    )
}

/// One column of a CSV file written by `rex.write`.
fn column(path: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = head
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no column {name} in {}", path.display()));
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

/// Mean and standard error from blocks of `len` samples.
fn blocked(x: &[f64], len: usize) -> (f64, f64, usize) {
    let means: Vec<f64> = x
        .chunks_exact(len)
        .map(|b| b.iter().sum::<f64>() / len as f64)
        .collect();
    let nb = means.len();
    let m = means.iter().sum::<f64>() / nb as f64;
    let var = means.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (nb - 1) as f64;
    (m, (var / nb as f64).sqrt(), nb)
}

fn run_ok(script: &Path, out: &Path, extra: &[&str]) -> String {
    let o = run_quiet(script, out, extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Every rung's P(z > 0) from its samples (after the warm-up rounds), in
/// blocks of four mean round trips, against the quadrature; the blocks'
/// error must have reached its plateau (blocks four times longer give no
/// larger error beyond the estimate's noise).
fn check_rungs(out: &Path, kts: &[f64], hs: &[f64], warm_rounds: usize) -> Vec<Vec<f64>> {
    let trips = column(&out.join("rex/round_trips.csv"), "rounds");
    assert!(trips.len() >= 100, "only {} round trips", trips.len());
    let trip = trips.iter().sum::<f64>() / trips.len() as f64;
    let len = (4.0 * trip).ceil() as usize;
    let mut ups = Vec::new();
    for r in 0..kts.len() {
        let up = column(&out.join(format!("rex/rung_{r}.csv")), "up");
        let up = up[warm_rounds..].to_vec();
        let exact = exact_upper(kts[r], hs[r]);
        let (m, se, nb) = blocked(&up, len);
        let (_, se4, nb4) = blocked(&up, 4 * len);
        let noise4 = se4 / (2.0 * (nb4 - 1) as f64).sqrt();
        let z = (m - exact) / se;
        println!(
            "rung {r}: kT {} H {}: P(z>0) = {m:.4} ± {se:.4} ({nb} blocks of {len}; {se4:.4} ± {noise4:.4} in blocks 4× longer), exact {exact:.4}, {z:+.2} σ",
            kts[r], hs[r]
        );
        assert!(nb >= 80, "{nb} blocks");
        assert!(
            se4 < se + 3.0 * noise4,
            "rung {r}: the error grows with the block length ({se} → {se4} ± {noise4})"
        );
        assert!(z.abs() < 3.0, "rung {r}: {m} ± {se}, exact {exact}");
        assert!(se < 0.03, "rung {r}: error {se} too large to test anything");
        ups.push(up);
    }
    ups
}

const KTS: [f64; 7] = [1.0, 1.6, 2.5, 4.0, 6.3, 10.0, 16.0];
const H_COLD: f64 = 26.0;

/// The temperature ladder of tests/exchange.rs, through the script: every
/// rung's well population within 3 blocked standard errors of the
/// quadrature; and `rex.reweight(kT)` (MBAR over all rungs' samples) at two
/// temperatures between the rungs against the quadrature, its error from
/// MBAR on 20 consecutive stretches of the run. The script's reweighted
/// value must equal MBAR of the written samples (the same numbers).
#[test]
fn temperature_ladder_through_the_script_matches_quadrature() {
    let d = tmp("t-ladder");
    let kts: Vec<String> = KTS.iter().map(|k| format!("{k:?}")).collect();
    let src = well_script(
        H_COLD,
        1600.0,
        &format!("kT: [{}]", kts.join(", ")),
        "exchange_every: 10, threads: 2",
        40_000,
        "let a = rex.reweight(2.0); let b = rex.reweight(3.2);\n\
         print(`warm ${warm}`);\n\
         print(`reweighted ${a.up} ${b.up} ${a.effective_samples} ${b.effective_samples}`);",
    );
    let s = write_script(&d, "t.rhai", &src);
    let out = d.join("o");
    let stdout = run_ok(&s, &out, &[]);
    let warm: usize = stdout
        .lines()
        .find_map(|l| l.strip_prefix("warm "))
        .unwrap()
        .parse()
        .unwrap();
    let ups = check_rungs(&out, &KTS, &[H_COLD; 7], warm);
    // Reweighting: the script's MBAR used every sample (warm-up included).
    let line: Vec<f64> = stdout
        .lines()
        .find_map(|l| l.strip_prefix("reweighted "))
        .unwrap()
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    let energies: Vec<Vec<f64>> = (0..KTS.len())
        .map(|r| column(&out.join(format!("rex/rung_{r}.csv")), "energy"))
        .collect();
    let betas: Vec<f64> = KTS.iter().map(|t| 1.0 / t).collect();
    let all_up: Vec<Vec<f64>> = (0..KTS.len())
        .map(|r| column(&out.join(format!("rex/rung_{r}.csv")), "up"))
        .collect();
    let m = Mbar::new(&energies, &betas).unwrap();
    for (k, kt) in [2.0, 3.2].into_iter().enumerate() {
        let mine = m.expectation(1.0 / kt, &all_up).unwrap();
        assert!(
            (mine - line[k]).abs() < 1e-9,
            "kT {kt}: the script reweighted to {}, MBAR of its samples gives {mine}",
            line[k]
        );
        assert!(
            line[2 + k] > 1000.0,
            "kT {kt}: {} effective samples",
            line[2 + k]
        );
    }
    // The error: MBAR on each of 20 consecutive stretches (after warm-up).
    let energies: Vec<Vec<f64>> = energies.iter().map(|e| e[warm..].to_vec()).collect();
    let n = ups[0].len() / 20;
    for kt in [2.0, 3.2] {
        let parts: Vec<f64> = (0..20)
            .map(|b| {
                let e: Vec<Vec<f64>> = energies
                    .iter()
                    .map(|x| x[b * n..(b + 1) * n].to_vec())
                    .collect();
                let u: Vec<Vec<f64>> = ups.iter().map(|x| x[b * n..(b + 1) * n].to_vec()).collect();
                Mbar::new(&e, &betas)
                    .unwrap()
                    .expectation(1.0 / kt, &u)
                    .unwrap()
            })
            .collect();
        let mean = parts.iter().sum::<f64>() / 20.0;
        let se = (parts.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / 19.0 / 20.0).sqrt();
        let exact = exact_upper(kt, H_COLD);
        println!("reweighted to kT {kt}: P(z>0) = {mean:.4} ± {se:.4}, exact {exact:.4}");
        assert!(
            (mean - exact).abs() < 3.0 * se,
            "kT {kt}: {mean} ± {se}, exact {exact}"
        );
        assert!(se < 0.02, "kT {kt}: error {se}");
    }
}

/// A Hamiltonian ladder over the script energy's own parameter (the barrier
/// height H, `ladder: #{ params: #{ H: [...] } }`) at kT = 1: every rung
/// against its quadrature.
#[test]
fn hamiltonian_ladder_over_a_script_parameter_matches_quadrature() {
    let d = tmp("h-ladder");
    let hs = [H_COLD, 10.0, 4.0, 1.6, 0.6];
    let src = well_script(
        H_COLD,
        400.0,
        "params: #{ H: [26.0, 10.0, 4.0, 1.6, 0.6] }",
        "exchange_every: 100, threads: 2",
        12_000,
        "print(`warm ${warm}`);",
    );
    let s = write_script(&d, "h.rhai", &src);
    let out = d.join("o");
    let stdout = run_ok(&s, &out, &[]);
    let warm: usize = stdout
        .lines()
        .find_map(|l| l.strip_prefix("warm "))
        .unwrap()
        .parse()
        .unwrap();
    check_rungs(&out, &[1.0; 5], &hs, warm);
    // A Hamiltonian ladder cannot be reweighted to a temperature.
    let bad = write_script(
        &d,
        "bad.rhai",
        &well_script(
            H_COLD,
            400.0,
            "params: #{ H: [26.0, 10.0] }",
            "exchange_every: 10",
            20,
            "rex.reweight(1.0);",
        ),
    );
    let o = run_quiet(&bad, &d.join("bad"), &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("needs a temperature ladder"), "{err}");
}

/// The 162-node vesicle (bending only, κ = 10) on a ladder close enough for
/// its ~500 degrees of freedom (ΔkT/kT ≈ 6 %). It is first equilibrated at
/// kT = 1 (EQUIL sweeps); the ladder and the plain runs start from copies of
/// that state and warm up WARM rounds. Why no area or volume constraint:
/// with soft ones (k_A = 100, k_V = 30) E kept 15 % of its variance
/// correlated over 2000 sweeps (a slow volume–area mode), the halves of a
/// 80 000-sweep plain run differed by 7 kT, and 20 000-sweep runs disagreed
/// by 3–4 "blocked σ" in both directions: the blocks were shorter than the
/// correlation. Bending alone decorrelates within 200 sweeps.
fn vesicle(ladder_kts: &str, opts: &str, rounds: u64, plain: bool) -> String {
    format!(
        r#"
const ROUNDS = {rounds};
const EQUIL = {equil};
const WARM = 100;
const EVERY = 10;
let mesh = icosphere(4, icosphere_radius(4, 1.0));
let e = helfrich(#{{ kappa: 10.0 }});
let mc = metropolis(mesh, e, #{{ l_min: 1.0, l_max: 1.7, step: 0.15, seed: 21 }});
mc.sweep(EQUIL);
let kts = [{ladder_kts}];
let rex = replica_exchange(mc, #{{ ladder: #{{ kT: kts }}, exchange_every: EVERY, {opts} }});
rex.run(WARM);
rex.run(ROUNDS);
rex.write("rex");
if {plain} {{
    for k in 0..kts.len() {{
        let p = metropolis(mesh.copy(), e, #{{ l_min: 1.0, l_max: 1.7, step: 0.15, seed: 100 + k, kT: kts[k] }});
        p.sweep(WARM * EVERY);
        let es = [];
        for i in 0..ROUNDS {{ p.sweep(EVERY); es.push(p.energy); }}
        save_csv(`plain_${{k}}.csv`, ["energy"], es.map(|x| [x]));
    }}
}}
"#,
        equil = if plain { 6000 } else { 100 }
    )
}

/// ⟨E⟩ and Var E (the blocked mean of (E − Ē)²), each with its blocked error.
fn moments(x: &[f64]) -> (f64, f64, f64, f64) {
    let (m, se) = blocked_mean(x);
    let sq: Vec<f64> = x.iter().map(|v| (v - m) * (v - m)).collect();
    let (v, sv) = blocked_mean(&sq);
    (m, se, v, sv)
}

/// Each rung of a temperature ladder on the 162-node vesicle samples the
/// same ⟨E⟩ and Var E as an independent plain run at its kT, within 3.5
/// combined blocked standard errors. Samples every 10 sweeps, 2000 per rung
/// after the warm-up (about 15 s of CPU).
#[test]
fn vesicle_rungs_agree_with_plain_runs() {
    let d = tmp("vesicle");
    let kts = [1.0, 1.06, 1.12];
    let s = write_script(
        &d,
        "v.rhai",
        &vesicle("1.0, 1.06, 1.12", "threads: 2", 2000, true),
    );
    let out = d.join("o");
    run_ok(&s, &out, &[]);
    for (r, kt) in kts.iter().enumerate() {
        let a = column(&out.join(format!("rex/rung_{r}.csv")), "energy");
        let a = &a[100..];
        let b = column(&out.join(format!("plain_{r}.csv")), "energy");
        let (ma, sa, va, sva) = moments(a);
        let (mb, sb, vb, svb) = moments(&b);
        let zm = (ma - mb) / (sa * sa + sb * sb).sqrt();
        let zv = (va - vb) / (sva * sva + svb * svb).sqrt();
        println!(
            "kT {kt}: ⟨E⟩ {ma:.3} ± {sa:.3} (ladder) vs {mb:.3} ± {sb:.3} (plain), {zm:+.2} σ; Var E {va:.2} ± {sva:.2} vs {vb:.2} ± {svb:.2}, {zv:+.2} σ"
        );
        assert!(zm.abs() < 3.5, "kT {kt}: ⟨E⟩ {ma} ± {sa} vs {mb} ± {sb}");
        assert!(
            zv.abs() < 3.5,
            "kT {kt}: Var E {va} ± {sva} vs {vb} ± {svb}"
        );
        // Errors small enough to mean something: 1 % of ⟨E⟩, 25 % of Var E.
        assert!(
            sa < 0.01 * ma.abs() && sva < 0.25 * va,
            "kT {kt}: errors {sa}, {sva}"
        );
    }
}

/// The long version (`cargo test --release --test cli replica_exchange:: --
/// --ignored`, a few minutes): the whole energy distribution of every rung
/// against the plain run's, χ² over 12 bins with each bin's error blocked
/// (the bins' indicator series are correlated), χ²/bins < 2; writes
/// `target/rex_vesicle_histograms.svg` (both histograms per rung).
#[test]
#[ignore]
fn vesicle_rung_distributions_agree_with_plain_runs_chi2() {
    let d = tmp("vesicle-chi2");
    let kts = [1.0, 1.06, 1.12];
    let s = write_script(
        &d,
        "v.rhai",
        &vesicle("1.0, 1.06, 1.12", "threads: 2", 20000, true),
    );
    let out = d.join("o");
    run_ok(&s, &out, &[]);
    let mut series = Vec::new();
    for (r, kt) in kts.iter().enumerate() {
        let a = column(&out.join(format!("rex/rung_{r}.csv")), "energy");
        let a = a[100..].to_vec();
        let b = column(&out.join(format!("plain_{r}.csv")), "energy");
        let (m, _, v, _) = moments(&b);
        let sd = v.sqrt();
        let edges: Vec<f64> = (0..=12)
            .map(|k| m - 3.0 * sd + k as f64 * sd / 2.0)
            .collect();
        let mut chi2 = 0.0;
        let (mut ha, mut hb) = (Vec::new(), Vec::new());
        for k in 0..12 {
            let ind = |x: &[f64]| -> Vec<f64> {
                x.iter()
                    .map(|&e| f64::from(u8::from(e >= edges[k] && e < edges[k + 1])))
                    .collect()
            };
            let (pa, ea) = blocked_mean(&ind(&a));
            let (pb, eb) = blocked_mean(&ind(&b));
            if ea > 0.0 || eb > 0.0 {
                chi2 += (pa - pb).powi(2) / (ea * ea + eb * eb);
            }
            ha.push(pa);
            hb.push(pb);
        }
        println!("kT {kt}: χ² = {chi2:.1} over 12 bins\n  ladder {ha:.4?}\n  plain  {hb:.4?}");
        assert!(chi2 / 12.0 < 2.0, "kT {kt}: χ²/12 = {}", chi2 / 12.0);
        let centres: Vec<f64> = (0..12).map(|k| (edges[k] + edges[k + 1]) / 2.0).collect();
        series.push((format!("kT {kt}"), centres, ha, hb));
    }
    // The figure: one panel per rung, ladder and plain histograms.
    let mut src = String::new();
    for (k, (name, x, ha, hb)) in series.iter().enumerate() {
        src += &format!(
            "plot_series(\"h{k}.svg\", #{{ x: {x:?}, series: #{{ \"ladder\": {ha:?}, \"plain\": {hb:?} }}, x_label: \"E\", title: \"{name}: P(E) per bin\", layout: \"shared\" }});\n"
        );
    }
    let fig = write_script(&d, "fig.rhai", &src);
    let target = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/rex_vesicle_histograms");
    run_ok(&fig, &target, &[]);
}

const OUTPUTS: [&str; 7] = [
    "rex/rung_0.csv",
    "rex/rung_1.csv",
    "rex/rung_2.csv",
    "rex/rungs.csv",
    "rex/swaps.csv",
    "rex/walkers.csv",
    "rex/round_trips.csv",
];

fn same_files(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{}: {e}", a.join(f).display()));
        let y = std::fs::read(b.join(f)).unwrap_or_else(|e| panic!("{}: {e}", b.join(f).display()));
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// The walkers sweep on 1 or 2 threads with the same result, byte for byte.
#[test]
fn one_and_two_threads_give_identical_outputs() {
    let d = tmp("threads");
    let s1 = write_script(
        &d,
        "t1.rhai",
        &vesicle("1.0, 1.06, 1.12", "threads: 1", 30, false),
    );
    let s2 = write_script(
        &d,
        "t2.rhai",
        &vesicle("1.0, 1.06, 1.12", "threads: 2", 30, false),
    );
    run_ok(&s1, &d.join("one"), &[]);
    run_ok(&s2, &d.join("two"), &[]);
    same_files(&d.join("one"), &d.join("two"), &OUTPUTS);
    let swaps = std::fs::read_to_string(d.join("one/rex/swaps.csv")).unwrap();
    assert!(
        swaps.lines().skip(1).any(|l| !l.ends_with(",0")),
        "no swap accepted:\n{swaps}"
    );
}

/// A ladder resumed from a periodic checkpoint writes what the
/// uninterrupted run wrote, byte for byte.
#[test]
fn resume_from_a_periodic_checkpoint_is_bit_identical() {
    let d = tmp("periodic");
    let s = write_script(
        &d,
        "r.rhai",
        &vesicle("1.0, 1.06, 1.12", "threads: 2", 30, false),
    );
    let a = d.join("a");
    run_ok(
        &s,
        &a,
        &[
            "--checkpoint-every",
            "200",
            "--checkpoint",
            "ck_{sweep}.json",
        ],
    );
    // 100 sweeps of the template, then 200 ladder sweeps = 20 rounds of 10
    // sweeps of 3 walkers.
    let ck = a.join("ck_700.json");
    assert!(ck.exists(), "no ck_700.json in {}", a.display());
    let b = d.join("b");
    run_ok(&s, &b, &["--resume", ck.to_str().unwrap()]);
    same_files(&a, &b, &OUTPUTS);
}

/// SIGINT while the script holds between two `rex.run` calls: the final
/// checkpoint is the ladder's, the printed command resumes it, and the
/// outputs equal an uninterrupted run's.
#[test]
fn sigint_between_rounds_resumes_exactly() {
    let d = tmp("sigint");
    let src = format!(
        "const GO = \"\";\n{}",
        vesicle("1.0, 1.06, 1.12", "threads: 2", 30, false).replace(
            "rex.run(ROUNDS);",
            "let released = GO == \"pass\";\n\
             if !released { try { load_egg(GO); released = true; } catch {} }\n\
             if !released { print(\"holding\"); loop { } }\n\
             rex.run(ROUNDS);"
        )
    );
    let s = write_script(&d, "s.rhai", &src);
    let full = d.join("reference");
    run_ok(&s, &full, &["--set", "GO=pass"]);
    let part = d.join("part");
    std::fs::create_dir_all(&part).unwrap();
    let log = d.join("child.stdout");
    let go_later = d.join("later.json");
    let child = run_command(&s, &part)
        .args(["--set", &format!("GO={}", go_later.display())])
        .stdout(std::fs::File::create(&log).unwrap())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !std::fs::read_to_string(&log).is_ok_and(|t| t.contains("holding")) {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the child never held"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let ok = std::process::Command::new("kill")
        .args(["-2", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let done = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&done.stderr).into_owned();
    assert_eq!(done.status.code(), Some(130), "{err}");
    assert!(err.contains("stopped at exchange round 100"), "{err}");
    // The hold is released by any readable egg: make one, then run the
    // printed command.
    let mk = write_script(&d, "mk.rhai", "save_egg(icosphere(1, 1.0), \"egg.json\");");
    run_ok(&mk, &d.join("mk"), &[]);
    std::fs::copy(d.join("mk/egg.json"), &go_later).unwrap();
    let line = err
        .lines()
        .find_map(|l| l.strip_prefix("resume with: "))
        .unwrap_or_else(|| panic!("no resume command in\n{err}"));
    let words: Vec<&str> = line.split(' ').collect();
    assert_eq!(words[0], "flippy", "{line}");
    let resumed = common::flippy().args(&words[1..]).output().unwrap();
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    same_files(&full, &part, &OUTPUTS);
}

/// Refusals name the problem: kT = 0, a state-changing ladder key, an
/// unknown key, ladder arrays of different lengths, a parameter the energy
/// does not have.
#[test]
fn bad_ladders_are_refused_with_clear_messages() {
    let d = tmp("refusals");
    let cases = [
        ("kT: [1.0, 0.0]", "rung 1 has kT = 0"),
        (
            "kT: [1.0, 2.0], l_min: [1.0, 0.9]",
            "ladder key `l_min` would change the bond window",
        ),
        (
            "kT: [1.0, 2.0], wall: [0.0, 1.0]",
            "which changes which states are allowed",
        ),
        (
            "kT: [1.0, 2.0], kapa: [1.0, 2.0]",
            "unknown ladder key `kapa` (did you mean `kappa`?)",
        ),
        (
            "kT: [1.0, 2.0, 3.0], kappa: [1.0, 2.0]",
            "every ladder key needs one value per rung",
        ),
        (
            "kT: [1.0, 2.0], tension: [1.0, 2.0]",
            "needs the updater's energy to have a tension term",
        ),
        ("kT: [1.0]", "it needs at least two"),
    ];
    for (k, (ladder, want)) in cases.iter().enumerate() {
        let src = format!(
            "let mesh = icosphere(1, icosphere_radius(1, 1.0));\n\
             let mc = metropolis(mesh, helfrich(#{{ kappa: 10.0 }}), #{{ l_min: 1.0, l_max: 1.7 }});\n\
             let rex = replica_exchange(mc, #{{ ladder: #{{ {ladder} }} }});\n"
        );
        let s = write_script(&d, &format!("c{k}.rhai"), &src);
        let o = run_quiet(&s, &d.join(format!("o{k}")), &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{ladder}: accepted");
        assert!(err.contains(want), "{ladder}: `{want}` missing in\n{err}");
        assert!(
            err.contains(&format!("c{k}.rhai:3:")),
            "{ladder}: no line in\n{err}"
        );
    }
}
