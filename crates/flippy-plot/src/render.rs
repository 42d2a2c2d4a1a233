//! Pictures for people who would rather look than read.
//!
//! This module owns every picture flippy draws. It works on plain data — node
//! positions as `[f64; 3]`, triangles as `[u32; 3]` node indices, traces as
//! `f64` slices — and depends on none of the engine's types:
//!
//! * [`render_mesh_png`]: a shaded orthographic view of a triangulated surface,
//!   optionally coloured by a per-node scalar (with a colour bar), as PNG bytes.
//! * [`cross_section`], [`cross_section_svg`], [`cross_section_png`]: the outline
//!   where a plane cuts the surface, drawn to scale on labelled axes.
//! * [`TracePlot`], [`trace_plot_svg`], [`trace_plot_png`]: time series such as
//!   energy per sweep, one panel per series or all on shared axes.
//! * [`LogLogPlot`] (in [`loglog`]): series with their own x values as markers and lines
//!   on logarithmic axes, such as error against cost.
//!
//! Everything is drawn by hand: a software z-buffer for meshes, a tiny vector
//! scene for plots that is either written as SVG or rasterised, and a built-in
//! 5×7 bitmap font so PNGs carry titles and numbers without font files.
//! Bad input gives `Err` with a message naming the offending node or triangle;
//! nothing here panics on user data.

pub mod loglog;

pub use loglog::{LogLogPlot, Marker, XySeries};

use std::collections::HashMap;
use std::fmt::Write as _;
use std::str::FromStr;

// ---------------------------------------------------------------------------
// Small vector helpers (plain arrays keep this module free of dependencies).

type V3 = [f64; 3];

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn mul(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Unit vector along `a`, or `None` when `a` has no usable length.
fn normalize(a: V3) -> Option<V3> {
    let n = dot(a, a).sqrt();
    (n.is_finite() && n > 1e-300).then(|| mul(a, 1.0 / n))
}

// ---------------------------------------------------------------------------
// Views.

/// Direction of the default oblique view (object → camera): a three-quarter
/// view from about 35° above the xy-plane, so a biconcave disc lying in that
/// plane shows both its rim and its dimple.
const OBLIQUE: V3 = [0.9, -0.5, 0.7];

/// Where the camera sits, seen from the object (the camera looks back at it).
///
/// `PlusZ` looks down from above with +y up in the picture; every other view
/// keeps +z up. Projection is orthographic, so only the direction matters.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum View {
    /// Camera on the +x side, looking towards −x.
    PlusX,
    /// Camera on the −x side, looking towards +x.
    MinusX,
    /// Camera on the +y side, looking towards −y.
    PlusY,
    /// Camera on the −y side, looking towards +y.
    MinusY,
    /// Camera above (+z), looking down; +y points up in the picture.
    PlusZ,
    /// Camera below (−z), looking up; +y points up in the picture.
    MinusZ,
    /// Three-quarter view from above, along (0.9, −0.5, 0.7).
    #[default]
    Oblique,
    /// Camera along this vector (object → camera); need not be normalised.
    Direction([f64; 3]),
}

impl View {
    /// Unit vector from the object towards the camera.
    pub fn direction(&self) -> Result<[f64; 3], String> {
        let v = match *self {
            View::PlusX => [1.0, 0.0, 0.0],
            View::MinusX => [-1.0, 0.0, 0.0],
            View::PlusY => [0.0, 1.0, 0.0],
            View::MinusY => [0.0, -1.0, 0.0],
            View::PlusZ => [0.0, 0.0, 1.0],
            View::MinusZ => [0.0, 0.0, -1.0],
            View::Oblique => OBLIQUE,
            View::Direction(d) => d,
        };
        normalize(v).ok_or_else(|| format!("view direction {v:?} has no usable length"))
    }
}

const VIEW_FORMS: &str = "x, -x, y, -y, z, -z (a leading + is allowed), oblique, \
                          or a direction such as 1,0.5,0.2";

/// Parses a view name: `x`, `-x`, `+y`, `z`, `oblique`, or a direction
/// `dx,dy,dz` (optionally in parentheses or brackets). Case and spaces are
/// ignored; the error message lists the valid forms.
pub fn parse_view(s: &str) -> Result<View, String> {
    let t: String = s
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect::<String>()
        .to_ascii_lowercase();
    let named = match t.as_str() {
        "x" | "+x" => Some(View::PlusX),
        "-x" => Some(View::MinusX),
        "y" | "+y" => Some(View::PlusY),
        "-y" => Some(View::MinusY),
        "z" | "+z" => Some(View::PlusZ),
        "-z" => Some(View::MinusZ),
        "oblique" | "default" => Some(View::Oblique),
        _ => None,
    };
    if let Some(v) = named {
        return Ok(v);
    }
    let bad = || format!("unknown view '{s}': expected {VIEW_FORMS}");
    let inner = t
        .trim_start_matches(['(', '['])
        .trim_end_matches([')', ']']);
    let parts: Vec<&str> = inner.split(',').collect();
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut d = [0.0; 3];
    for (slot, p) in d.iter_mut().zip(&parts) {
        *slot = p
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(bad)?;
    }
    if normalize(d).is_none() {
        return Err(format!(
            "view direction '{s}' is the zero vector: expected {VIEW_FORMS}"
        ));
    }
    Ok(View::Direction(d))
}

impl FromStr for View {
    type Err = String;
    /// Same as [`parse_view`], so `View` works directly as a CLI argument.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_view(s)
    }
}

/// Orthonormal camera frame: `right` and `up` span the picture, `to_cam`
/// points at the viewer (larger `dot(p, to_cam)` = nearer).
struct Camera {
    to_cam: V3,
    right: V3,
    up: V3,
}

