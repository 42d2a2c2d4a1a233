//! The vector scene for plots: primitives collected once, then written as SVG
//! ([`super::svg`]) or rasterised here for PNG.

use super::*;

// Vector scene for plots: built once, written as SVG or rasterised.

pub(crate) enum Prim {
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

pub(crate) struct Canvas {
    pub(crate) w: f64,
    pub(crate) h: f64,
    pub(crate) prims: Vec<Prim>,
}

impl Canvas {
    pub(crate) fn new(w: f64, h: f64) -> Self {
        Canvas {
            w,
            h,
            prims: Vec::new(),
        }
    }

    pub(crate) fn line(&mut self, a: (f64, f64), b: (f64, f64), color: Rgb, width: f64) {
        self.prims.push(Prim::Path {
            pts: vec![a, b],
            closed: false,
            color,
            width,
        });
    }

    pub(crate) fn text(
        &mut self,
        x: f64,
        y: f64,
        text: &str,
        scale: f64,
        anchor: Anchor,
        color: Rgb,
    ) {
        self.prims.push(Prim::Text {
            x,
            y,
            text: text.to_string(),
            scale,
            anchor,
            color,
        });
    }
}

impl Canvas {
    pub(crate) fn to_raster(&self) -> Raster {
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
                } => r.text(*x, *y, text, *scale, *color, *anchor),
            }
        }
        r
    }
}
