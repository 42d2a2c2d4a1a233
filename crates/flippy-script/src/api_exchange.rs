//! `replica_exchange(mc, #{ ladder: #{ kT: [...] }, exchange_every, ... })`:
//! a replica-exchange ladder built from a script's updater — its mesh (every
//! walker starts from a copy), energy and parameters — and its outputs
//! (per-rung samples, swap acceptance, walker histories, round trips), MBAR
//! reweighting to temperatures between the rungs, and its part in run
//! checkpoints (a resumed run fast-forwards `rex.run(n)` calls as it does
//! `mc.sweep(n)`, see [`super::replay`]).
//!
//! Threads: the walkers sweep in parallel between exchanges when the
//! energy is native or its script function was lowered (each rung gets its
//! own lowered copy, which is `Send`). A script energy that runs in the Rhai
//! interpreter is called through this thread's engine, which cannot be used
//! from another thread, so such ladders sweep their walkers one after the
//! other (a notice says so). Either way the result does not depend on the
//! number of threads: each walker has its own RNG stream and the swaps their
//! own.

use super::convert::{err, lift, number, to_array, Params, SResult};
use super::handles::{McHandle, MeshHandle, UserSpec};
use super::replay::LadderAdvance;
use super::user::InterpretedEnergy;
use super::{in_updater, lower, take_stop, Ctx, Stopped};
use flippy_analysis::reweight::Mbar;
use flippy_core::energy::Energy;
use flippy_core::exchange::{Ladder, LadderState, Rung, RungUsers, Walker};
use flippy_core::geometry::Membrane;
use flippy_core::mc::{McParams, Updater, UserRef};
use flippy_io::checkpoint::Checkpoint;
use rhai::{Dynamic, Engine, FnPtr, Map, NativeCallContext, Position, INT};
use std::cell::RefCell;
use std::fmt::Write as _;
use std::rc::Rc;

const REX_KEYS: &[&str] = &[
    "ladder",
    "exchange_every",
    "sample_every",
    "seed",
    "threads",
    "observe",
    "flips",
];

/// Ladder keys: the energy parameters a rung may change.
const LADDER_KEYS: &[&str] = &[
    "kT",
    "kappa",
    "area_target",
    "volume_target",
    "tension",
    "pressure",
    "c0",
    "params",
];

/// Keys that would change which states are allowed, with what they are.
const STATE_KEYS: &[(&str, &str)] = &[
    ("l_min", "the bond window"),
    ("l_max", "the bond window"),
    ("hard_core", "the hard beads"),
    ("wall", "a hard wall"),
    ("walls", "a hard wall"),
    ("radius", "particle radii"),
    ("particle_radius", "particle radii"),
    ("particles", "particle radii"),
    ("strict_self_avoidance", "self-avoidance"),
    ("step", "the move proposal (not a Hamiltonian parameter)"),
    ("frame_tension", "the box moves"),
];

/// Seeds the swap stream when the script gives none: the template updater's
/// seed XOR this (the golden-ratio constant), so it differs from every
/// walker's stream (seeds s, s + 1, …).
const SWAP_SEED_MIX: u64 = 0x9E37_79B9_7F4A_7C15;

/// One sample of the configuration at a rung.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    /// Ladder sweeps at the sample (exchange rounds × exchange_every + …).
    pub sweep: u64,
    /// The walker that was at the rung.
    pub walker: u32,
    /// The rung's full energy of that configuration.
    pub energy: f64,
    /// Area, volume, reduced volume, then the `observe` values.
    pub values: Vec<f64>,
}

/// Everything a ladder handle owns.
pub struct RexState {
    ladder: Ladder,
    /// The updater the ladder was made from (kept alive: run checkpoints are
    /// taken at an updater of the run).
    template: McHandle,
    /// Per rung, the script energy run by the interpreter (all `None` when
    /// the energy is native or was lowered).
    interpreted: Vec<Option<UserSpec>>,
    every: u64,
    sample_every: u64,
    observe: Option<FnPtr>,
    /// Names of the sampled values (after energy): area, volume,
    /// reduced_volume, then the `observe` map's keys.
    columns: Vec<String>,
    samples: Vec<Vec<Sample>>,
    kts: Vec<f64>,
    /// The ladder keys and their values, as given.
    ladder_spec: Vec<(String, Vec<f64>)>,
    /// Whether every rung has the same Hamiltonian (a temperature ladder).
    temperature_only: bool,
}

