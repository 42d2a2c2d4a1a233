//! The paper's biconcave demo scene, the one source of its parameters: a
//! sphere squashed along z, bending κ = 10 kT with area (K_A = 1000) and
//! volume (K_V = 100, V → 0.6 V₀) constraints, bonds from l_min = 2 to
//! 2 l_min with the C++ flip protocol. `flippy bench`, the soak and drift
//! tests run it as is; the stability suite's long run takes its membrane and
//! energy at unit bonds.

use flippy_core::energy::{Constraint, Energy};
use flippy_core::geometry::Membrane;
use flippy_core::mc::{BondRule, FlipMode, McParams, MoveShape};
use flippy_core::mesh::{icosphere, icosphere_radius_for_bond, MeshError, Vec3};
use std::f64::consts::PI;

/// Why the demo scene could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DemoError {
    /// The icosphere could not be built at the requested resolution (the mesh's own message).
    #[error(transparent)]
    Mesh(#[from] MeshError),
}

/// The CLI's bench commands still carry messages as `String`; this lets `?` cross that
/// edge with the message unchanged.
impl From<DemoError> for String {
    fn from(e: DemoError) -> String {
        e.to_string()
    }
}

/// The paper's biconcave demo scene: membrane, energy and updater parameters.
pub struct DemoScene {
    /// The squashed sphere.
    pub membrane: Membrane,
    /// Native energy of the demo.
    pub energy: Energy,
    /// Updater parameters (C++ flip protocol).
    pub params: McParams,
    /// Initial radius R.
    pub radius: f64,
}

/// The demo's starting membrane: the icosphere at `n_triang` whose shortest
/// bond is `l_min`, squashed along z by 0.8; and the sphere's radius R.
pub fn demo_membrane(n_triang: usize, l_min: f64) -> Result<(Membrane, f64), DemoError> {
    let r = icosphere_radius_for_bond(n_triang, l_min);
    let mut membrane = Membrane::new(icosphere(n_triang, r)?);
    membrane.scale(Vec3::new(1.0, 1.0, 0.8));
    Ok((membrane, r))
}

/// The demo's energy for a start from the sphere of radius `r`: κ = 10,
/// the area held at the sphere's and the volume pulled to 0.6 of it.
pub fn demo_energy(r: f64) -> Energy {
    Energy {
        kappa: Some(10.0),
        area: Some(Constraint {
            k: 1000.0,
            target: 4.0 * PI * r * r,
        }),
        volume: Some(Constraint {
            k: 100.0,
            target: 0.6 * 4.0 * PI * r.powi(3) / 3.0,
        }),
        ..Energy::default()
    }
}

/// Build the demo scene at `n_triang` with the paper's exact parameters.
pub fn demo_scene(n_triang: usize, seed: u64) -> Result<DemoScene, DemoError> {
    let l_min = 2.0;
    let (membrane, r) = demo_membrane(n_triang, l_min)?;
    let params = McParams {
        kt: 1.0,
        l_min,
        l_max: 2.0 * l_min,
        step: l_min / 8.0,
        move_shape: MoveShape::Cube,
        bond_rule: BondRule::Across,
        flip_mode: FlipMode::CppUncorrected,
        min_valence: 4,
        max_valence: None,
        hard_core: true,
        strict_self_avoidance: false,
        frame_tension: None,
        box_step: 0.01,
        seed,
    };
    Ok(DemoScene {
        membrane,
        energy: demo_energy(r),
        params,
        radius: r,
    })
}
