//! What can go wrong computing an axisymmetric reference shape: bad
//! arguments, a solve that does not converge, a branch that cannot be
//! followed. `Display` is the message the user sees; the wrapping variants
//! say where along the continuation the inner problem arose.

use super::Branch;

/// A problem computing an axisymmetric reference shape.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AxisymmetricError {
    /// A branch name that is not one of the three.
    #[error("unknown vesicle branch '{0}' (valid: prolate, oblate, stomatocyte)")]
    UnknownBranch(String),
    /// A parametrization name that is not one of the two.
    #[error("unknown contour parametrization '{0}' (valid: tangent-angle, polygon)")]
    UnknownParametrization(String),
    /// A reduced volume outside (0, 1].
    #[error("reduced volume must lie in (0, 1], got {0} (1 is the sphere)")]
    ReducedVolume(f64),
    /// Too few sine modes.
    #[error("tangent-angle resolution must be at least 8 sine modes, got {0}")]
    TooFewModes(usize),
    /// Too few polygon segments.
    #[error("polygon resolution must be at least 16 segments, got {0}")]
    TooFewSegments(usize),
    /// Two branches whose energy difference keeps its sign on the interval.
    #[error(
        "{a} and {b} energies do not cross in [{lo}, {hi}] (gaps {gap_lo:.4} and {gap_hi:.4})"
    )]
    NoCrossing {
        /// First branch.
        a: Branch,
        /// Second branch.
        b: Branch,
        /// Lower end of the interval.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// e_a − e_b at `lo`.
        gap_lo: f64,
        /// e_a − e_b at `hi`.
        gap_hi: f64,
    },
    /// The solver's start is not a valid contour.
    #[error("the starting contour is not valid (r ≤ 0 inside)")]
    InvalidStart,
    /// A finite-difference probe of the Hessian left the valid contours.
    #[error("Hessian probe left the valid contours (r ≤ 0)")]
    HessianProbe,
    /// The KKT system is singular.
    #[error("no descent direction (singular KKT system)")]
    NoDescent,
    /// The line search found no decrease.
    #[error("line search failed (no decrease of the merit function)")]
    LineSearch,
    /// Newton's method did not converge.
    #[error("no convergence in {0} Newton iterations")]
    NoConvergence(usize),
    /// The continuation's step jumped away from the prediction.
    #[error("the solution jumped by {0:.2} rad from the prediction")]
    Jumped(f64),
    /// An asymmetric branch's contour became symmetric.
    #[error("the contour became up-down symmetric (oblate)")]
    BecameSymmetric,
    /// A contour that crosses itself.
    #[error("the {branch} contour intersects itself at v = {v:.4}")]
    SelfIntersecting {
        /// The branch.
        branch: Branch,
        /// The reduced volume.
        v: f64,
    },
    /// A symmetric contour whose poles meet.
    #[error("the {branch} contour's poles touch at v = {v:.4}")]
    PolesTouch {
        /// The branch.
        branch: Branch,
        /// The reduced volume.
        v: f64,
    },
    /// The stomatocyte branch's starting solve failed.
    #[error("stomatocyte start at v = {v}: {source}")]
    StomatocyteStart {
        /// The reduced volume the branch starts at.
        v: f64,
        /// The problem.
        source: Box<AxisymmetricError>,
    },
    /// A solve along the branch failed.
    #[error("{branch} branch at v = {v:.4}: {source}")]
    BranchAt {
        /// The branch.
        branch: Branch,
        /// The reduced volume.
        v: f64,
        /// The problem.
        source: Box<AxisymmetricError>,
    },
    /// The continuation could not go on towards the target.
    #[error(
        "the {branch} branch could not be followed past v = {reached:.4} towards \
         v = {target} (it ends there or needs a finer resolution): {source}"
    )]
    CannotFollow {
        /// The branch.
        branch: Branch,
        /// The last reduced volume reached.
        reached: f64,
        /// The one aimed at.
        target: f64,
        /// The last step's problem.
        source: Box<AxisymmetricError>,
    },
    /// The solve at the final resolution failed.
    #[error("{branch} branch at v = {v}, refined resolution: {source}")]
    Refined {
        /// The branch.
        branch: Branch,
        /// The reduced volume.
        v: f64,
        /// The problem.
        source: Box<AxisymmetricError>,
    },
    /// Re-parametrising the neck kept changing the model.
    #[error("{branch} branch at v = {v}: the neck refinement did not settle")]
    NeckUnsettled {
        /// The branch.
        branch: Branch,
        /// The reduced volume.
        v: f64,
    },
}
