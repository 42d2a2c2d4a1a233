//! The one error type of the picture code: every way a mesh render, a cross-section or a
//! chart can refuse its input. Each variant's `Display` is the message users see (the CLI
//! and the script print it unchanged), so the wording is part of the interface.

use super::raster::MAX_SIDE;
use super::scene::VIEW_FORMS;

/// Why a picture could not be drawn. The message names the offending node, triangle,
/// series or size.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// The requested pixel size is outside the allowed range.
    #[error("image size {width}×{height} is outside {min}..={MAX_SIDE} pixels per side")]
    ImageSize {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// Smallest side this picture accepts.
        min: u32,
    },
    /// A chart is narrower than its minimum width.
    #[error("plot width {width} is below the minimum of {min} pixels")]
    PlotWidth {
        /// Requested width in pixels.
        width: u32,
        /// Smallest width this chart accepts.
        min: u32,
    },
    /// The PNG encoder failed (its message as text).
    #[error("PNG encoding failed: {0}")]
    PngEncoding(String),
    /// The mesh has no triangles.
    #[error("mesh has no triangles to draw")]
    NoTriangles,
    /// A node position has a NaN or infinite coordinate.
    #[error("node {node} has a non-finite position {position:?}")]
    NonFiniteNode {
        /// Index of the node.
        node: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// A triangle names a node past the end of the positions.
    #[error(
        "triangle {triangle} {nodes:?} refers to node {node}, but there are only {n_nodes} nodes"
    )]
    NodeOutOfRange {
        /// Index of the triangle.
        triangle: usize,
        /// Its node indices.
        nodes: [u32; 3],
        /// The out-of-range node index.
        node: u32,
        /// How many nodes there are.
        n_nodes: usize,
    },
    /// A triangle uses one node twice.
    #[error("triangle {triangle} {nodes:?} uses the same node twice")]
    RepeatedNode {
        /// Index of the triangle.
        triangle: usize,
        /// Its node indices.
        nodes: [u32; 3],
    },
    /// `color_by` does not have one value per node.
    #[error("color_by has {values} values but the mesh has {nodes} nodes")]
    ColorByLength {
        /// Number of colour values given.
        values: usize,
        /// Number of mesh nodes.
        nodes: usize,
    },
    /// `color_range` is not a finite interval with lo < hi.
    #[error("color_range ({0}, {1}) must be finite with lo < hi")]
    ColorRange(f64, f64),
    /// Every `color_by` value is NaN or infinite.
    #[error("color_by has no finite values to colour by")]
    NoFiniteColorValues,
    /// The mesh's extent overflows the drawing arithmetic.
    #[error("mesh extent is too large to draw")]
    MeshTooLarge,
    /// Every node used by a triangle is at the same point.
    #[error("all nodes used by the triangles sit at one point; nothing to draw")]
    MeshIsAPoint,
    /// A view direction has zero, NaN or infinite length.
    #[error("view direction {0:?} has no usable length")]
    ViewDirection([f64; 3]),
    /// A view name that is none of the accepted forms.
    #[error("unknown view '{0}': expected {VIEW_FORMS}")]
    UnknownView(String),
    /// A view given as the direction 0,0,0.
    #[error("view direction '{0}' is the zero vector: expected {VIEW_FORMS}")]
    ZeroViewDirection(String),
    /// The camera's right/up vectors could not be built.
    #[error("degenerate camera frame")]
    DegenerateCamera,
    /// A cross-section plane normal has zero, NaN or infinite length.
    #[error("plane normal {0:?} has no usable length")]
    PlaneNormal([f64; 3]),
    /// A cross-section plane offset is NaN or infinite.
    #[error("plane offset {0} is not finite")]
    PlaneOffset(f64),
    /// A chart was given no series.
    #[error("no series to plot")]
    NoSeries,
    /// A trace chart was given no x values.
    #[error("no x values to plot")]
    NoXValues,
    /// A trace series' length differs from x's.
    #[error("series '{name}' has {values} values but x has {x}")]
    SeriesLength {
        /// The series' name.
        name: String,
        /// Its number of values.
        values: usize,
        /// Number of x values.
        x: usize,
    },
    /// No point of a trace chart is finite.
    #[error("every point is NaN or infinite; nothing to plot")]
    NoFinitePoints,
    /// No point of a log-log chart can go on log axes.
    #[error("no point with positive finite x and y; nothing to plot on log axes")]
    NoPositivePoints,
    /// The picture is too short for the panels.
    #[error("picture is too small for {0} panel(s); make it taller")]
    TooShortForPanels(usize),
    /// The y values' range overflows.
    #[error("values span too large a range to plot")]
    ValueRange,
    /// The x values' range overflows.
    #[error("x values span too large a range to plot")]
    XRange,
    /// The picture is too narrow for any plot area.
    #[error("picture is too narrow for a plot; make it wider")]
    TooNarrow,
    /// The picture is too small for a log-log plot and its legend.
    #[error("picture is too small for the plot and its legend; make it larger")]
    TooSmallForLegend,
}

/// The script and CLI layers still carry messages as `String`; this lets `?` cross that
/// edge with the message unchanged.
impl From<RenderError> for String {
    fn from(e: RenderError) -> String {
        e.to_string()
    }
}
