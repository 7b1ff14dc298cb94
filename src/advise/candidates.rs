//! The settings the advisor tries: interrogation grids (one pass, or multi-pass down to the
//! final window), pre-processing chains and sub-pixel fits, each written as the `tecpiv piv`
//! arguments and the project keys that select it.

use crate::correlate::SubPixel;
use crate::grid::Roi;

/// Final windows tried (px); each with a step of half the window, or a quarter where half the
/// window misses the resolution asked for.
pub const FINAL_WINDOWS: [usize; 3] = [16, 32, 64];

/// Pre-processing chains tried: none, and local contrast normalisation (uneven light,
/// shadows; docs/preprocessing.md).
pub const CHAINS: [Option<&str>; 2] = [None, Some("localnorm")];

/// One candidate: its passes (window sizes from the first to the final one; a single window is
/// a single pass), the final step, the pre-processing chain and the sub-pixel fit.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    pub windows: Vec<usize>,
    pub step: usize,
    pub chain: Option<String>,
    pub subpixel: SubPixel,
    pub roi: Option<Roi>,
}

/// A window must hold four times the largest displacement (the quarter rule) to correlate it
/// without a predictor.
pub fn fits_quarter_rule(window: usize, max_displacement: f64) -> bool {
    window as f64 >= 4.0 * max_displacement
}

/// The candidates for displacements up to `max_displacement` px and a vector spacing of at most
/// `resolution` px (any when `None`), windows up to `largest_window`.
pub fn candidates(
    max_displacement: f64,
    resolution: Option<f64>,
    largest_window: usize,
    roi: Option<Roi>,
) -> Vec<Candidate> {
    let mut grids: Vec<(Vec<usize>, usize)> = Vec::new();
    for w in FINAL_WINDOWS {
        let Some(step) = [w / 2, w / 4]
            .into_iter()
            .find(|&s| resolution.is_none_or(|r| s as f64 <= r))
        else {
            continue;
        };
        if fits_quarter_rule(w, max_displacement) {
            grids.push((vec![w], step));
        }
        let mut windows = vec![w];
        while windows.len() < 2 || !fits_quarter_rule(windows[0], max_displacement) {
            windows.insert(0, 2 * windows[0]);
        }
        grids.push((windows, step));
    }
    grids.retain(|(windows, _)| windows[0] <= largest_window);
    let mut out = Vec::new();
    for (windows, step) in grids {
        for chain in CHAINS {
            for subpixel in [SubPixel::Gauss3, SubPixel::Gauss2d] {
                out.push(Candidate {
                    windows: windows.clone(),
                    step,
                    chain: chain.map(str::to_string),
                    subpixel,
                    roi,
                });
            }
        }
    }
    out
}

fn subpixel_name(s: SubPixel) -> &'static str {
    match s {
        SubPixel::Gauss3 => "gauss3",
        SubPixel::Gauss2d => "gauss2d",
        SubPixel::Smooth => "smooth",
    }
}

impl Candidate {
    /// The final window (px).
    pub fn window(&self) -> usize {
        *self.windows.last().unwrap_or(&0)
    }

    /// The largest window of any pass (px).
    pub fn largest_window(&self) -> usize {
        self.windows.iter().copied().max().unwrap_or(0)
    }

    /// The `tecpiv piv` arguments (between the frames and `-o`) that select this candidate. A
    /// single pass offsets every window by its first estimate (`--window-offset`), which a
    /// project's `window_offset = true` says too.
    pub fn args(&self) -> Vec<String> {
        let mut args: Vec<String> = match self.windows.as_slice() {
            [w] => vec![
                "--window".into(),
                w.to_string(),
                "--step".into(),
                self.step.to_string(),
                "--window-offset".into(),
            ],
            _ => vec!["--passes".into(), self.passes_text()],
        };
        args.extend(["--subpixel".into(), subpixel_name(self.subpixel).into()]);
        if let Some(chain) = &self.chain {
            args.extend(["--pre".into(), chain.clone()]);
        }
        if let Some(r) = &self.roi {
            args.extend([
                "--roi".into(),
                format!("{},{},{},{}", r.x0, r.y0, r.x1, r.y1),
            ]);
        }
        args
    }

