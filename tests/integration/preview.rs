//! `tecpiv preview`: the grid's window edges, the ROI, the static mask's edge and the followed
//! region where their pixel coordinates put them, the vectors counted, and the frame after the
//! pre-processing chain.

use crate::bin::tecpiv_ok;
use std::path::Path;
use tecpiv::image::Image;
use tecpiv::image_io::{write_image, BitDepth};
use tecpiv::render::preview::{FOLLOW_COLOUR, MASK_ALPHA, MASK_COLOUR, ROI_COLOUR, WINDOW_COLOUR};

/// `tecpiv preview FRAME -o DIR/p.png EXTRA…`: its standard output and the figure.
fn preview(dir: &Path, frame: &str, extra: &[&str]) -> (String, image::RgbImage) {
    let out_png = dir.join("p.png");
    let mut args = vec!["preview", frame, "-o", out_png.to_str().unwrap()];
    args.extend(extra);
    let out = tecpiv_ok(&args);
    let img = image::open(&out_png).unwrap().to_rgb8();
    (String::from_utf8_lossy(&out.stdout).into_owned(), img)
}

/// A 240 × 220 frame of grey `value` (left of `split`) and `right` (from `split` on).
fn frame(dir: &Path, name: &str, (value, right, split): (f32, f32, usize)) -> String {
    let (w, h) = (240, 220);
    let data = (0..w * h)
        .map(|i| if i % w < split { value } else { right })
        .collect();
    let path = dir.join(name);
    write_image(&path, &Image::from_vec(w, h, data).unwrap(), BitDepth::U8).unwrap();
    path.display().to_string()
}

fn close(got: [u8; 3], want: [f64; 3], tol: f64, what: &str) {
    for c in 0..3 {
        assert!(
            (f64::from(got[c]) - want[c]).abs() <= tol,
            "{what}: {got:?} vs {want:?}"
        );
    }
}

fn rgb(c: [u8; 3]) -> [f64; 3] {
    c.map(f64::from)
}

const GREY: [f64; 3] = [128.0; 3];

#[test]
fn windows_and_roi_are_drawn_on_their_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let f = frame(dir.path(), "a.png", (100.0, 100.0, 0));
    let (text, img) = preview(
        dir.path(),
        &f,
        &["--window", "32", "--step", "16", "--roi", "10,40,190,150"],
    );
    // ROI 180 × 110: 10 × 5 windows, the 176 × 96 they span centred: origin (12, 47).
    assert!(text.contains("10 × 5 = 50 vectors"), "{text}");
    assert_eq!(img.dimensions(), (240, 220));
    let at = |x: u32, y: u32| img.get_pixel(x, y).0;
    // Window (0, 0) spans columns 12..=43, rows 47..=78; window (2, 0) starts at column 44.
    close(
        at(12, 60),
        rgb(WINDOW_COLOUR),
        2.0,
        "left edge of window (0, 0)",
    );
    close(
        at(43, 60),
        rgb(WINDOW_COLOUR),
        2.0,
        "right edge of window (0, 0)",
    );
    close(
        at(44, 60),
        rgb(WINDOW_COLOUR),
        2.0,
        "left edge of window (2, 0)",
    );
    close(
        at(20, 47),
        rgb(WINDOW_COLOUR),
        2.0,
        "top edge of window (0, 0)",
    );
    close(at(20, 70), GREY, 1.0, "inside window (0, 0)");
    close(at(11, 100), GREY, 1.0, "between ROI and windows");
    close(at(10, 100), rgb(ROI_COLOUR), 2.0, "ROI's left column");
    close(at(100, 149), rgb(ROI_COLOUR), 2.0, "ROI's bottom row");
    close(at(100, 160), GREY, 1.0, "below the ROI");
}

#[test]
fn a_project_s_mask_and_followed_polygon_are_drawn_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let f = frame(dir.path(), "a.png", (100.0, 100.0, 0));
    frame(dir.path(), "b.png", (100.0, 100.0, 0));
    let project = dir.path().join("p.toml");
    std::fs::write(
        &project,
        "[images]\nlist = [\"a.png\", \"b.png\"]\n\n[piv]\nwindow = 32\nstep = 16\n\n\
         [mask]\npolygon = \"0,150.5;240,150.5;240,220.5;0,220.5\"\n\n\
         [roi]\nfollow = \"polygon\"\npolygon = \"30,60;200,60;200,120;30,120\"\n",
    )
    .unwrap();
    let (text, img) = preview(dir.path(), &f, &["--project", project.to_str().unwrap()]);
    // 14 × 12 windows from row 6; those starting at rows 150, 166 and 182 are more than half
    // below row 150.5.
    assert!(text.contains("14 × 12 = 168 vectors, 42 masked"), "{text}");
    let at = |x: u32, y: u32| img.get_pixel(x, y).0;
    let a = f64::from(MASK_ALPHA);
    let masked = rgb(MASK_COLOUR).map(|c| (1.0 - a) * 128.0 + a * c);
    close(at(40, 175), masked, 3.0, "inside the mask");
    close(at(40, 153), masked, 3.0, "just inside the mask's edge");
    close(at(40, 147), GREY, 1.0, "just outside the mask's edge");
    close(
        at(140, 60),
        rgb(FOLLOW_COLOUR),
        25.0,
        "followed polygon's top edge",
    );
    close(
        at(200, 90),
        rgb(FOLLOW_COLOUR),
        25.0,
        "followed polygon's right edge",
    );
    close(at(140, 64), GREY, 1.0, "inside the followed polygon");
}

#[test]
fn the_frame_is_drawn_after_the_pre_processing_chain() {
    let dir = tempfile::tempdir().unwrap();
    let f = frame(dir.path(), "a.png", (50.0, 200.0, 120));
    let grey_at = |extra: &[&str]| {
        let mut args = vec!["--window", "64"];
        args.extend(extra);
        let (_, img) = preview(dir.path(), &f, &args);
        (img.get_pixel(70, 100).0[0], img.get_pixel(170, 100).0[0])
    };
    assert_eq!(grey_at(&[]), (0, 255));
    assert_eq!(grey_at(&["--invert"]), (255, 0));
}
