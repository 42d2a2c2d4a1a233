//! Cross-sections: the curve where a plane cuts a surface, and its drawing
//! to scale on labelled axes.

use super::*;
use std::collections::HashMap;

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
) -> Result<Vec<SectionLoop>, RenderError> {
    validate_mesh(positions, triangles)?;
    let n = normalize(plane_normal).ok_or(RenderError::PlaneNormal(plane_normal))?;
    if !plane_offset.is_finite() {
        return Err(RenderError::PlaneOffset(plane_offset));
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
pub(crate) fn plane_basis(n: V3) -> (V3, V3) {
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

/// Axis title in words for the in-plane direction `e` (from [`plane_basis`]
/// for a plane that is `upright` or not; `vertical` for the picture's y axis):
/// "position along x", "height z", or, when `e` is no world axis, what it is.
pub(crate) fn axis_words(e: V3, upright: bool, vertical: bool) -> String {
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        if e[k].abs() > 0.999 {
            let sign = if e[k] < 0.0 { "−" } else { "" };
            return if k == 2 && vertical {
                format!("height {sign}z")
            } else {
                format!("position along {sign}{name}")
            };
        }
    }
    match (upright, vertical) {
        (true, false) => "horizontal position in the cut plane".into(),
        (true, true) => "height (z tilted into the cut plane)".into(),
        (false, false) => "x position, projected onto the cut plane".into(),
        (false, true) => "y position, projected onto the cut plane".into(),
    }
}

pub(crate) fn section_canvas(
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
    // Title and subtitle on top, tick labels and the axis name below.
    let title = if title.trim().is_empty() {
        "cross-section"
    } else {
        title.trim()
    };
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
        "plane n·r = {} with n = ({}, {}, {}); {summary}",
        fmt_sig(offset, 4),
        fmt_sig(n[0], 3),
        fmt_sig(n[1], 3),
        fmt_sig(n[2], 3)
    );
    let base = Layout::new(w, ts);
    let title_lines = base.wrap(title, TITLE_SCALE);
    let sub_lines = base.wrap(&subtitle, 1.0);
    let extra =
        base.extra_lines(title_lines.len(), TITLE_SCALE) + base.extra_lines(sub_lines.len(), 1.0);
    let lay = base
        .top_band(true, 4.4 + extra)
        .bottom_band(true, 3.2)
        .left_chars(8.0)
        .right_band(0.0, 3.0);
    let (ch, lh, pad) = (lay.ch, lay.lh, lay.pad);
    let (top, left, right, bottom) = (lay.top, lay.left, lay.right, lay.bottom);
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
    lay.draw_lines(&mut c, &title_lines, lay.title_y(), TITLE_SCALE, INK);
    let sub_y = pad + 2.9 * lh + lay.extra_lines(title_lines.len(), TITLE_SCALE) * lh;
    lay.draw_lines(&mut c, &sub_lines, sub_y, 1.0, GREY_TEXT);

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
    let upright = n[2].abs() < 0.9;
    c.text(
        left + 0.5 * pw,
        lay.x_label_y(h),
        &axis_words(e1, upright, false),
        ts,
        Anchor::Middle,
        INK,
    );
    c.text(
        left,
        top - 0.5 * lh,
        &axis_words(e2, upright, true),
        ts,
        Anchor::Start,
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
) -> Result<String, RenderError> {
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
) -> Result<Vec<u8>, RenderError> {
    check_size(width, height, 120)?;
    let loops = cross_section(positions, triangles, plane_normal, plane_offset)?;
    let n = normalize(plane_normal).unwrap_or([0.0, 0.0, 1.0]);
    let ts = png_text_scale(width, height);
    let size = (width as f64, Some(height as f64));
    section_canvas(&loops, n, plane_offset, title, size, ts)
        .to_raster()
        .encode_png()
}
