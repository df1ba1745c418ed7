//! An append-only record of one value per control cycle that never moves
//! what it holds. It grows by whole chunks, so a push in the real-time loop
//! never copies the run so far. A `Vec` doubles instead: at 2^19 cycles it
//! copies the run's 42 MB of gait samples and, under `mlockall`, faults in
//! 84 MB at once: a stall of milliseconds at 1 kHz (BENCHMARKS.md,
//! "Real-time latency").

/// Values per chunk: a chunk of gait samples is 80 KB, below glibc's mmap
/// threshold, so a new chunk comes from the heap.
const CHUNK: usize = 1024;

/// Append-only, in order; read back whole once the run is over.
#[derive(Debug, Clone)]
pub struct Record<T> {
    chunks: Vec<Vec<T>>,
}

impl<T> Default for Record<T> {
    fn default() -> Self {
        Self { chunks: Vec::new() }
    }
}

impl<T> Record<T> {
    /// Appends `v`. Allocates one chunk every [`CHUNK`] values and copies
    /// nothing already recorded.
    pub fn push(&mut self, v: T) {
        match self.chunks.last_mut() {
            Some(c) if c.len() < CHUNK => c.push(v),
            _ => {
                let mut c = Vec::with_capacity(CHUNK);
                c.push(v);
                self.chunks.push(c);
            }
        }
    }

    pub fn len(&self) -> usize {
        self.chunks.iter().map(Vec::len).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.chunks.is_empty()
    }

    /// The values in the order they were pushed.
    pub fn iter(&self) -> impl Iterator<Item = &T> {
        self.chunks.iter().flatten()
    }
}

impl<T: Clone> Record<T> {
    /// The values as one contiguous `Vec` (after the run: this copies).
    pub fn to_vec(&self) -> Vec<T> {
        self.iter().cloned().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_every_value_in_order_across_chunks() {
        let mut r = Record::default();
        assert!(r.is_empty());
        let n = 3 * CHUNK + 7;
        for i in 0..n {
            r.push(i);
        }
        assert_eq!(r.len(), n);
        assert_eq!(r.to_vec(), (0..n).collect::<Vec<_>>());
    }

    #[test]
    fn a_push_never_moves_what_is_recorded() {
        // The address of the first value stays put while the record grows
        // far past a chunk, where a Vec would have reallocated many times.
        let mut r = Record::default();
        r.push(0u64);
        let first: *const u64 = r.iter().next().unwrap();
        for i in 1..(20 * CHUNK as u64) {
            r.push(i);
        }
        assert_eq!(r.iter().next().unwrap() as *const u64, first);
        assert_eq!(r.chunks.len(), 20);
        assert!(r.chunks.iter().all(|c| c.len() == CHUNK));
    }
}
