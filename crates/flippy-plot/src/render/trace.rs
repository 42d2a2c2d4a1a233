//! Trace plots: time series against a shared x, one panel per series or all
//! on shared axes with a legend.

use super::*;

// Trace plots.

/// How several series share a trace plot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PlotLayout {
    /// One panel per series, stacked, each with its own y range; x is shared.
    #[default]
    Panels,
    /// All series on one set of axes, with a legend.
    Shared,
}

/// A line plot of one or more series against a common x (e.g. sweep number).
///
/// Non-finite points are skipped (and the title says how many); a plot with
/// no finite point at all is an error. Very long monotone series are reduced
/// to a per-pixel-column min/max envelope, which looks identical.
#[derive(Clone, Copy, Debug)]
pub struct TracePlot<'a> {
    /// Shared x values.
    pub x: &'a [f64],
    /// `(name, values)` pairs, each as long as `x`.
    pub series: &'a [(&'a str, &'a [f64])],
    /// Label under the x axis (may be empty).
    pub x_label: &'a str,
    /// Title across the top (may be empty).
    pub title: &'a str,
    /// Panels or shared axes.
    pub layout: PlotLayout,
}

pub(crate) const SVG_PLOT_WIDTH: f64 = 900.0;
pub(crate) const SVG_PANEL_HEIGHT: f64 = 190.0;
pub(crate) const SVG_TEXT_SCALE: f64 = 1.3;

impl<'a> TracePlot<'a> {
    /// A plot with panels, no labels and no title.
    pub fn new(x: &'a [f64], series: &'a [(&'a str, &'a [f64])]) -> Self {
        TracePlot {
            x,
            series,
            x_label: "",
            title: "",
            layout: PlotLayout::Panels,
        }
    }

    /// The plot as an SVG document (900 px wide, height grows with panels).
    pub fn svg(&self) -> Result<String, RenderError> {
        Ok(self.canvas(SVG_PLOT_WIDTH, None, SVG_TEXT_SCALE)?.to_svg())
    }

    /// The plot as PNG bytes of the given size (at least 120×90).
    pub fn png(&self, width: u32, height: u32) -> Result<Vec<u8>, RenderError> {
        check_size(width, height, 90)?;
        if width < 120 {
            return Err(RenderError::PlotWidth { width, min: 120 });
        }
        let ts = png_text_scale(width, height);
        self.canvas(width as f64, Some(height as f64), ts)?
            .to_raster()
            .encode_png()
    }

