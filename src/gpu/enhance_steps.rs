//! Each step of the pre-processing chain as sweeps of kernels over a [`Frame`]'s bands (see
//! [`super::enhance`]); the statistics are those of the CPU steps, reduced on the device.

use super::buffers;
use super::enhance::{groups, Band, BandBuffers, Batch, Frame};
use crate::enhance::clahe::kernel_layout;
use crate::enhance::localnorm::VARIANCE_FLOOR;
use crate::enhance::{gaussian_kernel, gaussian_of, Background, Step};
use crate::error::{Error, Result};
use crate::kernels_cpu::enhance_affine::{AffineParams, MODE_INVERT, MODE_NORMALIZE};
use crate::kernels_cpu::enhance_blur::{
    self, BlurParams, AXIS_COLUMNS, AXIS_COLUMNS_HIGHPASS, AXIS_COLUMNS_SUBTRACT, AXIS_ROWS,
};
use crate::kernels_cpu::enhance_clahe::{self, ClaheParams};
use crate::kernels_cpu::enhance_histogram::{
    self as histogram, HistogramParams, HALF_BINS, MODE_COARSE, MODE_FINE, NO_PREFIX,
};
use crate::kernels_cpu::enhance_minmax::{self, MinMaxParams, EMPTY};
use crate::kernels_cpu::enhance_moments::{self, Moments, MomentsParams};
use crate::kernels_cpu::enhance_pointwise::{
    PointwiseParams, MODE_CAP, MODE_DIVIDE_STD, MODE_SQUARE, MODE_STRETCH,
};
use crate::kernels_cpu::enhance_wiener::{self, WienerParams, MODE_APPLY, MODE_VARIANCE};

