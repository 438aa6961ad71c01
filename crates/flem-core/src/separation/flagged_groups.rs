//! The node groups that hold a flagged element node, kept from one separation check to
//! the next ([`super::schedule`], its branch for few flagged elements).
//!
//! Finding them afresh at every check takes a pass over the elements and one over every
//! group, which costs as much as evaluating the few due groups. Here the check's count of
//! flagged elements (a pass it makes anyway) also notes the elements flagged since it
//! last looked, so only their groups are added, and the list is rebuilt only when the
//! grouping changes.
//!
//! The list is a superset of the groups with a flagged element node: an element that was
//! flagged keeps its groups listed (a plastic state never returns to elastic, and a
//! listed group without a flagged member is only looked at, as before). It holds for one
//! model: it is rebuilt when the number of groups changes (every split adds groups) and
//! after [`FlaggedGroups::invalidate`].

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::Relaxed};

use rayon::prelude::*;

use crate::chunked::{for_each_chunk_mut, for_each_chunk_zip_mut};
use crate::model::Model;
use crate::par::Par;

/// Elements per block of the scan: the unit in which newly flagged elements are
/// counted (and later looked for), fixed so that no count depends on the thread count.
const SCAN_BLOCK: usize = 1024;

/// Elements per superblock of the scan: a scan asked to stop above a count stops after
/// the superblock that passes it (the dense branch needs no exact count). A multiple of
/// [`SCAN_BLOCK`].
const SCAN_SUPERBLOCK: usize = 64 * SCAN_BLOCK;

/// Per element: never seen flagged.
const UNSEEN: u8 = 0;
/// Per element: flagged, and its groups are listed.
const LISTED: u8 = 1;
/// Per element: seen flagged by a scan, its groups not listed yet.
const NEW: u8 = 2;

/// One flag per group, set in parallel (each store is of `true` only, so relaxed
/// atomics give the same flags whatever the thread count).
#[derive(Debug, Default)]
struct Flags(Vec<AtomicBool>);

impl Clone for Flags {
    fn clone(&self) -> Self {
        Flags(
            self.0
                .iter()
                .map(|m| AtomicBool::new(m.load(Relaxed)))
                .collect(),
        )
    }
}

/// The groups holding a flagged element node (see the module docs).
#[derive(Debug, Default, Clone)]
pub(crate) struct FlaggedGroups {
    /// Per element: [`UNSEEN`], [`LISTED`] or [`NEW`].
    seen: Vec<u8>,
    /// Per [`SCAN_BLOCK`]: its elements that the last scan found flagged and not listed.
    new_in_block: Vec<u32>,
    /// Per group: whether it is in `list`.
    listed: Flags,
    /// The listed groups, in id order.
    list: Vec<u32>,
    /// The number of groups `list` was built for; `None`: rebuild it.
    built_for: Option<usize>,
    /// Where the last scan stopped (the elements below were counted).
    scanned_to: usize,
    /// Groups to add (sorted before the merge).
    fresh: Vec<u32>,
    /// The merge of `list` and `fresh` (swapped with `list`).
    merged: Vec<u32>,
}

impl FlaggedGroups {
    /// Forgets the list: the next [`FlaggedGroups::groups`] rebuilds it.
    pub(crate) fn invalidate(&mut self) {
        self.built_for = None;
    }

    /// Counts the flagged elements of a model of `ne` elements, noting those not listed
    /// yet; stops after the superblock at which the count passes `stop_above` (then
    /// [`FlaggedGroups::finish_scan`] counts the rest). `yielded`: the elements' plastic
    /// states when an element is flagged exactly when it has yielded (every material
    /// separates, none with given bond values), which the scan then reads directly.
    pub(crate) fn scan(
        &mut self,
        ne: usize,
        is_flagged: &(impl Fn(usize) -> bool + Sync),
        yielded: Option<&[[u8; 4]]>,
        stop_above: usize,
        par: Par,
    ) -> usize {
        if self.seen.len() != ne {
            self.seen.clear();
            self.seen.resize(ne, UNSEEN);
            self.new_in_block.clear();
            self.new_in_block.resize(ne.div_ceil(SCAN_BLOCK), 0);
            self.built_for = None;
        }
        self.scan_from(0, 0, is_flagged, yielded, stop_above, par)
    }

    /// The count of every flagged element, after a [`FlaggedGroups::scan`] that found
    /// `flagged` and may have stopped early.
    pub(crate) fn finish_scan(
        &mut self,
        flagged: usize,
        is_flagged: &(impl Fn(usize) -> bool + Sync),
        yielded: Option<&[[u8; 4]]>,
        par: Par,
    ) -> usize {
        self.scan_from(
            self.scanned_to,
            flagged,
            is_flagged,
            yielded,
            usize::MAX,
            par,
        )
    }