impl Camera {
    fn new(view: &View) -> Result<Self, String> {
        let d = view.direction()?;
        // Keep z up unless we look along z, where z cannot be "up".
        let world_up = if d[2].abs() > 0.99 {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        let right = normalize(cross(world_up, d)).ok_or("degenerate camera frame")?;
        let up = cross(d, right);
        Ok(Camera {
            to_cam: d,
            right,
            up,
        })
    }
}

// ---------------------------------------------------------------------------
// Colours.

/// Linear-ish RGB in 0..1 (we blend in sRGB values; good enough for figures).
type Rgb = [f32; 3];

fn rgb8(c: [u8; 3]) -> Rgb {
    [
        c[0] as f32 / 255.0,
        c[1] as f32 / 255.0,
        c[2] as f32 / 255.0,
    ]
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Piecewise-linear map through evenly spaced colour stops, t in 0..1.
fn ramp(stops: &[[u8; 3]], t: f64) -> Rgb {
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (t.floor() as usize).min(stops.len() - 2);
    mix(rgb8(stops[i]), rgb8(stops[i + 1]), (t - i as f64) as f32)
}

/// Diverging blue–white–red: equal steps read as equal changes either side of 0.
const DIVERGING: [[u8; 3]; 7] = [
    [40, 60, 150],
    [70, 130, 195],
    [160, 200, 228],
    [246, 246, 246],
    [240, 180, 150],
    [215, 100, 80],
    [160, 20, 40],
];

/// Sequential dark-violet → teal → yellow, monotone in lightness (viridis-like).
const SEQUENTIAL: [[u8; 3]; 9] = [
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
const NAN_COLOR: Rgb = [0.62, 0.62, 0.62];
/// Membrane colour when nothing is mapped: a soft red-blood-cell salmon.
const BASE_COLOR: Rgb = [0.91, 0.52, 0.46];
const INK: Rgb = [0.13, 0.13, 0.16];
const GREY_TEXT: Rgb = [0.40, 0.40, 0.44];
const GRID: Rgb = [0.89, 0.89, 0.91];
const FRAME: Rgb = [0.55, 0.55, 0.58];
const WHITE: Rgb = [1.0, 1.0, 1.0];

/// Distinct line colours for plot series, in order of use.
const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
];

fn series_color(i: usize) -> Rgb {
    rgb8(PALETTE[i % PALETTE.len()])
}

/// Maps scalars to colours: diverging around 0 when the range straddles 0.
#[derive(Clone, Debug)]
struct ColorScale {
    lo: f64,
    hi: f64,
    diverging: bool,
}

impl ColorScale {
    fn new(values: &[f64], range: Option<(f64, f64)>) -> Result<Self, String> {
        let (lo, hi) = match range {
            Some((lo, hi)) => {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(format!(
                        "color_range ({lo}, {hi}) must be finite with lo < hi"
                    ));
                }
                (lo, hi)
            }
            None => {
                let (lo, hi) = finite_min_max(values.iter().copied())
                    .ok_or("color_by has no finite values to colour by")?;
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
    fn t(&self, v: f64) -> f64 {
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

    fn color_at_t(&self, t: f64) -> Rgb {
        if self.diverging {
            ramp(&DIVERGING, t)
        } else {
            ramp(&SEQUENTIAL, t)
        }
    }

    fn color(&self, v: f64) -> Rgb {
        if v.is_nan() {
            NAN_COLOR
        } else {
            self.color_at_t(self.t(v))
        }
    }

    /// Labelled values on the colour bar, with their bar positions.
    fn labels(&self) -> Vec<(f64, String)> {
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

fn finite_min_max(it: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    it.filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Widens an empty range so that a constant still gets an axis or a colour.
fn expand_range(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    }
}

// ---------------------------------------------------------------------------
// Number formatting.

/// Drops trailing zeros after a decimal point ("1.50" → "1.5", "2.0" → "2").
fn trim_decimals(s: String) -> String {
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Tidies Rust's `{:e}` output ("1.50e3" → "1.5e3").
fn trim_exponent(s: String) -> String {
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", trim_decimals(m.to_string())),
        None => s,
    }
}

/// `v` with about `sig` significant digits, switching to exponent form for
/// very large or small magnitudes so labels stay short.
fn fmt_sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let sig = sig.max(1);
    let e = v.abs().log10().floor() as i32;
    if !(-3..6).contains(&e) {
        trim_exponent(format!("{:.*e}", sig - 1, v))
    } else {
        let dec = (sig as i32 - 1 - e).max(0) as usize;
        trim_decimals(format!("{v:.dec$}"))
    }
}

/// Axis ticks at "nice" multiples (1, 2 or 5 × 10ᵏ) inside a range.
#[derive(Clone, Debug)]
struct Ticks {
    values: Vec<f64>,
    labels: Vec<String>,
}

impl Ticks {
    fn new(lo: f64, hi: f64, target: usize) -> Self {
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

    fn max_chars(&self) -> usize {
        self.labels
            .iter()
            .map(|l| l.chars().count())
            .max()
            .unwrap_or(1)
    }
}

fn nice_step(raw: f64) -> f64 {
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
fn tick_label(v: f64, step: f64, magnitude: f64) -> String {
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

// ---------------------------------------------------------------------------
// Built-in 5×7 bitmap font. Each row is 5 bits, bit 4 the leftmost column.
// Letters in DESCENDERS are drawn two rows lower so their tails hang below
// the baseline; their first five rows are the x-height body.

const GLYPH_W: usize = 5;
const GLYPH_H: usize = 7;
/// Horizontal advance per character in font pixels (glyph plus one gap).
const ADVANCE: usize = 6;
const DESCENDERS: &str = "gpqy";

#[rustfmt::skip]
const GLYPHS: &[(char, [u8; GLYPH_H])] = &[
    (' ', [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000]),
    ('0', [0b01110, 0b10001, 0b10011, 0b10101, 0b11001, 0b10001, 0b01110]),
    ('1', [0b00100, 0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110]),
    ('2', [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b01000, 0b11111]),
    ('3', [0b11111, 0b00010, 0b00100, 0b00010, 0b00001, 0b10001, 0b01110]),
    ('4', [0b00010, 0b00110, 0b01010, 0b10010, 0b11111, 0b00010, 0b00010]),
    ('5', [0b11111, 0b10000, 0b11110, 0b00001, 0b00001, 0b10001, 0b01110]),
    ('6', [0b00110, 0b01000, 0b10000, 0b11110, 0b10001, 0b10001, 0b01110]),
    ('7', [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b01000, 0b01000]),
    ('8', [0b01110, 0b10001, 0b10001, 0b01110, 0b10001, 0b10001, 0b01110]),
    ('9', [0b01110, 0b10001, 0b10001, 0b01111, 0b00001, 0b00010, 0b01100]),
    ('A', [0b01110, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001]),
    ('B', [0b11110, 0b10001, 0b10001, 0b11110, 0b10001, 0b10001, 0b11110]),
    ('C', [0b01110, 0b10001, 0b10000, 0b10000, 0b10000, 0b10001, 0b01110]),
    ('D', [0b11100, 0b10010, 0b10001, 0b10001, 0b10001, 0b10010, 0b11100]),
    ('E', [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b11111]),
    ('F', [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b10000]),
    ('G', [0b01110, 0b10001, 0b10000, 0b10111, 0b10001, 0b10001, 0b01111]),
    ('H', [0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001]),
    ('I', [0b01110, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110]),
    ('J', [0b00111, 0b00010, 0b00010, 0b00010, 0b00010, 0b10010, 0b01100]),
    ('K', [0b10001, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0b10001]),
    ('L', [0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b11111]),
    ('M', [0b10001, 0b11011, 0b10101, 0b10101, 0b10001, 0b10001, 0b10001]),
    ('N', [0b10001, 0b10001, 0b11001, 0b10101, 0b10011, 0b10001, 0b10001]),
    ('O', [0b01110, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110]),
    ('P', [0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000, 0b10000]),
    ('Q', [0b01110, 0b10001, 0b10001, 0b10001, 0b10101, 0b10010, 0b01101]),
    ('R', [0b11110, 0b10001, 0b10001, 0b11110, 0b10100, 0b10010, 0b10001]),
    ('S', [0b01111, 0b10000, 0b10000, 0b01110, 0b00001, 0b00001, 0b11110]),
    ('T', [0b11111, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100]),
    ('U', [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110]),
    ('V', [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100]),
    ('W', [0b10001, 0b10001, 0b10001, 0b10101, 0b10101, 0b10101, 0b01010]),
    ('X', [0b10001, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0b10001]),
    ('Y', [0b10001, 0b10001, 0b10001, 0b01010, 0b00100, 0b00100, 0b00100]),
    ('Z', [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b11111]),
    ('a', [0b00000, 0b00000, 0b01110, 0b00001, 0b01111, 0b10001, 0b01111]),
    ('b', [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b11110]),
    ('c', [0b00000, 0b00000, 0b01110, 0b10000, 0b10000, 0b10001, 0b01110]),
    ('d', [0b00001, 0b00001, 0b01101, 0b10011, 0b10001, 0b10001, 0b01111]),
    ('e', [0b00000, 0b00000, 0b01110, 0b10001, 0b11111, 0b10000, 0b01110]),
    ('f', [0b00110, 0b01001, 0b01000, 0b11100, 0b01000, 0b01000, 0b01000]),
    ('g', [0b01111, 0b10001, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110]),
    ('h', [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001]),
    ('i', [0b00100, 0b00000, 0b01100, 0b00100, 0b00100, 0b00100, 0b01110]),
    ('j', [0b00010, 0b00000, 0b00110, 0b00010, 0b00010, 0b10010, 0b01100]),
    ('k', [0b10000, 0b10000, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010]),
    ('l', [0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110]),
    ('m', [0b00000, 0b00000, 0b11010, 0b10101, 0b10101, 0b10001, 0b10001]),
    ('n', [0b00000, 0b00000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001]),
    ('o', [0b00000, 0b00000, 0b01110, 0b10001, 0b10001, 0b10001, 0b01110]),
    ('p', [0b11110, 0b10001, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000]),
    ('q', [0b01111, 0b10001, 0b10001, 0b10001, 0b01111, 0b00001, 0b00001]),
    ('r', [0b00000, 0b00000, 0b10110, 0b11001, 0b10000, 0b10000, 0b10000]),
    ('s', [0b00000, 0b00000, 0b01111, 0b10000, 0b01110, 0b00001, 0b11110]),
    ('t', [0b01000, 0b01000, 0b11100, 0b01000, 0b01000, 0b01001, 0b00110]),
    ('u', [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b10011, 0b01101]),
    ('v', [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100]),
    ('w', [0b00000, 0b00000, 0b10001, 0b10001, 0b10101, 0b10101, 0b01010]),
    ('x', [0b00000, 0b00000, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001]),
    ('y', [0b10001, 0b10001, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110]),
    ('z', [0b00000, 0b00000, 0b11111, 0b00010, 0b00100, 0b01000, 0b11111]),
    ('.', [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b01100]),
    (',', [0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b00100, 0b01000]),
    (':', [0b00000, 0b01100, 0b01100, 0b00000, 0b01100, 0b01100, 0b00000]),
    (';', [0b00000, 0b01100, 0b01100, 0b00000, 0b01100, 0b00100, 0b01000]),
    ('-', [0b00000, 0b00000, 0b00000, 0b01110, 0b00000, 0b00000, 0b00000]),
    ('+', [0b00000, 0b00100, 0b00100, 0b11111, 0b00100, 0b00100, 0b00000]),
    ('=', [0b00000, 0b00000, 0b11111, 0b00000, 0b11111, 0b00000, 0b00000]),
    ('(', [0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0b00100, 0b00010]),
    (')', [0b01000, 0b00100, 0b00010, 0b00010, 0b00010, 0b00100, 0b01000]),
    ('[', [0b01110, 0b01000, 0b01000, 0b01000, 0b01000, 0b01000, 0b01110]),
    (']', [0b01110, 0b00010, 0b00010, 0b00010, 0b00010, 0b00010, 0b01110]),
    ('/', [0b00000, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b00000]),
    ('_', [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b11111]),
    ('%', [0b11000, 0b11001, 0b00010, 0b00100, 0b01000, 0b10011, 0b00011]),
    ('<', [0b00010, 0b00100, 0b01000, 0b10000, 0b01000, 0b00100, 0b00010]),
    ('>', [0b01000, 0b00100, 0b00010, 0b00001, 0b00010, 0b00100, 0b01000]),
    ('\'', [0b00100, 0b00100, 0b01000, 0b00000, 0b00000, 0b00000, 0b00000]),
    ('"', [0b01010, 0b01010, 0b01010, 0b00000, 0b00000, 0b00000, 0b00000]),
    ('!', [0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00000, 0b00100]),
    ('?', [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b00000, 0b00100]),
    ('#', [0b01010, 0b01010, 0b11111, 0b01010, 0b11111, 0b01010, 0b01010]),
    ('*', [0b00000, 0b00100, 0b10101, 0b01110, 0b10101, 0b00100, 0b00000]),
    ('^', [0b00100, 0b01010, 0b10001, 0b00000, 0b00000, 0b00000, 0b00000]),
    ('|', [0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100]),
    ('~', [0b00000, 0b00000, 0b01000, 0b10101, 0b00010, 0b00000, 0b00000]),
    ('&', [0b01100, 0b10010, 0b10100, 0b01000, 0b10101, 0b10010, 0b01101]),
    ('°', [0b01100, 0b10010, 0b10010, 0b01100, 0b00000, 0b00000, 0b00000]),
    ('·', [0b00000, 0b00000, 0b00000, 0b01100, 0b01100, 0b00000, 0b00000]),
    ('×', [0b00000, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0b00000]),
    ('−', [0b00000, 0b00000, 0b00000, 0b01110, 0b00000, 0b00000, 0b00000]),
    ('–', [0b00000, 0b00000, 0b00000, 0b11111, 0b00000, 0b00000, 0b00000]),
    ('—', [0b00000, 0b00000, 0b00000, 0b11111, 0b00000, 0b00000, 0b00000]),
];

/// Shown for characters the font lacks, so missing glyphs are visible.
const UNKNOWN_GLYPH: [u8; GLYPH_H] = [
    0b11111, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b11111,
];

/// Rows of the glyph for `c` and how many rows it drops below the line.
fn glyph(c: char) -> ([u8; GLYPH_H], usize) {
    let rows = GLYPHS
        .iter()
        .find(|(g, _)| *g == c)
        .map_or(UNKNOWN_GLYPH, |(_, r)| *r);
    (rows, if DESCENDERS.contains(c) { 2 } else { 0 })
}

/// Width in font pixels of `s` drawn in the bitmap font (scale 1).
fn text_width(s: &str) -> f64 {
    let n = s.chars().count();
    if n == 0 {
        0.0
    } else {
        (n * ADVANCE - 1) as f64
    }
}

// ---------------------------------------------------------------------------
// Raster target shared by meshes and plots.

/// Horizontal placement of text relative to its anchor point.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Anchor {
    Start,
    Middle,
    End,
}

/// Largest picture side we agree to allocate (a 2× supersampled 8192² mesh
/// render already needs about 1 GiB of buffers).
const MAX_SIDE: u32 = 8192;

fn check_size(width: u32, height: u32, min: u32) -> Result<(), String> {
    if width < min || height < min || width > MAX_SIDE || height > MAX_SIDE {
        return Err(format!(
            "image size {width}×{height} is outside {min}..={MAX_SIDE} pixels per side"
        ));
    }
    Ok(())
}

/// Text scale of a PNG plot: the built-in font grows in whole steps with
/// the picture (1 up to ~525 px on the short side, at most 4).
fn png_text_scale(width: u32, height: u32) -> f64 {
    ((width.min(height) as f64 / 350.0).round()).clamp(1.0, 4.0)
}

struct Raster {
    w: usize,
    h: usize,
    px: Vec<Rgb>,
}

impl Raster {
    fn new(w: usize, h: usize, fill: Rgb) -> Self {
        Raster {
            w,
            h,
            px: vec![fill; w * h],
        }
    }

    fn blend(&mut self, x: i64, y: i64, c: Rgb, a: f32) {
        if x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 || a <= 0.0 {
            return;
        }
        let p = &mut self.px[y as usize * self.w + x as usize];
        *p = mix(*p, c, a.min(1.0));
    }

    /// Fills the pixels whose centres lie inside the rectangle.
    fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb) {
        let (xa, xb) = ((x0 - 0.5).ceil() as i64, (x1 - 0.5).ceil() as i64);
        let (ya, yb) = ((y0 - 0.5).ceil() as i64, (y1 - 0.5).ceil() as i64);
        for y in ya.max(0)..yb.min(self.h as i64) {
            for x in xa.max(0)..xb.min(self.w as i64) {
                self.px[y as usize * self.w + x as usize] = c;
            }
        }
    }

    /// Draws `s` with its baseline at `y`, in blocks of `scale` pixels.
    fn text(&mut self, x: f64, y: f64, s: &str, scale: u32, c: Rgb, anchor: Anchor) {
        let sc = scale.max(1) as i64;
        let w = text_width(s) * sc as f64;
        let left = match anchor {
            Anchor::Start => x,
            Anchor::Middle => x - 0.5 * w,
            Anchor::End => x - w,
        }
        .round() as i64;
        let top = y.round() as i64 - GLYPH_H as i64 * sc;
        for (k, ch) in s.chars().enumerate() {
            let (rows, drop) = glyph(ch);
            let gx = left + (k * ADVANCE) as i64 * sc;
            let gy = top + drop as i64 * sc;
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..GLYPH_W {
                    if bits >> (GLYPH_W - 1 - col) & 1 == 1 {
                        for dy in 0..sc {
                            for dx in 0..sc {
                                self.blend(
                                    gx + col as i64 * sc + dx,
                                    gy + r as i64 * sc + dy,
                                    c,
                                    1.0,
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    /// Antialiased stroke of a polyline; joins are not double-darkened because
    /// each pixel takes the largest coverage of any segment.
    fn stroke(&mut self, pts: &[(f64, f64)], closed: bool, width: f64, c: Rgb) {
        if pts.is_empty() {
            return;
        }
        let hw = 0.5 * width.max(1.0);
        let alpha = width.min(1.0) as f32;
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for &(x, y) in pts {
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
        let bx0 = ((x0 - hw - 1.0).floor() as i64).max(0);
        let by0 = ((y0 - hw - 1.0).floor() as i64).max(0);
        let bx1 = ((x1 + hw + 1.0).ceil() as i64).min(self.w as i64 - 1);
        let by1 = ((y1 + hw + 1.0).ceil() as i64).min(self.h as i64 - 1);
        if bx1 < bx0 || by1 < by0 {
            return;
        }
        let bw = (bx1 - bx0 + 1) as usize;
        let mut cov = vec![0f32; bw * (by1 - by0 + 1) as usize];
        let mut segment = |a: (f64, f64), b: (f64, f64)| {
            let sx0 = ((a.0.min(b.0) - hw - 1.0).floor() as i64).max(bx0);
            let sx1 = ((a.0.max(b.0) + hw + 1.0).ceil() as i64).min(bx1);
            let sy0 = ((a.1.min(b.1) - hw - 1.0).floor() as i64).max(by0);
            let sy1 = ((a.1.max(b.1) + hw + 1.0).ceil() as i64).min(by1);
            for y in sy0..=sy1 {
                for x in sx0..=sx1 {
                    let d = dist_to_segment((x as f64 + 0.5, y as f64 + 0.5), a, b);
                    let k = ((hw + 0.5 - d).clamp(0.0, 1.0)) as f32;
                    let slot = &mut cov[(y - by0) as usize * bw + (x - bx0) as usize];
                    *slot = slot.max(k);
                }
            }
        };
        if pts.len() == 1 {
            segment(pts[0], pts[0]);
        }
        for w in pts.windows(2) {
            segment(w[0], w[1]);
        }
        if closed && pts.len() > 2 {
            segment(pts[pts.len() - 1], pts[0]);
        }
        for (i, &k) in cov.iter().enumerate() {
            if k > 0.0 {
                let x = bx0 + (i % bw) as i64;
                let y = by0 + (i / bw) as i64;
                self.blend(x, y, c, k * alpha);
            }
        }
    }

    /// Even-odd scanline fill, so holes (e.g. a ring-shaped section) stay open.
    fn fill_rings(&mut self, rings: &[Vec<(f64, f64)>], c: Rgb, alpha: f32) {
        let mut xs = Vec::new();
        for y in 0..self.h {
            let yc = y as f64 + 0.5;
            xs.clear();
            for ring in rings {
                for (i, &a) in ring.iter().enumerate() {
                    let b = ring[(i + 1) % ring.len()];
                    if (a.1 <= yc) != (b.1 <= yc) {
                        xs.push(a.0 + (yc - a.1) * (b.0 - a.0) / (b.1 - a.1));
                    }
                }
            }
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks_exact(2) {
                let xa = (pair[0] - 0.5).ceil().max(0.0) as i64;
                let xb = ((pair[1] - 0.5).ceil() as i64).min(self.w as i64);
                for x in xa..xb {
                    self.blend(x, y as i64, c, alpha);
                }
            }
        }
    }

    fn encode_png(&self) -> Result<Vec<u8>, String> {
        let mut data = Vec::with_capacity(self.w * self.h * 3);
        for p in &self.px {
            for v in p {
                data.push((v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8);
            }
        }
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc
                .write_header()
                .map_err(|e| format!("PNG encoding failed: {e}"))?;
            writer
                .write_image_data(&data)
                .map_err(|e| format!("PNG encoding failed: {e}"))?;
        }
        Ok(out)
    }
}

fn dist_to_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a.0 + t * dx - p.0, a.1 + t * dy - p.1);
    (qx * qx + qy * qy).sqrt()
}

// ---------------------------------------------------------------------------
// Mesh rendering.

/// How surface normals are chosen for lighting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shading {
    /// One normal per triangle: facets stay visible, handy for judging the mesh.
    Flat,
    /// Node normals interpolated across each triangle, pixel by pixel.
    #[default]
    Smooth,
}

/// Settings for [`render_mesh_png`].
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Image width in pixels (16..=8192).
    pub width: u32,
    /// Image height in pixels (16..=8192).
    pub height: u32,
    /// Where the camera looks from.
    pub view: View,
    /// Optional per-node scalar (one value per position, e.g. mean curvature);
    /// NaN entries are drawn grey. Adds a colour bar on the right.
    pub color_by: Option<Vec<f64>>,
    /// Fixed colour-scale limits `(lo, hi)`, e.g. to compare movie frames;
    /// `None` takes them from `color_by` (symmetric about 0 if values change sign).
    pub color_range: Option<(f64, f64)>,
    /// Text drawn across the top.
    pub title: Option<String>,
    /// Draw thin dark lines along every triangle edge.
    pub edges: bool,
    /// Flat or smooth lighting.
    pub shading: Shading,
}

impl Default for RenderOptions {
    /// 800×800, oblique view, smooth shading, no colour map, no title, no edges.
    fn default() -> Self {
        RenderOptions {
            width: 800,
            height: 800,
            view: View::Oblique,
            color_by: None,
            color_range: None,
            title: None,
            edges: false,
            shading: Shading::Smooth,
        }
    }
}

/// Supersampling factor per axis; the final image is a box-filtered average.
const SS: usize = 2;
/// Empty border around the fitted mesh, as a fraction of the drawing region.
const MARGIN: f64 = 0.06;
const AMBIENT: f32 = 0.22;
/// Key light from the viewer's upper left: gives the shape its relief.
const DIFFUSE: f32 = 0.62;
/// Weak headlight so surfaces turned away from the key light keep detail.
const FILL: f32 = 0.2;
const SPECULAR: f32 = 0.12;
const SHININESS: i32 = 32;
/// Half-width of triangle edge lines, in supersampled pixels.
const EDGE_HALF_WIDTH: f64 = 0.9;
/// Edge lines fade out when the typical triangle edge on screen is shorter
/// than this (supersampled pixels), so a fine mesh reads as a surface rather
/// than a dark tangle of lines. One strength for the whole picture: per
/// triangle fading would show the mesh's size variations as patches.
const EDGE_FADE: (f64, f64) = (8.0, 20.0);
/// Depth jump (in supersampled pixel sizes) that counts as an occluding
/// contour. Large enough that steep but continuous surfaces do not trigger it.
const CONTOUR_DEPTH_PX: f64 = 30.0;

/// Background colour at fraction `t` (0 top, 1 bottom) of the image height:
/// a faint vertical gradient that reads as "paper", not as part of the mesh.
fn background(t: f32) -> Rgb {
    mix([0.985, 0.988, 0.995], [0.89, 0.91, 0.935], t)
}

/// Checks that the mesh can be drawn, naming the first bad node or triangle.
fn validate_mesh(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<(), String> {
    if triangles.is_empty() {
        return Err("mesh has no triangles to draw".into());
    }
    if let Some((i, p)) = positions
        .iter()
        .enumerate()
        .find(|(_, p)| !p.iter().all(|v| v.is_finite()))
    {
        return Err(format!("node {i} has a non-finite position {p:?}"));
    }
    let n = positions.len();
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&v) = tri.iter().find(|&&v| v as usize >= n) {
            return Err(format!(
                "triangle {t} {tri:?} refers to node {v}, but there are only {n} nodes"
            ));
        }
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            return Err(format!("triangle {t} {tri:?} uses the same node twice"));
        }
    }
    Ok(())
}

/// Renders the mesh as a shaded PNG: orthographic projection along the view,
/// z-buffered, lit from the viewer's upper left on both faces (membranes are
/// often seen from inside), fitted to the frame, 2× supersampled.
///
/// Triangles are node-index triples into `positions`. Errors name the first
/// offending node or triangle, or report a bad size or option.
pub fn render_mesh_png(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    opts: &RenderOptions,
) -> Result<Vec<u8>, String> {
    render_mesh_raster(positions, triangles, opts)?.encode_png()
}

fn render_mesh_raster(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    opts: &RenderOptions,
) -> Result<Raster, String> {
    check_size(opts.width, opts.height, 16)?;
    validate_mesh(positions, triangles)?;
    let scale = match &opts.color_by {
        Some(v) if v.len() != positions.len() => {
            return Err(format!(
                "color_by has {} values but the mesh has {} nodes",
                v.len(),
                positions.len()
            ))
        }
        Some(v) => Some(ColorScale::new(v, opts.color_range)?),
        None => None,
    };
    let cam = Camera::new(&opts.view)?;
    let (w, h) = (opts.width as usize, opts.height as usize);

    // Layout: optional title band on top, optional colour bar band on the right.
    let short = w.min(h) as f64;
    let title_scale = ((short / 280.0).round() as u32).clamp(1, 6);
    let label_scale = ((short / 420.0).round() as u32).clamp(1, 4);
    let title = opts.title.as_deref().filter(|t| !t.trim().is_empty());
    let top_band = if title.is_some() {
        (16 * title_scale as usize).min(h / 3)
    } else {
        0
    };
    let bar_band = scale
        .as_ref()
        .map_or(0, |s| color_bar_width(s, w, label_scale).min(w / 3));
    let region_w = (w - bar_band) as f64;
    let region_h = (h - top_band) as f64;

    // Project, then fit the nodes that triangles use into the region.
    let proj: Vec<V3> = positions
        .iter()
        .map(|&p| [dot(p, cam.right), dot(p, cam.up), dot(p, cam.to_cam)])
        .collect();
    let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
    for &v in triangles.iter().flatten() {
        let p = proj[v as usize];
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let (bw, bh) = (hi[0] - lo[0], hi[1] - lo[1]);
    if !(bw.is_finite() && bh.is_finite() && hi[2] - lo[2] < f64::INFINITY) {
        return Err("mesh extent is too large to draw".into());
    }
    if bw.max(bh) <= 0.0 {
        return Err("all nodes used by the triangles sit at one point; nothing to draw".into());
    }
    let fit = 1.0 - 2.0 * MARGIN;
    let s = SS as f64 * (fit * region_w / bw).min(fit * region_h / bh);
    if !s.is_finite() {
        return Err("mesh extent is too large to draw".into());
    }
    let (cx, cy) = (
        SS as f64 * 0.5 * region_w,
        SS as f64 * (top_band as f64 + 0.5 * region_h),
    );
    let (mx, my) = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
    let screen: Vec<V3> = proj
        .iter()
        .map(|p| [cx + (p[0] - mx) * s, cy - (p[1] - my) * s, p[2]])
        .collect();

    // Area-weighted node normals (unnormalised cross products weigh by area).
    let face_n: Vec<V3> = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            cross(sub(b, a), sub(c, a))
        })
        .collect();
    let mut node_n = vec![[0.0; 3]; positions.len()];
    for (t, n) in triangles.iter().zip(&face_n) {
        for &v in t {
            node_n[v as usize] = add(node_n[v as usize], *n);
        }
    }

    let light = normalize(add(
        cam.to_cam,
        add(mul(cam.up, 0.55), mul(cam.right, -0.45)),
    ))
    .unwrap_or(cam.to_cam);
    let half = normalize(add(light, cam.to_cam)).unwrap_or(cam.to_cam);

    let (sw, sh) = (w * SS, h * SS);
    let mut depth = vec![f64::NEG_INFINITY; sw * sh];
    let mut color = vec![[0f32; 3]; sw * sh];

    let edge_alpha = if opts.edges {
        let typical = median_edge_length(&screen, triangles);
        0.55 * ((typical - EDGE_FADE.0) / (EDGE_FADE.1 - EDGE_FADE.0)).clamp(0.0, 1.0) as f32
    } else {
        0.0
    };

    for (ti, tri) in triangles.iter().enumerate() {
        let Some(fnorm) = normalize(face_n[ti]) else {
            continue; // zero-area triangle: nothing to see
        };
        // Both faces are lit: turn every normal towards the viewer.
        let facing = if dot(fnorm, cam.to_cam) >= 0.0 {
            1.0
        } else {
            -1.0
        };
        let fnorm = mul(fnorm, facing);
        let normals = tri.map(|v| match normalize(node_n[v as usize]) {
            Some(n) if dot(n, fnorm) < 0.0 => mul(n, -1.0),
            Some(n) => n,
            None => fnorm,
        });
        let values = tri.map(|v| opts.color_by.as_ref().map_or(0.0, |c| c[v as usize]));
        let [p0, p1, p2] = tri.map(|v| screen[v as usize]);
        let area2 = (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1]);
        if area2.abs() < 1e-12 {
            continue; // seen edge-on
        }
        // Pixel distance to the edge opposite vertex i is weight_i × height_i.
        let heights = [
            area2.abs() / (p2[0] - p1[0]).hypot(p2[1] - p1[1]),
            area2.abs() / (p0[0] - p2[0]).hypot(p0[1] - p2[1]),
            area2.abs() / (p1[0] - p0[0]).hypot(p1[1] - p0[1]),
        ];
        let x0 = (p0[0].min(p1[0]).min(p2[0]).floor().max(0.0)) as usize;
        let x1 = (p0[0].max(p1[0]).max(p2[0]).ceil().min(sw as f64 - 1.0)) as usize;
        let y0 = (p0[1].min(p1[1]).min(p2[1]).floor().max(0.0)) as usize;
        let y1 = (p0[1].max(p1[1]).max(p2[1]).ceil().min(sh as f64 - 1.0)) as usize;
        for y in y0..=y1 {
            let pyc = y as f64 + 0.5;
            for x in x0..=x1 {
                let pxc = x as f64 + 0.5;
                let b0 = ((p1[0] - pxc) * (p2[1] - pyc) - (p2[0] - pxc) * (p1[1] - pyc)) / area2;
                let b1 = ((p2[0] - pxc) * (p0[1] - pyc) - (p0[0] - pxc) * (p2[1] - pyc)) / area2;
                let b2 = 1.0 - b0 - b1;
                if b0 < -1e-9 || b1 < -1e-9 || b2 < -1e-9 {
                    continue;
                }
                let z = b0 * p0[2] + b1 * p1[2] + b2 * p2[2];
                let idx = y * sw + x;
                if z <= depth[idx] {
                    continue;
                }
                depth[idx] = z;
                let n = match opts.shading {
                    Shading::Flat => fnorm,
                    Shading::Smooth => normalize(add(
                        add(mul(normals[0], b0), mul(normals[1], b1)),
                        mul(normals[2], b2),
                    ))
                    .unwrap_or(fnorm),
                };
                let base = match &scale {
                    Some(cs) => cs.color(b0 * values[0] + b1 * values[1] + b2 * values[2]),
                    None => BASE_COLOR,
                };
                let diffuse = dot(n, light).max(0.0) as f32;
                let spec = SPECULAR * (dot(n, half).max(0.0) as f32).powi(SHININESS);
                let fill = dot(n, cam.to_cam).max(0.0) as f32;
                let mut k = AMBIENT + DIFFUSE * diffuse + FILL * fill;
                if scale.is_some() {
                    // Softer relief so shadowed parts still match the colour bar.
                    k = 0.4 + 0.6 * k;
                }
                let mut c = [base[0] * k + spec, base[1] * k + spec, base[2] * k + spec];
                if edge_alpha > 0.0 {
                    let d = (b0 * heights[0]).min(b1 * heights[1]).min(b2 * heights[2]);
                    if d < EDGE_HALF_WIDTH {
                        c = mix(c, INK, edge_alpha);
                    }
                }
                color[idx] = c;
            }
        }
    }

    draw_contours(&mut color, &depth, sw, sh, CONTOUR_DEPTH_PX / s);

    // Box-filter down to the final size, filling uncovered samples with paper.
    let mut img = Raster::new(w, h, WHITE);
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0f32; 3];
            for dy in 0..SS {
                let sy = y * SS + dy;
                let bg = background(sy as f32 / sh as f32);
                for dx in 0..SS {
                    let i = sy * sw + x * SS + dx;
                    let c = if depth[i] > f64::NEG_INFINITY {
                        color[i]
                    } else {
                        bg
                    };
                    for k in 0..3 {
                        acc[k] += c[k];
                    }
                }
            }
            img.px[y * w + x] = acc.map(|v| v / (SS * SS) as f32);
        }
    }

    if let Some(t) = title {
        let baseline = (top_band as f64 * 0.5 + 3.5 * title_scale as f64).round();
        img.text(
            w as f64 * 0.5,
            baseline,
            t,
            title_scale,
            INK,
            Anchor::Middle,
        );
    }
    if let Some(cs) = &scale {
        draw_color_bar(&mut img, cs, w - bar_band, top_band, label_scale);
    }
    Ok(img)
}

/// Median on-screen length of triangle edges (each edge counted per triangle).
fn median_edge_length(screen: &[V3], triangles: &[[u32; 3]]) -> f64 {
    let mut lens: Vec<f64> = triangles
        .iter()
        .flat_map(|t| {
            (0..3).map(move |k| {
                let (a, b) = (screen[t[k] as usize], screen[t[(k + 1) % 3] as usize]);
                (a[0] - b[0]).hypot(a[1] - b[1])
            })
        })
        .collect();
    let mid = lens.len() / 2;
    *lens.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Darkens the silhouette and occluding contours (where a nearer surface
/// passes in front of a farther one): shading alone makes overlapping parts
/// of the same colour hard to tell apart.
fn draw_contours(color: &mut [Rgb], depth: &[f64], w: usize, h: usize, jump: f64) {
    let offsets: [(i64, i64); 8] = [
        (1, 0),
        (-1, 0),
        (0, 1),
        (0, -1),
        (2, 0),
        (-2, 0),
        (0, 2),
        (0, -2),
    ];
    let mut marked = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let d = depth[y * w + x];
            if d == f64::NEG_INFINITY {
                continue;
            }
            let edge = offsets.iter().any(|&(dx, dy)| {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    return true;
                }
                let nd = depth[ny as usize * w + nx as usize];
                // `nd` may be −∞ (background): then this is the silhouette.
                d - nd > jump * (dx.abs() + dy.abs()) as f64
            });
            if edge {
                marked.push(y * w + x);
            }
        }
    }
    for i in marked {
        color[i] = mix(color[i], INK, 0.85);
    }
}

fn color_bar_width(cs: &ColorScale, w: usize, label_scale: u32) -> usize {
    let chars = cs
        .labels()
        .iter()
        .map(|(_, l)| l.chars().count())
        .max()
        .unwrap_or(1);
    let pad = (w / 60).max(4);
    let bar = (w / 45).max(6);
    pad + bar
        + 4 * label_scale as usize
        + (text_width(&"0".repeat(chars)) as usize) * label_scale as usize
        + pad
}

fn draw_color_bar(img: &mut Raster, cs: &ColorScale, x_band: usize, top: usize, ls: u32) {
    let pad = (img.w / 60).max(4) as f64;
    let bar_w = (img.w / 45).max(6) as f64;
    let avail = (img.h - top) as f64;
    let bar_h = (0.5 * avail).max(20.0);
    let x0 = x_band as f64 + pad;
    let y0 = top as f64 + 0.5 * (avail - bar_h);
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
            ls,
            INK,
            Anchor::Start,
        );
    }
}

// ---------------------------------------------------------------------------
// Vector scene for plots: built once, written as SVG or rasterised.

enum Prim {
    /// Axis-aligned rectangle with optional fill and 1-px stroke.
    Rect {
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Option<Rgb>,
        stroke: Option<Rgb>,
    },
    /// Open or closed polyline.
    Path {
        pts: Vec<(f64, f64)>,
        closed: bool,
        color: Rgb,
        width: f64,
    },
    /// Even-odd filled area made of closed rings.
    Fill {
        rings: Vec<Vec<(f64, f64)>>,
        color: Rgb,
        alpha: f32,
    },
    /// Text with its baseline at `y`; `scale` 1 ≈ 10 px type.
    Text {
        x: f64,
        y: f64,
        text: String,
        scale: f64,
        anchor: Anchor,
        color: Rgb,
    },
}

struct Canvas {
    w: f64,
    h: f64,
    prims: Vec<Prim>,
}

/// Horizontal grid/tick lines are snapped to pixel centres so they stay crisp.
fn snap(v: f64) -> f64 {
    v.floor() + 0.5
}

fn svg_color(c: Rgb) -> String {
    let b = c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
    format!("#{:02x}{:02x}{:02x}", b[0], b[1], b[2])
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

fn svg_points(pts: &[(f64, f64)]) -> String {
    let mut s = String::with_capacity(pts.len() * 14);
    for (i, (x, y)) in pts.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        let _ = write!(s, "{x:.2},{y:.2}");
    }
    s
}

impl Canvas {
    fn new(w: f64, h: f64) -> Self {
        Canvas {
            w,
            h,
            prims: Vec::new(),
        }
    }

