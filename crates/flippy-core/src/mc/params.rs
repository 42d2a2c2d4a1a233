//! Updater parameters and their validation.

/// Shape of the random displacement of a node move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum MoveShape {
    /// Uniform in a cube of half-width δ (the paper's demo).
    Cube,
    /// Uniform in a ball of radius δ (isotropic).
    Ball,
}

/// What a move may do to a bond that is outside [l_min, l_max].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum BondRule {
    /// A bond inside the window may not leave it; a bond outside may only move
    /// towards it (default: a squashed start relaxes into the window and stays).
    Toward,
    /// The C++ flippy's rule: only a move taking a bond from inside to outside
    /// is rejected, so a bond that starts outside may wander further out (the
    /// C++ demo ends with bonds as short as 0.04 l_min). For comparisons.
    Across,
}

impl BondRule {
    /// Whether a bond whose squared length goes from `old2` to `new2` is
    /// rejected under this rule, for the window [lo2, hi2] of squared lengths.
    #[inline]
    pub fn rejects(self, old2: f64, new2: f64, lo2: f64, hi2: f64) -> bool {
        if new2 >= lo2 && new2 <= hi2 {
            return false;
        }
        let was_inside = old2 >= lo2 && old2 <= hi2;
        let worse = match self {
            BondRule::Toward => {
                if new2 < lo2 {
                    new2 < old2
                } else {
                    new2 > old2
                }
            }
            BondRule::Across => false,
        };
        worse || was_inside
    }

    /// Parse a script name: "toward" or "across".
    pub fn parse(s: &str) -> Result<BondRule, String> {
        match s {
            "toward" => Ok(BondRule::Toward),
            "across" | "cpp" => Ok(BondRule::Across),
            _ => Err(format!(
                "unknown bond rule \"{s}\"; valid: \"toward\" (default), \"across\""
            )),
        }
    }
}

/// How bonds to flip are proposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FlipMode {
    /// A uniformly random edge per attempt, with replacement (symmetric proposal).
    UniformEdge,
    /// A random node, then a random neighbour, per attempt, with the Hastings
    /// factor [1/(v_k+1) + 1/(v_l+1)] / [1/v_i + 1/v_j].
    RandomNeighbour,
    /// The C++ flippy's protocol: shuffled nodes, a random neighbour each, no
    /// correction (biased; for side-by-side comparison only).
    CppUncorrected,
}

impl FlipMode {
    /// Parse a script name: "edge", "neighbour" (or "neighbor"), "cpp".
    pub fn parse(s: &str) -> Result<FlipMode, String> {
        match s {
            "edge" | "uniform_edge" => Ok(FlipMode::UniformEdge),
            "neighbour" | "neighbor" | "random_neighbour" => Ok(FlipMode::RandomNeighbour),
            "cpp" | "cpp_uncorrected" => Ok(FlipMode::CppUncorrected),
            _ => Err(format!(
                "unknown flip mode \"{s}\"; valid: \"edge\" (default), \"neighbour\", \"cpp\""
            )),
        }
    }
    /// The script name.
    pub fn name(self) -> &'static str {
        match self {
            FlipMode::UniformEdge => "edge",
            FlipMode::RandomNeighbour => "neighbour",
            FlipMode::CppUncorrected => "cpp",
        }
    }
}

