//! One node's ordered neighbour list, stored inline in one cache line.
//!
//! Every move and flip reads the rings of several random nodes. A
//! `Vec<Vec<u32>>` made each of those two dependent loads (the `Vec` header,
//! then its heap block); a [`Ring`] holds up to [`INLINE`] neighbours in the
//! node's own 64-byte slot and moves to the heap only beyond that (a valence
//! a fluid membrane practically never reaches), so one load serves.

use smallvec::SmallVec;
use std::ops::{Deref, DerefMut};

/// Neighbours kept inline: with the length word, one cache line.
pub const INLINE: usize = 14;

/// An ordered ring of neighbour ids (dereferences to `[u32]`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[repr(align(64))]
pub struct Ring(SmallVec<[u32; INLINE]>);

impl Ring {
    /// A ring with the neighbours of `ids`, in order.
    pub fn from_slice(ids: &[u32]) -> Ring {
        Ring(SmallVec::from_slice(ids))
    }

    /// Insert `x` at index `at` (`at` ≤ length), shifting the rest up.
    #[inline(always)]
    pub(crate) fn insert(&mut self, at: usize, x: u32) {
        self.0.push(x);
        shift_in(&mut self.0, at, x);
    }

    /// Remove the neighbour at index `at`, shifting the rest down.
    #[inline(always)]
    pub(crate) fn remove(&mut self, at: usize) {
        shift_out(&mut self.0, at);
        self.0.pop();
    }
}

impl Deref for Ring {
    type Target = [u32];
    #[inline(always)]
    fn deref(&self) -> &[u32] {
        &self.0
    }
}

impl<'a> IntoIterator for &'a Ring {
    type Item = &'a u32;
    type IntoIter = std::slice::Iter<'a, u32>;
    #[inline(always)]
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

impl DerefMut for Ring {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [u32] {
        &mut self.0
    }
}

/// With `s` one element longer than before, move `s[at..]` up by one and
/// put `x` at `at`: an element-wise shift, where `Vec::insert` calls
/// `memmove`, whose call cost exceeds the copy of a few elements (it was
/// 2 % of the demo's time).
#[inline(always)]
pub(crate) fn shift_in<T: Copy>(s: &mut [T], at: usize, x: T) {
    let tail = &mut s[at..];
    for k in (1..tail.len()).rev() {
        tail[k] = tail[k - 1];
    }
    tail[0] = x;
}

/// Move `s[at + 1..]` down by one (the last element is then stale).
#[inline(always)]
pub(crate) fn shift_out<T: Copy>(s: &mut [T], at: usize) {
    let tail = &mut s[at..];
    for k in 1..tail.len() {
        tail[k - 1] = tail[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Inserts and removes agree with `Vec`'s, inline and spilled.
    #[test]
    fn edits_match_vec() {
        let mut r = Ring::from_slice(&[1, 2, 3]);
        let mut v = vec![1u32, 2, 3];
        for step in 0..40u32 {
            let at = (step as usize * 7) % (v.len() + 1);
            if step % 3 == 2 && !v.is_empty() {
                let at = at.min(v.len() - 1);
                r.remove(at);
                v.remove(at);
            } else {
                r.insert(at, 100 + step);
                v.insert(at, 100 + step);
            }
            assert_eq!(&r[..], &v[..], "step {step}");
        }
        assert!(v.len() > INLINE, "the test reaches the heap form");
    }

    #[test]
    fn one_cache_line() {
        assert_eq!(std::mem::size_of::<Ring>(), 64);
    }
}