    fn line(&mut self, a: (f64, f64), b: (f64, f64), color: Rgb, width: f64) {
        self.prims.push(Prim::Path {
            pts: vec![a, b],
            closed: false,
            color,
            width,
        });
    }

    fn text(&mut self, x: f64, y: f64, text: &str, scale: f64, anchor: Anchor, color: Rgb) {
        self.prims.push(Prim::Text {
            x,
            y,
            text: text.to_string(),
            scale,
            anchor,
            color,
        });
    }

    fn to_svg(&self) -> String {
        let (w, h) = (self.w.round(), self.h.round());
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"#
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        for p in &self.prims {
            match p {
                Prim::Rect {
                    x,
                    y,
                    w,
                    h,
                    fill,
                    stroke,
                } => {
                    let fill = fill.map_or("none".into(), svg_color);
                    let stroke = stroke.map_or("none".into(), svg_color);
                    let _ = writeln!(
                        s,
                        r#"<rect x="{x:.2}" y="{y:.2}" width="{w:.2}" height="{h:.2}" fill="{fill}" stroke="{stroke}" stroke-width="1"/>"#
                    );
                }
                Prim::Path {
                    pts,
                    closed,
                    color,
                    width,
                } => {
                    if let ([a, b], false) = (pts.as_slice(), closed) {
                        let _ = writeln!(
                            s,
                            r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="{}" stroke-width="{width:.2}"/>"#,
                            a.0,
                            a.1,
                            b.0,
                            b.1,
                            svg_color(*color)
                        );
                        continue;
                    }
                    let tag = if *closed { "polygon" } else { "polyline" };
                    let _ = writeln!(
                        s,
                        r#"<{tag} points="{}" fill="none" stroke="{}" stroke-width="{width:.2}" stroke-linejoin="round" stroke-linecap="round"/>"#,
                        svg_points(pts),
                        svg_color(*color)
                    );
                }
                Prim::Fill {
                    rings,
                    color,
                    alpha,
                } => {
                    let mut d = String::new();
                    for ring in rings {
                        for (i, (x, y)) in ring.iter().enumerate() {
                            let _ = write!(d, "{}{x:.2},{y:.2} ", if i == 0 { "M" } else { "L" });
                        }
                        d.push_str("Z ");
                    }
                    let _ = writeln!(
                        s,
                        r#"<path d="{}" fill="{}" fill-opacity="{alpha:.2}" fill-rule="evenodd" stroke="none"/>"#,
                        d.trim_end(),
                        svg_color(*color)
                    );
                }
                Prim::Text {
                    x,
                    y,
                    text,
                    scale,
                    anchor,
                    color,
                } => {
                    let anchor = match anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    let _ = writeln!(
                        s,
                        r#"<text x="{x:.2}" y="{y:.2}" font-size="{:.1}" text-anchor="{anchor}" fill="{}">{}</text>"#,
                        10.0 * scale,
                        svg_color(*color),
                        xml_escape(text)
                    );
                }
            }
        }
        s.push_str("</svg>\n");
        s
    }

