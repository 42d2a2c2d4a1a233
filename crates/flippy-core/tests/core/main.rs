//! flippy-core's integration tests: the engine on its own (geometry of
//! spheres and obtuse meshes, exact undo, topology under flips, external
//! potentials, colloid wrapping), as one test binary. Each module was a test
//! file of the root package; `cargo test --release -p flippy-core --test core
//! sphere::` runs one of them.

mod colloid_wrapping;
mod exact_undo;
mod external;
mod obtuse;
mod sphere;
mod topology;
