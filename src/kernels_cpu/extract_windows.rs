//! Twin of `shaders/extract_windows.wgsl`: cuts window pairs out of frames A and B, subtracts
//! each window's mean and packs them as one complex plane z = a + i·b, so that one complex FFT
//! transforms both windows.
//!
//! For linear correlation each window sits in the top-left corner of a larger plane
//! (`plane_x × plane_y`, twice the window) whose rest is zero, so that the circular correlation
//! of the planes is the linear correlation of the windows.
//!
//! With `weight` non-zero each window is multiplied, after subtracting its weighted mean, by a
//! separable weighting window ([`axis_weight`]: Gaussian or Blackman, Astarita 2007), the same
//! in both frames, so that the correlation answers mostly to the window's centre.
//!
//! Bindings: 0 `params` (uniform [`ExtractParams`]), 1 `image_a` and 2 `image_b` (storage,
//! f32 rows `band_row0 ..` of the frames), 3 `windows` (storage, `n_windows × plane_y ×
//! plane_x` complex, row-major), 4 `stats` (storage, one [`WindowStats`] per window),
//! 5 `offsets` (storage, one `vec2<i32>` per window of the chunk: how far frame B's window is
//! shifted from frame A's, in pixels; read only when `use_offsets` is 1).
//!
//! The caller guarantees that every shifted window lies inside the frame (see
//! `correlate::offset`), so the kernel needs no bounds logic.

use super::lane_sums::{Lanes, LANES};
use super::Complex32;
use bytemuck::{Pod, Zeroable};

/// Uniform parameters; field order and types match the WGSL struct.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct ExtractParams {
    /// Width of the frames in pixels (row stride of the image buffers).
    pub image_width: u32,
    /// First frame row held in the image buffers (they may hold a band only).
    pub band_row0: u32,
    pub window_x: u32,
    pub window_y: u32,
    pub step_x: u32,
    pub step_y: u32,
    /// Top-left pixel of grid window 0.
    pub origin_x: u32,
    pub origin_y: u32,
    /// Windows per grid row.
    pub grid_nx: u32,
    /// Grid index of the first window of this chunk.
    pub first_window: u32,
    /// Windows in this chunk.
    pub n_windows: u32,
    /// 1 when binding 5 holds per-window offsets of frame B's windows, 0 for none.
    pub use_offsets: u32,
    /// Size of the plane each window is written into (zero-padded beyond the window); 0 means
    /// the window size (circular correlation).
    pub plane_x: u32,
    pub plane_y: u32,
    /// Weighting of the windows: [`WEIGHT_NONE`], [`WEIGHT_GAUSS`] or [`WEIGHT_BLACKMAN`].
    pub weight: u32,
    pub _pad: u32,
}

/// Top-hat windows (every pixel counts the same).
pub const WEIGHT_NONE: u32 = 0;
/// Gaussian of σ a quarter of the window (0.14 at its edges).
pub const WEIGHT_GAUSS: u32 = 1;
/// Blackman window (0.42 − 0.5 cos 2πx + 0.08 cos 4πx over the pixel centres).
pub const WEIGHT_BLACKMAN: u32 = 2;

/// Weight of pixel `i` of `n` along one axis of a window (1 for [`WEIGHT_NONE`]); a window's
/// weight at (r, c) is the product of its row's and its column's.
#[inline]
pub fn axis_weight(kind: u32, i: u32, n: u32) -> f32 {
    let x = (i as f32 + 0.5) / n as f32;
    match kind {
        WEIGHT_GAUSS => {
            let t = 4.0 * (x - 0.5);
            (-0.5 * t * t).exp()
        }
        WEIGHT_BLACKMAN => {
            let a = std::f32::consts::TAU * x;
            0.42 - 0.5 * a.cos() + 0.08 * (2.0 * a).cos()
        }
        _ => 1.0,
    }
}

/// A window's weights (row-major, [`axis_weight`] of the row × of the column) and their sum
/// (the product of the axes' sums, each in pixel order as the kernel sums them).
struct Weights {
    key: (u32, u32, u32),
    table: Vec<f32>,
    sum: f64,
}

impl Weights {
    fn new(kind: u32, wx: u32, wy: u32) -> Self {
        let axis = |n: u32| -> Vec<f32> { (0..n).map(|i| axis_weight(kind, i, n)).collect() };
        let (cols, rows) = (axis(wx), axis(wy));
        let sum = |w: &[f32]| w.iter().sum::<f32>();
        Weights {
            key: (kind, wx, wy),
            table: rows
                .iter()
                .flat_map(|&r| cols.iter().map(move |&c| r * c))
                .collect(),
            sum: f64::from(sum(&rows) * sum(&cols)),
        }
    }
}

