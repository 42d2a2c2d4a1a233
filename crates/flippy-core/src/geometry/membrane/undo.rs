//! Tentative updates with exact undo: [`MoveUndo`] saves the touched
//! nodes' geometry and corners, so that a move or flip applied for real
//! (for energies that read the changed membrane) can be reverted bit for
//! bit.

use super::super::node::{Corner, Cross, NodeCache};
use super::{FlipPreview, Membrane, MovePreview, Totals};
use crate::mesh::{FlipRecord, FlipTopology, Vec3};

/// What a tentative change saved, so it can be reverted exactly.
#[derive(Debug, Clone, Default)]
pub struct MoveUndo {
    moved: Option<(usize, Vec3)>,
    flip: Option<FlipRecord>,
    saved: Vec<(u32, NodeCache)>,
    /// (node, start, length) of each saved corner list in `corner_buf` (and
    /// its crosses in `cross_buf`).
    saved_corners: Vec<(u32, u32, u32)>,
    corner_buf: Vec<Corner>,
    cross_buf: Vec<Cross>,
    move_preview: MovePreview,
    flip_preview: FlipPreview,
    old_totals: Totals,
    /// Change of the global sums caused by the tentative change.
    pub delta: Totals,
}

impl MoveUndo {
    /// Global sums before the change.
    pub fn old_totals(&self) -> &Totals {
        &self.old_totals
    }

    /// Ids of the nodes whose geometry the change touched.
    pub fn touched(&self) -> impl Iterator<Item = usize> + '_ {
        self.saved.iter().map(|s| s.0 as usize)
    }
}

impl Membrane {
    fn begin(&mut self, undo: &mut MoveUndo) {
        undo.moved = None;
        undo.flip = None;
        undo.saved.clear();
        undo.saved_corners.clear();
        undo.corner_buf.clear();
        undo.cross_buf.clear();
        undo.old_totals = self.totals;
        undo.delta = Totals::default();
    }

    /// Save node `n`'s geometry and corners for [`Membrane::revert`].
    fn save_node(&self, n: usize, undo: &mut MoveUndo) {
        undo.saved.push((n as u32, self.cache[n].0));
        let cs = self.corners.node(n);
        undo.saved_corners
            .push((n as u32, undo.corner_buf.len() as u32, cs.len() as u32));
        undo.corner_buf.extend_from_slice(cs);
        if self.corners.has_crosses() {
            undo.cross_buf.extend_from_slice(self.corners.crosses(n));
        }
    }

    /// Tentatively move node `i` to `p`: updates the node, its ring and the
    /// totals, recording what is needed to [`Membrane::revert`].
    pub fn apply_move(&mut self, i: usize, p: Vec3, undo: &mut MoveUndo) {
        self.refresh();
        self.begin(undo);
        let mut pv = std::mem::take(&mut undo.move_preview);
        self.preview_move(i, &p, &mut pv);
        undo.moved = Some((i, self.mesh.pos[i]));
        self.save_node(i, undo);
        for k in 0..self.mesh.rings[i].len() {
            self.save_node(self.mesh.rings[i][k] as usize, undo);
        }
        undo.delta = pv.delta;
        self.commit_move(&pv);
        undo.move_preview = pv;
    }

    /// Tentatively flip the edge described by `t` (validity already checked).
    pub fn apply_flip(&mut self, t: FlipTopology, undo: &mut MoveUndo) {
        self.refresh();
        self.begin(undo);
        for n in [t.i, t.j, t.k, t.l] {
            self.save_node(n, undo);
        }
        let mut pv = std::mem::take(&mut undo.flip_preview);
        self.preview_flip(t, &mut pv);
        undo.delta = pv.delta;
        undo.flip = Some(self.commit_flip(&pv));
        undo.flip_preview = pv;
    }

    /// Undo the last tentative move or flip exactly.
    pub fn revert(&mut self, undo: &MoveUndo) {
        if let Some((i, old)) = undo.moved {
            self.mesh.pos[i] = old;
        }
        if let Some(rec) = &undo.flip {
            self.mesh.unflip(rec);
        }
        for &(n, g) in undo.saved.iter().rev() {
            self.cache[n as usize].0 = g;
        }
        for &(n, start, len) in &undo.saved_corners {
            let range = start as usize..(start + len) as usize;
            let xs = if self.corners.has_crosses() {
                &undo.cross_buf[range.clone()]
            } else {
                &[]
            };
            self.corners
                .replace(n as usize, &undo.corner_buf[range], xs);
        }
        self.totals = undo.old_totals;
        self.generation += 1;
    }
}
