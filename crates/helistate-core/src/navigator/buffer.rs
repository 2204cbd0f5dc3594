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
        (self.len > 0).then(|| &self.items[self.head])
    }

    /// Removes and returns the oldest item.
    pub fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        let item = self.items[self.head];
        self.head = (self.head + 1) % C;
        self.len -= 1;
        Some(item)
    }

    /// Items from oldest to newest.
    pub fn iter(&self) -> impl Iterator<Item = &T> {
        (0..self.len).map(move |i| &self.items[(self.head + i) % C])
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
        if self.is_full() {
            return Err(item);
        }
        let key = item.key();
        // Descending storage: skip the items later than `item` from the front.
        let at = self.items[..self.len]
            .iter()
            .position(|x| !before(key, x.key()))
            .unwrap_or(self.len);
        self.items.copy_within(at..self.len, at + 1);
        self.items[at] = item;
        self.len += 1;
        Ok(())
    }

    /// The earliest item.
    pub fn first(&self) -> Option<&T> {
        self.len.checked_sub(1).map(|i| &self.items[i])
    }

    /// Removes and returns the earliest item.
    pub fn pop_first(&mut self) -> Option<T> {
        let i = self.len.checked_sub(1)?;
        self.len = i;
        Some(self.items[i])
    }
}
