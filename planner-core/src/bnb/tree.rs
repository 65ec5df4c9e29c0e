//! The open nodes of a search ("Node selection" in the [module docs](super)): a fixed pool of
//! slots, each holding a node and its fixings as two bitsets, and a priority queue over them
//! that orders depth-first or best-bound.

use core::cmp::Ordering;
use std::collections::BinaryHeap;

/// An open node: the bound it inherited, its depth, and when it was made.
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    bound: f64,
    depth: u32,
    seq: u64,
}

/// The open nodes of a search: a fixed pool of slots, each with a node and its fixings as a
/// pair of bitsets (fixed to 0, fixed to 1), and a priority queue over them.
#[derive(Debug)]
pub(super) struct Tree {
    nodes: Vec<Node>,
    /// Per slot, `words` words of "fixed to 0" bits, then `words` of "fixed to 1" bits.
    masks: Vec<u64>,
    words: usize,
    /// Free slots, as a stack.
    free: Vec<u32>,
    queue: BinaryHeap<Entry>,
    order: Order,
    /// Nodes made so far in this solve.
    seq: u64,
    /// Lowest bound of the nodes dropped unexplored (failed relaxation, no slot).
    unresolved: f64,
    /// Whether the pool is short of slots (see the module docs).
    pressure: bool,
    /// Free slots below which the pool is short: one per level of a dive.
    reserve: usize,
}

/// The order of the open nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Order {
    /// Deepest first.
    Depth,
    /// Lowest bound first.
    Bound,
}

/// A queue entry: larger `key` first, then larger (newer) `seq`.
#[derive(Clone, Copy, Debug)]
struct Entry {
    key: f64,
    seq: u64,
    slot: u32,
}