/// The script's ladder value.
#[derive(Clone)]
pub struct RexHandle(pub Rc<RefCell<RexState>>);

impl RexHandle {
    fn read(&self) -> SResult<std::cell::Ref<'_, RexState>> {
        self.0
            .try_borrow()
            .or_else(|_| err("the replica-exchange ladder is running"))
    }
    fn write(&self) -> SResult<std::cell::RefMut<'_, RexState>> {
        self.0
            .try_borrow_mut()
            .or_else(|_| err("the replica-exchange ladder is running"))
    }
}

/// Interpreted rung energies, lent per call on this thread.
struct Interpreted<'a, 'b> {
    ctx: &'b NativeCallContext<'a>,
    specs: &'b [Option<UserSpec>],
}

impl RungUsers for Interpreted<'_, '_> {
    fn with_user(
        &mut self,
        rung: usize,
        f: &mut dyn FnMut(&mut UserRef) -> Result<(), String>,
    ) -> Result<(), String> {
        match &self.specs[rung] {
            Some(spec) => {
                let mut ie = InterpretedEnergy::new(self.ctx, spec);
                let mut u: UserRef = Some(&mut ie);
                f(&mut u)
            }
            None => f(&mut None),
        }
    }
}

impl RexState {
    /// Exchange rounds done.
    pub fn rounds(&self) -> u64 {
        self.ladder.round()
    }

    fn interpreted(&self) -> bool {
        self.interpreted.iter().any(|s| s.is_some())
    }

    /// One round: `every` sweeps with a sample every `sample_every`, then an
    /// exchange.
    fn round(&mut self, rctx: &NativeCallContext) -> SResult<()> {
        for k in 0..self.every / self.sample_every {
            if self.interpreted() {
                let specs = std::mem::take(&mut self.interpreted);
                let r = self.ladder.sweep_with(
                    self.sample_every,
                    &mut Interpreted {
                        ctx: rctx,
                        specs: &specs,
                    },
                );
                self.interpreted = specs;
                lift(r)?;
            } else {
                lift(self.ladder.sweep(self.sample_every))?;
            }
            let sweep = self.ladder.round() * self.every + (k + 1) * self.sample_every;
            self.sample(rctx, sweep)?;
        }
        if self.interpreted() {
            let specs = std::mem::take(&mut self.interpreted);
            let r = self.ladder.exchange_with(&mut Interpreted {
                ctx: rctx,
                specs: &specs,
            });
            self.interpreted = specs;
            lift(r)
        } else {
            lift(self.ladder.exchange())
        }
    }

    fn energies(&mut self, rctx: &NativeCallContext) -> SResult<Vec<f64>> {
        if self.interpreted() {
            let specs = std::mem::take(&mut self.interpreted);
            let r = self.ladder.rung_energies_with(&mut Interpreted {
                ctx: rctx,
                specs: &specs,
            });
            self.interpreted = specs;
            lift(r)
        } else {
            lift(self.ladder.rung_energies())
        }
    }

    fn sample(&mut self, rctx: &NativeCallContext, sweep: u64) -> SResult<()> {
        let energies = self.energies(rctx)?;
        for (r, energy) in energies.into_iter().enumerate() {
            let m = self.ladder.membrane_at(r);
            let mut values = vec![m.area(), m.volume(), m.reduced_volume()];
            if let Some(f) = &self.observe {
                let view = MeshHandle(Rc::new(RefCell::new(m.clone())));
                let got: Dynamic = f.call_within_context(rctx, (view,))?;
                let Some(map) = got.clone().try_cast::<Map>() else {
                    return err(format!(
                        "replica_exchange: `observe` must return a map of numbers, returned {}",
                        super::convert::type_name(&got)
                    ));
                };
                let keys: Vec<String> = map.keys().map(|k| k.to_string()).collect();
                if self.columns.len() == 3 && !keys.is_empty() {
                    self.columns.extend(keys.iter().cloned());
                }
                if self.columns[3..] != keys[..] {
                    return err(format!(
                        "replica_exchange: `observe` returned the keys {keys:?}, earlier {:?}; it must return the same keys every time",
                        &self.columns[3..]
                    ));
                }
                for (k, v) in &map {
                    values.push(number(v, &format!("replica_exchange: `observe`'s `{k}`"))?);
                }
            }
            let walker = self.ladder.walker_at(r) as u32;
            self.samples[r].push(Sample {
                sweep,
                walker,
                energy,
                values,
            });
        }
        Ok(())
    }

