//! A bounded queue of numbered samples, from which each consumer takes everything new since
//! the last number it saw, and learns how many it missed.
//!
//! The host keeps one per device (numbered by the host, without gaps), and every device
//! client keeps one (numbered by the host, with gaps where the transport lost a message).
//! A consumer is only a number: the queue does not know its consumers, so any number of
//! them read without disturbing each other. A consumer that falls more than the queue's depth
//! behind loses the oldest samples, and is told how many: every sample is seen, or counted
//! as missed.

use std::collections::VecDeque;

/// Something numbered by a strictly increasing sequence.
pub trait Numbered {
    fn sequence(&self) -> u64;
}

/// The samples a consumer has not seen, and how many more it missed.
#[derive(Debug, Clone, PartialEq)]
pub struct Taken<T> {
    /// Oldest first.
    pub samples: Vec<T>,
    /// Samples numbered after the consumer's last one that are not in `samples`: evicted
    /// before it read them, or never received.
    pub missed: u64,
}

/// At most `depth` samples, the newest.
#[derive(Debug, Clone)]
pub struct SampleQueue<T> {
    depth: usize,
    items: VecDeque<T>,
    /// The sequence of the newest sample ever pushed (0: none).
    newest: u64,
}

impl<T: Numbered + Clone> SampleQueue<T> {
    /// An empty queue that keeps the `depth` newest samples (at least one).
    pub fn new(depth: usize) -> SampleQueue<T> {
        let depth = depth.max(1);
        SampleQueue {
            depth,
            items: VecDeque::with_capacity(depth.min(4096)),
            newest: 0,
        }
    }

    pub fn depth(&self) -> usize {
        self.depth
    }

    /// Keeps the `depth` newest samples from now on (at least one).
    pub fn set_depth(&mut self, depth: usize) {
        self.depth = depth.max(1);
        while self.items.len() > self.depth {
            self.items.pop_front();
        }
    }

    /// Adds `sample`, evicting the oldest if the queue is full. A sample numbered at or below
    /// the newest so far is refused (returns false): each sample is delivered once, in order.
    pub fn push(&mut self, sample: T) -> bool {
        let sequence = sample.sequence();
        if sequence <= self.newest {
            return false;
        }
        if self.items.len() == self.depth {
            self.items.pop_front();
        }
        self.items.push_back(sample);
        self.newest = sequence;
        true
    }

    /// The newest sample still held.
    pub fn newest(&self) -> Option<&T> {
        self.items.back()
    }

    /// The sequence of the newest sample ever pushed (0 before the first).
    pub fn newest_sequence(&self) -> u64 {
        self.newest
    }

    /// Every sample numbered after `after`, and how many numbered after it are missing.
    pub fn since(&self, after: u64) -> Taken<T> {
        let start = self.items.partition_point(|s| s.sequence() <= after);
        let samples: Vec<T> = self.items.range(start..).cloned().collect();
        let missed = self.newest.saturating_sub(after) - samples.len() as u64;
        Taken { samples, missed }
    }

    /// Forgets every sample and number: the next sample may start again from 1 (a restarted
    /// host numbers its readings afresh).
    pub fn clear(&mut self) {
        self.items.clear();
        self.newest = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    impl Numbered for u64 {
        fn sequence(&self) -> u64 {
            *self
        }
    }

    #[test]
    fn a_consumer_within_the_depth_sees_every_sample_once() {
        let mut q = SampleQueue::new(8);
        for s in 1..=5u64 {
            assert!(q.push(s));
        }
        let first = q.since(0);
        assert_eq!((first.samples, first.missed), (vec![1, 2, 3, 4, 5], 0));
        q.push(6);
        let next = q.since(5);
        assert_eq!((next.samples, next.missed), (vec![6], 0));
        let nothing = q.since(6);
        assert_eq!((nothing.samples.len(), nothing.missed), (0, 0));
    }

    #[test]
    fn a_consumer_that_falls_behind_the_depth_is_told_how_many_it_missed() {
        let mut q = SampleQueue::new(4);
        for s in 1..=10u64 {
            q.push(s);
        }
        let taken = q.since(2);
        assert_eq!(taken.samples, vec![7, 8, 9, 10]);
        // 3, 4, 5 and 6 were evicted before the consumer came back.
        assert_eq!(taken.missed, 4);
    }

    #[test]
    fn gaps_in_the_numbers_count_as_missed() {
        let mut q = SampleQueue::new(16);
        for s in [1u64, 2, 5, 6, 9] {
            q.push(s);
        }
        let taken = q.since(1);
        assert_eq!(taken.samples, vec![2, 5, 6, 9]);
        assert_eq!(taken.missed, 4, "3, 4, 7 and 8 never arrived");
    }

    #[test]
    fn repeated_or_older_samples_are_refused() {
        let mut q = SampleQueue::new(4);
        assert!(q.push(3u64));
        assert!(!q.push(3));
        assert!(!q.push(2));
        assert_eq!(q.since(0).samples, vec![3]);
        // Two missing before 3: the queue never had 1 and 2.
        assert_eq!(q.since(0).missed, 2);
    }

    #[test]
    fn shrinking_keeps_the_newest_and_clear_starts_afresh() {
        let mut q = SampleQueue::new(8);
        for s in 1..=6u64 {
            q.push(s);
        }
        q.set_depth(2);
        assert_eq!(q.since(0).samples, vec![5, 6]);
        q.clear();
        assert_eq!(q.newest_sequence(), 0);
        assert!(q.push(1));
        assert_eq!(q.newest(), Some(&1));
    }
}
