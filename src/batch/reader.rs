//! The frame reader: a thread decodes the frames a batch needs, each once, in the order the
//! pairs first need them, and hands them over through a bounded channel. The batch keeps a
//! frame only until its last pair, so frames in memory stay at three whatever the length of
//! the series: the two of the current pair and the next one, decoded while the pair is
//! correlated. With a channel of capacity 0 (a rendezvous) the reader waits holding that
//! frame instead of starting another, which makes the peak the same at every pair and not
//! depend on whether decoding or correlation is faster.

use crate::engine::{run_in, Threads};
use crate::error::Result;
use crate::image::Image;
use crate::image_io::read_image;
use crate::project::Pair;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::Arc;
use std::thread::JoinHandle;

/// A decoded frame, or why it could not be decoded (the message names the file).
pub type Frame = std::result::Result<Arc<Image>, String>;

/// Frames of a list of pairs, decoded ahead on a thread.
pub struct FrameSource {
    rx: Option<Receiver<(usize, Frame)>>,
    thread: Option<JoinHandle<()>>,
    /// Frames received and still needed, by frame index.
    held: HashMap<usize, Frame>,
    /// Position of the last pair that uses each frame.
    last_use: HashMap<usize, usize>,
}

/// Frames in the order `pairs` first need them, each once.
fn first_need_order(pairs: &[Pair]) -> Vec<usize> {
    let mut seen = std::collections::HashSet::new();
    pairs
        .iter()
        .flat_map(|p| [p.a, p.b])
        .filter(|f| seen.insert(*f))
        .collect()
}

impl FrameSource {
    /// Starts decoding the frames of `pairs` (frame index → path in `paths`), with at most
    /// `ahead` decoded frames waiting in the channel besides the one the reader holds.
    /// Decoding runs in `threads` when given.
    pub fn start(
        paths: &[PathBuf],
        pairs: &[Pair],
        ahead: usize,
        threads: Option<Threads>,
    ) -> FrameSource {
        Self::start_with(paths, pairs, ahead, threads, read_image)
    }

    /// [`Self::start`] with frames decoded by `read` (a project's grey conversion).
    pub fn start_with(
        paths: &[PathBuf],
        pairs: &[Pair],
        ahead: usize,
        threads: Option<Threads>,
        read: impl Fn(&Path) -> Result<Image> + Send + Sync + 'static,
    ) -> FrameSource {
        let order: Vec<(usize, PathBuf)> = first_need_order(pairs)
            .into_iter()
            .map(|f| (f, paths[f].clone()))
            .collect();
        let mut last_use = HashMap::new();
        for (pos, p) in pairs.iter().enumerate() {
            last_use.insert(p.a, pos);
            last_use.insert(p.b, pos);
        }
        let (tx, rx) = sync_channel(ahead);
        let thread = std::thread::Builder::new()
            .name("tecpiv-reader".into())
            .spawn(move || {
                for (f, path) in order {
                    let frame = run_in(threads.as_ref(), || read(&path))
                        .map(Arc::new)
                        .map_err(|e| e.to_string());
                    // The batch stopped listening: nothing more to read.
                    if tx.send((f, frame)).is_err() {
                        break;
                    }
                }
            })
            .expect("spawning the reader thread");
        FrameSource {
            rx: Some(rx),
            thread: Some(thread),
            held: HashMap::new(),
            last_use,
        }
    }

    /// Frames `frames` one after the other (a first pass over the series), decoded ahead as
    /// for pairs; take them with [`Self::frame`].
    pub fn start_frames(
        paths: &[PathBuf],
        frames: &[usize],
        ahead: usize,
        threads: Option<Threads>,
        read: impl Fn(&Path) -> Result<Image> + Send + Sync + 'static,
    ) -> FrameSource {
        let pairs: Vec<Pair> = frames.iter().map(|&f| Pair { a: f, b: f }).collect();
        Self::start_with(paths, &pairs, ahead, threads, read)
    }

    /// Frame `f` at position `pos` of the list given to [`Self::start_frames`], released.
    pub fn frame(&mut self, pos: usize, f: usize) -> Frame {
        self.pair(pos, Pair { a: f, b: f }).0
    }

    /// Frames A and B of the pair at position `pos` of the list given to [`Self::start`];
    /// frames that no later pair needs are released.
    pub fn pair(&mut self, pos: usize, pair: Pair) -> (Frame, Frame) {
        for f in [pair.a, pair.b] {
            while !self.held.contains_key(&f) {
                match self.rx.as_ref().and_then(|rx| rx.recv().ok()) {
                    Some((g, frame)) => {
                        self.held.insert(g, frame);
                    }
                    None => {
                        self.held
                            .insert(f, Err(format!("frame {f}: the reader thread stopped")));
                    }
                }
            }
        }
        let a = self.held[&pair.a].clone();
        let b = self.held[&pair.b].clone();
        for f in [pair.a, pair.b] {
            if self.last_use.get(&f).is_none_or(|&last| last <= pos) {
                self.held.remove(&f);
            }
        }
        (a, b)
    }

    /// Frames decoded and held right now (for tests of the memory bound).
    pub fn held(&self) -> usize {
        self.held.len()
    }
}

impl Drop for FrameSource {
    fn drop(&mut self) {
        // Closing the channel first lets a reader blocked on `send` finish.
        drop(self.rx.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_follow_first_need_and_are_read_once() {
        let chain: Vec<Pair> = (0..5).map(|i| Pair { a: i, b: i + 1 }).collect();
        assert_eq!(first_need_order(&chain), vec![0, 1, 2, 3, 4, 5]);
        let reference: Vec<Pair> = (1..4).map(|b| Pair { a: 0, b }).collect();
        assert_eq!(first_need_order(&reference), vec![0, 1, 2, 3]);
    }

    #[test]
    fn missing_files_are_errors_naming_them_and_frames_are_released() {
        let dir = tempfile::tempdir().unwrap();
        let paths: Vec<PathBuf> = (0..4)
            .map(|i| dir.path().join(format!("f{i}.tif")))
            .collect();
        for p in &paths[..3] {
            let img = Image::from_vec(8, 8, vec![0.5; 64]).unwrap();
            crate::image_io::write_image(p, &img, crate::image_io::BitDepth::U8).unwrap();
        }
        let pairs: Vec<Pair> = (0..3).map(|i| Pair { a: i, b: i + 1 }).collect();
        let mut src = FrameSource::start(&paths, &pairs, 0, None);
        for (pos, &p) in pairs.iter().enumerate() {
            let (a, b) = src.pair(pos, p);
            assert!(a.is_ok());
            assert_eq!(b.is_ok(), p.b < 3, "{:?}", b.err());
            if p.b == 3 {
                assert!(b.unwrap_err().contains("f3.tif"));
            }
            assert!(
                src.held() <= 1,
                "frames held after pair {pos}: {}",
                src.held()
            );
        }
        assert_eq!(src.held(), 0);
        // Against a fixed reference, the reference stays until its last pair.
        let pairs: Vec<Pair> = (1..3).map(|b| Pair { a: 0, b }).collect();
        let mut src = FrameSource::start(&paths, &pairs, 0, None);
        for (pos, &p) in pairs.iter().enumerate() {
            let (a, b) = src.pair(pos, p);
            assert!(a.is_ok() && b.is_ok());
            assert_eq!(src.held(), usize::from(pos + 1 < pairs.len()));
        }
    }
}
