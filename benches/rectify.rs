//! Rectifying a 36-Mpixel 16-bit image (7360×4912, a full-frame DSLR) with a camera model
//! (perspective + radial and tangential distortion) and with a homography, bilinear and
//! bicubic. `cargo bench --bench rectify`; prints seconds per image and Mpixel/s.

use std::time::Instant;
use tecpiv::calibration::camera::{Intrinsics, Pose};
use tecpiv::calibration::homography::Homography;
use tecpiv::calibration::{Interpolation, Model, OutputGrid, Rectifier};

#[path = "common/texture.rs"]
mod texture;
use texture::synthetic;
fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (w, h) = if quick { (1840, 1228) } else { (7360, 4912) };
    let img = synthetic(w, h);
    println!(
        "source {w}×{h} = {:.1} Mpixel, 16-bit values, {} rayon threads",
        (w * h) as f64 / 1e6,
        rayon::current_num_threads()
    );
    let f = 1.2 * w as f64;
    let camera = Model::Camera {
        intrinsics: Intrinsics {
            fx: f,
            fy: f,
            cx: w as f64 / 2.0 + 13.0,
            cy: h as f64 / 2.0 - 7.0,
            k1: -0.12,
            k2: 0.03,
            k3: 0.0,
            p1: 2e-4,
            p2: -1e-4,
        },
        pose: Pose {
            rotation: [0.05, -0.08, 0.01],
            translation: [-600.0, -400.0, 1200.0],
        },
    };
    // Output at the source's pixel count: 0.163 mm/px over 1200 × 800 mm.
    let mm = 1200.0 / w as f64;
    let grid = OutputGrid {
        width: w,
        height: h,
        x0_mm: 0.0,
        y0_mm: 800.0,
        mm_per_px: mm,
    };
    let h_model = {
        let to_img = Homography([
            1.0 / mm,
            0.02 / mm,
            5.0,
            0.01 / mm,
            -1.0 / mm,
            800.0 / mm,
            1e-6,
            2e-6,
            1.0,
        ]);
        Model::Homography {
            image_to_world: to_img.inverse().expect("invertible"),
            world_to_image: to_img,
        }
    };
    for (name, model) in [("camera", &camera), ("homography", &h_model)] {
        let t = Instant::now();
        let rect = Rectifier::new(model.image_mapper(), grid, w, h);
        let setup = t.elapsed().as_secs_f64();
        for interp in [Interpolation::Bilinear, Interpolation::Bicubic] {
            let mut best = f64::INFINITY;
            let mut checksum = 0.0f64;
            for _ in 0..3 {
                let t = Instant::now();
                let out = rect.apply(&img, interp, 0.0).expect("same size");
                best = best.min(t.elapsed().as_secs_f64());
                checksum = out.data.iter().step_by(997).map(|&v| f64::from(v)).sum();
            }
            println!(
                "{name:<10} {interp:<8?}: {best:.3} s per image ({:.1} Mpixel/s), lattice {} px \
                 (error {:.4} px), set-up {setup:.3} s, checksum {checksum:.0}",
                (w * h) as f64 / 1e6 / best,
                rect.lattice_step(),
                rect.lattice_error(),
            );
        }
    }
}
