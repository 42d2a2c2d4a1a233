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
//! scene for plots that is either written as SVG or rasterised; PNG text goes
//! through an embedded DejaVu Sans subset (Greek, math signs, accents; see
//! `fonts/README.md`), and titles that do not fit wrap onto more lines.
//! Bad input gives `Err` with a message naming the offending node or triangle;
//! nothing here panics on user data.

mod axes;
mod canvas;
mod colour;
mod error;
mod layout;
pub mod loglog;
mod mesh_view;
mod raster;
mod scene;
mod section;
mod svg;
mod text;
mod trace;

pub use error::RenderError;
pub use loglog::{LogLogPlot, Marker, XySeries};
pub use mesh_view::{render_mesh_png, RenderOptions};
pub use scene::{parse_view, Shading, View};
pub use section::{cross_section, cross_section_png, cross_section_svg, SectionLoop};
pub use trace::{trace_plot_png, trace_plot_svg, PlotLayout, TracePlot};

// The submodules share their crate-private helpers through these imports
// (each opens with `use super::*`), so moving a helper between files needs no
// edits elsewhere.
#[allow(unused_imports)]
use self::{
    axes::*, canvas::*, colour::*, layout::*, mesh_view::*, raster::*, scene::*, section::*,
    text::*, trace::*,
};

#[cfg(test)]
mod tests;
