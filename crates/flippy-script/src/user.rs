//! User-written energies evaluated by the Rhai interpreter: the adapter that
//! lets the updater call a script function `(node, mesh, params)`.

use super::handles::{MeshView, NodeView, UserSpec};
use flippy_core::geometry::Membrane;
use flippy_core::mc::{UserEnergy, UserEnergyForm};
use rhai::{Dynamic, NativeCallContext};

/// Calls the user's script function through the current native call context
/// (so it sees the script's functions); about 3 µs per call.
pub struct InterpretedEnergy<'a, 'b> {
    ctx: &'b NativeCallContext<'a>,
    spec: &'b UserSpec,
}

impl<'a, 'b> InterpretedEnergy<'a, 'b> {
    /// Adapter for one updater call.
    pub fn new(ctx: &'b NativeCallContext<'a>, spec: &'b UserSpec) -> Self {
        InterpretedEnergy { ctx, spec }
    }
}

impl UserEnergy for InterpretedEnergy<'_, '_> {
    fn node_energy(&mut self, node: usize, m: &Membrane) -> Result<f64, String> {
        let r: Dynamic = MeshView::scoped(m, |view| {
            let args = (
                Dynamic::from(NodeView::of(m, node)),
                Dynamic::from(view.clone()),
                self.spec.params.clone(),
            );
            self.spec.fnptr.call_within_context(self.ctx, args)
        })
        .map_err(|e| format!("in energy function `{}`: {e}", self.spec.fnptr.fn_name()))?;
        let x = if let Ok(f) = r.as_float() {
            f
        } else if let Ok(i) = r.as_int() {
            i as f64
        } else {
            return Err(format!(
                "energy function `{}` must return a number, returned {}",
                self.spec.fnptr.fn_name(),
                super::convert::type_name(&r)
            ));
        };
        Ok(x)
    }

    fn form(&self) -> UserEnergyForm {
        self.spec.form
    }
}