    pub(crate) fn canvas(&self, w: f64, h: Option<f64>, ts: f64) -> Result<Canvas, RenderError> {
        if self.series.is_empty() {
            return Err(RenderError::NoSeries);
        }
        if self.x.is_empty() {
            return Err(RenderError::NoXValues);
        }
        for (name, ys) in self.series {
            if ys.len() != self.x.len() {
                return Err(RenderError::SeriesLength {
                    name: name.to_string(),
                    values: ys.len(),
                    x: self.x.len(),
                });
            }
        }
        let pts: Vec<Vec<(f64, f64)>> = self
            .series
            .iter()
            .map(|(_, ys)| {
                self.x
                    .iter()
                    .zip(ys.iter())
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .map(|(a, b)| (*a, *b))
                    .collect()
            })
            .collect();
        let skipped: usize = pts.iter().map(|p| self.x.len() - p.len()).sum();
        if pts.iter().all(|p| p.is_empty()) {
            return Err(RenderError::NoFinitePoints);
        }
        let mut title = self.title.trim().to_string();
        if skipped > 0 {
            let note = format!(
                "({skipped} non-finite point{} skipped)",
                if skipped == 1 { "" } else { "s" }
            );
            title = if title.is_empty() {
                note
            } else {
                format!("{title} {note}")
            };
        }

        // Title on top; tick labels, then the x label, below.
        let title_lines = Layout::new(w, ts).wrap(&title, TITLE_SCALE);
        let lay = Layout::new(w, ts);
        let lay = lay
            .top_band(
                !title.is_empty(),
                1.6 + lay.extra_lines(title_lines.len(), TITLE_SCALE),
            )
            .bottom_band(true, 1.6)
            .bottom_band(!self.x_label.is_empty(), 1.5);
        let (ch, lh, pad, top, bottom) = (lay.ch, lay.lh, lay.pad, lay.top, lay.bottom);
        let shared = self.layout == PlotLayout::Shared;
        let n_panels = if shared { 1 } else { self.series.len() };
        let head = 1.5 * lh;
        let gap = 0.8 * lh;

        // Legend rows (shared layout) wrap to the plot width.
        let legend_item = |name: &str| 22.0 * ts + text_width(name) * ts + 14.0 * ts;
        let legend_rows = if shared {
            let mut rows = 1;
            let mut used = 0.0;
            for (name, _) in self.series {
                let wi = legend_item(name);
                if used > 0.0 && used + wi > w - 2.0 * pad {
                    rows += 1;
                    used = 0.0;
                }
                used += wi;
            }
            rows
        } else {
            0
        };
        let legend_h = legend_rows as f64 * 1.4 * lh + 0.5 * lh;
        let head_total = if shared {
            legend_h
        } else {
            head * n_panels as f64
        };

        let plot_h = match h {
            Some(h) => {
                (h - top - bottom - head_total - gap * (n_panels - 1) as f64) / n_panels as f64
            }
            None => SVG_PANEL_HEIGHT,
        };
        if plot_h < 3.0 * lh {
            return Err(RenderError::TooShortForPanels(n_panels));
        }
        let total_h = h.unwrap_or(
            top + bottom + head_total + n_panels as f64 * plot_h + gap * (n_panels - 1) as f64,
        );

        // Y ranges (padded so lines don't run along the frame) and ticks.
        let y_target = ((plot_h / (3.0 * lh)) as usize).clamp(2, 8);
        let panel_sets: Vec<Vec<usize>> = if shared {
            vec![(0..self.series.len()).collect()]
        } else {
            (0..self.series.len()).map(|i| vec![i]).collect()
        };
        // A panel's range leaves out a start-up transient (see `transient`),
        // which is clipped at the frame and reported in the panel's header.
        let skip: Vec<usize> = panel_sets
            .iter()
            .map(|set| if shared { 0 } else { transient(&pts[set[0]]) })
            .collect();
        let y_ranges: Vec<(f64, f64)> = panel_sets
            .iter()
            .zip(&skip)
            .map(|(set, &k)| {
                let ys = set.iter().flat_map(|&i| pts[i][k..].iter().map(|p| p.1));
                let mm = finite_min_max(ys);
                let (lo, hi) = mm.map_or((0.0, 1.0), |(a, b)| expand_range(a, b));
                let padv = 0.06 * (hi - lo);
                (lo - padv, hi + padv)
            })
            .collect();
        let too_big = |r: (f64, f64)| !(r.1 - r.0).is_finite();
        if y_ranges.iter().any(|&r| too_big(r)) {
            return Err(RenderError::ValueRange);
        }
        let y_ticks: Vec<Ticks> = y_ranges
            .iter()
            .map(|&(lo, hi)| Ticks::new(lo, hi, y_target))
            .collect();
        let y_chars = y_ticks.iter().map(Ticks::max_chars).max().unwrap_or(1);

        let (xlo, xhi) = {
            let mm = finite_min_max(pts.iter().flat_map(|p| p.iter().map(|q| q.0)));
            let (a, b) = mm.unwrap_or((0.0, 1.0));
            expand_range(a, b)
        };
        if too_big((xlo, xhi)) {
            return Err(RenderError::XRange);
        }
        let lay = lay.y_tick_band(y_chars).right_band(0.0, 4.0);
        let (left, plot_w) = (lay.left, lay.plot_w());
        if plot_w < 60.0 {
            return Err(RenderError::TooNarrow);
        }
        // Fewer ticks until the labels (plus some air) fit side by side.
        let mut target = ((plot_w / (10.0 * ch)) as usize).max(2);
        let mut x_ticks = Ticks::new(xlo, xhi, target);
        while target > 1
            && x_ticks.values.len() as f64 * (x_ticks.max_chars() + 3) as f64 * ch > plot_w
        {
            target -= 1;
            x_ticks = Ticks::new(xlo, xhi, target);
        }

        let mut c = Canvas::new(w, total_h);
        lay.draw_lines(&mut c, &title_lines, lay.title_y(), TITLE_SCALE, INK);
        let line_w = 1.0 * ts;
        let mut y_cursor = top;
        if shared {
            // Legend: short line swatch then name, left to right, wrapping.
            let (mut lx, mut ly) = (left, top + lh);
            for (i, (name, _)) in self.series.iter().enumerate() {
                let wi = legend_item(name);
                if lx > left && lx + wi > w - pad {
                    lx = left;
                    ly += 1.4 * lh;
                }
                let yy = ly - 3.5 * ts;
                c.line(
                    (lx, yy),
                    (lx + 16.0 * ts, yy),
                    series_color(i),
                    2.0 * line_w,
                );
                let label = if pts[i].is_empty() {
                    format!("{name} (no finite values)")
                } else {
                    name.to_string()
                };
                c.text(lx + 22.0 * ts, ly, &label, ts, Anchor::Start, INK);
                lx += wi;
            }
            y_cursor += legend_h;
        }
        for (k, set) in panel_sets.iter().enumerate() {
            if !shared {
                y_cursor += head;
            }
            let ax = Axes {
                x0: left,
                y0: y_cursor,
                w: plot_w,
                h: plot_h,
                xr: (xlo, xhi),
                yr: y_ranges[k],
            };
            ax.draw(&mut c, &x_ticks, &y_ticks[k], k + 1 == n_panels, ts);
            for &i in set {
                let data = decimate(&pts[i], plot_w.max(1.0) as usize);
                let line: Vec<(f64, f64)> =
                    data.iter().map(|&(a, b)| (ax.px(a), ax.py(b))).collect();
                for piece in ax.clip(&line) {
                    c.prims.push(Prim::Path {
                        pts: piece,
                        closed: false,
                        color: series_color(i),
                        width: line_w,
                    });
                }
            }
            if !shared {
                let i = set[0];
                let name = self.series[i].0;
                let base = y_cursor - 0.45 * lh;
                c.text(left, base, name, ts, Anchor::Start, series_color(i));
                match pts[i].last() {
                    Some(&(_, last)) => {
                        let mut s = format!("last {}", fmt_sig(last, 5));
                        if skip[k] > 0 {
                            let far =
                                pts[i][..skip[k]]
                                    .iter()
                                    .map(|p| p.1)
                                    .fold(f64::NAN, |a, v| {
                                        if (v - last).abs() > (a - last).abs() || a.is_nan() {
                                            v
                                        } else {
                                            a
                                        }
                                    });
                            let n = skip[k];
                            s = format!(
                                "first {n} sample{} off scale (to {}), {s}",
                                if n == 1 { "" } else { "s" },
                                fmt_sig(far, 4)
                            );
                        }
                        c.text(left + plot_w, base, &s, ts, Anchor::End, GREY_TEXT);
                    }
                    None => c.text(
                        left + 0.5 * plot_w,
                        y_cursor + 0.5 * plot_h,
                        "no finite values",
                        ts,
                        Anchor::Middle,
                        GREY_TEXT,
                    ),
                }
            }
            y_cursor += plot_h + gap;
        }
        if !self.x_label.is_empty() {
            c.text(
                lay.plot_mid_x(),
                lay.x_label_y(total_h),
                self.x_label,
                ts,
                Anchor::Middle,
                INK,
            );
        }
        Ok(c)
    }
}