    fn to_raster(&self) -> Raster {
        let mut r = Raster::new(self.w.round() as usize, self.h.round() as usize, WHITE);
        for p in &self.prims {
            match p {
                Prim::Rect {
                    x,
                    y,
                    w,
                    h,
                    fill,
                    stroke,
                } => {
                    if let Some(f) = fill {
                        r.fill_rect(*x, *y, x + w, y + h, *f);
                    }
                    if let Some(c) = stroke {
                        let pts = [(*x, *y), (x + w, *y), (x + w, y + h), (*x, y + h)];
                        r.stroke(&pts, true, 1.0, *c);
                    }
                }
                Prim::Path {
                    pts,
                    closed,
                    color,
                    width,
                } => r.stroke(pts, *closed, *width, *color),
                Prim::Fill {
                    rings,
                    color,
                    alpha,
                } => r.fill_rings(rings, *color, *alpha),
                Prim::Text {
                    x,
                    y,
                    text,
                    scale,
                    anchor,
                    color,
                } => r.text(*x, *y, text, scale.round().max(1.0) as u32, *color, *anchor),
            }
        }
        r
    }
}

/// A rectangle on the canvas with the data ranges it shows.
struct Axes {
    x0: f64,
    y0: f64,
    w: f64,
    h: f64,
    xr: (f64, f64),
    yr: (f64, f64),
}

impl Axes {
    fn px(&self, x: f64) -> f64 {
        self.x0 + (x - self.xr.0) / (self.xr.1 - self.xr.0) * self.w
    }

