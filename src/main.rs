//! The `flippy` command: a thin dispatcher to the library's entry points.

use clap::{Parser, Subcommand};
use flippy::cli;
use flippy::script::RunOptions;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "flippy",
    version,
    about = "Dynamically triangulated membrane Monte Carlo, driven by Rhai scripts",
    long_about = "flippy simulates lipid vesicles and membranes as dynamically triangulated surfaces \
                  (Helfrich bending, area/volume constraints, tension, pressure, external potentials) \
                  with Metropolis node moves and bond flips. Experiments are short .rhai scripts.",
    after_help = "Examples:\n  flippy run scripts/biconcave.rhai\n  flippy run scripts/biconcave.rhai --set SWEEPS=5000 --seed 7 --out results\n  flippy repl\n  flippy check tests/checks\n  flippy bench biconcave --n-triang 7 --sweeps 2000\n  flippy chart accuracy --out docs --quick"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run an experiment script.
    #[command(
        after_help = "Examples:\n  flippy run scripts/biconcave.rhai\n  flippy run scripts/biconcave.rhai --set SWEEPS=2000 --set KAPPA=20.0 --out out/k20\n  flippy run scripts/biconcave.rhai --checkpoint-every 1000\n  flippy run scripts/biconcave.rhai --resume out/checkpoint.json\n\nRelative output paths in the script are written under --out. --set overrides a top-level\n`const NAME = value;` of the script (an unknown NAME is an error listing the script's constants)."
    )]
    Run {
        /// The .rhai script.
        script: PathBuf,
        /// Override a top-level `const NAME = value;` of the script.
        #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
        sets: Vec<(String, String)>,
        /// Seed for every updater (overrides the script's `seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Write a checkpoint every N sweeps (atomically, to --checkpoint); default 0 (never).
        #[arg(long, value_name = "N")]
        checkpoint_every: Option<u64>,
        /// Checkpoint file name (under --out unless absolute; default checkpoint.json);
        /// `{sweep}` in it is replaced by the sweep number, to keep every checkpoint.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Continue from a checkpoint written by an earlier run of the same script
        /// (its --set, --seed and checkpoint options are reapplied).
        #[arg(long, value_name = "CKPT")]
        resume: Option<PathBuf>,
        /// No progress output.
        #[arg(long, short)]
        quiet: bool,
        /// Stop the script after this many Rhai operations (0 = no limit).
        #[arg(long, default_value_t = 0)]
        max_operations: u64,
        #[command(flatten)]
        fs: cli::fs_args::FsArgs,
    },
    /// Run a script over a grid of --set values and seed replicates, on all cores.
    #[command(
        after_help = "Examples:\n  flippy ensemble scripts/biconcave.rhai --grid KAPPA=10,20,40 --seeds 4 --set SWEEPS=5000 --out ens\n  flippy ensemble scripts/biconcave.rhai --grid DEFLATION=0.5:0.95:10 --jobs 2 --out shapes\n  flippy ensemble scripts/biconcave.rhai --grid KAPPA=10,20,40 --seeds 4 --out ens --member 3\n\nEach member is `flippy run SCRIPT --set … --seed S --out DIR/<member>`; its seed hashes the base\nseed, its --set values and its replicate number. Writes DIR/manifest.json, DIR/summary.csv (what\nthe script passes to report(#{…})) and one directory per member (its files, member.json, log.txt).\nRerunning the command skips finished members and resumes stopped ones; --extend adds members.\nExit: 0 done, 1 a member failed, 2 bad input, 75 stopped by --max-time/SIGUSR1, 130/143 by SIGINT/SIGTERM."
    )]
    Ensemble {
        /// The .rhai script.
        script: PathBuf,
        /// A grid axis: NAME=v1,v2,… or NAME=a:b:n (n values from a to b); several form their product.
        #[arg(long = "grid", value_name = "NAME=VALUES")]
        grids: Vec<String>,
        /// Override a constant in every member.
        #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
        sets: Vec<(String, String)>,
        /// Replicates (seeds) per grid point.
        #[arg(long, default_value_t = 1)]
        seeds: u64,
        /// Base seed that member seeds are hashed from.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory (one subdirectory per member).
        #[arg(long, default_value = "out/ensemble")]
        out: PathBuf,
        /// Members run at once (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Each member writes a checkpoint every N sweeps (and on a stop).
        #[arg(long, value_name = "N", default_value_t = 1000)]
        checkpoint_every: u64,
        /// Stop cleanly after this long (e.g. 90s, 45m, 11h30m); rerun to continue.
        #[arg(long, value_name = "DURATION")]
        max_time: Option<String>,
        /// Accept a grid or seed list that is a superset of the earlier one.
        #[arg(long)]
        extend: bool,
        /// Run only member K (0-based, as listed by --list), e.g. a job-array task.
        #[arg(long, value_name = "K")]
        member: Option<usize>,
        /// Rerun members that failed before (they are skipped otherwise).
        #[arg(long)]
        retry_failed: bool,
        /// List the members (index, directory, seed, command) and run nothing.
        #[arg(long)]
        list: bool,
        /// No progress output.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Interactive session (reads piped standard input when it is not a terminal).
    #[command(
        after_help = "Examples:\n  flippy repl\n  flippy repl scripts/biconcave.rhai\n  printf 'let m = icosphere(3, 10.0);\\nprint(m.nodes);\\n' | flippy repl"
    )]
    Repl {
        /// A script to load first.
        script: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        #[command(flatten)]
        fs: cli::fs_args::FsArgs,
    },
    /// Run regression-check scripts (assert / assert_near); prints `N passed, N failed`.
    #[command(
        after_help = "Examples:\n  flippy check tests/checks\n  flippy check tests/checks/sphere.rhai"
    )]
    Check {
        /// Script files or directories of .rhai files.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// Output directory for files the checks write.
        #[arg(long, default_value = "out/check")]
        out: PathBuf,
        #[command(flatten)]
        fs: cli::fs_args::FsArgs,
    },
    /// Benchmarks (attempts per second); the last line printed is JSON.
    #[command(
        after_help = "Examples:\n  flippy bench biconcave --n-triang 7 --sweeps 2000\n  flippy bench biconcave --energy all\n  flippy bench sizes --sweeps 2000\n  flippy bench needs --sweeps 1000"
    )]
    Bench {
        /// Which benchmark: biconcave (the paper's demo scene), sizes (the
        /// demo at 642, 2562, 10242 and 40962 nodes with equal work: --sweeps
        /// at 642 nodes, scaled by 642/nodes), needs (the demo with
        /// bending-free energies, computing only area and volume), or
        /// ensemble (independent demo members on 1 and on 2 worker threads).
        #[arg(value_parser = ["biconcave", "sizes", "needs", "ensemble"])]
        which: String,
        /// Mesh level n_triang.
        #[arg(long, default_value_t = 7)]
        n_triang: usize,
        /// Sweeps to run.
        #[arg(long, default_value_t = 2000)]
        sweeps: u64,
        /// RNG seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Energy implementation: native, script (lowered), script-interpreted, or all.
        #[arg(long, default_value = "native", value_parser = ["native", "script", "script-interpreted", "all"])]
        energy: String,
        /// Turn on strict self-avoidance (triangle–triangle checks) to measure its cost.
        #[arg(long)]
        strict: bool,
        /// Worker threads: with N ≥ 2, `biconcave` runs the serial sweep and
        /// the parallel move sweep (--domains) alternately and prints both
        /// rates and their ratio (wall time). Other benchmarks take only 1.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Domains of the parallel move sweep (default 16 with --threads ≥ 2;
        /// given with --threads 1, the parallel sweep runs on one thread).
        /// Part of the chain's definition: never taken from the hardware.
        #[arg(long)]
        domains: Option<usize>,
        /// Alternating serial/parallel rounds (with --threads ≥ 2).
        #[arg(long, default_value_t = 3)]
        rounds: usize,
        /// Nodes per visit block of the move and C++-protocol flip sweeps
        /// (default: the engine's; a value ≥ the node count gives one fully
        /// shuffled order). For locality measurements; changes the trajectory.
        #[arg(long)]
        visit_block: Option<usize>,
    },
    /// Render an egg file as a shaded PNG (coloured by mean curvature) and an SVG cross-section.
    #[command(
        after_help = "Examples:\n  flippy render out/biconcave.json\n  flippy render out/biconcave.json --view x --out pictures\n  flippy render hand_made.json --repair\n\nWrites EGG-NAME.png and EGG-NAME_section.svg in --out; an existing file is never\noverwritten (the new pictures get the next free name, EGG-NAME-2.png, ...)."
    )]
    Render {
        /// The egg file.
        egg: PathBuf,
        /// View: oblique, side, top, x, -x, y, -y, z, -z, or a direction such as 1,0.5,0.2.
        #[arg(long, default_value = "oblique", value_parser = parse_view_arg)]
        view: String,
        /// Output directory (default: the egg's directory).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Put each neighbour ring in cyclic order and orient the surface
        /// outward before rendering (for hand-written eggs).
        #[arg(long)]
        repair: bool,
    },
    /// Charts that compare methods: accuracy against cost, and stability under hard
    /// conditions, of each bending scheme.
    Chart {
        #[command(subcommand)]
        which: ChartCommand,
    },
    /// Print the script API reference (markdown).
    Api,
}

