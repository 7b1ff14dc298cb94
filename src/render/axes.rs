//! Tick positions and labels, and the frame, ticks and titles of a plot's axes.

use super::canvas::{Canvas, BLACK};
use super::text::{self, Align, VAlign};

/// A step of 1, 2, 2.5 or 5 × 10^k giving about `target` intervals over `span`.
pub fn nice_step(span: f64, target: usize) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / target.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let nice = if m < 1.5 {
        1.0
    } else if m < 2.25 {
        2.0
    } else if m < 3.5 {
        2.5
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * p
}

/// Multiples of `step` inside [lo, hi].
pub fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    let eps = step * 1e-9;
    let first = ((lo - eps) / step).ceil() as i64;
    let last = ((hi + eps) / step).floor() as i64;
    (first..=last.max(first - 1))
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < eps {
                0.0
            } else {
                v
            }
        })
        .collect()
}

/// A tick label with as many decimals as `step` needs; scientific for very small or large.
pub fn label(value: f64, step: f64) -> String {
    if value == 0.0 {
        return "0".into();
    }
    let big = value.abs().max(step);
    if step < 1e-3 || big >= 1e6 {
        let digits = ((big.log10().floor() - step.log10().floor()) as usize).min(6);
        return format!("{value:.digits$e}");
    }
    let mut decimals = (-step.log10().floor()).max(0.0) as usize;
    if (step / 10f64.powi(-(decimals as i32)) - (step / 10f64.powi(-(decimals as i32))).round())
        .abs()
        > 1e-6
    {
        decimals += 1;
    }
    format!("{value:.decimals$}")
}

/// `value` with `digits` significant digits, plain between 10⁻³ and 10⁵, scientific beyond.
pub fn significant(value: f64, digits: usize) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    let magnitude = value.abs().log10().floor();
    if (-3.0..5.0).contains(&magnitude) {
        let decimals = (digits as f64 - 1.0 - magnitude).max(0.0) as usize;
        format!("{value:.decimals$}")
    } else {
        format!("{value:.prec$e}", prec = digits.saturating_sub(1))
    }
}

/// A linear map from axis values to figure pixels along one side of the plot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisMap {
    /// Axis value at the start (left or top) and end (right or bottom) of the plot.
    pub lo: f64,
    pub hi: f64,
    /// Figure pixel of the start edge and length of the side.
    pub start: f32,
    pub len: f32,
}

impl AxisMap {
    pub fn to_px(&self, v: f64) -> f32 {
        self.start + ((v - self.lo) / (self.hi - self.lo)) as f32 * self.len
    }
}

/// The frame of the plot rectangle, ticks outside it, labels and axis titles.
pub struct AxesStyle<'a> {
    pub font: f32,
    pub x_title: &'a str,
    pub y_title: &'a str,
    /// About how many intervals between ticks.
    pub x_ticks: usize,
    pub y_ticks: usize,
}

/// Draws axes for a plot spanning `x` horizontally and `y` vertically.
pub fn draw(canvas: &mut Canvas, x: &AxisMap, y: &AxisMap, style: &AxesStyle) {
    let fs = style.font;
    let line = (fs / 14.0).max(1.0);
    let tick = 0.4 * fs;
    let (left, right) = (x.start, x.start + x.len);
    let (top, bottom) = (y.start, y.start + y.len);
    canvas.outline((left, top, right, bottom), line, BLACK);
    let step = nice_step((x.hi - x.lo).abs(), style.x_ticks);
    for v in ticks(x.lo, x.hi, step) {
        let px = x.to_px(v);
        canvas.polyline(&[(px, bottom), (px, bottom + tick)], line, BLACK);
        let t = label(v, step);
        text::draw(
            canvas,
            &t,
            px,
            bottom + tick + 0.25 * fs,
            fs,
            BLACK,
            Align::Centre,
            VAlign::Top,
        );
    }
    let step = nice_step((y.hi - y.lo).abs(), style.y_ticks);
    let mut widest: f32 = 0.0;
    for v in ticks(y.lo, y.hi, step) {
        let py = y.to_px(v);
        canvas.polyline(&[(left - tick, py), (left, py)], line, BLACK);
        let t = label(v, step);
        widest = widest.max(text::width(&t, fs));
        text::draw(
            canvas,
            &t,
            left - tick - 0.25 * fs,
            py,
            fs,
            BLACK,
            Align::Right,
            VAlign::Middle,
        );
    }
    text::draw(
        canvas,
        style.x_title,
        left + x.len / 2.0,
        bottom + tick + 1.6 * fs,
        fs,
        BLACK,
        Align::Centre,
        VAlign::Top,
    );
    let title_x = left - tick - 0.5 * fs - widest - 0.7 * fs;
    text::draw_vertical(canvas, style.y_title, title_x, top + y.len / 2.0, fs, BLACK);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_ticks_and_labels() {
        assert_eq!(nice_step(1000.0, 5), 200.0);
        assert_eq!(nice_step(8688.0, 8), 1000.0);
        assert_eq!(nice_step(0.012, 4), 0.0025);
        assert_eq!(
            ticks(-0.5, 1023.5, 200.0),
            vec![0.0, 200.0, 400.0, 600.0, 800.0, 1000.0]
        );
        assert_eq!(ticks(-0.3, 0.3, 0.1).len(), 7);
        assert_eq!(label(200.0, 200.0), "200");
        assert_eq!(label(0.0025, 0.0025), "0.0025");
        assert_eq!(label(-0.2, 0.1), "-0.2");
        assert_eq!(label(1.5e-4, 5e-5), "1.5e-4");
        assert_eq!(label(7.5, 2.5), "7.5");
        assert_eq!(significant(0.0157452, 3), "0.0157");
        assert_eq!(significant(-44.16, 3), "-44.2");
        assert_eq!(significant(2.5e-6, 2), "2.5e-6");
    }
}
