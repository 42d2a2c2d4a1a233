//! The 3-D scene: vector arithmetic on `[f64; 3]`, the named views and their
//! parser, the orthographic camera frame, and the lighting model's constants.

use super::RenderError;
use std::str::FromStr;

// Small vector helpers (plain arrays keep this module free of dependencies).

pub(crate) type V3 = [f64; 3];

pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn mul(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Unit vector along `a`, or `None` when `a` has no usable length.
pub(crate) fn normalize(a: V3) -> Option<V3> {
    let n = dot(a, a).sqrt();
    (n.is_finite() && n > 1e-300).then(|| mul(a, 1.0 / n))
}

// Views.

/// Direction of the default oblique view (object → camera): a three-quarter
/// view from about 35° above the xy-plane, so a biconcave disc lying in that
/// plane shows both its rim and its dimple.
pub(crate) const OBLIQUE: V3 = [0.9, -0.5, 0.7];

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
    pub fn direction(&self) -> Result<[f64; 3], RenderError> {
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
        normalize(v).ok_or(RenderError::ViewDirection(v))
    }
}

pub(crate) const VIEW_FORMS: &str = "x, -x, y, -y, z, -z (a leading + is allowed), oblique, \
                          or a direction such as 1,0.5,0.2";

/// Parses a view name: `x`, `-x`, `+y`, `z`, `oblique`, or a direction
/// `dx,dy,dz` (optionally in parentheses or brackets). Case and spaces are
/// ignored; the error message lists the valid forms.
pub fn parse_view(s: &str) -> Result<View, RenderError> {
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
    let bad = || RenderError::UnknownView(s.to_string());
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
        return Err(RenderError::ZeroViewDirection(s.to_string()));
    }
    Ok(View::Direction(d))
}

impl FromStr for View {
    type Err = RenderError;
    /// Same as [`parse_view`], so `View` works directly as a CLI argument.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_view(s)
    }
}

/// Orthonormal camera frame: `right` and `up` span the picture, `to_cam`
/// points at the viewer (larger `dot(p, to_cam)` = nearer).
pub(crate) struct Camera {
    pub(crate) to_cam: V3,
    pub(crate) right: V3,
    pub(crate) up: V3,
}

impl Camera {
    pub(crate) fn new(view: &View) -> Result<Self, RenderError> {
        let d = view.direction()?;
        // Keep z up unless we look along z, where z cannot be "up".
        let world_up = if d[2].abs() > 0.99 {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        let right = normalize(cross(world_up, d)).ok_or(RenderError::DegenerateCamera)?;
        let up = cross(d, right);
        Ok(Camera {
            to_cam: d,
            right,
            up,
        })
    }
}

/// How surface normals are chosen for lighting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shading {
    /// One normal per triangle: facets stay visible, handy for judging the mesh.
    Flat,
    /// Node normals interpolated across each triangle, pixel by pixel.
    #[default]
    Smooth,
}

pub(crate) const AMBIENT: f32 = 0.22;
/// Key light from the viewer's upper left: gives the shape its relief.
pub(crate) const DIFFUSE: f32 = 0.62;
/// Weak headlight so surfaces turned away from the key light keep detail.
pub(crate) const FILL: f32 = 0.2;
pub(crate) const SPECULAR: f32 = 0.12;
pub(crate) const SHININESS: i32 = 32;