/// How many leading points form a start-up transient that would flatten the
/// rest of the trace (e.g. the energy of a freshly deflated vesicle): the
/// leading run of points lying more than twice the settled range outside the
/// range of the last three quarters, if that run is at most a quarter of the
/// series. 0 when there is none, or fewer than 8 points.
pub(crate) fn transient(pts: &[(f64, f64)]) -> usize {
    let n = pts.len();
    if n < 8 {
        return 0;
    }
    let Some((lo, hi)) = finite_min_max(pts[n / 4..].iter().map(|p| p.1)) else {
        return 0;
    };
    let span = (hi - lo).max(1e-12 * lo.abs().max(hi.abs()));
    let k = pts
        .iter()
        .take_while(|p| p.1 < lo - 2.0 * span || p.1 > hi + 2.0 * span)
        .count();
    if k <= n / 4 {
        k
    } else {
        0
    }
}

/// Keeps at most a min and a max per pixel column for long series whose x
/// never decreases; the drawn envelope is the same, the file far smaller.
pub(crate) fn decimate(pts: &[(f64, f64)], columns: usize) -> Vec<(f64, f64)> {
    let monotone = pts.windows(2).all(|w| w[1].0 >= w[0].0);
    if pts.len() <= 4 * columns || !monotone || columns == 0 {
        return pts.to_vec();
    }
    let (x0, x1) = (pts[0].0, pts[pts.len() - 1].0);
    let span = (x1 - x0).max(f64::MIN_POSITIVE);
    let mut out = Vec::with_capacity(2 * columns + 2);
    let mut start = 0;
    while start < pts.len() {
        let col = (((pts[start].0 - x0) / span) * columns as f64) as usize;
        let mut end = start + 1;
        while end < pts.len() && (((pts[end].0 - x0) / span) * columns as f64) as usize == col {
            end += 1;
        }
        let chunk = &pts[start..end];
        let (mut imin, mut imax) = (0, 0);
        for (j, p) in chunk.iter().enumerate() {
            if p.1 < chunk[imin].1 {
                imin = j;
            }
            if p.1 > chunk[imax].1 {
                imax = j;
            }
        }
        // Keep the column's first and last points too, so joins stay true.
        let mut keep = [0, imin.min(imax), imin.max(imax), chunk.len() - 1];
        keep.sort_unstable();
        let mut prev = usize::MAX;
        for j in keep {
            if j != prev {
                out.push(chunk[j]);
                prev = j;
            }
        }
        start = end;
    }
    out
}

/// SVG line plot with one panel per series (see [`TracePlot`] for shared axes).
pub fn trace_plot_svg(
    x: &[f64],
    series: &[(&str, &[f64])],
    x_label: &str,
    title: &str,
) -> Result<String, RenderError> {
    TracePlot {
        x,
        series,
        x_label,
        title,
        layout: PlotLayout::Panels,
    }
    .svg()
}

/// PNG line plot with one panel per series, text in the embedded font.
pub fn trace_plot_png(
    x: &[f64],
    series: &[(&str, &[f64])],
    x_label: &str,
    title: &str,
    width: u32,
    height: u32,
) -> Result<Vec<u8>, RenderError> {
    TracePlot {
        x,
        series,
        x_label,
        title,
        layout: PlotLayout::Panels,
    }
    .png(width, height)
}