    /// The ladder's complete state, for a run checkpoint.
    pub fn capture(&self) -> Result<serde_json::Value, String> {
        let walkers: Vec<Checkpoint> = self
            .ladder
            .walkers()
            .iter()
            .map(|w| {
                let mut m = w.membrane.clone();
                m.refresh();
                Checkpoint::capture(
                    &m,
                    &w.updater.energy,
                    w.updater.state(),
                    serde_json::Value::Null,
                )
            })
            .collect();
        serde_json::to_value(serde_json::json!({
            "ladder": self.ladder.state(),
            "walkers": walkers,
            "columns": self.columns,
            "samples": self.samples,
        }))
        .map_err(|e| format!("cannot encode the replica-exchange ladder: {e}"))
    }

    /// Put a checkpointed state in place.
    fn install(&mut self, state: &serde_json::Value) -> Result<(), String> {
        let bad = |e: String| format!("--resume: the replica-exchange ladder's state: {e}");
        let get = |k: &str| state.get(k).cloned().ok_or(bad(format!("no `{k}`")));
        let book: LadderState =
            serde_json::from_value(get("ladder")?).map_err(|e| bad(e.to_string()))?;
        let cks: Vec<Checkpoint> =
            serde_json::from_value(get("walkers")?).map_err(|e| bad(e.to_string()))?;
        let mut walkers = Vec::with_capacity(cks.len());
        for ck in cks {
            let m = ck.membrane().map_err(|e| bad(e.to_string()))?;
            let mut u =
                Updater::new(&m, ck.energy.clone(), ck.updater.params.clone()).map_err(bad)?;
            u.restore(&m, ck.updater.clone()).map_err(bad)?;
            walkers.push(Walker::new(m, u));
        }
        self.ladder.restore(book, walkers)?;
        self.columns = serde_json::from_value(get("columns")?).map_err(|e| bad(e.to_string()))?;
        self.samples = serde_json::from_value(get("samples")?).map_err(|e| bad(e.to_string()))?;
        Ok(())
    }

    /// The MBAR solution over every rung's energy samples (temperature
    /// ladders only: with one Hamiltonian the samples' weights at another
    /// temperature follow from their energies alone).
    fn mbar(&self) -> Result<Mbar, String> {
        if !self.temperature_only {
            return Err("reweight: the rungs differ in their Hamiltonian, not only in kT; reweighting to a temperature needs a temperature ladder".into());
        }
        let e: Vec<Vec<f64>> = self
            .samples
            .iter()
            .map(|s| s.iter().map(|x| x.energy).collect())
            .collect();
        let b: Vec<f64> = self.kts.iter().map(|t| 1.0 / t).collect();
        Mbar::new(&e, &b)
    }

    fn column(&self, r: usize, name: &str) -> Result<Vec<f64>, String> {
        let s = &self.samples[r];
        Ok(match name {
            "energy" => s.iter().map(|x| x.energy).collect(),
            "sweep" => s.iter().map(|x| x.sweep as f64).collect(),
            "walker" => s.iter().map(|x| x.walker as f64).collect(),
            _ => {
                let c = self.columns.iter().position(|c| c == name).ok_or_else(|| {
                    format!(
                        "replica exchange: no sampled value `{name}`; valid: energy, sweep, walker, {}",
                        self.columns.join(", ")
                    )
                })?;
                s.iter().map(|x| x.values[c]).collect()
            }
        })
    }

