//! Colour: RGB values and the ink colours, the series palette, the colour
//! maps (diverging and sequential) with their scale, and the colour bar.

use super::*;

// Colours.

/// Linear-ish RGB in 0..1 (we blend in sRGB values; good enough for figures).
pub(crate) type Rgb = [f32; 3];

pub(crate) fn rgb8(c: [u8; 3]) -> Rgb {
    [
        c[0] as f32 / 255.0,
        c[1] as f32 / 255.0,
        c[2] as f32 / 255.0,
    ]
}

pub(crate) fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Piecewise-linear map through evenly spaced colour stops, t in 0..1.
pub(crate) fn ramp(stops: &[[u8; 3]], t: f64) -> Rgb {
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (t.floor() as usize).min(stops.len() - 2);
    mix(rgb8(stops[i]), rgb8(stops[i + 1]), (t - i as f64) as f32)
}

/// Diverging blue–white–red: equal steps read as equal changes either side of 0.
pub(crate) const DIVERGING: [[u8; 3]; 7] = [
    [40, 60, 150],
    [70, 130, 195],
    [160, 200, 228],
    [246, 246, 246],
    [240, 180, 150],
    [215, 100, 80],
    [160, 20, 40],
];

/// Sequential dark-violet → teal → yellow, monotone in lightness (viridis-like).
pub(crate) const SEQUENTIAL: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 45, 123],
    [59, 82, 139],
    [44, 114, 142],
    [33, 145, 140],
    [40, 174, 128],
    [94, 201, 98],
    [173, 220, 48],
    [253, 231, 37],
];

/// Colour of nodes whose scalar is NaN: neutral, so it never reads as data.
pub(crate) const NAN_COLOR: Rgb = [0.62, 0.62, 0.62];
/// Membrane colour when nothing is mapped: a soft red-blood-cell salmon.
pub(crate) const BASE_COLOR: Rgb = [0.91, 0.52, 0.46];
pub(crate) const INK: Rgb = [0.13, 0.13, 0.16];
pub(crate) const GREY_TEXT: Rgb = [0.40, 0.40, 0.44];
pub(crate) const GRID: Rgb = [0.89, 0.89, 0.91];
pub(crate) const FRAME: Rgb = [0.55, 0.55, 0.58];
pub(crate) const WHITE: Rgb = [1.0, 1.0, 1.0];

/// Distinct line colours for plot series, in order of use.
pub(crate) const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
];

pub(crate) fn series_color(i: usize) -> Rgb {
    rgb8(PALETTE[i % PALETTE.len()])
}

/// Maps scalars to colours: diverging around 0 when the range straddles 0.
#[derive(Clone, Debug)]
pub(crate) struct ColorScale {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    pub(crate) diverging: bool,
}

impl ColorScale {
    pub(crate) fn new(values: &[f64], range: Option<(f64, f64)>) -> Result<Self, RenderError> {
        let (lo, hi) = match range {
            Some((lo, hi)) => {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(RenderError::ColorRange(lo, hi));
                }
                (lo, hi)
            }
            None => {
                let (lo, hi) = finite_min_max(values.iter().copied())
                    .ok_or(RenderError::NoFiniteColorValues)?;
                if lo < 0.0 && hi > 0.0 {
                    // Symmetric so that equal |values| get equally strong colours.
                    let m = lo.abs().max(hi);
                    (-m, m)
                } else {
                    expand_range(lo, hi)
                }
            }
        };
        Ok(ColorScale {
            lo,
            hi,
            diverging: lo < 0.0 && hi > 0.0,
        })
    }

    /// Position of `v` along the colour bar, 0 at `lo` and 1 at `hi`; for a
    /// diverging scale 0 always sits at the middle, even for lopsided ranges.
    pub(crate) fn t(&self, v: f64) -> f64 {
        if self.diverging {
            if v < 0.0 {
                0.5 - 0.5 * (v / self.lo).min(1.0)
            } else {
                0.5 + 0.5 * (v / self.hi).min(1.0)
            }
        } else {
            ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
        }
    }

    pub(crate) fn color_at_t(&self, t: f64) -> Rgb {
        if self.diverging {
            ramp(&DIVERGING, t)
        } else {
            ramp(&SEQUENTIAL, t)
        }
    }

    pub(crate) fn color(&self, v: f64) -> Rgb {
        if v.is_nan() {
            NAN_COLOR
        } else {
            self.color_at_t(self.t(v))
        }
    }

    /// Labelled values on the colour bar, with their bar positions.
    pub(crate) fn labels(&self) -> Vec<(f64, String)> {
        let mid = if self.diverging {
            0.0
        } else {
            0.5 * (self.lo + self.hi)
        };
        [self.hi, mid, self.lo]
            .iter()
            .map(|&v| (self.t(v), fmt_sig(v, 3)))
            .collect()
    }
}

