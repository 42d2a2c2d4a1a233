//! Log–log scatter-and-line plots: several series, each with its own x values, drawn as
//! markers joined by lines on logarithmic axes (e.g. error against cost), with a legend.
//!
//! Built on the parent module's vector scene, so the same plot is written as SVG or PNG.

use super::*;

/// Shape drawn at each point of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// Filled disc.
    Circle,
    /// Filled square.
    Square,
    /// Filled upward triangle.
    Triangle,
    /// Filled diamond.
    Diamond,
}

impl Marker {
    /// All markers, in order of use.
    pub const ALL: [Marker; 4] = [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
    ];

    /// Outline of the marker centred at `(x, y)` with half-size `r`.
    fn ring(self, x: f64, y: f64, r: f64) -> Vec<(f64, f64)> {
        match self {
            Marker::Circle => (0..12)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::PI / 6.0;
                    (x + r * a.cos(), y + r * a.sin())
                })
                .collect(),
            Marker::Square => {
                let s = 0.85 * r;
                vec![
                    (x - s, y - s),
                    (x + s, y - s),
                    (x + s, y + s),
                    (x - s, y + s),
                ]
            }
            Marker::Triangle => vec![
                (x, y - 1.15 * r),
                (x + r, y + 0.75 * r),
                (x - r, y + 0.75 * r),
            ],
            Marker::Diamond => vec![(x, y - 1.2 * r), (x + r, y), (x, y + 1.2 * r), (x - r, y)],
        }
    }
}

/// One series of a [`LogLogPlot`]: points joined in the order given.
#[derive(Clone, Copy, Debug)]
pub struct XySeries<'a> {
    /// Legend entry.
    pub name: &'a str,
    /// `(x, y)` points; those with a non-positive or non-finite coordinate are skipped.
    pub points: &'a [(f64, f64)],
    /// Palette index of the colour.
    pub color: usize,
    /// Marker shape.
    pub marker: Marker,
}

/// A log–log plot of several [`XySeries`] on shared axes, legend on the right.
#[derive(Clone, Copy, Debug)]
pub struct LogLogPlot<'a> {
    /// The series.
    pub series: &'a [XySeries<'a>],
    /// Label under the x axis (may be empty).
    pub x_label: &'a str,
    /// Label above the y axis (may be empty).
    pub y_label: &'a str,
    /// Title across the top (may be empty).
    pub title: &'a str,
}

/// Decade (and, over short spans, 2× and 5×) ticks inside `[lo, hi]` given in log10.
fn log_ticks(lo: f64, hi: f64) -> Ticks {
    let mults: &[f64] = if hi - lo < 2.0 {
        &[1.0, 2.0, 5.0]
    } else {
        &[1.0]
    };
    let step = ((hi - lo) / 6.0).ceil().max(1.0) as i64;
    let mut t = Ticks {
        values: Vec::new(),
        labels: Vec::new(),
    };
    for k in (lo.floor() as i64)..=(hi.ceil() as i64) {
        if mults.len() == 1 && k.rem_euclid(step) != 0 {
            continue;
        }
        for m in mults {
            let v = m * 10f64.powi(k as i32);
            let l = v.log10();
            if l >= lo - 1e-9 && l <= hi + 1e-9 {
                t.values.push(l);
                t.labels.push(fmt_sig(v, 1));
            }
        }
    }
    t
}