    /// The output files' contents: (file name, text).
    fn files(&self) -> Vec<(String, String)> {
        let n = self.kts.len();
        let mut out = Vec::new();
        for r in 0..n {
            let mut t = format!("sweep,walker,energy,{}\n", self.columns.join(","));
            for s in &self.samples[r] {
                let _ = write!(t, "{},{},{}", s.sweep, s.walker, s.energy);
                for v in &s.values {
                    let _ = write!(t, ",{v}");
                }
                t.push('\n');
            }
            out.push((format!("rung_{r}.csv"), t));
        }
        let mut t = String::from("rung,kT");
        for (k, _) in &self.ladder_spec {
            if k != "kT" {
                let _ = write!(t, ",{k}");
            }
        }
        t.push('\n');
        for r in 0..n {
            let _ = write!(t, "{r},{}", self.kts[r]);
            for (k, v) in &self.ladder_spec {
                if k != "kT" {
                    let _ = write!(t, ",{}", v[r]);
                }
            }
            t.push('\n');
        }
        out.push(("rungs.csv".into(), t));
        let mut t = String::from("pair,rung_i,rung_j,attempts,accepted,acceptance\n");
        let acc = self.ladder.pair_acceptance();
        for (i, a) in acc.iter().enumerate() {
            let _ = writeln!(
                t,
                "{i},{i},{},{},{},{a}",
                i + 1,
                self.ladder.pair_attempts()[i],
                self.ladder.pair_accepted()[i],
            );
        }
        out.push(("swaps.csv".into(), t));
        let mut t = String::from("round");
        for w in 0..n {
            let _ = write!(t, ",walker_{w}");
        }
        t.push('\n');
        let h = self.ladder.history();
        for round in 0..h[0].len() {
            let _ = write!(t, "{}", round + 1);
            for hw in h {
                let _ = write!(t, ",{}", hw[round]);
            }
            t.push('\n');
        }
        out.push(("walkers.csv".into(), t));
        let mut t = String::from("trip,rounds,sweeps\n");
        for (k, &r) in self.ladder.round_trips().iter().enumerate() {
            let _ = writeln!(t, "{k},{r},{}", r * self.every);
        }
        out.push(("round_trips.csv".into(), t));
        out
    }
}

/// A number array from a script value.
fn numbers(v: &Dynamic, what: &str) -> SResult<Vec<f64>> {
    let Ok(a) = v.clone().into_array() else {
        return err(format!(
            "{what} must be an array of numbers, got {}",
            super::convert::type_name(v)
        ));
    };
    a.iter()
        .enumerate()
        .map(|(k, x)| number(x, &format!("{what}[{k}]")))
        .collect()
}

/// The ladder keys in order: kT first, then the others by name (Rhai maps
/// are ordered by key), `params` flattened to `params.NAME`.
fn parse_ladder(v: &Dynamic) -> SResult<Vec<(String, Vec<f64>)>> {
    let Some(map) = v.clone().try_cast::<Map>() else {
        return err("replica_exchange: `ladder` must be a map such as #{ kT: [1.0, 1.3, 1.7] }");
    };
    let mut out = Vec::new();
    for (k, val) in &map {
        let k = k.as_str();
        if let Some((_, what)) = STATE_KEYS.iter().find(|(s, _)| *s == k) {
            return err(format!(
                "replica_exchange: ladder key `{k}` would change {what}, which changes which states are allowed, not only their weight; \
                 a ladder may vary only energy parameters ({}), and every rung shares the updater's l_min, l_max, walls and particles",
                LADDER_KEYS.join(", ")
            ));
        }
        if k == "params" {
            let Some(p) = val.clone().try_cast::<Map>() else {
                return err("replica_exchange: ladder key `params` must be a map of the energy function's parameters, e.g. #{ H: [26.0, 10.0, 4.0] }");
            };
            for (name, vals) in &p {
                out.push((
                    format!("params.{name}"),
                    numbers(vals, &format!("replica_exchange: ladder.params.{name}"))?,
                ));
            }
            continue;
        }
        if !LADDER_KEYS.contains(&k) {
            let hint = LADDER_KEYS
                .iter()
                .find(|v| super::convert::similar(k, v))
                .map(|v| format!(" (did you mean `{v}`?)"))
                .unwrap_or_default();
            return err(format!(
                "replica_exchange: unknown ladder key `{k}`{hint}; valid: {}",
                LADDER_KEYS.join(", ")
            ));
        }
        out.push((
            k.to_string(),
            numbers(val, &format!("replica_exchange: ladder.{k}"))?,
        ));
    }
    if out.is_empty() {
        return err("replica_exchange: the ladder is empty; give e.g. #{ kT: [1.0, 1.3, 1.7] }");
    }
    out.sort_by_key(|(k, _)| k != "kT");
    let n = out[0].1.len();
    for (k, v) in &out {
        if v.len() != n {
            return err(format!(
                "replica_exchange: ladder.{k} has {} values but ladder.{} has {n}; every ladder key needs one value per rung",
                v.len(),
                out[0].0
            ));
        }
    }
    if n < 2 {
        return err(format!(
            "replica_exchange: the ladder has {n} rung; it needs at least two"
        ));
    }
    Ok(out)
}

