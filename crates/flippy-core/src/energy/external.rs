//! External potentials acting on node positions: gravity, flat walls (hard or
//! soft), harmonic traps and constant forces on chosen nodes.

use crate::mesh::Vec3;

/// One external term. Node sets are sorted id lists.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum External {
    /// U = g z on every node (g > 0 pulls towards −z).
    Gravity {
        /// Weight per node (energy per unit height).
        g: f64,
    },
    /// A flat wall z = z0; nodes must stay at z ≥ z0. Hard when `k` is 0
    /// (infinite energy below), else U = k/2 (z0 − z)² below it.
    Wall {
        /// Height of the wall.
        z0: f64,
        /// Stiffness of a soft wall (0 = hard).
        k: f64,
    },
    /// Harmonic trap U = k/2 |x − c|² on each listed node, c its anchor.
    Trap {
        /// Trapped node ids (sorted).
        nodes: Vec<u32>,
        /// Anchor point per trapped node.
        anchors: Vec<[f64; 3]>,
        /// Trap stiffness.
        k: f64,
    },
    /// Constant force f on each listed node: U = −f · x.
    Force {
        /// Node ids (sorted).
        nodes: Vec<u32>,
        /// Force vector per node.
        f: [f64; 3],
    },
}

impl External {
    /// Potential of node `i` at `p`.
    #[inline]
    pub fn potential(&self, i: usize, p: &Vec3) -> f64 {
        match self {
            External::Gravity { g } => g * p.z,
            External::Wall { z0, k } => {
                if p.z >= *z0 {
                    0.0
                } else if *k == 0.0 {
                    f64::INFINITY
                } else {
                    0.5 * k * (z0 - p.z).powi(2)
                }
            }
            External::Trap { nodes, anchors, k } => match nodes.binary_search(&(i as u32)) {
                Ok(s) => {
                    let a = Vec3::from(anchors[s]);
                    0.5 * k * (p - a).norm_squared()
                }
                Err(_) => 0.0,
            },
            External::Force { nodes, f } => {
                if nodes.binary_search(&(i as u32)).is_ok() {
                    -(f[0] * p.x + f[1] * p.y + f[2] * p.z)
                } else {
                    0.0
                }
            }
        }
    }

    /// Check the parameters.
    pub fn validate(&self) -> Result<(), String> {
        let ok = match self {
            External::Gravity { g } => g.is_finite(),
            External::Wall { z0, k } => z0.is_finite() && k.is_finite() && *k >= 0.0,
            External::Trap { anchors, k, nodes } => {
                k.is_finite()
                    && *k >= 0.0
                    && anchors.len() == nodes.len()
                    && anchors.iter().flatten().all(|x| x.is_finite())
            }
            External::Force { f, .. } => f.iter().all(|x| x.is_finite()),
        };
        if ok {
            Ok(())
        } else {
            Err(format!("invalid external term parameters: {self:?}"))
        }
    }
}
