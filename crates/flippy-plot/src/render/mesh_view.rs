//! The shaded mesh view: a z-buffered, supersampled orthographic render of a
//! triangulated surface, optionally coloured by a per-node scalar.

use super::*;

// Mesh rendering.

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
    /// Text drawn across the top (wrapped onto more lines when too wide).
    pub title: Option<String>,
    /// What `color_by` is, with its unit, e.g. "mean curvature H [1/l_min]";
    /// written above the colour bar.
    pub color_label: Option<String>,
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
            color_label: None,
            edges: false,
            shading: Shading::Smooth,
        }
    }
}

/// Supersampling factor per axis; the final image is a box-filtered average.
pub(crate) const SS: usize = 2;
/// Empty border around the fitted mesh, as a fraction of the drawing region.
pub(crate) const MARGIN: f64 = 0.06;

/// Half-width of triangle edge lines, in supersampled pixels.
pub(crate) const EDGE_HALF_WIDTH: f64 = 0.9;
/// Edge lines fade out when the typical triangle edge on screen is shorter
/// than this (supersampled pixels), so a fine mesh reads as a surface rather
/// than a dark tangle of lines. One strength for the whole picture: per
/// triangle fading would show the mesh's size variations as patches.
pub(crate) const EDGE_FADE: (f64, f64) = (8.0, 20.0);
/// Depth jump (in supersampled pixel sizes) that counts as an occluding
/// contour. Large enough that steep but continuous surfaces do not trigger it.
pub(crate) const CONTOUR_DEPTH_PX: f64 = 30.0;

/// Background colour at fraction `t` (0 top, 1 bottom) of the image height:
/// a faint vertical gradient that reads as "paper", not as part of the mesh.
pub(crate) fn background(t: f32) -> Rgb {
    mix([0.985, 0.988, 0.995], [0.89, 0.91, 0.935], t)
}

/// Checks that the mesh can be drawn, naming the first bad node or triangle.
pub(crate) fn validate_mesh(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
) -> Result<(), RenderError> {
    if triangles.is_empty() {
        return Err(RenderError::NoTriangles);
    }
    if let Some((i, p)) = positions
        .iter()
        .enumerate()
        .find(|(_, p)| !p.iter().all(|v| v.is_finite()))
    {
        return Err(RenderError::NonFiniteNode {
            node: i,
            position: *p,
        });
    }
    let n = positions.len();
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&v) = tri.iter().find(|&&v| v as usize >= n) {
            return Err(RenderError::NodeOutOfRange {
                triangle: t,
                nodes: *tri,
                node: v,
                n_nodes: n,
            });
        }
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            return Err(RenderError::RepeatedNode {
                triangle: t,
                nodes: *tri,
            });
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
) -> Result<Vec<u8>, RenderError> {
    render_mesh_raster(positions, triangles, opts)?.encode_png()
}

pub(crate) fn render_mesh_raster(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    opts: &RenderOptions,
) -> Result<Raster, RenderError> {
    check_size(opts.width, opts.height, 16)?;
    validate_mesh(positions, triangles)?;
    let scale = match &opts.color_by {
        Some(v) if v.len() != positions.len() => {
            return Err(RenderError::ColorByLength {
                values: v.len(),
                nodes: positions.len(),
            })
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
    // Long titles wrap onto more lines instead of running off the picture.
    let title_lines = title.map_or(Vec::new(), |t| {
        wrap_text(t, 0.94 * w as f64, title_scale as f64)
    });
    let top_band = (16 * title_scale as usize * title_lines.len()).min(h / 3);
    let bar_band = scale.as_ref().map_or(0, |s| {
        color_bar_width(s, w, label_scale, opts.color_label.as_deref()).min(w / 3)
    });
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
        return Err(RenderError::MeshTooLarge);
    }
    if bw.max(bh) <= 0.0 {
        return Err(RenderError::MeshIsAPoint);
    }
    let fit = 1.0 - 2.0 * MARGIN;
    let s = SS as f64 * (fit * region_w / bw).min(fit * region_h / bh);
    if !s.is_finite() {
        return Err(RenderError::MeshTooLarge);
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

    let line_h = top_band as f64 / title_lines.len().max(1) as f64;
    for (k, line) in title_lines.iter().enumerate() {
        let baseline = (line_h * (k as f64 + 0.5) + 3.5 * title_scale as f64).round();
        img.text(
            w as f64 * 0.5,
            baseline,
            line,
            title_scale as f64,
            INK,
            Anchor::Middle,
        );
    }
    if let Some(cs) = &scale {
        let label = opts.color_label.as_deref();
        draw_color_bar(&mut img, cs, w - bar_band, top_band, label_scale, label);
    }
    Ok(img)
}

/// Median on-screen length of triangle edges (each edge counted per triangle).
pub(crate) fn median_edge_length(screen: &[V3], triangles: &[[u32; 3]]) -> f64 {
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
pub(crate) fn draw_contours(color: &mut [Rgb], depth: &[f64], w: usize, h: usize, jump: f64) {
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
