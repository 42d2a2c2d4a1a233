//! Measure the height spectrum of a periodic planar patch; settings from env vars
//! (N, A, KAPPA, SIGMA, STEP, EQUIL, SAMPLES, EVERY, SEED, NMAX, SCHEME, WEIGHTS).
use flippy::analysis::planar_run::{HeightWeights, PlanarRun};
use flippy::analysis::spectrum::Wavenumber;
use flippy::energy::BendingScheme;
use flippy::mc::McParams;

mod common;
use common::env;

fn main() {
    let n: usize = env("N", 24);
    let a: f64 = env("A", 1.3);
    let kappa: f64 = env("KAPPA", 10.0);
    let sigma: f64 = env("SIGMA", 0.0);
    let run = PlanarRun {
        nx: n,
        ny: env("NY", n),
        spacing: a,
        kappa,
        scheme: BendingScheme::parse(&env("SCHEME", "meyer".to_string())).unwrap(),
        sigma,
        params: McParams {
            step: env("STEP", 0.15),
            l_max: env("L_MAX", 1.7),
            seed: env("SEED", 5),
            ..McParams::default()
        },
        moves_per_flip: env("MPF", 1),
        equilibration: env("EQUIL", 2000),
        samples: env("SAMPLES", 200),
        every: env("EVERY", 10),
        n_max: env("NMAX", 4),
        weights: if env("WEIGHTS", "area".to_string()) == "area" {
            HeightWeights::ProjectedArea
        } else {
            HeightWeights::Uniform
        },
    };
    let s = run.run().unwrap();
    println!(
        "L {:.2}x{:.2}  sweeps {}  {:.1} sweeps/s  acc move {:.3} flip {:.3}",
        s.lx, s.ly, s.sweeps, s.sweeps_per_second, s.move_acceptance, s.flip_acceptance
    );
    for b in s.bins.iter().take(12) {
        let e = s.helfrich(b.q, 1.0, kappa, sigma);
        println!(
            "q {:.4} qa {:.3} modes {} ratio {:.3} ± {:.3}  tau {:.0} {}",
            b.q,
            b.q * a,
            b.modes,
            b.mean / e,
            b.std_error / e,
            b.tau_sweeps,
            if b.reliable { "" } else { "UNRELIABLE" }
        );
    }
    if let Ok(out) = std::env::var("OUT") {
        let qa_fit: f64 = env("QA_FIT", 0.5);
        let f = s.fit(1.0, 0.0, qa_fit / a, s.lattice());
        let area = s.lx * s.ly;
        let shown: Vec<_> = s.bins.iter().filter(|b| b.q * a < 1.0).collect();
        let x: Vec<f64> = shown.iter().map(|b| b.q.log10()).collect();
        let meas: Vec<f64> = shown.iter().map(|b| (area * b.mean).log10()).collect();
        let lo: Vec<f64> = shown
            .iter()
            .map(|b| (area * (b.mean - 2.0 * b.std_error).max(1e-300)).log10())
            .collect();
        let hi: Vec<f64> = shown
            .iter()
            .map(|b| (area * (b.mean + 2.0 * b.std_error)).log10())
            .collect();
        // The fitted model is kT/(A(κk⁴ + σk²)) in the lattice wavenumber k,
        // so the curves are drawn in it too.
        let wn = s.lattice();
        let model = |q: f64, kap: f64| {
            let k2 = wn.squared(q);
            (1.0 / (kap * k2 * k2 + f.sigma * k2)).log10()
        };
        let fit: Vec<f64> = shown.iter().map(|b| model(b.q, f.kappa)).collect();
        let input: Vec<f64> = shown.iter().map(|b| model(b.q, kappa)).collect();
        let fit_name = format!(
            "lattice fit qa<{qa_fit}: κ={:.2}±{:.2}, σ={:.3}",
            f.kappa, f.kappa_err, f.sigma
        );
        let input_name = format!("input κ={kappa}, fitted σ");
        let series: Vec<(&str, &[f64])> = vec![
            ("measured log10 L²<|h_q|²>", &meas),
            ("measured +2 s.e.", &hi),
            ("measured −2 s.e.", &lo),
            (fit_name.as_str(), &fit),
            (input_name.as_str(), &input),
        ];
        let title = format!(
            "periodic patch {}x{} nodes, a={a}, κ={kappa}, {} sweeps",
            run.nx, run.ny, s.sweeps
        );
        write_plot(&x, &series, "log10 q", &title, &out);
        // Ratio to the continuum with the input κ and σ = 0, next to the
        // perfect lattice's static factor (q along x) and the fit.
        let cont = |q: f64| s.helfrich(q, 1.0, kappa, 0.0);
        let ratio: Vec<f64> = shown.iter().map(|b| b.mean / cont(b.q)).collect();
        let rlo: Vec<f64> = shown
            .iter()
            .map(|b| (b.mean - 2.0 * b.std_error) / cont(b.q))
            .collect();
        let rhi: Vec<f64> = shown
            .iter()
            .map(|b| (b.mean + 2.0 * b.std_error) / cont(b.q))
            .collect();
        let rfit: Vec<f64> = shown
            .iter()
            .map(|b| s.helfrich(b.q, 1.0, f.kappa, f.sigma) / cont(b.q))
            .collect();
        let lattice: Vec<f64> = shown
            .iter()
            .map(|b| {
                let qa = b.q * a;
                let lap =
                    (2.0 * (qa.cos() - 1.0) + 4.0 * ((0.5 * qa).cos() - 1.0)) / (1.5 * qa * qa);
                1.0 / (lap * lap)
            })
            .collect();
        let xs: Vec<f64> = shown.iter().map(|b| b.q * a).collect();
        let series: Vec<(&str, &[f64])> = vec![
            ("measured / continuum (input κ, σ=0)", &ratio),
            ("+2 s.e.", &rhi),
            ("−2 s.e.", &rlo),
            (fit_name.as_str(), &rfit),
            ("static discretization, perfect lattice", &lattice),
        ];
        let title = format!("{title}: κq⁴L²<|h_q|²>/kT");
        let out = out
            .replace(".svg", "_ratio.svg")
            .replace(".png", "_ratio.png");
        write_plot(&xs, &series, "q·a", &title, &out);
    }
    for qa_max in [0.4, 0.5, 0.6, 0.8] {
        for (name, k) in [
            ("lattice", s.lattice()),
            ("continuum", Wavenumber::Continuum),
        ] {
            let f = s.fit(1.0, 0.0, qa_max / a, k);
            println!(
                "fit qa<{qa_max} ({name}): kappa {:.3} ± {:.3}  sigma {:.4} ± {:.4}  n {} chi2 {:.2}",
                f.kappa, f.kappa_err, f.sigma, f.sigma_err, f.n_points, f.chi2_red
            );
        }
    }
}

/// The series on shared axes, written to `out`: a 900 × 600 PNG if its name
/// ends in `.png`, else SVG.
fn write_plot(x: &[f64], series: &[(&str, &[f64])], x_label: &str, title: &str, out: &str) {
    let plot = flippy::io::render::TracePlot {
        x,
        series,
        x_label,
        title,
        layout: flippy::io::render::PlotLayout::Shared,
    };
    let bytes = if out.ends_with(".png") {
        plot.png(900, 600).unwrap()
    } else {
        plot.svg().unwrap().into_bytes()
    };
    flippy::io::atomic::write_atomic(std::path::Path::new(out), &bytes).unwrap();
    println!("wrote {out}");
}