    fn scan_from(
        &mut self,
        from: usize,
        mut flagged: usize,
        is_flagged: &(impl Fn(usize) -> bool + Sync),
        yielded: Option<&[[u8; 4]]>,
        stop_above: usize,
        par: Par,
    ) -> usize {
        let ne = self.seen.len();
        let mut start = from;
        while start < ne && flagged <= stop_above {
            let end = (start + SCAN_SUPERBLOCK).min(ne);
            let blocks = start / SCAN_BLOCK..end.div_ceil(SCAN_BLOCK);
            // An integer sum: the same whatever the order the blocks add to it.
            let count = AtomicUsize::new(0);
            let (seen, new) = (&mut self.seen[start..end], &mut self.new_in_block[blocks]);
            for_each_chunk_zip_mut(par, seen, SCAN_BLOCK, new, 1, |b, seen, new| {
                let e0 = start + b * SCAN_BLOCK;
                let (n, fresh) = match yielded {
                    Some(plastic) => {
                        note_flagged(seen, &plastic[e0..e0 + seen.len()], |p| *p != [0; 4])
                    }
                    None => note_flagged(seen, e0..e0 + seen.len(), is_flagged),
                };
                *new = fresh;
                count.fetch_add(n, Relaxed);
            });
            flagged += count.into_inner();
            start = end;
        }
        self.scanned_to = start;
        flagged
    }

    /// The listed groups, in id order, once a scan (finished) has counted every element:
    /// those of the newly flagged elements added, or the list rebuilt if the grouping
    /// changed.
    pub(crate) fn groups(
        &mut self,
        model: &Model,
        is_flagged: &(impl Fn(usize) -> bool + Sync),
        par: Par,
    ) -> &[u32] {
        debug_assert_eq!(
            self.scanned_to,
            self.seen.len(),
            "the scan was not finished"
        );
        let ng = model.groups.len();
        if self.built_for == Some(ng) && self.listed.0.len() == ng {
            self.add_new(model);
        } else {
            self.rebuild(model, is_flagged, par);
        }
        &self.list
    }

    /// Lists every flagged element's groups from scratch.
    fn rebuild(&mut self, model: &Model, is_flagged: &(impl Fn(usize) -> bool + Sync), par: Par) {
        let ng = model.groups.len();
        if self.listed.0.len() == ng {
            let clear = |f: &AtomicBool| f.store(false, Relaxed);
            match par {
                Par::Seq => self.listed.0.iter().for_each(clear),
                Par::Rayon => self.listed.0.par_iter().for_each(clear),
            }
        } else {
            self.listed.0.clear();
            self.listed.0.resize_with(ng, || AtomicBool::new(false));
        }
        let listed = self.listed.0.as_slice();
        let group = &model.nodes.group;
        for_each_chunk_mut(par, &mut self.seen, SCAN_BLOCK, |b, seen| {
            for (k, s) in seen.iter_mut().enumerate() {
                let e = b * SCAN_BLOCK + k;
                *s = if is_flagged(e) {
                    for &g in &group[4 * e..4 * e + 4] {
                        listed[g as usize].store(true, Relaxed);
                    }
                    LISTED
                } else {
                    UNSEEN
                };
            }
        });
        self.new_in_block.fill(0);
        self.list.clear();
        // The collection keeps the order.
        let is_listed = |(g, f): (usize, &AtomicBool)| f.load(Relaxed).then_some(g as u32);
        match par {
            Par::Seq => self
                .list
                .extend(listed.iter().enumerate().filter_map(is_listed)),
            Par::Rayon => self.list.par_extend(
                listed
                    .par_iter()
                    .enumerate()
                    .with_min_len(4096)
                    .filter_map(is_listed),
            ),
        }
        self.built_for = Some(ng);
    }

    /// Adds the groups of the elements the last scan found newly flagged (few per step:
    /// looked for only in the blocks that have some, and merged into the sorted list).
    fn add_new(&mut self, model: &Model) {
        let FlaggedGroups {
            seen,
            new_in_block,
            listed,
            list,
            fresh,
            merged,
            ..
        } = self;
        fresh.clear();
        let ne = seen.len();
        for (b, new) in new_in_block.iter_mut().enumerate() {
            if *new == 0 {
                continue;
            }
            *new = 0;
            let e0 = b * SCAN_BLOCK;
            for (k, s) in seen[e0..(e0 + SCAN_BLOCK).min(ne)].iter_mut().enumerate() {
                if *s != NEW {
                    continue;
                }
                *s = LISTED;
                let e = e0 + k;
                for &g in &model.nodes.group[4 * e..4 * e + 4] {
                    let f = &listed.0[g as usize];
                    if !f.load(Relaxed) {
                        f.store(true, Relaxed);
                        fresh.push(g);
                    }
                }
            }
        }
        if fresh.is_empty() {
            return;
        }
        fresh.sort_unstable();
        merged.clear();
        let (mut i, mut j) = (0, 0);
        while i < list.len() && j < fresh.len() {
            if list[i] < fresh[j] {
                merged.push(list[i]);
                i += 1;
            } else {
                merged.push(fresh[j]);
                j += 1;
            }
        }
        merged.extend_from_slice(&list[i..]);
        merged.extend_from_slice(&fresh[j..]);
        std::mem::swap(list, merged);
    }
}

