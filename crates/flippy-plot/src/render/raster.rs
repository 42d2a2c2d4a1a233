//! The raster back end: an RGB pixel buffer with antialiased strokes,
//! even-odd fills, bitmap text, and PNG encoding; picture size checks.

use super::*;

/// Largest picture side we agree to allocate (a 2× supersampled 8192² mesh
/// render already needs about 1 GiB of buffers).
pub(crate) const MAX_SIDE: u32 = 8192;

pub(crate) fn check_size(width: u32, height: u32, min: u32) -> Result<(), RenderError> {
    if width < min || height < min || width > MAX_SIDE || height > MAX_SIDE {
        return Err(RenderError::ImageSize { width, height, min });
    }
    Ok(())
}

/// Text scale of a PNG plot: the text grows in whole steps with
/// the picture (1 up to ~525 px on the short side, at most 4).
pub(crate) fn png_text_scale(width: u32, height: u32) -> f64 {
    ((width.min(height) as f64 / 350.0).round()).clamp(1.0, 4.0)
}

pub(crate) struct Raster {
    pub(crate) w: usize,
    pub(crate) h: usize,
    pub(crate) px: Vec<Rgb>,
}

impl Raster {
    pub(crate) fn new(w: usize, h: usize, fill: Rgb) -> Self {
        Raster {
            w,
            h,
            px: vec![fill; w * h],
        }
    }

    pub(crate) fn blend(&mut self, x: i64, y: i64, c: Rgb, a: f32) {
        if x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 || a <= 0.0 {
            return;
        }
        let p = &mut self.px[y as usize * self.w + x as usize];
        *p = mix(*p, c, a.min(1.0));
    }

    /// Fills the pixels whose centres lie inside the rectangle.
    pub(crate) fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb) {
        let (xa, xb) = ((x0 - 0.5).ceil() as i64, (x1 - 0.5).ceil() as i64);
        let (ya, yb) = ((y0 - 0.5).ceil() as i64, (y1 - 0.5).ceil() as i64);
        for y in ya.max(0)..yb.min(self.h as i64) {
            for x in xa.max(0)..xb.min(self.w as i64) {
                self.px[y as usize * self.w + x as usize] = c;
            }
        }
    }

    /// Draws `s` in the embedded font with its baseline at `y`, at text
    /// scale `scale` (1 ≈ 10 px type), antialiased.
    pub(crate) fn text(&mut self, x: f64, y: f64, s: &str, scale: f64, c: Rgb, anchor: Anchor) {
        let w = text_width(s) * scale;
        let left = match anchor {
            Anchor::Start => x,
            Anchor::Middle => x - 0.5 * w,
            Anchor::End => x - w,
        };
        let px = PX_PER_SCALE * scale as f32;
        rasterize_text(s, left, y, px, |px, py, k| self.blend(px, py, c, k));
    }

    /// Antialiased stroke of a polyline; joins are not double-darkened because
    /// each pixel takes the largest coverage of any segment.
    pub(crate) fn stroke(&mut self, pts: &[(f64, f64)], closed: bool, width: f64, c: Rgb) {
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
    pub(crate) fn fill_rings(&mut self, rings: &[Vec<(f64, f64)>], c: Rgb, alpha: f32) {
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

    pub(crate) fn encode_png(&self) -> Result<Vec<u8>, RenderError> {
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
                .map_err(|e| RenderError::PngEncoding(e.to_string()))?;
            writer
                .write_image_data(&data)
                .map_err(|e| RenderError::PngEncoding(e.to_string()))?;
        }
        Ok(out)
    }
}

pub(crate) fn dist_to_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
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