impl Frame<'_> {
    /// Runs `step` on the frame.
    pub fn step(&mut self, step: &Step) -> Result<()> {
        match *step {
            Step::Invert => self.affine(MODE_INVERT),
            Step::Normalize => self.affine(MODE_NORMALIZE),
            Step::Background(bg) => self.blur_subtract(&bg, AXIS_COLUMNS_SUBTRACT),
            Step::Highpass { sigma } => {
                self.blur_subtract(&gaussian_of(sigma), AXIS_COLUMNS_HIGHPASS)
            }
            Step::LocalNorm {
                sigma_mean,
                sigma_var,
            } => self.localnorm(sigma_mean, sigma_var),
            Step::Cap { k } => self.cap(k),
            Step::Stretch { lo, hi } => self.stretch(lo, hi),
            Step::Wiener { n } => self.wiener(n),
            Step::Clahe { tile, clip } => self.clahe(tile, clip),
        }
    }

    /// The range of the frame, accumulated by `enhance_minmax` across bands, then the affine
    /// map of `mode`.
    fn affine(&mut self, mode: u32) -> Result<()> {
        let (ctx, k, w) = (self.ctx, self.k, self.width);
        let range = buffers::storage_init(ctx, "range", &EMPTY);
        self.sweep(0, false, |bufs, b| {
            let mut batch = Batch::new(ctx);
            range_of(&mut batch, k, &bufs.src, b.out_rows() * w, &range);
            batch.submit();
            Ok(())
        })?;
        self.sweep(0, true, |bufs, b| {
            let len = b.out_rows() * w;
            let mut batch = Batch::new(ctx);
            batch.copy(&bufs.src, 0, &bufs.dst, len);
            let p = AffineParams {
                len: len as u32,
                mode,
                _pad: [0; 2],
            };
            batch.run(&k.affine, &p, &[&bufs.dst, &range], groups(len));
            batch.submit();
            Ok(())
        })
    }

    /// The frame minus its Gaussian blur `bg`, clipped (`background`) or signed (`highpass`).
    fn blur_subtract(&mut self, bg: &Background, axis: u32) -> Result<()> {
        let weights = gaussian_kernel(bg);
        let radius = weights.len() / 2;
        let wb = buffers::storage_init(self.ctx, "blur weights", &weights);
        let (ctx, k) = (self.ctx, self.k);
        let blur = self.blur_params(radius);
        self.sweep(radius, true, |bufs, b| {
            let mut batch = Batch::new(ctx);
            let rows = blur(b.in0, b.in_rows(), 0, b.in_rows(), AXIS_ROWS);
            let cols = blur(b.in0, b.in_rows(), b.y0 - b.in0, b.out_rows(), axis);
            batch.run(
                &k.blur,
                &rows,
                &[&bufs.src, &wb, &bufs.src, &bufs.t1],
                g(&rows),
            );
            batch.run(
                &k.blur,
                &cols,
                &[&bufs.t1, &wb, &bufs.src, &bufs.dst],
                g(&cols),
            );
            batch.submit();
            Ok(())
        })
    }

    /// Parameters of one blur pass: (band's first frame row, its rows, first output row in
    /// the band, output rows, axis).
    fn blur_params(&self, radius: usize) -> impl Fn(usize, usize, usize, usize, u32) -> BlurParams {
        let (width, height) = (self.width as u32, self.height as u32);
        move |row0, rows, out0, out_rows, axis| BlurParams {
            width,
            image_height: height,
            band_row0: row0 as u32,
            band_rows: rows as u32,
            out_row0: out0 as u32,
            out_rows: out_rows as u32,
            radius: radius as u32,
            axis,
        }
    }

    /// Local normalisation: a sweep for the frame's mean local variance (its floor), then a
    /// sweep that divides by the local standard deviation, both computing h = I − G_s1·I on
    /// the rows G_s2 needs and the local variance G_s2·h² on the output rows.
    fn localnorm(&mut self, sigma_mean: f64, sigma_var: f64) -> Result<()> {
        let (ctx, k, w) = (self.ctx, self.k, self.width);
        let k1 = gaussian_kernel(&gaussian_of(sigma_mean));
        let k2 = gaussian_kernel(&gaussian_of(sigma_var));
        let (r1, r2) = (k1.len() / 2, k2.len() / 2);
        let w1 = buffers::storage_init(ctx, "mean weights", &k1);
        let w2 = buffers::storage_init(ctx, "variance weights", &k2);
        let p1 = self.blur_params(r1);
        let p2 = self.blur_params(r2);
        let height = self.height;
        // h into t2 from frame row hb0, the local variance into t3 for the output rows.
        let variance = |batch: &mut Batch, bufs: &BandBuffers, b: &Band| -> usize {
            let hb0 = b.y0.saturating_sub(r2);
            let hb1 = (b.y1 + r2).min(height);
            let rows = p1(b.in0, b.in_rows(), 0, b.in_rows(), AXIS_ROWS);
            let high = p1(
                b.in0,
                b.in_rows(),
                hb0 - b.in0,
                hb1 - hb0,
                AXIS_COLUMNS_HIGHPASS,
            );
            let h_len = (hb1 - hb0) * w;
            let square = PointwiseParams::new(MODE_SQUARE, h_len, 0, 0.0, 0.0);
            let rows2 = p2(hb0, hb1 - hb0, 0, hb1 - hb0, AXIS_ROWS);
            let cols2 = p2(hb0, hb1 - hb0, b.y0 - hb0, b.out_rows(), AXIS_COLUMNS);
            batch.run(
                &k.blur,
                &rows,
                &[&bufs.src, &w1, &bufs.src, &bufs.t1],
                g(&rows),
            );
            batch.run(
                &k.blur,
                &high,
                &[&bufs.t1, &w1, &bufs.src, &bufs.t2],
                g(&high),
            );
            batch.run(
                &k.pointwise,
                &square,
                &[&bufs.t2, &bufs.t2, &bufs.t3],
                groups(h_len),
            );
            batch.run(
                &k.blur,
                &rows2,
                &[&bufs.t3, &w2, &bufs.t3, &bufs.t1],
                g(&rows2),
            );
            batch.run(
                &k.blur,
                &cols2,
                &[&bufs.t1, &w2, &bufs.t1, &bufs.t3],
                g(&cols2),
            );
            hb0
        };
        let halo = r1 + r2;
        let mut total = Moments::new(0.0);
        let partials = self.partials_buffer();
        self.sweep(halo, false, |bufs, b| {
            let mut batch = Batch::new(ctx);
            variance(&mut batch, bufs, b);
            moments_of(
                ctx,
                k,
                batch,
                &bufs.t3,
                b.out_rows() * w,
                0.0,
                &partials,
                &mut total,
            )
        })?;
        let floor = (VARIANCE_FLOOR * total.sum / self.pixels() as f64) as f32;
        self.sweep(halo, true, |bufs, b| {
            let mut batch = Batch::new(ctx);
            let hb0 = variance(&mut batch, bufs, b);
            let len = b.out_rows() * w;
            let p = PointwiseParams::new(MODE_DIVIDE_STD, len, (b.y0 - hb0) * w, floor, 0.0);
            batch.run(
                &k.pointwise,
                &p,
                &[&bufs.t2, &bufs.t3, &bufs.dst],
                groups(len),
            );
            batch.submit();
            Ok(())
        })
    }

    fn partials_buffer(&self) -> wgpu::Buffer {
        let values = self.width * self.height.min(self.limit_rows());
        let n = values.div_ceil(enhance_moments::GROUP_VALUES);
        buffers::storage(self.ctx, "moments", (n * 16) as u64)
    }

    /// The frame's moments (shifted by `shift`) over all bands.
    fn moments(&mut self, shift: f32) -> Result<Moments> {
        let (ctx, k, w) = (self.ctx, self.k, self.width);
        let partials = self.partials_buffer();
        let mut total = Moments::new(shift);
        self.sweep(0, false, |bufs, b| {
            let batch = Batch::new(ctx);
            moments_of(
                ctx,
                k,
                batch,
                &bufs.src,
                b.out_rows() * w,
                shift,
                &partials,
                &mut total,
            )
        })?;
        Ok(total)
    }

    /// Exact quantiles of the finite values (as `enhance::quantile`): a coarse and a fine
    /// histogram of the values' bit patterns give the order statistics they interpolate.
    fn quantiles(&mut self, qs: &[f64]) -> Result<Vec<f32>> {
        let (ctx, k, w) = (self.ctx, self.k, self.width);
        let hist = buffers::storage(ctx, "histogram", (4 * HALF_BINS * 4) as u64);
        let pass = |frame: &mut Self, mode, prefix: [u32; 4], bins| -> Result<Vec<u32>> {
            let mut clear = Batch::new(ctx);
            clear.clear(&hist);
            clear.submit();
            frame.sweep(0, false, |bufs, b| {
                let len = b.out_rows() * w;
                let p = HistogramParams {
                    len: len as u32,
                    mode,
                    _pad: [0; 2],
                    prefix,
                };
                let mut batch = Batch::new(ctx);
                batch.run(&k.histogram, &p, &[&bufs.src, &hist], groups(len));
                batch.submit();
                Ok(())
            })?;
            buffers::download(ctx, &hist, bins)
        };
        let coarse = pass(self, MODE_COARSE, [NO_PREFIX; 4], HALF_BINS)?;
        let count: u64 = coarse.iter().map(|&c| c as u64).sum();
        if count == 0 {
            return Ok(vec![0.0; qs.len()]);
        }
        let wanted: Vec<_> = qs
            .iter()
            .map(|&q| histogram::quantile_ranks(count, q))
            .collect();
        let mut ranks: Vec<u64> = wanted
            .iter()
            .flat_map(|&(a, b)| std::iter::once(a).chain(b.map(|b| b.0)))
            .collect();
        ranks.sort_unstable();
        ranks.dedup();
        let located: Vec<(usize, u64)> = ranks
            .iter()
            .map(|&r| histogram::locate(&coarse, r).expect("rank below the count"))
            .collect();
        let mut prefix = [NO_PREFIX; 4];
        let mut slots = 0;
        for &(bin, _) in &located {
            if !prefix[..slots].contains(&(bin as u32)) {
                prefix[slots] = bin as u32;
                slots += 1;
            }
        }
        let fine = pass(self, MODE_FINE, prefix, 4 * HALF_BINS)?;
        let value = |rank: u64| -> f32 {
            let (bin, within) = located[ranks.binary_search(&rank).unwrap()];
            let j = prefix.iter().position(|&p| p == bin as u32).unwrap();
            let (low, _) = histogram::locate(&fine[j * HALF_BINS..(j + 1) * HALF_BINS], within)
                .expect("the fine histogram holds the coarse bin's values");
            histogram::value_of(bin as u32, low)
        };
        Ok(wanted
            .iter()
            .map(|&(k, above)| {
                let below = value(k);
                match above {
                    None => below,
                    Some((k1, frac)) => {
                        let above = value(k1);
                        (below as f64 + frac * (above as f64 - below as f64)) as f32
                    }
                }
            })
            .collect())
    }

    /// A map of each value by `enhance_pointwise` in `mode`.
    fn pointwise(&mut self, mode: u32, a: f32, b: f32) -> Result<()> {
        let (ctx, k, w) = (self.ctx, self.k, self.width);
        self.sweep(0, true, |bufs, band| {
            let len = band.out_rows() * w;
            let p = PointwiseParams::new(mode, len, 0, a, b);
            let mut batch = Batch::new(ctx);
            batch.run(
                &k.pointwise,
                &p,
                &[&bufs.src, &bufs.src, &bufs.dst],
                groups(len),
            );
            batch.submit();
            Ok(())
        })
    }

    /// Capping at median + k·σ.
    fn cap(&mut self, k: f64) -> Result<()> {
        let median = self.quantiles(&[0.5])?[0];
        let (_, std) = self.moments(median)?.mean_std();
        let level = (median as f64 + k * std) as f32;
        self.pointwise(MODE_CAP, level, 0.0)
    }

    /// Percentiles `lo` and `hi` to 0 and 1.
    fn stretch(&mut self, lo: f64, hi: f64) -> Result<()> {
        let q = self.quantiles(&[lo / 100.0, hi / 100.0])?;
        let (lo, hi) = (q[0], q[1]);
        let scale = if hi > lo { 1.0 / (hi - lo) } else { 0.0 };
        self.pointwise(MODE_STRETCH, lo, scale)
    }

    /// Wiener denoising: a sweep for the noise (the mean local variance), then one to apply.
    fn wiener(&mut self, n: usize) -> Result<()> {
        let (ctx, k, w) = (self.ctx, self.k, self.width);
        let halo = enhance_wiener::reach(n);
        let height = self.height as u32;
        let params = move |b: &Band, mode, noise| WienerParams {
            width: w as u32,
            image_height: height,
            band_row0: b.in0 as u32,
            out_row0: (b.y0 - b.in0) as u32,
            out_rows: b.out_rows() as u32,
            n: n as u32,
            mode,
            noise,
        };
        let partials = self.partials_buffer();
        let mut total = Moments::new(0.0);
        self.sweep(halo, false, |bufs, b| {
            let len = b.out_rows() * w;
            let mut batch = Batch::new(ctx);
            let p = params(b, MODE_VARIANCE, 0.0);
            batch.run(&k.wiener, &p, &[&bufs.src, &bufs.t1], groups(len));
            moments_of(ctx, k, batch, &bufs.t1, len, 0.0, &partials, &mut total)
        })?;
        let noise = (total.sum / self.pixels() as f64) as f32;
        self.sweep(halo, true, |bufs, b| {
            let len = b.out_rows() * w;
            let mut batch = Batch::new(ctx);
            let p = params(b, MODE_APPLY, noise);
            batch.run(&k.wiener, &p, &[&bufs.src, &bufs.dst], groups(len));
            batch.submit();
            Ok(())
        })
    }

    /// CLAHE: the frame's range and whether it is integer, the tile histograms over all
    /// bands, the clipped CDFs, then the blended mapping.
    fn clahe(&mut self, tile: usize, clip: f64) -> Result<()> {
        let (ctx, k, w) = (self.ctx, self.k, self.width);
        let range = buffers::storage_init(ctx, "range", &EMPTY);
        let partials = self.partials_buffer();
        let mut total = Moments::new(0.0);
        self.sweep(0, false, |bufs, b| {
            let len = b.out_rows() * w;
            let mut batch = Batch::new(ctx);
            range_of(&mut batch, k, &bufs.src, len, &range);
            moments_of(ctx, k, batch, &bufs.src, len, 0.0, &partials, &mut total)
        })?;
        let keys: Vec<u32> = buffers::download(ctx, &range, 2)?;
        let (lo, hi) = enhance_minmax::decode(&[keys[0], keys[1]]);
        if hi <= lo {
            return Ok(());
        }
        let layout = kernel_layout(w, self.height, tile, lo, hi, total.non_integer == 0.0);
        let tiles = layout.tiles_x * layout.tiles_y;
        let axes = buffers::storage_init(ctx, "clahe axes", &layout.axes);
        let mut thresholds = layout.thresholds.clone();
        thresholds.push(0.0);
        let thresholds_buf = buffers::storage_init(ctx, "clahe thresholds", &thresholds);
        let bins = enhance_clahe::BINS;
        let cdf_bytes = (tiles * (bins + 1) * 4) as u64;
        let device = ctx.limits.max_storage_buffer_binding_size;
        if cdf_bytes > device {
            return Err(Error::Gpu(format!(
                "clahe:{tile} on a {w}×{} frame makes {tiles} tiles, whose histograms ({cdf_bytes}                  bytes) exceed the device's binding limit of {device} bytes: use larger tiles or                  --backend cpu",
                self.height
            )));
        }
        let hist = buffers::storage(ctx, "clahe histograms", (tiles * bins * 4) as u64);
        let cdf = buffers::storage(ctx, "clahe cdf", cdf_bytes);
        let base = ClaheParams::for_layout(w, &layout, lo, hi, clip);
        // One pass of `mode` over `len` items, the band starting at frame row `row0`.
        let pass = |bufs: &BandBuffers, mode, row0: usize, len: usize| {
            let p = ClaheParams {
                band_row0: row0 as u32,
                len: len as u32,
                mode,
                ..base
            };
            let mut batch = Batch::new(ctx);
            let all = [&bufs.src, &axes, &thresholds_buf, &hist, &cdf, &bufs.dst];
            batch.run(&k.clahe, &p, &all, groups(len));
            batch.submit();
            Ok(())
        };
        self.sweep(0, false, |bufs, b| {
            pass(bufs, enhance_clahe::MODE_HISTOGRAM, b.in0, b.out_rows() * w)
        })?;
        pass(&self.bufs, enhance_clahe::MODE_CDF, 0, tiles)?;
        self.sweep(0, true, |bufs, b| {
            pass(bufs, enhance_clahe::MODE_MAP, b.in0, b.out_rows() * w)
        })
    }
}

