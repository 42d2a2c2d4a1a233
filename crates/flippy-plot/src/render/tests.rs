//! Unit tests of `render`.

use super::*;
use std::collections::HashMap;

/// Unit icosphere: icosahedron with each triangle split `levels` times.
fn icosphere(levels: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pos: Vec<[f64; 3]> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| normalize(p).unwrap())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::with_capacity(tris.len() * 4);
        for t in &tris {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                m[k] = *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let p = add(pos[a as usize], pos[b as usize]);
                    pos.push(normalize(p).unwrap());
                    (pos.len() - 1) as u32
                });
            }
            next.push([t[0], m[0], m[2]]);
            next.push([t[1], m[1], m[0]]);
            next.push([t[2], m[2], m[1]]);
            next.push(m);
        }
        tris = next;
    }
    (pos, tris)
}

fn decode(png_bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(png_bytes);
    let mut reader = dec.read_info().expect("valid PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("valid PNG data");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Whether pixel (x, y) differs visibly from the paper background.
fn is_ink(img: &[u8], w: u32, h: u32, x: u32, y: u32) -> bool {
    let i = ((y * w + x) * 3) as usize;
    // Background of the final pixel = average of its supersampled rows.
    let bg = mix(
        background((y as f32 * 2.0 + 0.0) / (2.0 * h as f32)),
        background((y as f32 * 2.0 + 1.0) / (2.0 * h as f32)),
        0.5,
    );
    (0..3).any(|k| (img[i + k] as f32 - bg[k] * 255.0).abs() > 6.0)
}

#[test]
fn mesh_png_decodes_to_requested_size() {
    let (p, t) = icosphere(2);
    let opts = RenderOptions {
        width: 120,
        height: 90,
        title: Some("Sphere".into()),
        edges: true,
        ..Default::default()
    };
    let (w, h, _) = decode(&render_mesh_png(&p, &t, &opts).unwrap());
    assert_eq!((w, h), (120, 90));
}

#[test]
fn sphere_covers_expected_fraction_and_centre() {
    let (p, t) = icosphere(3);
    for view in [View::Oblique, View::PlusZ, View::MinusX] {
        let opts = RenderOptions {
            width: 200,
            height: 200,
            view,
            ..Default::default()
        };
        let (w, h, img) = decode(&render_mesh_png(&p, &t, &opts).unwrap());
        let covered = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| is_ink(&img, w, h, x, y))
            .count() as f64;
        let r = 0.5 * (1.0 - 2.0 * MARGIN) * w as f64;
        let expected = std::f64::consts::PI * r * r / (w * h) as f64;
        let got = covered / (w * h) as f64;
        assert!(
            (got / expected - 1.0).abs() < 0.06,
            "{view:?}: covered {got:.3}, expected {expected:.3}"
        );
        assert!(
            is_ink(&img, w, h, w / 2, h / 2),
            "{view:?}: centre is background"
        );
    }
}

#[test]
fn both_faces_are_lit() {
    // One triangle facing +z, seen from above and from below.
    let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let t = [[0, 1, 2]];
    let mut lum = Vec::new();
    for view in [View::PlusZ, View::MinusZ] {
        let opts = RenderOptions {
            width: 64,
            height: 64,
            view,
            ..Default::default()
        };
        let (w, _, img) = decode(&render_mesh_png(&p, &t, &opts).unwrap());
        // Centroid of the triangle lands left/right of centre; sample a
        // pixel well inside: one third across from the right angle.
        let xs = if view == View::PlusZ {
            w / 3
        } else {
            2 * w / 3
        };
        let i = (((2 * w / 3) * w + xs) * 3) as usize;
        lum.push(img[i] as f64 + img[i + 1] as f64 + img[i + 2] as f64);
    }
    assert!((lum[0] - lum[1]).abs() < 30.0, "{lum:?}");
    assert!(lum[0] > 200.0, "front face too dark: {lum:?}");
}

#[test]
fn colour_map_and_range() {
    let (p, t) = icosphere(2);
    let curv: Vec<f64> = p.iter().map(|q| q[2]).collect();
    let opts = RenderOptions {
        width: 160,
        height: 120,
        color_by: Some(curv.clone()),
        title: Some("z".into()),
        ..Default::default()
    };
    assert!(render_mesh_png(&p, &t, &opts).is_ok());
    let cs = ColorScale::new(&curv, None).unwrap();
    assert!(cs.diverging);
    assert!((cs.lo + cs.hi).abs() < 1e-12);
    assert_eq!(cs.color(0.0), ramp(&DIVERGING, 0.5));
    let seq = ColorScale::new(&[1.0, 2.0, 3.0], None).unwrap();
    assert!(!seq.diverging);
    assert_eq!(seq.color(f64::NAN), NAN_COLOR);
    let bad = RenderOptions {
        color_by: Some(vec![0.0; 3]),
        ..opts.clone()
    };
    let e = render_mesh_png(&p, &t, &bad).unwrap_err().to_string();
    assert!(e.contains("3 values"), "{e}");
    let bad = RenderOptions {
        color_range: Some((1.0, 1.0)),
        ..opts
    };
    assert!(render_mesh_png(&p, &t, &bad).is_err());
}

#[test]
fn invalid_meshes_are_errors_not_panics() {
    let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let o = RenderOptions {
        width: 32,
        height: 32,
        ..Default::default()
    };
    let e = render_mesh_png(&p, &[], &o).unwrap_err().to_string();
    assert!(e.contains("no triangles"), "{e}");
    let e = render_mesh_png(&p, &[[0, 1, 7]], &o)
        .unwrap_err()
        .to_string();
    assert!(e.contains("triangle 0") && e.contains("node 7"), "{e}");
    let e = render_mesh_png(&p, &[[0, 1, 1]], &o)
        .unwrap_err()
        .to_string();
    assert!(e.contains("triangle 0"), "{e}");
    let mut q = p.clone();
    q[2][1] = f64::NAN;
    let e = render_mesh_png(&q, &[[0, 1, 2]], &o)
        .unwrap_err()
        .to_string();
    assert!(e.contains("node 2"), "{e}");
    let e = render_mesh_png(&[[1.0; 3]; 3], &[[0, 1, 2]], &o)
        .unwrap_err()
        .to_string();
    assert!(e.contains("one point"), "{e}");
    let tiny = RenderOptions {
        width: 0,
        ..o.clone()
    };
    assert!(render_mesh_png(&p, &[[0, 1, 2]], &tiny).is_err());
    let zero = RenderOptions {
        view: View::Direction([0.0; 3]),
        ..o
    };
    assert!(render_mesh_png(&p, &[[0, 1, 2]], &zero).is_err());
    assert!(cross_section(&p, &[[0, 1, 9]], [0.0, 0.0, 1.0], 0.0).is_err());
    assert!(cross_section(&p, &[[0, 1, 2]], [0.0; 3], 0.0).is_err());
}

#[test]
fn cross_section_of_unit_sphere() {
    let (p, t) = icosphere(3);
    for (normal, offset) in [([0.0, 0.0, 1.0], 0.0), ([1.0, 1.0, 0.0], 0.5)] {
        let loops = cross_section(&p, &t, normal, offset).unwrap();
        assert_eq!(loops.len(), 1);
        assert!(loops[0].closed);
        assert!(loops[0].points.len() > 20);
        let expect = (1.0 - offset * offset).sqrt();
        let nn = normalize(normal).unwrap();
        for q in &loops[0].points {
            assert!((dot(*q, nn) - offset).abs() < 1e-9, "off the plane");
            let centre = mul(nn, offset);
            let r = dot(sub(*q, centre), sub(*q, centre)).sqrt();
            assert!((r - expect).abs() < 0.01 * expect, "radius {r} vs {expect}");
        }
    }
    let svg = cross_section_svg(&p, &t, [0.0, 1.0, 0.0], 0.0, "y = 0").unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<polygon"));
    assert!(svg.contains(">position along x</text>") && svg.contains(">height z</text>"));
    assert_eq!(
        axis_words([0.0, 0.6, 0.8], true, true),
        "height (z tilted into the cut plane)"
    );
    let miss = cross_section_svg(&p, &t, [0.0, 0.0, 1.0], 5.0, "").unwrap();
    assert!(miss.contains("does not cut"));
    let (w, h, _) =
        decode(&cross_section_png(&p, &t, [0.0, 0.0, 1.0], 0.2, "s", 300, 280).unwrap());
    assert_eq!((w, h), (300, 280));
}

#[test]
fn trace_plot_svg_points_and_nan() {
    let x: Vec<f64> = (0..50).map(|i| i as f64 * 10.0).collect();
    let mut e: Vec<f64> = x.iter().map(|v| (v * 0.01).sin()).collect();
    e[10] = f64::NAN;
    let a: Vec<f64> = x.iter().map(|v| 0.3 + v * 1e-4).collect();
    let series = [("energy", &e[..]), ("acceptance", &a[..])];
    let svg = trace_plot_svg(&x, &series, "sweep", "run 1").unwrap();
    let lines: Vec<&str> = svg.lines().filter(|l| l.starts_with("<polyline")).collect();
    assert_eq!(lines.len(), 2);
    let count = |l: &str| {
        l.split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .split(' ')
            .count()
    };
    assert_eq!(count(lines[0]), 49);
    assert_eq!(count(lines[1]), 50);
    assert!(svg.contains("1 non-finite point skipped"));
    assert!(svg.contains(">sweep</text>"));
    let shared = TracePlot {
        layout: PlotLayout::Shared,
        ..TracePlot::new(&x, &series)
    };
    let svg = shared.svg().unwrap();
    assert_eq!(svg.matches("<polyline").count(), 2);
    let all_nan = vec![f64::NAN; 50];
    assert!(trace_plot_svg(&x, &[("e", &all_nan[..])], "", "").is_err());
    assert!(trace_plot_svg(&x, &[("e", &e[..3])], "", "").is_err());
    assert!(trace_plot_svg(&x, &[], "", "").is_err());
}

#[test]
fn long_traces_are_decimated_but_keep_extremes() {
    let x: Vec<f64> = (0..100_000).map(|i| i as f64).collect();
    let y: Vec<f64> = x
        .iter()
        .map(|v| (v * 0.001).sin() + if *v == 5000.0 { 9.0 } else { 0.0 })
        .collect();
    let pts: Vec<(f64, f64)> = x.iter().copied().zip(y.iter().copied()).collect();
    let d = decimate(&pts, 500);
    assert!(d.len() <= 4 * 500 + 4, "{}", d.len());
    assert!(d.iter().any(|p| p.1 > 8.0), "spike lost");
    assert_eq!(d.first(), pts.first());
    assert_eq!(d.last(), pts.last());
}

#[test]
fn trace_plot_png_decodes() {
    let x: Vec<f64> = (0..200).map(f64::from).collect();
    let y: Vec<f64> = x.iter().map(|v| v.sqrt()).collect();
    let s = [("sqrt", &y[..])];
    let (w, h, _) = decode(&trace_plot_png(&x, &s, "step", "t", 400, 300).unwrap());
    assert_eq!((w, h), (400, 300));
    assert!(trace_plot_png(&x, &s, "", "", 50, 50).is_err());
}

/// Tiny deterministic xorshift generator: no test dependency needed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Mostly values in [-1, 1], sometimes NaN, infinities or extremes.
    fn val(&mut self) -> f64 {
        const SPECIAL: [f64; 6] = [f64::NAN, f64::INFINITY, 1e300, -1e300, 0.0, 1e-300];
        let r = self.next();
        if r.is_multiple_of(9) {
            SPECIAL[(r / 9 % 6) as usize]
        } else {
            (r % 2001) as f64 / 1000.0 - 1.0
        }
    }
}