impl LogLogPlot<'_> {
    /// The plot as an SVG document (900 × 600 px).
    pub fn svg(&self) -> Result<String, RenderError> {
        Ok(self.canvas(900.0, 600.0, 1.3)?.to_svg())
    }

    /// The plot as PNG bytes of the given size (at least 300×200).
    pub fn png(&self, width: u32, height: u32) -> Result<Vec<u8>, RenderError> {
        super::check_size(width, height, 200)?;
        if width < 300 {
            return Err(RenderError::PlotWidth { width, min: 300 });
        }
        let ts = png_text_scale(width, height);
        self.canvas(width as f64, height as f64, ts)?
            .to_raster()
            .encode_png()
    }

    fn canvas(&self, w: f64, h: f64, ts: f64) -> Result<Canvas, RenderError> {
        if self.series.is_empty() {
            return Err(RenderError::NoSeries);
        }
        let ok = |p: &&(f64, f64)| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite();
        let logs: Vec<Vec<(f64, f64)>> = self
            .series
            .iter()
            .map(|s| {
                s.points
                    .iter()
                    .filter(ok)
                    .map(|p| (p.0.log10(), p.1.log10()))
                    .collect()
            })
            .collect();
        let skipped: usize = self
            .series
            .iter()
            .zip(&logs)
            .map(|(s, l)| s.points.len() - l.len())
            .sum();
        let all = || logs.iter().flatten();
        if all().next().is_none() {
            return Err(RenderError::NoPositivePoints);
        }
        let range = |f: fn(&(f64, f64)) -> f64| {
            let (lo, hi) = all()
                .map(f)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
            let (lo, hi) = if hi - lo < 0.3 {
                let m = 0.5 * (lo + hi);
                (m - 0.15, m + 0.15)
            } else {
                (lo, hi)
            };
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        };
        let (xr, yr) = (range(|p| p.0), range(|p| p.1));

        let mut title = self.title.trim().to_string();
        if skipped > 0 {
            title = format!("{title} ({skipped} non-positive or non-finite points skipped)")
                .trim()
                .to_string();
        }
        let base = Layout::new(w, ts);
        let title_lines = base.wrap(&title, TITLE_SCALE);
        let (ch, lh, pad) = (base.ch, base.lh, base.pad);
        let legend_w = self
            .series
            .iter()
            .map(|s| text_width(s.name) * ts)
            .fold(0.0, f64::max)
            + 30.0 * ts;
        let y_ticks = log_ticks(yr.0, yr.1);
        let x_ticks = log_ticks(xr.0, xr.1);
        let y_chars = y_ticks.max_chars();
        // Title and y label on top, legend on the right, tick labels and x label below.
        let lay = base
            .top_band(
                !title.is_empty(),
                1.8 + base.extra_lines(title_lines.len(), TITLE_SCALE),
            )
            .top_band(true, 1.6)
            .y_tick_band(y_chars)
            .right_band(legend_w, 2.0)
            .bottom_band(true, 1.8)
            .bottom_band(!self.x_label.is_empty(), 1.5);
        let (top, left) = (lay.top, lay.left);
        let (pw, ph) = (lay.plot_w(), lay.plot_h(h));
        if pw < 60.0 || ph < 40.0 {
            return Err(RenderError::TooSmallForLegend);
        }
        let ax = Axes {
            x0: left,
            y0: top,
            w: pw,
            h: ph,
            xr,
            yr,
        };

        let mut c = Canvas::new(w, h);
        lay.draw_lines(&mut c, &title_lines, lay.title_y(), TITLE_SCALE, INK);
        if !self.y_label.is_empty() {
            c.text(left, top - 0.6 * lh, self.y_label, ts, Anchor::Start, INK);
        }
        ax.draw(&mut c, &x_ticks, &y_ticks, true, ts);
        let r = 3.2 * ts;
        for (s, pts) in self.series.iter().zip(&logs) {
            let color: Rgb = series_color(s.color);
            let line: Vec<(f64, f64)> = pts.iter().map(|p| (ax.px(p.0), ax.py(p.1))).collect();
            if line.len() > 1 {
                c.prims.push(Prim::Path {
                    pts: line.clone(),
                    closed: false,
                    color,
                    width: 1.2 * ts,
                });
            }
            for &(x, y) in &line {
                c.prims.push(Prim::Fill {
                    rings: vec![s.marker.ring(x, y, r)],
                    color,
                    alpha: 0.9,
                });
            }
        }
        // Legend: one row per series, swatch line with its marker, then the name.
        let lx = left + pw + 2.0 * ch;
        for (i, s) in self.series.iter().enumerate() {
            let y = top + (i as f64 + 0.8) * 1.5 * lh;
            if y > h - pad {
                c.text(lx, y, "...", ts, Anchor::Start, GREY_TEXT);
                break;
            }
            let color = series_color(s.color);
            let yy = y - 3.5 * ts;
            c.line((lx, yy), (lx + 20.0 * ts, yy), color, 1.2 * ts);
            c.prims.push(Prim::Fill {
                rings: vec![s.marker.ring(lx + 10.0 * ts, yy, r)],
                color,
                alpha: 0.9,
            });
            let name = if logs[i].is_empty() {
                format!("{} (no points)", s.name)
            } else {
                s.name.to_string()
            };
            c.text(lx + 26.0 * ts, y, &name, ts, Anchor::Start, INK);
        }
        if !self.x_label.is_empty() {
            c.text(
                lay.plot_mid_x(),
                lay.x_label_y(h),
                self.x_label,
                ts,
                Anchor::Middle,
                INK,
            );
        }
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decade_ticks_and_short_spans() {
        assert_eq!(log_ticks(-3.2, 0.1).labels, ["0.001", "0.01", "0.1", "1"]);
        assert_eq!(log_ticks(0.0, 0.8).labels, ["1", "2", "5"]);
    }

    #[test]
    fn svg_and_png_are_written_and_bad_points_are_counted() {
        let a = [(1.0, 0.1), (10.0, 0.01), (100.0, 0.001)];
        let b = [(2.0, 0.2), (-1.0, 0.5), (20.0, 0.05)];
        let s = [
            XySeries {
                name: "a",
                points: &a,
                color: 0,
                marker: Marker::Circle,
            },
            XySeries {
                name: "b",
                points: &b,
                color: 1,
                marker: Marker::Triangle,
            },
        ];
        let p = LogLogPlot {
            series: &s,
            x_label: "cost",
            y_label: "error",
            title: "t",
        };
        let svg = p.svg().unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("1 non-positive"));
        let png = p.png(600, 400).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let none = [XySeries {
            name: "z",
            points: &[(0.0, 1.0)],
            color: 0,
            marker: Marker::Square,
        }];
        let e = LogLogPlot { series: &none, ..p }
            .svg()
            .unwrap_err()
            .to_string();
        assert!(e.contains("nothing to plot"), "{e}");
    }
}
