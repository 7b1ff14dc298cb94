//! The command-line spellings of library enums: the library knows nothing of clap, so each
//! choice a flag offers is named here, with the help line `--help` shows beside it.

use crate::calibration::{Extent, ImageFormat, Interpolation as RectifyInterpolation};
use crate::correlate::hart::HartCorrection;
use crate::correlate::multipass::{Deformation, Interpolation as DeformInterpolation, Predictors};
use crate::correlate::SubPixel;
use crate::output::Format;
use crate::render::{MapKind, Placement, VectorsOf};
use crate::validate::MedianCombine;
use clap::builder::PossibleValue;

/// `clap::ValueEnum` for enums of unit variants: `Type { Variant => "name" | "alias": "help" }`.
macro_rules! value_enums {
    ($($ty:ident {
        $($variant:ident => $name:literal $(| $alias:literal)* $(: $help:literal)?),+ $(,)?
    })+) => {$(
        impl clap::ValueEnum for $ty {
            fn value_variants<'a>() -> &'a [Self] {
                &[$($ty::$variant),+]
            }

            fn to_possible_value(&self) -> Option<PossibleValue> {
                Some(match self {
                    $($ty::$variant => PossibleValue::new($name)$(.alias($alias))*$(.help($help))?,)+
                })
            }
        }
    )+};
}

value_enums! {
    Format {
        Csv => "csv":
            "Comma-separated values, one header line, x varying fastest (+ `<file>.json` sidecar)",
        NetCdf => "netcdf" | "nc":
            "NetCDF classic in the pivpy/xarray layout: dims y, x; u, v, chc, status, …",
        OpenPiv => "openpiv":
            "OpenPIV `tools.save` text: `# x y u v flags mask`, tab separated, %.4e, y up, v negated",
        PivLab => "pivlab":
            "PIVlab ASCII chart export: three header lines, CRLF, y varying fastest, NaN for invalid",
        Tecplot => "tecplot":
            "Tecplot ASCII, one ZONE in POINT packing (TSI .vec style header, read by pivpy too)",
        Vtk => "vtk": "VTK legacy ASCII, STRUCTURED_POINTS, for ParaView",
        PivpyText => "pivpy":
            "Five whitespace-separated columns `x y u v chc` (1 = usable), read by pivpy",
    }
    MapKind {
        Auto => "auto": "Diverging for values of both signs, sequential otherwise",
        Diverging => "diverging":
            "RdBu reversed: blue at the lower limit, white at the midpoint, red at the upper limit",
        Sequential => "sequential":
            "Viridis: dark blue at the lower limit to yellow at the upper limit",
    }
    VectorsOf {
        Increment => "increment": "The pair's own displacement (u, v)",
        Eulerian => "eul": "Eulerian cumulative displacement of a series (u_eul, v_eul)",
        Lagrangian => "lag":
            "Lagrangian cumulative displacement of a series (u_lag, v_lag), tails at the start",
    }
    Placement {
        Start => "start": "At the material points' start positions (draw over the first frame)",
        Current => "current":
            "Where the material points are now (draw over the pair's second frame)",
    }
    SubPixel {
        Gauss3 => "gauss3": "Separable three-point Gaussian in x and y",
        Gauss2d => "gauss2d":
            "2-D Gaussian regression over the 3×3 neighbourhood (Nobach & Honkanen 2005)",
        Smooth => "smooth":
            "Maximum of the correlation plane smoothed by a Gaussian (σ = 1 px) over the 7×7 \
         neighbourhood: no locking to whole pixels for narrow, tilted or non-Gaussian peaks; \
         the residual of a deformed pass is fitted by gauss3",
    }
    HartCorrection {
        Off => "off": "Each window's own correlation plane",
        Cross => "cross": "Times the planes of the four neighbours sharing a grid edge",
        Square => "square": "Times the planes of the eight neighbours of the 3 × 3 block",
        Wide => "wide": "Times the planes of the 24 neighbours of the 5 × 5 block",
    }
    Deformation {
        None => "none":
            "No resampling: frame B's windows are shifted by the rounded predictor (window offset)",
        SecondFrame => "b": "Frame B resampled at x + d (as PIVlab)",
        Symmetric => "symmetric":
            "Frame A at x − d/2 and frame B at x + d/2: the estimate is centred on the window \
         (second-order accurate in time)",
    }
    Predictors {
        Coarse => "coarse":
            "Passes before the last without overlap (step = window) unless given a step, and the \
         last window run once without overlap before its own grid: each predictor costs a \
         quarter of a pass at 50 % overlap, and the last pass starts from a predictor of its \
         own window, so it seldom needs repeating",
        Overlapped => "overlapped":
            "Every pass at the overlap given (as PIVlab and OpenPIV's windef)",
    }
    DeformInterpolation {
        Bilinear => "bilinear",
        Bicubic => "bicubic": "Keys' cubic convolution (a = −½)",
        Bspline => "bspline":
            "Cubic B-spline on prefiltered coefficients (interpolating)",
        Bspline5 => "bspline5":
            "Quintic B-spline: 36 taps instead of 16, for a smaller sub-pixel bias (which a steady \
         flow repeats in every pair of a cumulative series)",
    }
    MedianCombine {
        Either => "either":
            "Reject when either component's residual exceeds the threshold (Westerweel & Scarano)",
        Norm => "norm":
            "Reject when √(r_u² + r_v²) exceeds the threshold (as PIVlab does); slightly stricter",
    }
    Extent {
        Auto => "auto":
            "The whole image for maps valid everywhere (homography, camera), the board otherwise",
        Board => "board": "The board's corners plus a margin of one square",
        Image => "image":
            "Everything the image sees (limited to four times the source's pixel count)",
    }
    ImageFormat {
        Tif => "tif":
            "TIFF (Deflate, lossless), with the calibration summary in its ImageDescription",
        Png => "png",
    }
    RectifyInterpolation {
        Bilinear => "bilinear":
            "Four neighbours: smooth, never overshoots",
        Bicubic => "bicubic":
            "Sixteen neighbours, Keys' cubic convolution (a = −½): sharper, may overshoot slightly",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    /// The library's own names (used by project files) are the command line's.
    #[test]
    fn format_names_agree_with_the_library() {
        for f in Format::value_variants() {
            let name = f.to_possible_value().unwrap().get_name().to_string();
            assert_eq!(name.parse::<Format>().unwrap(), *f, "{name}");
        }
    }
}
