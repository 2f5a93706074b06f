//! The sparsity pattern of the condensed QP and a bounded cache of solvers keyed by it.
//!
//! The condensed QP has a force variable only for a leg in stance at a step, and a row (with its
//! slack) only for an active CBF row, so its pattern is fixed by the horizon's contact flags and
//! by whether the global and the local rows are in use. A gait visits few such patterns (a trot
//! with N = 10 and five stance steps per half period: ten phases), so one clarabel solver is built
//! on the first use of a pattern and updated in place afterwards. The cache holds at most
//! `capacity` solvers and evicts the least recently used one; building (allocation, symbolic
//! factorisation, equilibration) happens only on a miss.

/// Which rows and variables exist: the key of a cached solver.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PatternKey {
    /// Contact flags of steps 0..N-1 (true = stance: the leg has a force variable).
    pub contact: Vec<[bool; 4]>,
    /// The global CBF row of every step x_1..x_N is in the QP.
    pub global: bool,
    /// The local CBF rows are in the QP (for the axes each step's support holds).
    pub local: bool,
}

/// FNV-1a over the key, to reject mismatches quickly without allocating.
pub fn hash(contact: &[[bool; 4]], global: bool, local: bool) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |b: u8| {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    for c in contact {
        eat(c.iter().enumerate().map(|(i, &s)| u8::from(s) << i).sum());
    }
    eat(u8::from(global) | (u8::from(local) << 1));
    h
}

impl PatternKey {
    /// True when the key equals (contact, global, local). No allocation.
    pub fn matches(&self, contact: &[[bool; 4]], global: bool, local: bool) -> bool {
        self.global == global && self.local == local && self.contact == contact
    }
}

struct Entry<T> {
    key: PatternKey,
    hash: u64,
    last_used: u64,
    value: T,
}

/// Counters of the cache (for benchmarks and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CacheStats {
    /// Solvers built (misses).
    pub builds: u64,
    /// Lookups served by a cached solver.
    pub hits: u64,
    /// Solvers dropped to make room.
    pub evictions: u64,
    /// Failed reduced solves solved again by the full formulation (counted by `Mpc`, not by
    /// the cache).
    pub rescues: u64,
}

/// Least-recently-used cache of at most `capacity` values keyed by [`PatternKey`].
pub struct PatternCache<T> {
    entries: Vec<Entry<T>>,
    capacity: usize,
    clock: u64,
    stats: CacheStats,
}

impl<T> PatternCache<T> {
    /// Empty cache holding at most `capacity` (>= 1) values.
    pub fn new(capacity: usize) -> Self {
        Self {
            entries: Vec::with_capacity(capacity.max(1)),
            capacity: capacity.max(1),
            clock: 0,
            stats: CacheStats::default(),
        }
    }

    pub fn stats(&self) -> CacheStats {
        self.stats
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Index of the value for (contact, global, local), building it with `build` on a miss
    /// (evicting the least recently used value when full). Allocates only on a miss.
    pub fn get_or_build<E>(
        &mut self,
        contact: &[[bool; 4]],
        global: bool,
        local: bool,
        build: impl FnOnce(&PatternKey) -> Result<T, E>,
    ) -> Result<usize, E> {
        self.clock += 1;
        let h = hash(contact, global, local);
        if let Some(i) = self
            .entries
            .iter()
            .position(|e| e.hash == h && e.key.matches(contact, global, local))
        {
            self.entries[i].last_used = self.clock;
            self.stats.hits += 1;
            return Ok(i);
        }
        let key = PatternKey {
            contact: contact.to_vec(),
            global,
            local,
        };
        let value = build(&key)?;
        let entry = Entry {
            key,
            hash: h,
            last_used: self.clock,
            value,
        };
        self.stats.builds += 1;
        if self.entries.len() < self.capacity {
            self.entries.push(entry);
            return Ok(self.entries.len() - 1);
        }
        let oldest = self
            .entries
            .iter()
            .enumerate()
            .min_by_key(|(_, e)| e.last_used)
            .map_or(0, |(i, _)| i);
        self.entries[oldest] = entry;
        self.stats.evictions += 1;
        Ok(oldest)
    }

    pub fn get(&self, i: usize) -> &T {
        &self.entries[i].value
    }

    pub fn get_mut(&mut self, i: usize) -> &mut T {
        &mut self.entries[i].value
    }

    /// Every cached value.
    pub fn values_mut(&mut self) -> impl Iterator<Item = &mut T> {
        self.entries.iter_mut().map(|e| &mut e.value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(key: &PatternKey) -> Result<usize, ()> {
        Ok(key.contact.iter().flatten().filter(|&&s| s).count())
    }

    #[test]
    fn second_lookup_of_a_pattern_does_not_build() {
        let mut c = PatternCache::new(4);
        let trot = [[true, false, false, true], [false, true, true, false]];
        let i = c.get_or_build(&trot, true, false, build).unwrap();
        let j = c
            .get_or_build(&trot, true, false, |_| -> Result<usize, ()> {
                panic!("rebuilt")
            })
            .unwrap();
        assert_eq!(i, j);
        assert_eq!(*c.get(i), 4);
        // A different CBF flag is a different pattern.
        c.get_or_build(&trot, false, false, build).unwrap();
        assert_eq!(
            c.stats(),
            CacheStats {
                builds: 2,
                hits: 1,
                evictions: 0,
                rescues: 0
            }
        );
    }

    #[test]
    fn full_cache_evicts_the_least_recently_used_pattern() {
        let mut c = PatternCache::new(2);
        let a = [[true; 4]];
        let b = [[false; 4]];
        let d = [[true, false, true, false]];
        c.get_or_build(&a, false, false, build).unwrap();
        c.get_or_build(&b, false, false, build).unwrap();
        c.get_or_build(&a, false, false, build).unwrap(); // a is now the most recent
        c.get_or_build(&d, false, false, build).unwrap(); // evicts b
        assert_eq!(c.len(), 2);
        assert_eq!(c.stats().evictions, 1);
        c.get_or_build(&a, false, false, build).unwrap();
        assert_eq!(c.stats().builds, 3);
        c.get_or_build(&b, false, false, build).unwrap();
        assert_eq!(c.stats().builds, 4);
    }
}