impl Entry {
    fn new(order: Order, node: &Node, slot: u32) -> Self {
        let key = match order {
            Order::Depth => f64::from(node.depth),
            Order::Bound => -node.bound,
        };
        Self {
            key,
            seq: node.seq,
            slot,
        }
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key
            .total_cmp(&other.key)
            .then(self.seq.cmp(&other.seq))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Entry {}

impl Tree {
    pub(super) fn new(capacity: usize, binaries: usize) -> Self {
        let words = binaries.div_ceil(64);
        Self {
            nodes: vec![Node::default(); capacity],
            masks: vec![0; capacity * 2 * words],
            words,
            free: Vec::with_capacity(capacity),
            queue: BinaryHeap::with_capacity(capacity),
            order: Order::Depth,
            seq: 0,
            unresolved: f64::INFINITY,
            pressure: false,
            reserve: binaries,
        }
    }

    /// Whether the pool has slots, each with room for the fixings of `binaries` binaries.
    pub(super) fn fits(&self, binaries: usize) -> bool {
        !self.nodes.is_empty() && self.words * 64 >= binaries
    }

    /// Empties the tree for a search over `binaries` binaries and opens the root (no fixing,
    /// bound `-inf`).
    pub(super) fn reset(&mut self, binaries: usize) {
        self.reserve = binaries;
        let capacity = self.nodes.len() as u32;
        self.free.clear();
        self.free.extend((0..capacity).rev());
        self.queue.clear();
        self.order = Order::Depth;
        self.seq = 0;
        self.unresolved = f64::INFINITY;
        self.pressure = false;
        if let Some(root) = self.free.pop() {
            let masks = self.mask_range(root as usize);
            self.masks[masks].fill(0);
            self.open(root as usize, f64::NEG_INFINITY, 0);
        }
    }

    pub(super) fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }

    /// Chooses depth-first (no incumbent yet, or the pool is short) or best-bound order.
    pub(super) fn select_order(&mut self, have_incumbent: bool) {
        if self.free.len() <= self.reserve {
            self.pressure = true;
        } else if 2 * self.queue.len() <= self.nodes.len() {
            self.pressure = false;
        }
        let order = if have_incumbent && !self.pressure {
            Order::Bound
        } else {
            Order::Depth
        };
        if order != self.order {
            self.order = order;
            let mut entries = core::mem::take(&mut self.queue).into_vec();
            for e in &mut entries {
                *e = Entry::new(order, &self.nodes[e.slot as usize], e.slot);
            }
            self.queue = BinaryHeap::from(entries);
        }
    }

    /// The lowest bound over the open and the dropped nodes.
    pub(super) fn lower_bound(&self) -> f64 {
        let open = match self.order {
            Order::Bound => self.queue.peek().map(|e| self.nodes[e.slot as usize].bound),
            Order::Depth => self
                .queue
                .iter()
                .map(|e| self.nodes[e.slot as usize].bound)
                .reduce(f64::min),
        };
        open.unwrap_or(f64::INFINITY).min(self.unresolved)
    }

    /// Takes the next node off the queue (its slot stays taken until released or branched).
    pub(super) fn pop(&mut self) -> Option<usize> {
        self.queue.pop().map(|e| e.slot as usize)
    }

    pub(super) fn bound(&self, slot: usize) -> f64 {
        self.nodes[slot].bound
    }

    /// The fixing of binary `k` at the node in `slot`.
    pub(super) fn fixing(&self, slot: usize, k: usize) -> Option<bool> {
        let (word, bit) = (self.mask_range(slot).start + k / 64, 1u64 << (k % 64));
        if self.masks[word] & bit != 0 {
            Some(false)
        } else if self.masks[self.words + word] & bit != 0 {
            Some(true)
        } else {
            None
        }
    }

    pub(super) fn release(&mut self, slot: usize) {
        self.free.push(slot as u32);
    }

    /// Releases a node whose subtree was not explored, keeping its bound.
    pub(super) fn drop_unresolved(&mut self, slot: usize, bound: f64) {
        self.unresolved = self.unresolved.min(bound);
        self.release(slot);
    }

    /// Replaces the node in `slot` by its two children on binary `k`, both with `bound`; the
    /// child `up_first` says is made last, so it comes first among equals.
    pub(super) fn branch(&mut self, slot: usize, k: usize, up_first: bool, bound: f64) {
        let depth = self.nodes[slot].depth + 1;
        if let Some(other) = self.sibling_of(slot, bound) {
            self.fix(other, k, !up_first);
            self.open(other, bound, depth);
        }
        self.fix(slot, k, up_first);
        self.open(slot, bound, depth);
    }

    /// Replaces the node in `slot` by two children: the first (explored first among equals)
    /// with the binaries `group[split..]` fixed to 0, the second with `group[..split]`.
    pub(super) fn branch_group(&mut self, slot: usize, group: &[usize], split: usize, bound: f64) {
        let depth = self.nodes[slot].depth + 1;
        if let Some(other) = self.sibling_of(slot, bound) {
            for &k in &group[..split] {
                self.fix(other, k, false);
            }
            self.open(other, bound, depth);
        }
        for &k in &group[split..] {
            self.fix(slot, k, false);
        }
        self.open(slot, bound, depth);
    }

    /// A free slot holding a copy of the fixings of the node in `slot`, for its second
    /// child; `None` when the pool is full, and `bound` is then kept as unresolved.
    fn sibling_of(&mut self, slot: usize, bound: f64) -> Option<usize> {
        let Some(other) = self.free.pop() else {
            self.unresolved = self.unresolved.min(bound);
            return None;
        };
        let other = other as usize;
        let from = self.mask_range(slot);
        let to = self.mask_range(other).start;
        self.masks.copy_within(from, to);
        Some(other)
    }

    /// Fixes binary `k` to `value` at the node in `slot`.
    fn fix(&mut self, slot: usize, k: usize, value: bool) {
        let half = if value { self.words } else { 0 };
        let word = self.mask_range(slot).start + half + k / 64;
        self.masks[word] |= 1u64 << (k % 64);
    }

    /// Makes the node in `slot` (fixings already written) and queues it.
    fn open(&mut self, slot: usize, bound: f64, depth: u32) {
        self.nodes[slot] = Node {
            bound,
            depth,
            seq: self.seq,
        };
        self.seq += 1;
        self.queue
            .push(Entry::new(self.order, &self.nodes[slot], slot as u32));
    }

    /// The words of `masks` that belong to `slot`.
    fn mask_range(&self, slot: usize) -> core::ops::Range<usize> {
        let base = slot * 2 * self.words;
        base..base + 2 * self.words
    }
}
