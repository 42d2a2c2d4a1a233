//! Replica exchange: the ladder lives in `flippy_core::exchange` (so that the
//! script API in flippy-script can drive it); this path is kept for the
//! tests and library users that name it here.

pub use flippy_core::exchange::*;