#[test]
fn garbage_input_never_panics() {
    let mut g = Rng(0x2545_f491_4f6c_dd1d);
    for round in 0..60u32 {
        let n = (g.next() % 7) as usize;
        let p: Vec<[f64; 3]> = (0..n).map(|_| [g.val(), g.val(), g.val()]).collect();
        let c: Vec<f64> = (0..n).map(|_| g.val()).collect();
        let x: Vec<f64> = (0..n).map(|_| g.val()).collect();
        let n_tri = g.next() % 5;
        let t: Vec<[u32; 3]> = (0..n_tri)
            .map(|_| [0, 1, 2].map(|_| (g.next() % 8) as u32))
            .collect();
        let o = RenderOptions {
            width: 16 + (g.next() % 40) as u32,
            height: 16 + (g.next() % 40) as u32,
            color_by: round.is_multiple_of(2).then(|| c.clone()),
            title: Some("t".into()),
            edges: round.is_multiple_of(3),
            view: View::Direction([g.val(), g.val(), g.val()]),
            ..Default::default()
        };
        let _ = render_mesh_png(&p, &t, &o);
        let _ = cross_section_svg(&p, &t, [g.val(), g.val(), g.val()], g.val(), "");
        let _ = trace_plot_svg(&x, &[("a", &c[..])], "", "");
        let _ = trace_plot_png(&x, &[("a", &c[..]), ("b", &x[..])], "x", "", 130, 100);
    }
}