/// Counts the flagged elements of one block and marks those not listed as [`NEW`]: the
/// flagged elements and the new ones. Without branches: the flagged elements of a
/// failing zone are scattered, and a branch on the flag mispredicts often; with the
/// plastic states read directly the loop vectorises.
#[inline(always)]
fn note_flagged<T>(
    seen: &mut [u8],
    elements: impl IntoIterator<Item = T>,
    is_flagged: impl Fn(T) -> bool,
) -> (usize, u32) {
    let (mut count, mut fresh) = (0usize, 0u32);
    for (s, e) in seen.iter_mut().zip(elements) {
        let flagged = is_flagged(e);
        let new = flagged & (*s != LISTED);
        count += usize::from(flagged);
        fresh += u32::from(new);
        *s = if new { NEW } else { *s };
    }
    (count, fresh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{grid, mohr_coulomb, uniform};

    /// The groups with an element node in a flagged element, in id order.
    fn expected(model: &Model, flagged: &[bool]) -> Vec<u32> {
        let mut g: Vec<u32> = (0..model.n_elements())
            .filter(|&e| flagged[e])
            .flat_map(|e| model.nodes.group[4 * e..4 * e + 4].to_vec())
            .collect();
        g.sort_unstable();
        g.dedup();
        g
    }

    #[test]
    fn the_kept_list_is_that_of_the_flagged_elements_at_every_call() {
        // A 300 x 100 grid (several superblocks and a partial last block); elements are
        // flagged a few at a time in random places, then by the hundred; some scans stop
        // early (as the check's count does above its dense threshold) and are finished
        // later or not at all. At every call the list is exactly the groups of the
        // flagged elements (without the additions it misses the new ones; the test of the
        // check itself compares the events with the full check at every step).
        let (points, elements) = grid(300, 100, |_, _| [0.0; 2]);
        let ne = elements.len();
        let model = Model::new(
            &points,
            &elements,
            vec![0; ne],
            vec![mohr_coulomb(1e4, None, None)],
        )
        .unwrap();
        let mut flagged = vec![false; ne];
        let mut plastic = vec![[0u8; 4]; ne];
        let mut kept = FlaggedGroups::default();
        let mut rng = 0x5eed_u64;
        let mut added = 0;
        for call in 0..60 {
            let n_new = if call < 30 { call % 4 } else { 300 };
            for _ in 0..n_new {
                let e = (uniform(&mut rng) * ne as f64) as usize;
                flagged[e] = true;
                plastic[e] = [0, 0, 3, 0];
            }
            let is_flagged = |e: usize| flagged[e];
            // Every other call reads the plastic states directly (the same flags).
            let yielded = (call % 2 == 1).then_some(plastic.as_slice());
            let stop_above = if call % 5 == 0 { 10 } else { usize::MAX };
            let mut count = kept.scan(ne, &is_flagged, yielded, stop_above, Par::Seq);
            if call % 10 == 5 {
                continue; // an early stop not finished: the next scan counts again
            }
            count = kept.finish_scan(count, &is_flagged, yielded, Par::Seq);
            assert_eq!(count, flagged.iter().filter(|f| **f).count(), "call {call}");
            let before = kept.list.len();
            let list = kept.groups(&model, &is_flagged, Par::Seq).to_vec();
            added += list.len() - before;
            assert_eq!(list, expected(&model, &flagged), "call {call}");
        }
        assert!(added > 1000, "{added}");
    }

    #[test]
    fn a_change_of_the_grouping_rebuilds_the_list() {
        // After a split the element nodes of the split point belong to new groups: the
        // list follows (a list kept from before names the old group only).
        use super::super::{apply_separation, check_separation};
        let (points, elements) = grid(4, 4, |_, _| [0.0; 2]);
        let ne = elements.len();
        let mut model = Model::new(
            &points,
            &elements,
            vec![0; ne],
            vec![mohr_coulomb(1e4, None, None)],
        )
        .unwrap();
        let mut state = crate::model::State::at_rest(&model);
        for e in 0..ne {
            state.plastic[e] = [1; 4];
            state.stress[e] = [[1e6, 1e6, 0.0, 1e6]; 4];
        }
        let is_flagged = |e: usize| e == 5;
        let mut kept = FlaggedGroups::default();
        let count = kept.scan(ne, &is_flagged, None, usize::MAX, Par::Rayon);
        assert_eq!(count, 1);
        let flagged: Vec<bool> = (0..ne).map(is_flagged).collect();
        assert_eq!(
            kept.groups(&model, &is_flagged, Par::Rayon),
            expected(&model, &flagged)
        );
        let mut events = Vec::new();
        check_separation(&model, &state, &mut events);
        assert!(!events.is_empty());
        apply_separation(&mut model, &mut state, &events).unwrap();
        kept.scan(ne, &is_flagged, None, usize::MAX, Par::Rayon);
        let list = kept.groups(&model, &is_flagged, Par::Rayon).to_vec();
        assert_eq!(list, expected(&model, &flagged));
        assert_eq!(list.len(), 4, "element 5 alone at each of its corners");
    }
}
