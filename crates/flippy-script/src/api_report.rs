//! `report(#{ name: value, ... })`: a script's results, written to
//! `report.json` in the output directory. `flippy run` leaves the file for the
//! user; `flippy ensemble` reads it after each member and puts the numbers in
//! `summary.csv` (a reported series as its block-averaged mean and error).

use super::convert::{err, SResult};
use super::Ctx;
use rhai::{Dynamic, Engine, Map};
use std::cell::RefCell;
use std::rc::Rc;

/// The file `report` writes, under the output directory.
pub const REPORT_FILE: &str = "report.json";

/// A reported value as a number or a series of numbers (finite only: a NaN
/// result is an error that names the key, so a broken member fails visibly).
fn to_json(key: &str, v: &Dynamic) -> SResult<serde_json::Value> {
    let num = |d: &Dynamic, what: &str| -> SResult<f64> {
        let x = if let Some(f) = d.clone().try_cast::<f64>() {
            f
        } else if let Some(i) = d.clone().try_cast::<i64>() {
            i as f64
        } else {
            return err(format!(
                "report: `{key}`{what} must be a number, got {}",
                d.type_name()
            ));
        };
        if !x.is_finite() {
            return err(format!("report: `{key}`{what} is {x}"));
        }
        Ok(x)
    };
    if v.is_array() {
        let a = v.clone().cast::<rhai::Array>();
        let mut out = Vec::with_capacity(a.len());
        for (k, x) in a.iter().enumerate() {
            out.push(serde_json::json!(num(x, &format!("[{k}]"))?));
        }
        Ok(serde_json::Value::Array(out))
    } else {
        Ok(serde_json::json!(num(v, "")?))
    }
}

/// Register `report`.
pub fn register(engine: &mut Engine, ctx: &Rc<Ctx>) {
    // One map per engine (per run): later calls add keys or replace them.
    let reported: Rc<RefCell<serde_json::Map<String, serde_json::Value>>> = Rc::default();
    let c = ctx.clone();
    engine.register_fn("report", move |values: Map| -> SResult<()> {
        let mut r = reported.borrow_mut();
        for (k, v) in &values {
            r.insert(k.to_string(), to_json(k, v)?);
        }
        let text = serde_json::to_string_pretty(&*r).map_err(|e| e.to_string())? + "\n";
        let path = c.out_path(REPORT_FILE);
        match flippy_io::atomic::write_atomic(&path, text.as_bytes()) {
            Ok(()) => Ok(()),
            Err(e) => err(format!("report: cannot write {}: {e}", path.display())),
        }
    });
}