/// Parameters of the Metropolis updater.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct McParams {
    /// Temperature kT (≥ 0; 0 means pure descent).
    pub kt: f64,
    /// Minimum bond length and hard-bead diameter.
    pub l_min: f64,
    /// Maximum bond length.
    pub l_max: f64,
    /// Move step δ (half-width of the cube, or the ball radius).
    pub step: f64,
    /// Displacement shape.
    pub move_shape: MoveShape,
    /// Treatment of bonds outside the length window.
    pub bond_rule: BondRule,
    /// Flip proposal.
    pub flip_mode: FlipMode,
    /// Minimum valence after a flip (4 as in the C++ flippy).
    pub min_valence: usize,
    /// Optional maximum valence after a flip.
    pub max_valence: Option<usize>,
    /// Hard beads of diameter l_min between non-bonded nodes.
    pub hard_core: bool,
    /// Reject every update after which a moved or new triangle would meet
    /// another triangle (exact self-avoidance of the surface, whatever the
    /// bond window; off by default: it costs a local triangle search).
    #[serde(default)]
    pub strict_self_avoidance: bool,
    /// Frame tension τ of a periodic patch's box: with it set, every sweep ends
    /// with one box move (in-plane scaling of the box and the nodes) sampling
    /// exp(−(E + τ·A_p)/kT) with A_p = lx·ly the projected area; τ = 0 is the
    /// tensionless membrane. None (default) keeps the box fixed.
    #[serde(default)]
    pub frame_tension: Option<f64>,
    /// Largest |ln s| of a box move's scale factor s (default 0.01).
    #[serde(default = "default_box_step")]
    pub box_step: f64,
    /// RNG seed.
    pub seed: u64,
}

fn default_box_step() -> f64 {
    0.01
}

impl Default for McParams {
    fn default() -> Self {
        McParams {
            kt: 1.0,
            l_min: 1.0,
            l_max: 1.7,
            step: 0.1,
            move_shape: MoveShape::Cube,
            bond_rule: BondRule::Toward,
            flip_mode: FlipMode::UniformEdge,
            min_valence: 4,
            max_valence: None,
            hard_core: true,
            strict_self_avoidance: false,
            frame_tension: None,
            box_step: default_box_step(),
            seed: 1,
        }
    }
}

impl McParams {
    /// Check that the parameters describe a possible simulation.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.kt.is_finite() && self.kt >= 0.0) {
            return Err(format!("kT must be a finite number ≥ 0, got {}", self.kt));
        }
        if !(self.l_min.is_finite() && self.l_min > 0.0) {
            return Err(format!(
                "l_min must be a positive finite number, got {}",
                self.l_min
            ));
        }
        if !(self.l_max.is_finite() && self.l_max > self.l_min) {
            return Err(format!(
                "l_max must be finite and larger than l_min = {}, got {}",
                self.l_min, self.l_max
            ));
        }
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(format!(
                "step must be a positive finite number, got {}",
                self.step
            ));
        }
        if let Some(t) = self.frame_tension {
            if !t.is_finite() {
                return Err(format!("frame_tension must be a finite number, got {t}"));
            }
        }
        if !(self.box_step.is_finite() && self.box_step > 0.0 && self.box_step < 1.0) {
            return Err(format!(
                "box_step must be a number in (0, 1) (the largest |ln s| of a box move), got {}",
                self.box_step
            ));
        }
        if self.min_valence < 3 {
            return Err(format!("min_valence must be ≥ 3, got {}", self.min_valence));
        }
        if let Some(m) = self.max_valence {
            if m <= self.min_valence {
                return Err(format!(
                    "max_valence ({m}) must be larger than min_valence ({})",
                    self.min_valence
                ));
            }
        }
        Ok(())
    }

    /// A warning when the bond window lets a hard bead slip through a
    /// triangle (l_max > √3 l_min). Below that, two bonds longer than √2 l_min
    /// can still cross at sharp creases of very floppy membranes (κ ≲ 0.5 kT;
    /// docs/stability.md), which no bond window above √2 l_min excludes;
    /// strict self-avoidance excludes both, so it silences the warning.
    pub fn warning(&self) -> Option<String> {
        if self.l_max > 3f64.sqrt() * self.l_min && !self.strict_self_avoidance {
            Some(format!(
                "warning: l_max = {} > √3·l_min = {:.4}: a hard bead can slip through a triangle, so the membrane is not self-avoiding (Gompper & Kroll)",
                self.l_max,
                3f64.sqrt() * self.l_min
            ))
        } else {
            None
        }
    }
}