    /// `--passes` text: the predicting passes without overlap, the last at the step.
    fn passes_text(&self) -> String {
        let (last, first) = self.windows.split_last().expect("multi-pass windows");
        let mut items: Vec<String> = first.iter().map(|w| w.to_string()).collect();
        items.push(format!("{last}:{}", self.step));
        items.join(",")
    }

    /// The `[enhance]` and `[piv]` tables of a project file with the same settings.
    pub fn project_block(&self) -> String {
        let steps = match &self.chain {
            Some(c) => c
                .split(',')
                .map(|s| format!("\"{s}\""))
                .collect::<Vec<_>>()
                .join(", "),
            None => String::new(),
        };
        let mut piv = match self.windows.as_slice() {
            [w] => format!("window = {w}\nstep = {}\nwindow_offset = true\n", self.step),
            _ => {
                let (last, first) = self.windows.split_last().expect("multi-pass windows");
                let mut items: Vec<String> = first.iter().map(|w| format!("[{w}, {w}]")).collect();
                items.push(format!("[{last}, {}]", self.step));
                format!("passes = [{}]\n", items.join(", "))
            }
        };
        piv.push_str(&format!(
            "subpixel = \"{}\"\n",
            subpixel_name(self.subpixel)
        ));
        if let Some(r) = &self.roi {
            piv.push_str(&format!("roi = [{}, {}, {}, {}]\n", r.x0, r.y0, r.x1, r.y1));
        }
        format!("[enhance]\nsteps = [{steps}]\n\n[piv]\n{piv}")
    }

    /// A short description for the table: passes, step, chain, fit.
    pub fn label(&self) -> String {
        let grid = match self.windows.as_slice() {
            [w] => format!("{w} step {} (one pass)", self.step),
            _ => format!("{} step {}", self.passes_text(), self.step),
        };
        format!(
            "{grid}, {}, {}",
            self.chain.as_deref().unwrap_or("no pre-processing"),
            subpixel_name(self.subpixel)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_follow_the_quarter_rule_and_steps_the_resolution() {
        let all = candidates(6.0, Some(10.0), 128, None);
        assert!(!all.is_empty());
        for c in &all {
            assert!(fits_quarter_rule(c.windows[0], 6.0), "{c:?}");
            assert!(c.step <= 10, "{c:?}");
            assert!(c.largest_window() <= 128);
        }
        // 16 px at 6 px needs a predictor: 32, 16.
        assert!(all.iter().any(|c| c.windows == [32, 16] && c.step == 8));
        assert!(!all.iter().any(|c| c.windows == [16]));
        // 64 px windows miss 10 px even at a quarter step; 32 px meet it there.
        assert!(!all.iter().any(|c| c.window() == 64));
        assert!(all.iter().any(|c| c.windows == [32] && c.step == 8));
        assert!(candidates(4.0, Some(1.0), 128, None).is_empty());
    }

    #[test]
    fn arguments_and_project_keys() {
        let c = Candidate {
            windows: vec![64, 32],
            step: 16,
            chain: Some("localnorm".into()),
            subpixel: SubPixel::Gauss2d,
            roi: Some(Roi {
                x0: 1,
                y0: 2,
                x1: 300,
                y1: 200,
            }),
        };
        assert_eq!(
            c.args(),
            [
                "--passes",
                "64,32:16",
                "--subpixel",
                "gauss2d",
                "--pre",
                "localnorm",
                "--roi",
                "1,2,300,200"
            ]
        );
        let block = c.project_block();
        assert!(block.contains("passes = [[64, 64], [32, 16]]"), "{block}");
        assert!(block.contains("steps = [\"localnorm\"]"), "{block}");
        assert!(block.contains("roi = [1, 2, 300, 200]"), "{block}");
    }
}