/// Apply ladder key `k` = `x` to a rung's energy, c0 and user parameters.
fn apply(
    k: &str,
    x: f64,
    energy: &mut Energy,
    c0: &mut Option<f64>,
    user: &mut Option<UserSpec>,
) -> SResult<()> {
    let missing = |what: &str| {
        err(format!(
            "replica_exchange: ladder key `{k}` needs the updater's energy to have {what}"
        ))
    };
    match k {
        "kappa" => match &mut energy.kappa {
            Some(v) => *v = x,
            None => return missing("a bending term (helfrich)"),
        },
        "area_target" => match &mut energy.area {
            Some(c) => c.target = x,
            None => return missing("an area constraint"),
        },
        "volume_target" => match &mut energy.volume {
            Some(c) => c.target = x,
            None => return missing("a volume constraint"),
        },
        "tension" => match &mut energy.tension {
            Some(v) => *v = x,
            None => return missing("a tension term"),
        },
        "pressure" => match &mut energy.pressure {
            Some(v) => *v = x,
            None => return missing("a pressure term"),
        },
        "c0" => *c0 = Some(x),
        _ => {
            let name = k.trim_start_matches("params.");
            let Some(spec) = user.as_mut() else {
                return missing("a script energy function (custom_energy or node_energy)");
            };
            let Some(mut map) = spec.params.clone().try_cast::<Map>() else {
                return err(format!(
                    "replica_exchange: ladder key `{k}`: the energy function's parameters are not a map"
                ));
            };
            let Some(old) = map.get(name) else {
                return err(format!(
                    "replica_exchange: ladder key `{k}`: the energy function `{}` has no parameter `{name}`; its parameters: {}",
                    spec.fnptr.fn_name(),
                    map.keys().map(|k| k.as_str()).collect::<Vec<_>>().join(", ")
                ));
            };
            // Keep an integer parameter an integer where the value is one.
            let v = if old.is_int() && x.fract() == 0.0 {
                Dynamic::from_int(x as INT)
            } else {
                Dynamic::from_float(x)
            };
            map.insert(name.into(), v);
            spec.params = Dynamic::from_map(map);
        }
    }
    Ok(())
}

