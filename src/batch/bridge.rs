//! Bridging bad frames: in a chain of pairs (each pair's frame B is the next pair's frame A, as
//! with consecutive or skip-n pairing) the pairs lost to unreadable frames are replaced by one
//! pair from the last good frame before them to the first good frame after, so that the
//! cumulative fields and the material points go on across the gap instead of stopping there.
//! The batch correlates such a pair (`pair_<a>_<b>` like any other), the series uses it in
//! place of the pairs it spans.

use crate::project::Pair;
use std::ops::Range;

/// A pair that replaces the lost pairs `spans` (positions in the pair list) of a chain.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Bridge {
    pub spans: Range<usize>,
    pub pair: Pair,
}

/// Runs of at least two lost, chained pairs of `pairs`, each with the pair from its first
/// frame to its last. A single lost pair has no frame in between to step over.
pub fn candidates(pairs: &[Pair], lost: impl Fn(usize) -> bool) -> Vec<Bridge> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < pairs.len() {
        if !lost(i) {
            i += 1;
            continue;
        }
        let mut j = i + 1;
        while j < pairs.len() && lost(j) && pairs[j].a == pairs[j - 1].b {
            j += 1;
        }
        if j - i >= 2 {
            out.push(Bridge {
                spans: i..j,
                pair: Pair {
                    a: pairs[i].a,
                    b: pairs[j - 1].b,
                },
            });
        }
        i = j;
    }
    out
}

/// The bridges a batch makes: runs of lost pairs whose inner frames are all bad and whose end
/// frames are not (a pair lost for another reason, a blank frame say, is not stepped over).
pub fn over_bad_frames(pairs: &[Pair], lost: &[bool], bad: impl Fn(usize) -> bool) -> Vec<Bridge> {
    candidates(pairs, |k| lost[k])
        .into_iter()
        .filter(|b| {
            let inner = &pairs[b.spans.start..b.spans.end - 1];
            !bad(b.pair.a) && !bad(b.pair.b) && inner.iter().all(|p| bad(p.b))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(frames: &[usize]) -> Vec<Pair> {
        frames
            .windows(2)
            .map(|w| Pair { a: w[0], b: w[1] })
            .collect()
    }

    #[test]
    fn runs_of_lost_pairs_become_one_pair_over_the_bad_frames() {
        let pairs = chain(&[0, 1, 2, 3, 4, 5, 6, 7]);
        // Frame 2 bad: pairs 1-2 and 2-3 lost; frames 5 and 6 bad: pairs 4-5, 5-6, 6-7 lost.
        let bad = |f: usize| [2, 5, 6].contains(&f);
        let lost: Vec<bool> = pairs.iter().map(|p| bad(p.a) || bad(p.b)).collect();
        let got = over_bad_frames(&pairs, &lost, bad);
        assert_eq!(
            got,
            [
                Bridge {
                    spans: 1..3,
                    pair: Pair { a: 1, b: 3 }
                },
                // Frame 7 is the last, good: 4 → 7.
                Bridge {
                    spans: 4..7,
                    pair: Pair { a: 4, b: 7 }
                },
            ]
        );
    }

    #[test]
    fn no_bridge_at_the_ends_across_a_break_or_over_a_good_frame() {
        let pairs = chain(&[0, 1, 2, 3]);
        // The first frame bad: only pair 0-1 lost, nothing before it.
        let lost = [true, false, false];
        assert!(over_bad_frames(&pairs, &lost, |f| f == 0).is_empty());
        // Two lost pairs around a good frame (lost for other reasons): not stepped over.
        let lost = [true, true, false];
        assert!(over_bad_frames(&pairs, &lost, |_| false).is_empty());
        // A reference pairing is no chain: 0-1, 0-2, 0-3.
        let reference: Vec<Pair> = (1..4).map(|b| Pair { a: 0, b }).collect();
        assert!(candidates(&reference, |_| true).is_empty());
    }
}
