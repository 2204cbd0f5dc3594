//! Fixed-capacity, heap-free buffers of the delayed-fusion navigator: a FIFO ring of IMU
//! samples and a time-sorted queue of aiding samples waiting for the fusion horizon.

/// A FIFO ring of at most `C` copyable items.
#[derive(Debug, Clone)]
pub struct Ring<T: Copy + Default, const C: usize> {
    items: [T; C],
    head: usize,
    len: usize,
}

impl<T: Copy + Default, const C: usize> Default for Ring<T, C> {
    fn default() -> Self {
        Self {
            items: [T::default(); C],
            head: 0,
            len: 0,
        }
    }
}

impl<T: Copy + Default, const C: usize> Ring<T, C> {
    /// Number of items held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether another push would not fit.
    pub fn is_full(&self) -> bool {
        self.len == C
    }

    /// Appends `item`; when full, the oldest item is dropped and returned.
    pub fn push(&mut self, item: T) -> Option<T> {
        if C == 0 {
            return Some(item);
        }
        let dropped = self.is_full().then(|| self.pop()).flatten();
        self.items[(self.head + self.len) % C] = item;
        self.len += 1;
        dropped
    }

    /// The oldest item.
    pub fn front(&self) -> Option<&T> {
        // `get`, not indexing: `head < C` is an invariant the compiler cannot see, and the
        // core has no reachable panic (docs/EMBEDDED.md).
        if self.len == 0 {
            None
        } else {
            self.items.get(self.head)
        }
    }

    /// Removes and returns the oldest item.
    pub fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        let item = *self.items.get(self.head)?;
        self.head = (self.head + 1) % C;
        self.len -= 1;
        Some(item)
    }

    /// Items from oldest to newest.
    pub fn iter(&self) -> impl Iterator<Item = &T> {
        (0..self.len).map(move |i| &self.items[(self.head + i) % C])
    }

    /// Empties the ring (the items stay in place, unread).
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// Calls `f` on every item, oldest first.
    pub fn for_each_mut(&mut self, mut f: impl FnMut(&mut T)) {
        for i in 0..self.len {
            f(&mut self.items[(self.head + i) % C]);
        }
    }
}

/// Something with a fusion order: time of validity, then a tie-breaking rank.
pub trait Ordered {
    /// `(time, rank)`: earlier time first, lower rank first among equal times.
    fn key(&self) -> (f64, u64);
}

/// At most `C` items kept sorted by [`Ordered::key`], earliest out first. Stored latest
/// first so that taking the earliest is O(1); inserting the latest, the usual case for
/// delayed sensors, shifts the queue once.
#[derive(Debug, Clone)]
pub struct SortedQueue<T: Copy + Default + Ordered, const C: usize> {
    items: [T; C],
    len: usize,
}

impl<T: Copy + Default + Ordered, const C: usize> Default for SortedQueue<T, C> {
    fn default() -> Self {
        Self {
            items: [T::default(); C],
            len: 0,
        }
    }
}

fn before(a: (f64, u64), b: (f64, u64)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

impl<T: Copy + Default + Ordered, const C: usize> SortedQueue<T, C> {
    /// Number of items waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing waits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether another insert would not fit.
    pub fn is_full(&self) -> bool {
        self.len == C
    }

    /// Inserts `item` in order; gives it back if the queue is full.
    pub fn insert(&mut self, item: T) -> Result<(), T> {
        if self.len >= C {
            return Err(item);
        }
        let key = item.key();
        // Descending storage: skip the items later than `item` from the front (a new sample
        // is usually the latest: one comparison), then move up the rest. Every index stays
        // below `len < C`; `get` says so at every optimisation level (no bounds check, no
        // panic).
        let mut at = 0;
        while at < self.len && before(key, self.items[at].key()) {
            at += 1;
        }
        let mut i = self.len;
        while i > at {
            if let Some(&before_it) = self.items.get(i - 1)
                && let Some(slot) = self.items.get_mut(i)
            {
                *slot = before_it;
            }
            i -= 1;
        }
        let Some(slot) = self.items.get_mut(at) else {
            return Err(item);
        };
        *slot = item;
        self.len += 1;
        Ok(())
    }

    /// The earliest item.
    pub fn first(&self) -> Option<&T> {
        self.len.checked_sub(1).and_then(|i| self.items.get(i))
    }

    /// Removes and returns the earliest item.
    pub fn pop_first(&mut self) -> Option<T> {
        let i = self.len.checked_sub(1)?;
        let item = *self.items.get(i)?;
        self.len = i;
        Some(item)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, Default, PartialEq)]
    struct Item(f64, u64);

    /// The ring's items, oldest first, in a fixed array (the crate has no heap).
    fn items<const C: usize>(r: &Ring<u32, C>) -> ([u32; 4], usize) {
        let mut out = [0; 4];
        for (o, x) in out.iter_mut().zip(r.iter()) {
            *o = *x;
        }
        (out, r.len())
    }

    impl Ordered for Item {
        fn key(&self) -> (f64, u64) {
            (self.0, self.1)
        }
    }

    #[test]
    fn ring_is_fifo_and_drops_the_oldest_when_full() {
        let mut r = Ring::<u32, 3>::default();
        assert!(r.is_empty() && !r.is_full());
        assert_eq!(r.len(), 0);
        for k in 0..3 {
            assert_eq!(r.push(k), None);
        }
        assert!(r.is_full() && !r.is_empty() && r.len() == 3);
        assert_eq!(r.push(3), Some(0));
        assert_eq!(items(&r), ([1, 2, 3, 0], 3));
        assert_eq!(r.front(), Some(&1));
        assert_eq!((r.pop(), r.pop(), r.len()), (Some(1), Some(2), 1));
        assert_eq!(r.push(4), None);
        assert_eq!(items(&r), ([3, 4, 0, 0], 2));
        assert_eq!((r.pop(), r.pop(), r.pop()), (Some(3), Some(4), None));
        assert!(r.front().is_none());
        let mut none = Ring::<u32, 0>::default();
        assert_eq!(none.push(7), Some(7));
    }

    #[test]
    fn sorted_queue_gives_the_earliest_first_and_refuses_when_full() {
        let mut q = SortedQueue::<Item, 4>::default();
        assert!(q.is_empty() && !q.is_full());
        assert_eq!(q.len(), 0);
        for item in [Item(2.0, 0), Item(1.0, 5), Item(2.0, 1), Item(1.0, 2)] {
            assert_eq!(q.insert(item), Ok(()));
        }
        assert!(q.is_full() && !q.is_empty() && q.len() == 4);
        assert_eq!(q.insert(Item(0.0, 0)), Err(Item(0.0, 0)));
        assert_eq!(q.first(), Some(&Item(1.0, 2)));
        // Time first, then rank among equal times.
        for want in [Item(1.0, 2), Item(1.0, 5), Item(2.0, 0), Item(2.0, 1)] {
            assert_eq!(q.pop_first(), Some(want));
        }
        assert!(q.is_empty() && q.first().is_none());
        // Equal keys leave in the order they came.
        q.insert(Item(3.0, 1)).unwrap();
        q.insert(Item(3.0, 1)).unwrap();
        assert_eq!(q.len(), 2);
    }
}