#[test]
fn parse_view_table() {
    let ok = [
        ("x", View::PlusX),
        ("+X", View::PlusX),
        ("-x", View::MinusX),
        ("y", View::PlusY),
        ("-y", View::MinusY),
        (" z ", View::PlusZ),
        ("-z", View::MinusZ),
        ("oblique", View::Oblique),
        ("1,0.5,0.2", View::Direction([1.0, 0.5, 0.2])),
        ("(0, -1, 2)", View::Direction([0.0, -1.0, 2.0])),
    ];
    for (s, v) in ok {
        assert_eq!(parse_view(s), Ok(v), "{s}");
    }
    for s in ["w", "", "0,0,0", "1,2", "1,nan,0", "1,2,3,4"] {
        let e = parse_view(s).unwrap_err().to_string();
        assert!(e.contains("oblique") && e.contains("-x"), "{s}: {e}");
    }
    assert_eq!("z".parse::<View>(), Ok(View::PlusZ));
}

#[test]
fn camera_frames_are_right_handed() {
    let c = Camera::new(&View::PlusZ).unwrap();
    assert_eq!((c.right, c.up), ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]));
    for v in [View::PlusX, View::MinusY, View::Oblique, View::MinusZ] {
        let c = Camera::new(&v).unwrap();
        let k = cross(c.right, c.up);
        assert!(dot(k, c.to_cam) > 0.999, "{v:?}");
        if v != View::MinusZ {
            assert!(c.up[2] > 0.0, "{v:?}: z should point up");
        }
    }
}

