//! Deterministic splits of a pair list for scale-out: `--shard K/N` (contiguous blocks, so
//! each shard decodes a frame once; shard K of N is the same on every node) and `--pairs A:B`.

use crate::error::{Error, Result};
use std::ops::Range;
use std::str::FromStr;

/// Which pairs of the series a run takes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Selection {
    #[default]
    All,
    /// Shard `k` (1-based) of `n` equal contiguous blocks.
    Shard { k: usize, n: usize },
    /// Pairs `start..end` (0-based, half-open; `end` None: to the last pair).
    Pairs { start: usize, end: Option<usize> },
}

impl Selection {
    /// The pair positions this selection takes from a series of `total` pairs.
    pub fn range(self, total: usize) -> Result<Range<usize>> {
        match self {
            Selection::All => Ok(0..total),
            // Block k covers [⌊(k−1)·P/N⌋, ⌊k·P/N⌋): sizes differ by one at most.
            Selection::Shard { k, n } => Ok((k - 1) * total / n..k * total / n),
            Selection::Pairs { start, end } => {
                let end = end.unwrap_or(total);
                if start >= end || end > total {
                    return Err(Error::Settings(format!(
                        "--pairs {start}:{end}: the series has pairs 0:{total} (half-open)"
                    )));
                }
                Ok(start..end)
            }
        }
    }
}

/// `K/N` with 1 ≤ K ≤ N.
pub fn parse_shard(text: &str) -> Result<Selection> {
    let err = || {
        Error::Settings(format!(
            "--shard '{text}': expected K/N with 1 ≤ K ≤ N, e.g. 2/8"
        ))
    };
    let (k, n) = text.split_once('/').ok_or_else(err)?;
    let k: usize = k.trim().parse().map_err(|_| err())?;
    let n: usize = n.trim().parse().map_err(|_| err())?;
    if k == 0 || k > n {
        return Err(err());
    }
    Ok(Selection::Shard { k, n })
}

/// `A:B` (half-open, 0-based) or `A:` (to the end).
pub fn parse_pairs(text: &str) -> Result<Selection> {
    let err = || {
        Error::Settings(format!(
            "--pairs '{text}': expected A:B (pairs A to B−1, from 0) or A:"
        ))
    };
    let (start, end) = parse_span(text).ok_or_else(err)?;
    Ok(Selection::Pairs { start, end })
}

/// `A:B` (B > A) or `A:` as (A, B): the span syntax of `--pairs` and of the project's
/// `temporal_frames`; None when malformed.
pub(crate) fn parse_span(text: &str) -> Option<(usize, Option<usize>)> {
    let (a, b) = text.split_once(':')?;
    let start: usize = a.trim().parse().ok()?;
    let end = match b.trim() {
        "" => None,
        b => Some(b.parse::<usize>().ok()?),
    };
    if end.is_some_and(|e| e <= start) {
        return None;
    }
    Some((start, end))
}

impl FromStr for Selection {
    type Err = Error;

    /// `K/N` (a shard) or `A:B` (a range of pairs).
    fn from_str(s: &str) -> Result<Selection> {
        if s.contains('/') {
            parse_shard(s)
        } else {
            parse_pairs(s)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_pair_once_in_order() {
        for total in [0, 1, 2, 7, 10, 299] {
            for n in 1..=7 {
                let mut next = 0;
                for k in 1..=n {
                    let r = Selection::Shard { k, n }.range(total).unwrap();
                    assert_eq!(r.start, next, "total {total} shard {k}/{n}");
                    assert!(r.len() <= total / n + 1);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
    }

    #[test]
    fn parses_and_rejects() {
        assert_eq!(parse_shard("2/3").unwrap(), Selection::Shard { k: 2, n: 3 });
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        assert_eq!(
            parse_pairs("3:7").unwrap(),
            Selection::Pairs {
                start: 3,
                end: Some(7)
            }
        );
        assert_eq!(
            parse_pairs("3:").unwrap(),
            Selection::Pairs {
                start: 3,
                end: None
            }
        );
        for bad in ["7:3", "3:3", "x:1", "3"] {
            assert!(parse_pairs(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_pairs("3:").unwrap().range(10).unwrap(), 3..10);
        assert!(parse_pairs("3:11").unwrap().range(10).is_err());
    }
}
