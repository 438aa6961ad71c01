//! Contact history in a form that outlives the pair list: keyed by (node, element, local
//! edge), which stays valid across separation events (edge indices do not), for
//! refreshes, topology changes and checkpoint/restart.

use crate::narrow::{Pair, ACTIVE};
use crate::Edge;

/// The history of one (node, edge) contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistoryEntry {
    /// Element node `p`.
    pub node: u32,
    /// Element owning the edge.
    pub element: u32,
    /// Local index of the edge in its element.
    pub local: u8,
    /// Accumulated normal spring force [N/m] (>= 0).
    pub normal_force: f64,
    /// Accumulated shear force [N/m], along the edge from `i` to `j`.
    pub shear_force: f64,
}

impl HistoryEntry {
    /// Sort key: (node, element, local). Edge indices follow (element, local) order, so
    /// this is also (node, edge index) order within one surface.
    pub fn key(&self) -> (u32, u32, u8) {
        (self.node, self.element, self.local)
    }
}

/// Appends the history of every pair in contact to `out`, in pair order (which is key
/// order).
pub(crate) fn extract<'a>(
    pairs: impl IntoIterator<Item = (u32, &'a Pair)>,
    edges: &[Edge],
    out: &mut Vec<HistoryEntry>,
) {
    out.extend(
        pairs
            .into_iter()
            .filter(|(_, p)| p.flags & ACTIVE != 0)
            .map(|(node, p)| {
                let e = &edges[p.edge as usize];
                HistoryEntry {
                    node,
                    element: e.element,
                    local: e.local,
                    normal_force: p.f_n,
                    shear_force: p.f_s,
                }
            }),
    );
}

/// Gives each pair the history of its entry in `src` (sorted by key), by one merge of the
/// two sorted lists. Entries without a pair are dropped: a pair that is not even a
/// broad-phase candidate cannot be touching.
pub(crate) fn merge<'a>(
    pairs: impl IntoIterator<Item = (u32, &'a mut Pair)>,
    edges: &[Edge],
    src: &[HistoryEntry],
) {
    let mut s = 0;
    for (node, p) in pairs {
        let e = &edges[p.edge as usize];
        let key = (node, e.element, e.local);
        while s < src.len() && src[s].key() < key {
            s += 1;
        }
        if s < src.len() && src[s].key() == key {
            p.flags |= ACTIVE;
            p.f_n = src[s].normal_force;
            p.f_s = src[s].shear_force;
            s += 1;
        }
    }
}
