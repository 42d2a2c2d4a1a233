//! Layout: the one place that turns text size into spacing. A plot's picture
//! is a plot area framed by four bands — title (and legend) on top, tick labels
//! and the x label below, y tick labels on the left, legend or colour bar on the
//! right — each measured in multiples of the text's character width and line
//! height, so every chart spaces its text alike.

use super::*;

/// Spacing of one picture: its text metrics and the widths of the bands
/// around the plot area, in pixels. Built with the `*_band` methods, which add
/// to a band in the order called.
/// Text scale of titles relative to labels.
pub(crate) const TITLE_SCALE: f64 = 1.15;
/// Baseline-to-baseline distance of wrapped lines, in line heights.
const LINE_SPACING: f64 = 1.3;

#[derive(Clone, Copy, Debug)]
pub(crate) struct Layout {
    /// Picture width.
    pub(crate) w: f64,
    /// Text scale (1 ≈ 10 px type).
    pub(crate) ts: f64,
    /// Nominal advance of one character (see [`ADVANCE`]).
    pub(crate) ch: f64,
    /// Line height.
    pub(crate) lh: f64,
    /// Padding between the picture's edge and anything drawn.
    pub(crate) pad: f64,
    /// Band above the plot area (padding included).
    pub(crate) top: f64,
    /// Band below the plot area (padding included).
    pub(crate) bottom: f64,
    /// Band left of the plot area (padding included).
    pub(crate) left: f64,
    /// Band right of the plot area (padding included).
    pub(crate) right: f64,
}

impl Layout {
    /// A picture `w` wide with text at scale `ts`: every band starts as padding.
    pub(crate) fn new(w: f64, ts: f64) -> Self {
        let pad = 8.0 * ts;
        Layout {
            w,
            ts,
            ch: ADVANCE as f64 * ts,
            lh: 10.0 * ts,
            pad,
            top: pad,
            bottom: pad,
            left: pad,
            right: pad,
        }
    }

    /// Adds `lines` line heights to the top band when `present`.
    pub(crate) fn top_band(mut self, present: bool, lines: f64) -> Self {
        if present {
            self.top += lines * self.lh;
        }
        self
    }

    /// Adds `lines` line heights to the bottom band when `present`.
    pub(crate) fn bottom_band(mut self, present: bool, lines: f64) -> Self {
        if present {
            self.bottom += lines * self.lh;
        }
        self
    }

    /// Left band for y tick labels of up to `chars` characters and their ticks.
    pub(crate) fn y_tick_band(mut self, chars: usize) -> Self {
        self.left += chars as f64 * self.ch;
        self.left += 8.0 * self.ts;
        self
    }

    /// Adds `chars` character widths to the left band.
    pub(crate) fn left_chars(mut self, chars: f64) -> Self {
        self.left += chars * self.ch;
        self
    }

    /// Adds `px` pixels, then `chars` character widths, to the right band.
    pub(crate) fn right_band(mut self, px: f64, chars: f64) -> Self {
        self.right += px;
        self.right += chars * self.ch;
        self
    }

    /// Width of the plot area.
    pub(crate) fn plot_w(&self) -> f64 {
        self.w - self.left - self.right
    }

    /// Height of the plot area in a picture `h` tall.
    pub(crate) fn plot_h(&self, h: f64) -> f64 {
        h - self.top - self.bottom
    }

    /// Baseline of the title, one line below the top padding.
    pub(crate) fn title_y(&self) -> f64 {
        self.pad + self.lh
    }

    /// Baseline of the x-axis label in a picture `h` tall.
    pub(crate) fn x_label_y(&self, h: f64) -> f64 {
        h - self.pad
    }

    /// `s` wrapped at spaces to the picture's width inside the padding, at
    /// `scale` times the text scale; no lines for an empty `s`.
    pub(crate) fn wrap(&self, s: &str, scale: f64) -> Vec<String> {
        if s.trim().is_empty() {
            return Vec::new();
        }
        wrap_text(s, self.w - 2.0 * self.pad, scale * self.ts)
    }

    /// Line heights taken by the lines after the first of a wrapped text
    /// at `scale` times the text scale.
    pub(crate) fn extra_lines(&self, lines: usize, scale: f64) -> f64 {
        LINE_SPACING * scale * lines.saturating_sub(1) as f64
    }

    /// Draws wrapped lines centred across the picture, the first with its
    /// baseline at `y`.
    pub(crate) fn draw_lines(
        &self,
        c: &mut Canvas,
        lines: &[String],
        y: f64,
        scale: f64,
        color: Rgb,
    ) {
        for (k, line) in lines.iter().enumerate() {
            let yk = y + LINE_SPACING * scale * self.lh * k as f64;
            c.text(
                0.5 * self.w,
                yk,
                line,
                scale * self.ts,
                Anchor::Middle,
                color,
            );
        }
    }

    /// Horizontal centre of the plot area (where axis labels are centred).
    pub(crate) fn plot_mid_x(&self) -> f64 {
        self.left + 0.5 * self.plot_w()
    }
}