#[test]
fn number_formatting() {
    assert_eq!(fmt_sig(0.012345, 3), "0.0123");
    assert_eq!(fmt_sig(-1.5, 3), "-1.5");
    assert_eq!(fmt_sig(1.23e-7, 3), "1.23e-7");
    assert_eq!(fmt_sig(2.0e6, 3), "2e6");
    let t = Ticks::new(0.0, 1.0, 5);
    assert_eq!(t.labels, ["0", "0.2", "0.4", "0.6", "0.8", "1"]);
    let t = Ticks::new(-3.0e-5, 3.0e-5, 3);
    assert!(t.labels.contains(&"2e-5".to_string()), "{:?}", t.labels);
    assert_eq!(nice_step(0.7), 0.5);
    assert_eq!(nice_step(3.2), 5.0);
}

/// Width, height and pixels of a glyph's ink.
type Bitmap = (u32, u32, Vec<u8>);

/// Coverage bitmap of glyph `c` at 40 px, cropped to its ink box, with the
/// box size: enough to tell two glyph shapes apart.
fn glyph_bitmap(c: char) -> Bitmap {
    let (mut xs, mut ys, mut px) = (vec![], vec![], vec![]);
    rasterize_text(&c.to_string(), 0.0, 40.0, 40.0, |x, y, k| {
        if k > 0.25 {
            xs.push(x);
            ys.push(y);
            px.push((x, y));
        }
    });
    if px.is_empty() {
        return (0, 0, vec![]);
    }
    let (x0, y0) = (*xs.iter().min().unwrap(), *ys.iter().min().unwrap());
    let (w, h) = (
        (xs.iter().max().unwrap() - x0 + 1) as u32,
        (ys.iter().max().unwrap() - y0 + 1) as u32,
    );
    let mut bits = vec![0u8; (w * h) as usize];
    for (x, y) in px {
        bits[((y - y0) as u32 * w + (x - x0) as u32) as usize] = 1;
    }
    (w, h, bits)
}

#[test]
fn font_covers_greek_math_and_accents() {
    let sample = "ABCXYZabcxyz0123456789 .,:;-+=()[]/_%<>'\"!?#*^|~& \
                  κσαβγδεμνπρτφχψωΔΣΩ ⟨⟩±×·√≈≤≥−½²³₀₁₂₃₄₅₆₇₈₉ éèêàçñöüÅØß°";
    for ch in sample.chars().filter(|c| !c.is_whitespace()) {
        assert!(
            has_glyph(ch),
            "font has no glyph for {ch:?} (U+{:04X})",
            ch as u32
        );
    }
    // A character outside the subset falls back to notdef, which the check sees.
    assert!(!has_glyph('\u{4E2D}'));
}