#[derive(Subcommand)]
enum ChartCommand {
    /// Bending-energy error of every bending scheme against cost (µs per sweep), on a
    /// sphere, two spheroids and the relaxed v = 0.6 vesicle, 162 to 10242 nodes.
    #[command(
        after_help = "Examples:\n  flippy chart accuracy --out docs --quick\n  flippy chart accuracy --out out/accuracy\n\nWrites accuracy.csv, accuracy.md, accuracy.svg and accuracy.png under --out. --quick\nstops at 2562 nodes (a few minutes); the full chart adds 10242 nodes."
    )]
    Accuracy {
        /// Output directory.
        #[arg(long, default_value = "out/chart")]
        out: PathBuf,
        /// Stop at 2562 nodes (n_triang 15) instead of 10242.
        #[arg(long)]
        quick: bool,
    },
    /// Run every scheme where methods fail (obtuse meshes, high kT, long runs, valence
    /// limits, self-avoidance) and write stability.csv and stability.md.
    #[command(
        after_help = "Examples:\n  flippy chart stability --out docs/stability\n  flippy chart stability --quick --out out/stability\n  flippy chart stability --case floppy_lmax_1.7 --out out/floppy"
    )]
    Stability {
        /// Output directory.
        #[arg(long, default_value = "out/stability")]
        out: PathBuf,
        /// Small meshes and short runs (the test sizes).
        #[arg(long)]
        quick: bool,
        /// RNG seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Run only this case (repeatable), e.g. floppy_lmax_1.7.
        #[arg(long = "case", value_name = "NAME")]
        cases: Vec<String>,
    },
}