thread_local! {
    /// The last window shape's weights on this thread: a dispatch cuts thousands of windows of
    /// one shape, and the exponentials would otherwise cost a tenth of the extraction.
    static WEIGHTS: std::cell::RefCell<Option<Weights>> = const { std::cell::RefCell::new(None) };
}

/// `f` on the weights of windows of `p`'s shape and weighting.
fn with_weights<R>(p: &ExtractParams, f: impl FnOnce(&Weights) -> R) -> R {
    WEIGHTS.with(|cell| {
        let key = (p.weight, p.window_x, p.window_y);
        let mut cached = cell.borrow_mut();
        if cached.as_ref().is_none_or(|w| w.key != key) {
            *cached = Some(Weights::new(key.0, key.1, key.2));
        }
        f(cached.as_ref().expect("just set"))
    })
}

impl ExtractParams {
    /// The plane each window is written into.
    #[inline]
    pub fn plane(&self) -> (usize, usize) {
        let pick = |plane: u32, window: u32| plane.max(window) as usize;
        (
            pick(self.plane_x, self.window_x),
            pick(self.plane_y, self.window_y),
        )
    }
}

/// Per-window means and variances (population) of A and B; a zero variance marks a blank window.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct WindowStats {
    pub mean_a: f32,
    pub mean_b: f32,
    pub var_a: f32,
    pub var_b: f32,
}

impl WindowStats {
    /// A window with no texture in either frame cannot be correlated. The relative threshold
    /// absorbs f32 rounding of the mean of a constant float window.
    pub fn is_blank(&self) -> bool {
        let blank = |var: f32, mean: f32| var <= 1e-12 * mean * mean || var <= f32::MIN_POSITIVE;
        blank(self.var_a, self.mean_a) || blank(self.var_b, self.mean_b)
    }
}

/// Top-left pixel (column, row in the full frame) of the chunk's `local`-th window.
#[inline]
pub fn window_origin(p: &ExtractParams, local: usize) -> (usize, usize) {
    let k = p.first_window as usize + local;
    let ix = k % p.grid_nx as usize;
    let iy = k / p.grid_nx as usize;
    (
        p.origin_x as usize + ix * p.step_x as usize,
        p.origin_y as usize + iy * p.step_y as usize,
    )
}

/// One workgroup's work: window `local` of the chunk into `out` (the plane, `plane_y × plane_x`).
/// `offset` is frame B's window shift (`offsets[local]`, or zero when `use_offsets` is 0).
pub fn extract_window(
    p: &ExtractParams,
    image_a: &[f32],
    image_b: &[f32],
    local: usize,
    offset: [i32; 2],
    out: &mut [Complex32],
) -> WindowStats {
    if p.weight != WEIGHT_NONE {
        return extract_weighted(p, image_a, image_b, local, offset, out);
    }
    let (wx, wy) = (p.window_x as usize, p.window_y as usize);
    let (c0, r0) = window_origin(p, local);
    let stride = p.image_width as usize;
    let row_start = |r: usize| (r0 + r - p.band_row0 as usize) * stride + c0;
    let shift = offset[1] as isize * stride as isize + offset[0] as isize;
    let row_start_b = |r: usize| (row_start(r) as isize + shift) as usize;
    let (mut sum_a, mut sum_b) = (Lanes::default(), Lanes::default());
    for r in 0..wy {
        let (s, t) = (row_start(r), row_start_b(r));
        sum_a.add(&image_a[s..s + wx]);
        sum_b.add(&image_b[t..t + wx]);
    }
    let n = (wx * wy) as f64;
    let (mean_a, mean_b) = ((sum_a.total() / n) as f32, (sum_b.total() / n) as f32);
    let (mut ss_a, mut ss_b) = (Lanes::default(), Lanes::default());
    let (px, py) = p.plane();
    let zero = Complex32::new(0.0, 0.0);
    for r in 0..py {
        let row = &mut out[r * px..(r + 1) * px];
        if r >= wy {
            row.fill(zero);
            continue;
        }
        row[wx..].fill(zero);
        let (s, t) = (row_start(r), row_start_b(r));
        let dst = &mut row[..wx];
        let mut sq = [[0.0f32; LANES]; 2];
        for ((d, a), b) in dst
            .chunks_mut(LANES)
            .zip(image_a[s..s + wx].chunks(LANES))
            .zip(image_b[t..t + wx].chunks(LANES))
        {
            for (j, ((d, &a), &b)) in d.iter_mut().zip(a).zip(b).enumerate() {
                let (da, db) = (a - mean_a, b - mean_b);
                sq[0][j] = da * da;
                sq[1][j] = db * db;
                *d = Complex32::new(da, db);
            }
            let m = d.len();
            ss_a.add(&sq[0][..m]);
            ss_b.add(&sq[1][..m]);
        }
    }
    WindowStats {
        mean_a,
        mean_b,
        var_a: (ss_a.total() / n) as f32,
        var_b: (ss_b.total() / n) as f32,
    }
}

