//! flippy-plot — pictures, on plain data (positions, triangles, series): the
//! shaded mesh render, cross-sections, trace plots and log-log charts, as SVG
//! and PNG. Depends on no other flippy crate.

#![warn(missing_docs)]

pub mod render;