fn parse_set(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
        _ => Err(format!("expected NAME=VALUE, got `{s}`")),
    }
}

/// A `--view` that the renderer accepts (the error lists the valid views).
fn parse_view_arg(s: &str) -> Result<String, String> {
    // `side` and `top` are resolved against the shape by the script API.
    match s.trim().to_ascii_lowercase().as_str() {
        "side" | "top" => Ok(s.to_string()),
        _ => flippy::io::render::parse_view(s)
            .map(|_| s.to_string())
            .map_err(|e| format!("{e}, side (along the largest extent) or top")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let code = match cli.command {
        Command::Run {
            script,
            sets,
            seed,
            out,
            checkpoint_every,
            checkpoint,
            resume,
            quiet,
            max_operations,
            fs,
        } => {
            // Reads: the script's directory and the checkpoint to resume.
            let roots = std::iter::once(cli::fs_args::script_dir(&script))
                .chain(resume.clone())
                .collect();
            let opts = RunOptions {
                out_dir: out,
                resume,
                quiet,
                progress_bar: std::io::stderr().is_terminal(),
                max_operations,
                fs: fs.policy(roots),
                ..RunOptions::default()
            };
            cli::run::run(cli::run::RunArgs {
                script,
                sets,
                seed,
                checkpoint_every,
                checkpoint,
                opts,
            })
        }
        Command::Ensemble {
            script,
            grids,
            sets,
            seeds,
            seed,
            out,
            jobs,
            checkpoint_every,
            max_time,
            extend,
            member,
            retry_failed,
            list,
            quiet,
        } => cli::ensemble::ensemble(cli::ensemble::EnsembleArgs {
            script,
            grids,
            sets,
            seeds,
            seed,
            out,
            jobs,
            checkpoint_every,
            max_time,
            extend,
            member,
            retry_failed,
            list,
            quiet,
            command_line: std::env::args().collect(),
        }),
        Command::Repl { script, out, fs } => {
            // Reads: the current directory and the script's.
            let roots = std::iter::once(PathBuf::from("."))
                .chain(script.as_deref().map(cli::fs_args::script_dir))
                .collect();
            cli::repl::repl(script, out, fs.policy(roots))
        }
        Command::Check { paths, out, fs } => cli::check::check(&paths, &out, &fs),
        Command::Bench {
            which,
            n_triang,
            sweeps,
            seed,
            energy,
            strict,
            threads,
            domains,
            rounds,
            visit_block,
        } => {
            if let Err(e) = cli::bench::check_threads(&which, threads) {
                eprintln!("error: {e}");
                2
            } else if threads > 1 || domains.is_some() {
                if which != "biconcave" {
                    eprintln!(
                        "error: --domains: only `flippy bench biconcave` runs the parallel sweep"
                    );
                    2
                } else {
                    let domains = domains.unwrap_or(16);
                    cli::bench_parallel::parallel_command(
                        n_triang, sweeps, seed, domains, threads, rounds,
                    )
                }
            } else if which == "ensemble" {
                cli::bench_ensemble::ensemble_command(n_triang, sweeps, seed)
            } else if which == "needs" {
                cli::bench_needs::needs_command(n_triang, sweeps, seed)
            } else if which == "sizes" {
                cli::bench::sizes_command(sweeps, seed, visit_block)
            } else {
                cli::bench::bench_command(n_triang, sweeps, seed, &energy, strict, visit_block)
            }
        }
        Command::Render {
            egg,
            view,
            out,
            repair,
        } => cli::render::render(&egg, &view, out, repair),
        Command::Chart { which } => match which {
            ChartCommand::Accuracy { out, quick } => cli::chart::accuracy_command(out, quick),
            ChartCommand::Stability {
                out,
                quick,
                seed,
                cases,
            } => cli::stability::stability_command(&out, quick, seed, &cases),
        },
        Command::Api => {
            print!("{}", flippy::script::api_docs::markdown());
            0
        }
    };
    ExitCode::from(code.clamp(0, 255) as u8)
}