fn make(rctx: &NativeCallContext, ctx: &Ctx, mc: &McHandle, opts: Map) -> SResult<RexHandle> {
    let p = Params::new("replica_exchange", opts, REX_KEYS)?;
    let Some(lad) = p.get("ladder") else {
        return err(
            "replica_exchange: the `ladder` key is required, e.g. ladder: #{ kT: [1.0, 1.3, 1.7] }",
        );
    };
    let spec = parse_ladder(lad)?;
    let every = p.opt_uint("exchange_every")?.unwrap_or(100);
    if every == 0 {
        return err("replica_exchange: exchange_every must be ≥ 1 sweep");
    }
    let sample_every = p.opt_uint("sample_every")?.unwrap_or(every);
    if sample_every == 0 || every % sample_every != 0 {
        return err(format!(
            "replica_exchange: sample_every ({sample_every}) must divide exchange_every ({every})"
        ));
    }
    let flips = p.bool_or("flips", true)?;
    let observe = match p.get("observe") {
        None => None,
        Some(v) => Some(v.clone().try_cast::<FnPtr>().ok_or_else(|| {
            Box::<rhai::EvalAltResult>::from(format!(
                "replica_exchange: `observe` must be a function |mesh| #{{ name: value, … }}, got {}",
                super::convert::type_name(v)
            ))
        })?),
    };
    let st = mc.read()?;
    let params: McParams = st.updater.params().clone();
    let n = spec[0].1.len();
    let kts = match spec.iter().find(|(k, _)| k == "kT") {
        Some((_, v)) => v.clone(),
        None => vec![params.kt; n],
    };
    let swap_seed = p.opt_uint("seed")?.unwrap_or(params.seed ^ SWAP_SEED_MIX);
    let threads = match p.opt_uint("threads")? {
        Some(0) => return err("replica_exchange: threads must be ≥ 1"),
        Some(t) => t as usize,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    for (r, &kt) in kts.iter().enumerate() {
        if !(kt > 0.0 && kt.is_finite()) {
            return err(format!(
                "replica_exchange: rung {r} has kT = {kt}; every rung needs kT > 0 (the swap rule uses β = 1/kT; anneal to kT = 0 after the exchange run instead)"
            ));
        }
    }
    let mut rungs = Vec::with_capacity(n);
    let mut interpreted = Vec::with_capacity(n);
    let mut origin_rungs = Vec::with_capacity(n);
    for r in 0..n {
        let mut energy = st.updater.energy.clone();
        let mut c0 = None;
        let mut user = st.user.clone();
        for (k, v) in &spec {
            if k != "kT" {
                apply(k, v[r], &mut energy, &mut c0, &mut user)?;
            }
        }
        let mut native = None;
        let mut interp = None;
        if let Some(u) = &user {
            if st.lowered {
                native = Some(lift(lower::lower_user_energy(rctx, u).map_err(|e| {
                    format!(
                        "replica_exchange: rung {r}: energy function `{}`: {e}",
                        u.fnptr.fn_name()
                    )
                }))?);
            } else {
                interp = Some(u.clone());
            }
        }
        origin_rungs.push(serde_json::json!({
            "kT": kts[r],
            "energy": energy,
            "c0": c0,
            "user_params": user.as_ref().map(|u| format!("{:?}", u.params)),
        }));
        rungs.push(Rung {
            kt: kts[r],
            energy,
            c0,
            user: native,
        });
        interpreted.push(interp);
    }
    let is_interpreted = interpreted.iter().any(|s| s.is_some());
    let start = {
        let mut m = st.mesh.borrow_mut();
        m.refresh();
        m.clone()
    };
    let starts: Vec<Membrane> = (0..n).map(|_| start.clone()).collect();
    let mut ladder = lift(Ladder::new(rungs, starts, &params, swap_seed))?;
    ladder.flips = flips;
    ladder.threads = if is_interpreted {
        if threads > 1 {
            ctx.notice(format!(
                "notice: replica_exchange: the energy function `{}` runs in the Rhai interpreter, which cannot leave the script's thread; the {n} walkers sweep one after the other",
                st.user.as_ref().map_or("", |u| u.fnptr.fn_name())
            ));
        }
        1
    } else {
        threads
    };
    let temperature_only = origin_rungs.iter().all(|o| {
        o["energy"] == origin_rungs[0]["energy"]
            && o["c0"] == origin_rungs[0]["c0"]
            && o["user_params"] == origin_rungs[0]["user_params"]
    });
    let origin = serde_json::json!({
        "rungs": origin_rungs,
        "params": params,
        "user_energy": st.user.as_ref().map(|u| u.fnptr.fn_name().to_string()),
        "nodes": start.n_nodes(),
        "exchange_every": every,
        "sample_every": sample_every,
        "swap_seed": swap_seed,
        "flips": flips,
        "observe": observe.as_ref().map(|f| f.fn_name().to_string()),
    });
    drop(st);
    let h = RexHandle(Rc::new(RefCell::new(RexState {
        ladder,
        template: mc.clone(),
        interpreted,
        every,
        sample_every,
        observe,
        columns: vec!["area".into(), "volume".into(), "reduced_volume".into()],
        samples: vec![Vec::new(); n],
        kts,
        ladder_spec: spec,
        temperature_only,
    })));
    let due = lift(
        ctx.run
            .borrow_mut()
            .ladder_created(&h, origin, every * n as u64),
    )?;
    if let Some(state) = due {
        lift(h.write()?.install(&state))?;
    }
    Ok(h)
}

/// `rex.run(rounds)`: `rounds` exchange rounds (the ones a resumed run has
/// already done are fast-forwarded). Periodic checkpoints and interrupts
/// are taken between rounds.
fn run(rctx: &NativeCallContext, ctx: &Ctx, h: &RexHandle, rounds: INT) -> SResult<()> {
    if rounds < 0 {
        return err(format!("rex.run: rounds ({rounds}) must be ≥ 0"));
    }
    // Bound first: the log's borrow must end before the arms read it.
    let step = ctx.run.borrow_mut().ladder_advance(h, rounds as u64);
    let k = match lift(step)? {
        LadderAdvance::Run(k) => k,
        LadderAdvance::InstallThenRun(state, k) => {
            lift(h.write()?.install(&state))?;
            if !ctx.opts.quiet && !ctx.run.borrow().replaying() {
                if let Some(p) = &ctx.opts.resume {
                    eprintln!(
                        "resumed from {} at exchange round {}",
                        p.display(),
                        h.read()?.rounds()
                    );
                }
            }
            k
        }
    };
    let ce = ctx.opts.checkpoint_every;
    for _ in 0..k {
        // No interrupt inside a round (`observe` runs script code): a
        // checkpoint is only ever of a whole round.
        in_updater(|| h.write()?.round(rctx))?;
        let (done, every, mc) = {
            let st = h.read()?;
            (st.rounds(), st.every, st.template.clone())
        };
        ctx.run.borrow_mut().ladder_swept(h, done);
        let sweeps = done * every;
        if ce > 0 && sweeps / ce > (sweeps - every) / ce {
            let total = ctx.run.borrow().total_sweeps();
            lift(super::api_mc::write_run_checkpoint(
                ctx,
                &mc,
                &ctx.checkpoint_path(total),
            ))?;
        }
        if let Some(signal) = take_stop() {
            return Err(Stopped {
                signal,
                after_sweep: None,
            }
            .into_error(Position::NONE));
        }
    }
    Ok(())
}

fn rung_index(st: &RexState, r: INT) -> SResult<usize> {
    let n = st.kts.len();
    if r < 0 || r as usize >= n {
        return err(format!(
            "replica exchange: rung {r} does not exist (the ladder has {n}: 0 … {})",
            n - 1
        ));
    }
    Ok(r as usize)
}

fn reweighted(st: &RexState, kt: f64) -> SResult<Map> {
    if !(kt > 0.0 && kt.is_finite()) {
        return err(format!("rex.reweight: kT = {kt}; it must be > 0"));
    }
    let m = lift(st.mbar())?;
    let beta = 1.0 / kt;
    let (e, var) = m.energy_moments(beta);
    let mut out = Map::new();
    out.insert("kT".into(), kt.into());
    out.insert("energy".into(), e.into());
    out.insert("energy_var".into(), var.into());
    out.insert("effective_samples".into(), m.effective_samples(beta).into());
    for c in &st.columns {
        let a: Vec<Vec<f64>> = (0..st.kts.len())
            .map(|r| st.column(r, c))
            .collect::<Result<_, _>>()
            .map_err(Box::<rhai::EvalAltResult>::from)?;
        out.insert(c.as_str().into(), lift(m.expectation(beta, &a))?.into());
    }
    Ok(out)
}

/// Register the replica-exchange API.
pub fn register(engine: &mut Engine, ctx: &Rc<Ctx>) {
    engine.register_type_with_name::<RexHandle>("ReplicaExchange");
    let c = ctx.clone();
    engine.register_fn(
        "replica_exchange",
        move |rctx: NativeCallContext, mc: McHandle, opts: Map| -> SResult<RexHandle> {
            make(&rctx, &c, &mc, opts)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "run",
        move |rctx: NativeCallContext, h: &mut RexHandle, rounds: INT| -> SResult<()> {
            run(&rctx, &c, h, rounds)
        },
    );
    let c = ctx.clone();
    engine.register_get("rounds", move |h: &mut RexHandle| -> SResult<INT> {
        match c.run.borrow().ladder_virtual_rounds(h) {
            Some(n) => Ok(n as INT),
            None => Ok(h.read()?.rounds() as INT),
        }
    });
    engine.register_get("rungs", |h: &mut RexHandle| -> SResult<INT> {
        Ok(h.read()?.kts.len() as INT)
    });
    engine.register_get("kT", |h: &mut RexHandle| -> SResult<rhai::Array> {
        Ok(to_array(&h.read()?.kts))
    });
    engine.register_get("acceptance", |h: &mut RexHandle| -> SResult<rhai::Array> {
        Ok(to_array(&h.read()?.ladder.pair_acceptance()))
    });
    engine.register_get("round_trips", |h: &mut RexHandle| -> SResult<rhai::Array> {
        Ok(h.read()?
            .ladder
            .round_trips()
            .iter()
            .map(|&r| Dynamic::from_int(r as INT))
            .collect())
    });
    engine.register_get("history", |h: &mut RexHandle| -> SResult<rhai::Array> {
        Ok(h.read()?
            .ladder
            .history()
            .iter()
            .map(|w| Dynamic::from_array(w.iter().map(|&r| Dynamic::from_int(r as INT)).collect()))
            .collect())
    });
    engine.register_fn(
        "energies",
        |h: &mut RexHandle, r: INT| -> SResult<rhai::Array> {
            let st = h.read()?;
            let r = rung_index(&st, r)?;
            Ok(to_array(&lift(st.column(r, "energy"))?))
        },
    );
    engine.register_fn(
        "samples",
        |h: &mut RexHandle, r: INT, name: &str| -> SResult<rhai::Array> {
            let st = h.read()?;
            let r = rung_index(&st, r)?;
            Ok(to_array(&lift(st.column(r, name))?))
        },
    );
    engine.register_fn("mesh", |h: &mut RexHandle, r: INT| -> SResult<MeshHandle> {
        let st = h.read()?;
        let r = rung_index(&st, r)?;
        let mut m = st.ladder.membrane_at(r).clone();
        m.refresh();
        Ok(MeshHandle(Rc::new(RefCell::new(m))))
    });
    engine.register_fn("reweight", |h: &mut RexHandle, kt: f64| -> SResult<Map> {
        reweighted(&*h.read()?, kt)
    });
    engine.register_fn("reweight", |h: &mut RexHandle, kt: INT| -> SResult<Map> {
        reweighted(&*h.read()?, kt as f64)
    });
    let c = ctx.clone();
    engine.register_fn(
        "write",
        move |h: &mut RexHandle, dir: &str| -> SResult<()> {
            let files = h.read()?.files();
            for (name, text) in files {
                let rel = format!("{}/{name}", dir.trim_end_matches('/'));
                let path = c.write_path("rex.write", &rel)?;
                flippy_io::atomic::write_atomic(&path, text.as_bytes())
                    .or_else(|e| err(format!("rex.write: cannot write {}: {e}", path.display())))?;
            }
            Ok(())
        },
    );
    engine.register_fn("to_string", |h: &mut RexHandle| -> SResult<String> {
        let st = h.read()?;
        Ok(format!(
            "ReplicaExchange: {} rungs (kT {:?}), {} rounds of {} sweeps, swap acceptance {:.3?}, {} round trips",
            st.kts.len(),
            st.kts,
            st.rounds(),
            st.every,
            st.ladder.pair_acceptance(),
            st.ladder.round_trips().len()
        ))
    });
    // Reweighting of any energy series (e.g. from separate runs).
    engine.register_fn(
        "reweight",
        |energies: rhai::Array, kts: rhai::Array, kt: f64| -> SResult<Map> {
            let e: Vec<Vec<f64>> = energies
                .iter()
                .enumerate()
                .map(|(k, s)| numbers(s, &format!("reweight: energies[{k}]")))
                .collect::<SResult<_>>()?;
            let t = numbers(&Dynamic::from_array(kts), "reweight: kTs")?;
            let b: Vec<f64> = t.iter().map(|t| 1.0 / t).collect();
            if !(kt > 0.0 && kt.is_finite()) {
                return err(format!("reweight: kT = {kt}; it must be > 0"));
            }
            let m = lift(Mbar::new(&e, &b))?;
            let (mean, var) = m.energy_moments(1.0 / kt);
            let mut out = Map::new();
            out.insert("energy".into(), mean.into());
            out.insert("energy_var".into(), var.into());
            out.insert(
                "effective_samples".into(),
                m.effective_samples(1.0 / kt).into(),
            );
            out.insert(
                "free_energies".into(),
                Dynamic::from_array(to_array(m.free_energies())),
            );
            Ok(out)
        },
    );
}
