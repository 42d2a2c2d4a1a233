//! Text: the embedded font (DejaVu Sans) with text widths, glyph layout,
//! rasterisation and line wrapping; text anchors; number formatting for labels.

use ab_glyph::{point, Font, FontRef, Glyph, GlyphId, PxScale, ScaleFont};
use std::sync::OnceLock;

// Number formatting.

/// Drops trailing zeros after a decimal point ("1.50" → "1.5", "2.0" → "2").
pub(crate) fn trim_decimals(s: String) -> String {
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
pub(crate) fn trim_exponent(s: String) -> String {
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", trim_decimals(m.to_string())),
        None => s,
    }
}

/// `v` with about `sig` significant digits, switching to exponent form for
/// very large or small magnitudes so labels stay short.
pub(crate) fn fmt_sig(v: f64, sig: usize) -> String {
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

/// DejaVu Sans, cut down to ASCII, Latin-1, Greek, general punctuation,
/// super- and subscripts, arrows, mathematical operators and ⟨ ⟩ (the
/// pyftsubset command is in `fonts/README.md`); its licence is
/// `fonts/LICENSE-DejaVu.txt`. Embedded so pictures never depend on the
/// fonts installed where flippy runs.
static FONT_BYTES: &[u8] = include_bytes!("../../fonts/DejaVuSans-subset.ttf");

/// Nominal advance of one character at text scale 1, in pixels: the unit in
/// which layouts reserve room for labels (DejaVu Sans digits are 6.4 px wide
/// at 10 px type).
pub(crate) const ADVANCE: usize = 6;

/// Type size in pixels at text scale 1 (SVG writes `font-size = 10 × scale`).
pub(crate) const PX_PER_SCALE: f32 = 10.0;

/// The embedded font, parsed once.
pub(crate) fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("embedded font parses"))
}

/// Whether the font has a glyph for `c` (otherwise it is drawn as the
/// font's empty-box "notdef" glyph, so the gap is visible).
#[cfg(test)]
pub(crate) fn has_glyph(c: char) -> bool {
    font().glyph_id(c).0 != 0
}

/// The glyphs of `s` laid out on a baseline at y = 0 from x = 0, kerned,
/// at `px` pixels per em-ish type size.
pub(crate) fn layout_glyphs(s: &str, px: f32) -> Vec<Glyph> {
    let f = font().as_scaled(PxScale::from(px));
    let mut x = 0.0;
    let mut prev: Option<GlyphId> = None;
    let mut out = Vec::with_capacity(s.len());
    for ch in s.chars() {
        let id = f.glyph_id(ch);
        if let Some(p) = prev {
            x += f.kern(p, id);
        }
        out.push(id.with_scale_and_position(PxScale::from(px), point(x, 0.0)));
        x += f.h_advance(id);
        prev = Some(id);
    }
    out
}

/// Width in pixels of `s` at text scale 1 (10 px type).
pub(crate) fn text_width(s: &str) -> f64 {
    text_width_px(s, PX_PER_SCALE) as f64
}

fn text_width_px(s: &str, px: f32) -> f32 {
    let f = font().as_scaled(PxScale::from(px));
    match layout_glyphs(s, px).last() {
        Some(g) => g.position.x + f.h_advance(g.id),
        None => 0.0,
    }
}

/// Calls `plot(x, y, coverage)` for every pixel the text covers, with the
/// text's left end at `left` and its baseline at `baseline`.
pub(crate) fn rasterize_text(
    s: &str,
    left: f64,
    baseline: f64,
    px: f32,
    mut plot: impl FnMut(i64, i64, f32),
) {
    for mut g in layout_glyphs(s, px) {
        g.position.x += left as f32;
        g.position.y += baseline as f32;
        if let Some(og) = font().outline_glyph(g) {
            let b = og.px_bounds();
            og.draw(|x, y, c| plot(b.min.x as i64 + x as i64, b.min.y as i64 + y as i64, c));
        }
    }
}

/// Splits `s` at spaces into lines no wider than `max_w` pixels at text
/// scale `scale`; a single word wider than that keeps a line of its own.
pub(crate) fn wrap_text(s: &str, max_w: f64, scale: f64) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in s.split_whitespace() {
        let trial = if cur.is_empty() {
            word.to_string()
        } else {
            format!("{cur} {word}")
        };
        if !cur.is_empty() && text_width(&trial) * scale > max_w {
            lines.push(std::mem::replace(&mut cur, word.to_string()));
        } else {
            cur = trial;
        }
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

/// Horizontal placement of text relative to its anchor point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Anchor {
    Start,
    Middle,
    End,
}