pub(crate) fn finite_min_max(it: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    it.filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Widens an empty range so that a constant still gets an axis or a colour.
pub(crate) fn expand_range(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    }
}

/// Lines of the colour bar's name, wrapped to the width the bar band can take.
fn bar_label_lines(label: Option<&str>, w: usize, ls: u32) -> Vec<String> {
    match label.map(str::trim).filter(|l| !l.is_empty()) {
        Some(l) => wrap_text(l, (w / 3) as f64 - 2.0 * (w / 60).max(4) as f64, ls as f64),
        None => Vec::new(),
    }
}

pub(crate) fn color_bar_width(
    cs: &ColorScale,
    w: usize,
    label_scale: u32,
    label: Option<&str>,
) -> usize {
    let chars = cs
        .labels()
        .iter()
        .map(|(_, l)| l.chars().count())
        .max()
        .unwrap_or(1);
    let pad = (w / 60).max(4);
    let bar = (w / 45).max(6);
    let ticks = pad
        + bar
        + 4 * label_scale as usize
        + (text_width(&"0".repeat(chars)) as usize) * label_scale as usize
        + pad;
    let name = bar_label_lines(label, w, label_scale)
        .iter()
        .map(|l| (text_width(l) * label_scale as f64).ceil() as usize + 2 * pad)
        .max()
        .unwrap_or(0);
    ticks.max(name)
}

/// Draws the colour bar in the band right of `x_band`, below `top`: the
/// gradient, its tick values and, above it, the name of the quantity.
pub(crate) fn draw_color_bar(
    img: &mut Raster,
    cs: &ColorScale,
    x_band: usize,
    top: usize,
    ls: u32,
    label: Option<&str>,
) {
    let pad = (img.w / 60).max(4) as f64;
    let bar_w = (img.w / 45).max(6) as f64;
    let avail = (img.h - top) as f64;
    let bar_h = (0.5 * avail).max(20.0);
    let x0 = x_band as f64 + pad;
    let y0 = top as f64 + 0.5 * (avail - bar_h);
    let lines = bar_label_lines(label, img.w, ls);
    let line_h = 13.0 * ls as f64;
    for (k, line) in lines.iter().enumerate() {
        let y = y0 - 0.6 * line_h - (lines.len() - 1 - k) as f64 * line_h;
        img.text(x0, y, line, ls as f64, INK, Anchor::Start);
    }
    let rows = bar_h.round() as usize;
    for r in 0..rows {
        let t = 1.0 - (r as f64 + 0.5) / rows as f64;
        let yy = y0 + r as f64;
        img.fill_rect(x0, yy, x0 + bar_w, yy + 1.0, cs.color_at_t(t));
    }
    let frame = [
        (x0, y0),
        (x0 + bar_w, y0),
        (x0 + bar_w, y0 + bar_h),
        (x0, y0 + bar_h),
    ];
    img.stroke(&frame, true, 1.0, FRAME);
    for (t, label) in cs.labels() {
        let yy = y0 + (1.0 - t) * bar_h;
        let xr = x0 + bar_w;
        img.stroke(&[(xr, yy), (xr + 3.0 * ls as f64, yy)], false, 1.0, INK);
        img.text(
            xr + 4.0 * ls as f64 + 1.0,
            yy + 3.5 * ls as f64,
            &label,
            ls as f64,
            INK,
            Anchor::Start,
        );
    }
}
