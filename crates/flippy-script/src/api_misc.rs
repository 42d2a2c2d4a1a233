//! Script helpers: regression assertions and small vector math.

use super::convert::{err, number, vec3, SResult};
use super::Ctx;
use rhai::{Array, Dynamic, Engine};
use std::rc::Rc;

/// Register assertions and math helpers.
pub fn register(engine: &mut Engine, _ctx: &Rc<Ctx>) {
    engine.register_fn("assert", |cond: bool, msg: &str| -> SResult<()> {
        if cond {
            Ok(())
        } else {
            err(format!("assertion failed: {msg}"))
        }
    });
    engine.register_fn("assert", |cond: bool| -> SResult<()> {
        if cond {
            Ok(())
        } else {
            err("assertion failed")
        }
    });
    engine.register_fn(
        "assert_near",
        |a: Dynamic, b: Dynamic, tol: Dynamic, msg: &str| assert_near(&a, &b, &tol, Some(msg)),
    );
    engine.register_fn("assert_near", |a: Dynamic, b: Dynamic, tol: Dynamic| {
        assert_near(&a, &b, &tol, None)
    });
    engine.register_fn("dot", |a: Array, b: Array| -> SResult<f64> {
        let (a, b) = (vec3(&a.into(), "dot: a")?, vec3(&b.into(), "dot: b")?);
        Ok(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
    });
    engine.register_fn("cross", |a: Array, b: Array| -> SResult<Array> {
        let (a, b) = (vec3(&a.into(), "cross: a")?, vec3(&b.into(), "cross: b")?);
        Ok(super::convert::to_array(&[
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]))
    });
    engine.register_fn("norm", |a: Array| -> SResult<f64> {
        let a = vec3(&a.into(), "norm")?;
        Ok((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())
    });
    engine.register_fn("sqr", |x: f64| x * x);
}

/// `|a − b| ≤ tol`, else an error quoting both values (and `msg` if given).
fn assert_near(a: &Dynamic, b: &Dynamic, tol: &Dynamic, msg: Option<&str>) -> SResult<()> {
    let (a, b, tol) = (
        number(a, "assert_near: a")?,
        number(b, "assert_near: b")?,
        number(tol, "assert_near: tol")?,
    );
    if (a - b).abs() <= tol {
        return Ok(());
    }
    let what = msg.map(|m| format!("{m}: ")).unwrap_or_default();
    // One format for all four numbers (shortest round-trip, scientific), so
    // the difference and the tolerance compare at a glance at any scale.
    err(format!(
        "assertion failed: {what}|{a:e} − {b:e}| = {:e} > tolerance {tol:e}",
        (a - b).abs()
    ))
}
