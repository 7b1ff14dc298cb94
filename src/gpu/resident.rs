//! Pre-processed frames kept on the device while their pair is correlated, so that the
//! correlation's bands and the deformation read them there instead of uploading the host copy
//! again.
//!
//! A frame is known by the address and length of its host copy. That is sound because a frame
//! is held only while the borrowed host copy lives ([`ResidentFrames::hold`] returns a guard the
//! caller keeps for exactly that long): two live allocations never share an address, and the
//! host copy cannot change while it is borrowed.

use crate::image::Image;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// (address, length) of a host copy.
type Key = (usize, usize);

fn key(data: &[f32]) -> Key {
    (data.as_ptr() as usize, data.len())
}

/// The frames on the device, and how often the correlation read a frame there or from the host.
#[derive(Default)]
pub struct ResidentFrames {
    frames: Mutex<Vec<(Key, wgpu::Buffer)>>,
    from_device: AtomicUsize,
    from_host: AtomicUsize,
}

/// Keeps frames on the device until dropped.
pub struct Hold<'a> {
    owner: &'a ResidentFrames,
    keys: Vec<Key>,
}

impl ResidentFrames {
    /// Holds `buffer` as the device copy of `image` (the whole frame, row-major) while the
    /// guard lives; the guard must not outlive the borrow of `image`.
    pub fn hold<'a>(&'a self, frames: &[(&Image, wgpu::Buffer)]) -> Hold<'a> {
        let mut held = self.lock();
        let keys = frames
            .iter()
            .filter(|(img, _)| !img.data.is_empty())
            .map(|(img, buffer)| {
                let k = key(&img.data);
                held.retain(|(other, _)| *other != k);
                held.push((k, buffer.clone()));
                k
            })
            .collect();
        Hold { owner: self, keys }
    }

    /// The device copy of exactly the frame `data`, if one is held; counts the read.
    pub fn buffer_of(&self, data: &[f32]) -> Option<wgpu::Buffer> {
        let k = key(data);
        let found = self
            .lock()
            .iter()
            .find(|(other, _)| *other == k)
            .map(|(_, b)| b.clone());
        let counter = if found.is_some() {
            &self.from_device
        } else {
            &self.from_host
        };
        counter.fetch_add(1, Ordering::Relaxed);
        found
    }

    /// Frames the correlation and deformation read (device copy, host upload) so far.
    pub fn reads(&self) -> (usize, usize) {
        (
            self.from_device.load(Ordering::Relaxed),
            self.from_host.load(Ordering::Relaxed),
        )
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<(Key, wgpu::Buffer)>> {
        self.frames.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Drop for Hold<'_> {
    fn drop(&mut self) {
        self.owner.lock().retain(|(k, _)| !self.keys.contains(k));
    }
}