#[test]
fn title_glyphs_are_drawn_not_boxes() {
    // The notdef glyph (what a missing character is drawn as) as reference.
    let notdef = glyph_bitmap('\u{4E2D}');
    assert!(!notdef.2.is_empty(), "notdef glyph has an outline");
    let title = "κ = 10 kT, σ = 0.5, ⟨h²⟩";
    let mut seen: Vec<(char, Bitmap)> = Vec::new();
    for ch in title.chars().filter(|c| !c.is_whitespace()) {
        let g = glyph_bitmap(ch);
        assert!(!g.2.is_empty(), "{ch:?} draws nothing");
        assert_ne!(g, notdef, "{ch:?} is drawn as the notdef box");
        for (other, og) in &seen {
            if *other != ch {
                assert_ne!(&g, og, "{ch:?} and {other:?} give the same bitmap");
            }
        }
        seen.push((ch, g));
    }
    // And the whole title reaches a PNG: ink in the title band of a plot.
    let x = [0.0, 1.0, 2.0];
    let y = [1.0, 2.0, 1.5];
    let series = [("⟨h²⟩", &y[..])];
    let plot = TracePlot {
        title,
        ..TracePlot::new(&x, &series)
    };
    let png = plot.png(600, 400).unwrap();
    if let Ok(dir) = std::env::var("FLIPPY_PLOT_SAMPLES") {
        std::fs::write(format!("{dir}/greek_title.png"), &png).unwrap();
    }
    let (w, h, img) = decode(&png);
    let band = (0..30).flat_map(|y| (0..w).map(move |x| (x, y)));
    let ink = band.filter(|&(x, y)| is_ink(&img, w, h, x, y)).count();
    assert!(ink > 100, "title band has only {ink} inked pixels");
}

#[test]
fn start_up_transient_does_not_flatten_the_trace() {
    // Energy of a relaxing run: one huge first sample, then values near 100.
    let x: Vec<f64> = (0..40).map(|i| i as f64).collect();
    let mut e: Vec<f64> = x.iter().map(|&i| 100.0 + (0.7 * i).sin()).collect();
    e[0] = 1.0e5;
    let pts: Vec<(f64, f64)> = x.iter().copied().zip(e.iter().copied()).collect();
    assert_eq!(transient(&pts), 1);
    // Without the outlier there is no transient to leave out.
    assert_eq!(transient(&pts[1..]), 0);
    let series = [("energy [kT]", &e[..])];
    let plot = TracePlot::new(&x, &series);
    let svg = plot.svg().unwrap();
    assert!(
        svg.contains("first 1 sample off scale (to 100000)"),
        "{svg}"
    );
    // The y tick labels stay near 100, not 0 … 1e5.
    assert!(svg.contains(">100</text>") && !svg.contains(">5e4</text>"));
    let png = plot.png(600, 300).unwrap();
    if let Ok(dir) = std::env::var("FLIPPY_PLOT_SAMPLES") {
        std::fs::write(format!("{dir}/transient.png"), &png).unwrap();
    }
}

#[test]
fn clipping_keeps_lines_inside_the_frame() {
    let ax = Axes {
        x0: 0.0,
        y0: 0.0,
        w: 10.0,
        h: 10.0,
        xr: (0.0, 1.0),
        yr: (0.0, 1.0),
    };
    let pieces = ax.clip(&[(5.0, -20.0), (5.0, 5.0), (8.0, 5.0), (20.0, 5.0)]);
    assert_eq!(
        pieces,
        vec![vec![(5.0, 0.0), (5.0, 5.0), (8.0, 5.0), (10.0, 5.0)]]
    );
    assert!(ax.clip(&[(-5.0, -5.0), (-1.0, -2.0)]).is_empty());
}

#[test]
fn long_titles_wrap_instead_of_being_clipped() {
    let lines = wrap_text("a rather long title that cannot fit", 60.0, 1.0);
    assert!(lines.len() > 2, "{lines:?}");
    assert!(lines
        .iter()
        .all(|l| text_width(l) <= 60.0 || !l.contains(' ')));
    assert_eq!(lines.join(" "), "a rather long title that cannot fit");
    let x = [0.0, 1.0];
    let y = [0.0, 1.0];
    let series = [("y", &y[..])];
    let title = "energy trace of the deflated vesicle at κ = 10 kT, σ = 0.5 with K_A = 1000";
    let svg = TracePlot {
        title,
        ..TracePlot::new(&x, &series)
    }
    .png(300, 300);
    assert!(svg.is_ok());
    let opts = RenderOptions {
        width: 200,
        height: 200,
        title: Some(title.into()),
        ..RenderOptions::default()
    };
    let (p, t) = icosphere(1);
    let img = render_mesh_raster(&p, &t, &opts).unwrap();
    // Wrapped: no title pixels in the outer columns (a clipped title runs to the edges).
    let inked = |x: usize| (0..40).any(|y| img.px[y * img.w + x][0] < 0.5);
    assert!(!inked(0) && !inked(img.w - 1));
}