/// [`extract_window`] with weighting: the weighted means Σ w·a / Σ w subtracted, then each
/// pixel multiplied by its weight, so that the weighted window sums to zero; the variances are
/// those of the weighted values (what the correlation plane is made of).
fn extract_weighted(
    p: &ExtractParams,
    image_a: &[f32],
    image_b: &[f32],
    local: usize,
    offset: [i32; 2],
    out: &mut [Complex32],
) -> WindowStats {
    let (wx, wy) = (p.window_x as usize, p.window_y as usize);
    let (c0, r0) = window_origin(p, local);
    let stride = p.image_width as usize;
    let row_start = |r: usize| (r0 + r - p.band_row0 as usize) * stride + c0;
    let shift = offset[1] as isize * stride as isize + offset[0] as isize;
    let row_start_b = |r: usize| (row_start(r) as isize + shift) as usize;
    let (px, py) = p.plane();
    let zero = Complex32::new(0.0, 0.0);
    let (mean_a, mean_b, ss_a, ss_b) = with_weights(p, |weights| {
        let (mut sum_a, mut sum_b) = (Lanes::default(), Lanes::default());
        let mut weighted = [[0.0f32; LANES]; 2];
        for r in 0..wy {
            let (s, t) = (row_start(r), row_start_b(r));
            for ((a, b), w) in image_a[s..s + wx]
                .chunks(LANES)
                .zip(image_b[t..t + wx].chunks(LANES))
                .zip(weights.table[r * wx..(r + 1) * wx].chunks(LANES))
            {
                for (j, ((&a, &b), &w)) in a.iter().zip(b).zip(w).enumerate() {
                    weighted[0][j] = w * a;
                    weighted[1][j] = w * b;
                }
                let m = a.len();
                sum_a.add(&weighted[0][..m]);
                sum_b.add(&weighted[1][..m]);
            }
        }
        let (mean_a, mean_b) = (
            (sum_a.total() / weights.sum) as f32,
            (sum_b.total() / weights.sum) as f32,
        );
        let (mut ss_a, mut ss_b) = (Lanes::default(), Lanes::default());
        let mut sq = [[0.0f32; LANES]; 2];
        for r in 0..py {
            let row = &mut out[r * px..(r + 1) * px];
            if r >= wy {
                row.fill(zero);
                continue;
            }
            row[wx..].fill(zero);
            let (s, t) = (row_start(r), row_start_b(r));
            for (((d, a), b), w) in row[..wx]
                .chunks_mut(LANES)
                .zip(image_a[s..s + wx].chunks(LANES))
                .zip(image_b[t..t + wx].chunks(LANES))
                .zip(weights.table[r * wx..(r + 1) * wx].chunks(LANES))
            {
                for (j, (((d, &a), &b), &w)) in d.iter_mut().zip(a).zip(b).zip(w).enumerate() {
                    let (da, db) = (w * (a - mean_a), w * (b - mean_b));
                    sq[0][j] = da * da;
                    sq[1][j] = db * db;
                    *d = Complex32::new(da, db);
                }
                let m = d.len();
                ss_a.add(&sq[0][..m]);
                ss_b.add(&sq[1][..m]);
            }
        }
        (mean_a, mean_b, ss_a, ss_b)
    });
    let n = (wx * wy) as f64;
    WindowStats {
        mean_a,
        mean_b,
        var_a: (ss_a.total() / n) as f32,
        var_b: (ss_b.total() / n) as f32,
    }
}

/// The whole dispatch: every window of the chunk.
pub fn run(
    p: &ExtractParams,
    image_a: &[f32],
    image_b: &[f32],
    windows: &mut [Complex32],
    stats: &mut [WindowStats],
    offsets: &[[i32; 2]],
) {
    let (px, py) = p.plane();
    let size = px * py;
    for (local, (out, st)) in windows
        .chunks_exact_mut(size)
        .zip(stats.iter_mut())
        .take(p.n_windows as usize)
        .enumerate()
    {
        *st = extract_window(
            p,
            image_a,
            image_b,
            local,
            offset_of(p, offsets, local),
            out,
        );
    }
}

/// Frame B's shift for window `local`: `offsets[local]` when offsets are in use, else zero.
#[inline]
pub fn offset_of(p: &ExtractParams, offsets: &[[i32; 2]], local: usize) -> [i32; 2] {
    if p.use_offsets == 1 {
        offsets[local]
    } else {
        [0, 0]
    }
}