    fn py(&self, y: f64) -> f64 {
        self.y0 + self.h - (y - self.yr.0) / (self.yr.1 - self.yr.0) * self.h
    }

    /// Plot background, grid, frame, tick marks and (optionally) x labels.
    fn draw(&self, c: &mut Canvas, xt: &Ticks, yt: &Ticks, x_labels: bool, ts: f64) {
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

// ---------------------------------------------------------------------------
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

const SVG_PLOT_WIDTH: f64 = 900.0;
const SVG_PANEL_HEIGHT: f64 = 190.0;
const SVG_TEXT_SCALE: f64 = 1.3;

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
    pub fn svg(&self) -> Result<String, String> {
        Ok(self.canvas(SVG_PLOT_WIDTH, None, SVG_TEXT_SCALE)?.to_svg())
    }

    /// The plot as PNG bytes of the given size (at least 120×90).
    pub fn png(&self, width: u32, height: u32) -> Result<Vec<u8>, String> {
        check_size(width, height, 90)?;
        if width < 120 {
            return Err(format!(
                "plot width {width} is below the minimum of 120 pixels"
            ));
        }
        let ts = png_text_scale(width, height);
        self.canvas(width as f64, Some(height as f64), ts)?
            .to_raster()
            .encode_png()
    }

    fn canvas(&self, w: f64, h: Option<f64>, ts: f64) -> Result<Canvas, String> {
        if self.series.is_empty() {
            return Err("no series to plot".into());
        }
        if self.x.is_empty() {
            return Err("no x values to plot".into());
        }
        for (name, ys) in self.series {
            if ys.len() != self.x.len() {
                return Err(format!(
                    "series '{name}' has {} values but x has {}",
                    ys.len(),
                    self.x.len()
                ));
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
            return Err("every point is NaN or infinite; nothing to plot".into());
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

        let (ch, lh, pad) = (ADVANCE as f64 * ts, 10.0 * ts, 8.0 * ts);
        let shared = self.layout == PlotLayout::Shared;
        let n_panels = if shared { 1 } else { self.series.len() };
        let mut top = pad;
        if !title.is_empty() {
            top += 1.6 * lh;
        }
        let head = 1.5 * lh;
        let gap = 0.8 * lh;
        let bottom = pad
            + 1.6 * lh
            + if self.x_label.is_empty() {
                0.0
            } else {
                1.5 * lh
            };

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
            return Err(format!(
                "picture is too small for {n_panels} panel(s); make it taller"
            ));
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
        let y_ranges: Vec<(f64, f64)> = panel_sets
            .iter()
            .map(|set| {
                let mm = finite_min_max(set.iter().flat_map(|&i| pts[i].iter().map(|p| p.1)));
                let (lo, hi) = mm.map_or((0.0, 1.0), |(a, b)| expand_range(a, b));
                let padv = 0.06 * (hi - lo);
                (lo - padv, hi + padv)
            })
            .collect();
        let too_big = |r: (f64, f64)| !(r.1 - r.0).is_finite();
        if y_ranges.iter().any(|&r| too_big(r)) {
            return Err("values span too large a range to plot".into());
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
            return Err("x values span too large a range to plot".into());
        }
        let left = pad + y_chars as f64 * ch + 8.0 * ts;
        let right = pad + 4.0 * ch;
        let plot_w = w - left - right;
        if plot_w < 60.0 {
            return Err("picture is too narrow for a plot; make it wider".into());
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
        if !title.is_empty() {
            c.text(w * 0.5, pad + lh, &title, ts * 1.15, Anchor::Middle, INK);
        }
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
                if !line.is_empty() {
                    c.prims.push(Prim::Path {
                        pts: line,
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
                        let s = format!("last {}", fmt_sig(last, 5));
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
                left + 0.5 * plot_w,
                total_h - pad,
                self.x_label,
                ts,
                Anchor::Middle,
                INK,
            );
        }
        Ok(c)
    }
}

/// Keeps at most a min and a max per pixel column for long series whose x
/// never decreases; the drawn envelope is the same, the file far smaller.
fn decimate(pts: &[(f64, f64)], columns: usize) -> Vec<(f64, f64)> {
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
) -> Result<String, String> {
    TracePlot {
        x,
        series,
        x_label,
        title,
        layout: PlotLayout::Panels,
    }
    .svg()
}

/// PNG line plot with one panel per series, text in the built-in font.
pub fn trace_plot_png(
    x: &[f64],
    series: &[(&str, &[f64])],
    x_label: &str,
    title: &str,
    width: u32,
    height: u32,
) -> Result<Vec<u8>, String> {
    TracePlot {
        x,
        series,
        x_label,
        title,
        layout: PlotLayout::Panels,
    }
    .png(width, height)
}

// ---------------------------------------------------------------------------
// Cross-sections.

/// One connected piece of the curve where a plane cuts the surface.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionLoop {
    /// Points on the plane, in order along the curve (one per cut edge).
    pub points: Vec<[f64; 3]>,
    /// True when the curve closes on itself (always, for a closed surface).
    pub closed: bool,
}

/// Cuts the mesh with the plane `n̂·r = plane_offset`, where n̂ is
/// `plane_normal` normalised (so the offset is a signed distance from the
/// origin). Returns the cut as chained loops, empty if the plane misses.
pub fn cross_section(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    plane_normal: [f64; 3],
    plane_offset: f64,
) -> Result<Vec<SectionLoop>, String> {
    validate_mesh(positions, triangles)?;
    let n = normalize(plane_normal)
        .ok_or_else(|| format!("plane normal {plane_normal:?} has no usable length"))?;
    if !plane_offset.is_finite() {
        return Err(format!("plane offset {plane_offset} is not finite"));
    }
    let side: Vec<f64> = positions
        .iter()
        .map(|&p| dot(p, n) - plane_offset)
        .collect();
    // Nodes exactly on the plane count as the positive side, so every cut
    // edge has one strictly negative end and no segment degenerates.
    let above = |v: u32| side[v as usize] >= 0.0;
    let mut point_of: HashMap<(u32, u32), V3> = HashMap::new();
    let mut segments: Vec<[(u32, u32); 2]> = Vec::new();
    for tri in triangles {
        let mut ends = Vec::with_capacity(2);
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            if above(a) != above(b) {
                let key = (a.min(b), a.max(b));
                // Computed from the sorted key so both neighbours agree exactly.
                point_of.entry(key).or_insert_with(|| {
                    let (i, j) = (key.0 as usize, key.1 as usize);
                    let t = side[i] / (side[i] - side[j]);
                    add(positions[i], mul(sub(positions[j], positions[i]), t))
                });
                ends.push(key);
            }
        }
        if ends.len() == 2 {
            segments.push([ends[0], ends[1]]);
        }
    }
    let mut by_edge: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (i, s) in segments.iter().enumerate() {
        for key in s {
            by_edge.entry(*key).or_default().push(i);
        }
    }
    let mut used = vec![false; segments.len()];
    // Follows unused segments from the last key until the chain ends or closes.
    let extend = |keys: &mut Vec<(u32, u32)>, used: &mut Vec<bool>| loop {
        let last = keys[keys.len() - 1];
        let next = by_edge
            .get(&last)
            .and_then(|list| list.iter().copied().find(|&s| !used[s]));
        let Some(s) = next else { break };
        used[s] = true;
        let other = if segments[s][0] == last {
            segments[s][1]
        } else {
            segments[s][0]
        };
        keys.push(other);
        if other == keys[0] {
            break;
        }
    };
    let mut loops = Vec::new();
    for start in 0..segments.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let mut keys = vec![segments[start][0], segments[start][1]];
        extend(&mut keys, &mut used);
        let closed = keys.len() > 2 && keys[0] == keys[keys.len() - 1];
        if closed {
            keys.pop();
        } else {
            // Open curve (surface with a boundary): grow the other end too.
            keys.reverse();
            extend(&mut keys, &mut used);
        }
        loops.push(SectionLoop {
            points: keys.iter().map(|k| point_of[k]).collect(),
            closed,
        });
    }
    Ok(loops)
}

/// In-plane axes for drawing a section: keep world z up when the plane is
/// upright, otherwise x to the right, each pointing along positive world axes.
fn plane_basis(n: V3) -> (V3, V3) {
    if n[2].abs() < 0.9 {
        let e2 = normalize(sub([0.0, 0.0, 1.0], mul(n, n[2]))).unwrap_or([0.0, 0.0, 1.0]);
        let mut e1 = cross(e2, n);
        if e1[0] < -1e-9 || (e1[0].abs() <= 1e-9 && e1[1] < 0.0) {
            e1 = mul(e1, -1.0);
        }
        (e1, e2)
    } else {
        let e1 = normalize(sub([1.0, 0.0, 0.0], mul(n, n[0]))).unwrap_or([1.0, 0.0, 0.0]);
        let mut e2 = cross(n, e1);
        if e2[1] < 0.0 {
            e2 = mul(e2, -1.0);
        }
        (e1, e2)
    }
}

/// "x", "-z", … for axis-aligned directions, else the rounded components.
fn axis_name(e: V3) -> String {
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        if e[k] > 0.999 {
            return name.to_string();
        }
        if e[k] < -0.999 {
            return format!("-{name}");
        }
    }
    format!(
        "({}, {}, {})",
        fmt_sig(e[0], 2),
        fmt_sig(e[1], 2),
        fmt_sig(e[2], 2)
    )
}

fn section_canvas(
    loops: &[SectionLoop],
    n: V3,
    offset: f64,
    title: &str,
    size: (f64, Option<f64>),
    ts: f64,
) -> Canvas {
    let w = size.0;
    let (e1, e2) = plane_basis(n);
    let flat: Vec<(Vec<(f64, f64)>, bool)> = loops
        .iter()
        .map(|l| {
            let p = l.points.iter().map(|&p| (dot(p, e1), dot(p, e2))).collect();
            (p, l.closed)
        })
        .collect();
    let (ch, lh, pad) = (ADVANCE as f64 * ts, 10.0 * ts, 8.0 * ts);
    let top = pad + 4.4 * lh;
    let left = pad + 8.0 * ch;
    let right = pad + 3.0 * ch;
    let bottom = pad + 3.2 * lh;
    // Equal scale on both axes: the section must not look squashed.
    let bounds = finite_min_max(flat.iter().flat_map(|(p, _)| p.iter().map(|q| q.0))).zip(
        finite_min_max(flat.iter().flat_map(|(p, _)| p.iter().map(|q| q.1))),
    );
    let ((ux0, ux1), (uy0, uy1)) = bounds.unwrap_or(((-1.0, 1.0), (-1.0, 1.0)));
    let span = (ux1 - ux0).max(uy1 - uy0).max(1e-12);
    let (hx, hy) = (
        0.5 * (ux1 - ux0) + 0.08 * span,
        0.5 * (uy1 - uy0) + 0.08 * span,
    );
    let pw = (w - left - right).max(10.0);
    // With a free height (SVG) the plot takes the section's aspect ratio,
    // within limits, instead of leaving bands of empty axes.
    let h = size
        .1
        .unwrap_or_else(|| top + bottom + (pw * hy / hx).clamp(0.4 * pw, 1.2 * pw));
    let ph = (h - top - bottom).max(10.0);
    let scale = (pw / (2.0 * hx)).min(ph / (2.0 * hy));
    let (hx, hy) = (0.5 * pw / scale, 0.5 * ph / scale);
    let (mx, my) = (0.5 * (ux0 + ux1), 0.5 * (uy0 + uy1));
    let ax = Axes {
        x0: left,
        y0: top,
        w: pw,
        h: ph,
        xr: (mx - hx, mx + hx),
        yr: (my - hy, my + hy),
    };
    let target = |len: f64| ((len / (9.0 * ch)) as usize).clamp(2, 10);
    let xt = Ticks::new(ax.xr.0, ax.xr.1, target(pw));
    let yt = Ticks::new(ax.yr.0, ax.yr.1, target(ph));

    let mut c = Canvas::new(w, h);
    let title = if title.trim().is_empty() {
        "cross-section"
    } else {
        title.trim()
    };
    c.text(w * 0.5, pad + lh, title, ts * 1.15, Anchor::Middle, INK);
    let n_points: usize = loops.iter().map(|l| l.points.len()).sum();
    let n_closed = loops.iter().filter(|l| l.closed).count();
    let count = |n: usize, what: &str| match n {
        0 => None,
        1 => Some(format!("1 {what} curve")),
        n => Some(format!("{n} {what} curves")),
    };
    let summary = if loops.is_empty() {
        "the plane does not cut the mesh".to_string()
    } else {
        let parts: Vec<String> = [
            count(n_closed, "closed"),
            count(loops.len() - n_closed, "open"),
        ]
        .into_iter()
        .flatten()
        .collect();
        format!("{}, {n_points} points", parts.join(", "))
    };
    let subtitle = format!(
        "plane n.r = {} with n = ({}, {}, {}); {summary}",
        fmt_sig(offset, 4),
        fmt_sig(n[0], 3),
        fmt_sig(n[1], 3),
        fmt_sig(n[2], 3)
    );
    c.text(
        w * 0.5,
        pad + 2.9 * lh,
        &subtitle,
        ts,
        Anchor::Middle,
        GREY_TEXT,
    );

    ax.draw(&mut c, &xt, &yt, true, ts);
    // Through-origin lines help to judge symmetry.
    if ax.xr.0 < 0.0 && ax.xr.1 > 0.0 {
        let x = snap(ax.px(0.0));
        c.line((x, top), (x, top + ph), FRAME, 1.0);
    }
    if ax.yr.0 < 0.0 && ax.yr.1 > 0.0 {
        let y = snap(ax.py(0.0));
        c.line((left, y), (left + pw, y), FRAME, 1.0);
    }
    let to_px = |p: &[(f64, f64)]| -> Vec<(f64, f64)> {
        p.iter().map(|&(a, b)| (ax.px(a), ax.py(b))).collect()
    };
    let rings: Vec<Vec<(f64, f64)>> = flat
        .iter()
        .filter(|(p, closed)| *closed && p.len() > 2)
        .map(|(p, _)| to_px(p))
        .collect();
    if !rings.is_empty() {
        c.prims.push(Prim::Fill {
            rings,
            color: BASE_COLOR,
            alpha: 0.35,
        });
    }
    for (p, closed) in &flat {
        c.prims.push(Prim::Path {
            pts: to_px(p),
            closed: *closed,
            color: [0.62, 0.12, 0.16],
            width: 2.0 * ts.max(1.0) / 1.3,
        });
    }
    c.text(
        left + 0.5 * pw,
        h - pad,
        &axis_name(e1),
        ts,
        Anchor::Middle,
        INK,
    );
    c.text(
        left - 2.0 * ts,
        top - 0.5 * lh,
        &axis_name(e2),
        ts,
        Anchor::End,
        INK,
    );
    c
}

/// SVG drawing (700 px wide, height following the section's shape) of where the plane `n̂·r = plane_offset` cuts the
/// mesh, on equal-scale axes with numbered ticks. A plane that misses the
/// mesh gives a picture saying so; bad input gives `Err`.
pub fn cross_section_svg(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    plane_normal: [f64; 3],
    plane_offset: f64,
    title: &str,
) -> Result<String, String> {
    let loops = cross_section(positions, triangles, plane_normal, plane_offset)?;
    let n = normalize(plane_normal).unwrap_or([0.0, 0.0, 1.0]);
    Ok(section_canvas(
        &loops,
        n,
        plane_offset,
        title,
        (700.0, None),
        SVG_TEXT_SCALE,
    )
    .to_svg())
}

/// Same picture as [`cross_section_svg`], as PNG bytes of the given size.
pub fn cross_section_png(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    plane_normal: [f64; 3],
    plane_offset: f64,
    title: &str,
    width: u32,
    height: u32,
) -> Result<Vec<u8>, String> {
    check_size(width, height, 120)?;
    let loops = cross_section(positions, triangles, plane_normal, plane_offset)?;
    let n = normalize(plane_normal).unwrap_or([0.0, 0.0, 1.0]);
    let ts = png_text_scale(width, height);
    let size = (width as f64, Some(height as f64));
    section_canvas(&loops, n, plane_offset, title, size, ts)
        .to_raster()
        .encode_png()
}

// ---------------------------------------------------------------------------

#[cfg(test)]
mod tests;