/// Records the range of `data[..len]` into `range` (`enhance_minmax`).
fn range_of(
    batch: &mut Batch,
    k: &super::enhance::Kernels,
    data: &wgpu::Buffer,
    len: usize,
    range: &wgpu::Buffer,
) {
    let p = MinMaxParams {
        len: len as u32,
        _pad: [0; 3],
    };
    let g = len.div_ceil(enhance_minmax::GROUP_VALUES);
    batch.run(&k.minmax, &p, &[data, range], g);
}

/// Workgroups of a blur pass.
fn g(p: &BlurParams) -> usize {
    enhance_blur::workgroups(p)
}

/// Adds the moments of `data[..len]` to `total`, submitting `batch` (and the kernels it holds)
/// first.
#[allow(clippy::too_many_arguments)]
fn moments_of(
    ctx: &crate::gpu::GpuContext,
    k: &super::enhance::Kernels,
    mut batch: Batch,
    data: &wgpu::Buffer,
    len: usize,
    shift: f32,
    partials: &wgpu::Buffer,
    total: &mut Moments,
) -> Result<()> {
    let p = MomentsParams {
        len: len as u32,
        shift,
        _pad: [0; 2],
    };
    let n = len.div_ceil(enhance_moments::GROUP_VALUES);
    batch.run(&k.moments, &p, &[data, partials], n);
    batch.submit();
    let sums: Vec<[f32; 4]> = buffers::download(ctx, partials, n)?;
    total.add(&sums);
    Ok(())
}
