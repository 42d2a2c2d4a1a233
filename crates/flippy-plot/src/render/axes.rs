//! Axes: "nice" linear tick positions and labels, and the rectangle on the
//! canvas that maps data to pixels and draws its grid, frame and ticks.

use super::*;

/// Axis ticks at "nice" multiples (1, 2 or 5 × 10ᵏ) inside a range.
#[derive(Clone, Debug)]
pub(crate) struct Ticks {
    pub(crate) values: Vec<f64>,
    pub(crate) labels: Vec<String>,
}

impl Ticks {
    pub(crate) fn new(lo: f64, hi: f64, target: usize) -> Self {
        let step = nice_step((hi - lo) / target.max(1) as f64);
        let mut values = Vec::new();
        if step.is_finite() && step > 0.0 {
            let first = (lo / step - 1e-9).ceil() as i64;
            let last = (hi / step + 1e-9).floor() as i64;
            // The range is at most a few target steps wide, so this is short.
            for k in first..=last.min(first + 1000) {
                values.push(k as f64 * step);
            }
        }
        let mag = lo.abs().max(hi.abs());
        let labels = values.iter().map(|&v| tick_label(v, step, mag)).collect();
        Ticks { values, labels }
    }

    pub(crate) fn max_chars(&self) -> usize {
        self.labels
            .iter()
            .map(|l| l.chars().count())
            .max()
            .unwrap_or(1)
    }
}

pub(crate) fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    let f = raw / p;
    let m = if f < 1.5 {
        1.0
    } else if f < 3.0 {
        2.0
    } else if f < 7.0 {
        5.0
    } else {
        10.0
    };
    m * p
}

/// Shortest label that still tells neighbouring ticks apart.
pub(crate) fn tick_label(v: f64, step: f64, magnitude: f64) -> String {
    if v.abs() < step * 1e-6 {
        return "0".into();
    }
    let step_exp = (step.log10() + 1e-9).floor();
    if !(1e-3..1e6).contains(&magnitude) {
        let e = v.abs().log10().floor();
        let digits = ((e - step_exp).max(0.0) as usize).min(8);
        trim_exponent(format!("{:.*e}", digits, v))
    } else {
        let dec = (-step_exp).max(0.0) as usize;
        trim_decimals(format!("{v:.dec$}"))
    }
}

/// Horizontal grid/tick lines are snapped to pixel centres so they stay crisp.
pub(crate) fn snap(v: f64) -> f64 {
    v.floor() + 0.5
}

/// A rectangle on the canvas with the data ranges it shows.
pub(crate) struct Axes {
    pub(crate) x0: f64,
    pub(crate) y0: f64,
    pub(crate) w: f64,
    pub(crate) h: f64,
    pub(crate) xr: (f64, f64),
    pub(crate) yr: (f64, f64),
}

impl Axes {
    pub(crate) fn px(&self, x: f64) -> f64 {
        self.x0 + (x - self.xr.0) / (self.xr.1 - self.xr.0) * self.w
    }

    pub(crate) fn py(&self, y: f64) -> f64 {
        self.y0 + self.h - (y - self.yr.0) / (self.yr.1 - self.yr.0) * self.h
    }

    /// Pieces of the polyline `pts` (pixels) inside the axes' rectangle:
    /// segments are cut where they cross the frame (Liang–Barsky), so data
    /// off scale does not run over labels.
    pub(crate) fn clip(&self, pts: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
        let (x0, y0, x1, y1) = (self.x0, self.y0, self.x0 + self.w, self.y0 + self.h);
        let inside = |p: (f64, f64)| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1;
        let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut cur: Vec<(f64, f64)> = Vec::new();
        if pts.len() == 1 && inside(pts[0]) {
            return vec![pts.to_vec()];
        }
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            let mut visible = true;
            for (p, q) in [
                (-dx, a.0 - x0),
                (dx, x1 - a.0),
                (-dy, a.1 - y0),
                (dy, y1 - a.1),
            ] {
                if p == 0.0 {
                    if q < 0.0 {
                        visible = false;
                    }
                } else {
                    let r = q / p;
                    if p < 0.0 {
                        t0 = t0.max(r);
                    } else {
                        t1 = t1.min(r);
                    }
                }
            }
            if !visible || t0 > t1 {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
                continue;
            }
            let pa = if t0 > 0.0 {
                (a.0 + t0 * dx, a.1 + t0 * dy)
            } else {
                a
            };
            let pb = if t1 < 1.0 {
                (a.0 + t1 * dx, a.1 + t1 * dy)
            } else {
                b
            };
            if cur.is_empty() || t0 > 0.0 {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur = vec![pa];
            }
            cur.push(pb);
            if t1 < 1.0 {
                out.push(std::mem::take(&mut cur));
            }
        }
        if cur.len() > 1 {
            out.push(cur);
        }
        out
    }

    /// Plot background, grid, frame, tick marks and (optionally) x labels.
    pub(crate) fn draw(&self, c: &mut Canvas, xt: &Ticks, yt: &Ticks, x_labels: bool, ts: f64) {
        c.prims.push(Prim::Rect {
            x: self.x0,
            y: self.y0,
            w: self.w,
            h: self.h,
            fill: Some([0.995, 0.995, 1.0]),
            stroke: None,
        });
        let tick = 4.0 * ts;
        let bottom = self.y0 + self.h;
        for (v, label) in xt.values.iter().zip(&xt.labels) {
            let x = snap(self.px(*v));
            c.line((x, self.y0), (x, bottom), GRID, 1.0);
            c.line((x, bottom), (x, bottom + tick), FRAME, 1.0);
            if x_labels {
                c.text(x, bottom + tick + 10.0 * ts, label, ts, Anchor::Middle, INK);
            }
        }
        for (v, label) in yt.values.iter().zip(&yt.labels) {
            let y = snap(self.py(*v));
            c.line((self.x0, y), (self.x0 + self.w, y), GRID, 1.0);
            c.line((self.x0 - tick, y), (self.x0, y), FRAME, 1.0);
            c.text(
                self.x0 - tick - 2.0 * ts,
                y + 3.5 * ts,
                label,
                ts,
                Anchor::End,
                INK,
            );
        }
        c.prims.push(Prim::Rect {
            x: snap(self.x0),
            y: snap(self.y0),
            w: self.w.round(),
            h: self.h.round(),
            fill: None,
            stroke: Some(FRAME),
        });
    }
}
