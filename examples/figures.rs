//! The example figures of docs/figures.md: a Rankine vortex and a shear zone measured by the
//! CPU engine on synthetic particle images (the TecPIV paper's test cases at a quarter of
//! their size), a profile across the shear zone beside its exact field, and an animation of a
//! shear-zone series (three pairs).
//!
//! `cargo run --release --example figures -- [DIR]` (default docs/img)

use std::path::{Path, PathBuf};
use tecpiv::correlate::{self, cpu::CpuEngine, CorrelationSettings};
use tecpiv::derivatives;
use tecpiv::field::VectorField;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::render::{
    animate, render_to_png, write_profile, AnimationSettings, ProfileSettings, RenderSettings,
};
use tecpiv::replace::{self, Replacement};
use tecpiv::synth::{render_pair, render_series, Axis, Flow, ParticleSettings};
use tecpiv::validate::{self, Filter, ValidationSettings};

const SIZE: usize = 1024;
const WIDTH: usize = 680;

/// Correlates a pair (w = 64, s = 16, window offset), validates with the normalised median
/// test, fills by the Laplacian method and computes the derivatives.
fn measure(a: &Image, b: &Image, names: [&str; 2]) -> tecpiv::Result<VectorField> {
    let grid = Grid::new(&GridSpec::square(64, 16), a.width, a.height)?;
    let settings = CorrelationSettings {
        window_offset: true,
        ..CorrelationSettings::default()
    };
    let mut field = correlate::run(&CpuEngine::new(), a, b, &grid, &settings)?;
    validate::validate(
        &mut field,
        &ValidationSettings {
            filters: vec![Filter::median_default()],
        },
    )?;
    replace::replace(&mut field, &Replacement::Laplacian)?;
    derivatives::compute(&mut field, None, None)?;
    field.provenance.input_files = names.iter().map(|s| s.to_string()).collect();
    Ok(field)
}

fn main() -> tecpiv::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("docs/img"), PathBuf::from);
    std::fs::create_dir_all(&dir).map_err(|e| tecpiv::Error::io(&dir, e))?;
    let out = |name: &str| -> PathBuf { dir.join(name) };
    let particles = ParticleSettings::default();
    let centre = SIZE as f64 / 2.0;

    let rankine = Flow::Rankine {
        cx: centre,
        cy: centre,
        radius: 256.0,
        max_displacement: 5.0,
    };
    let (a, b) = render_pair(SIZE, SIZE, &particles, &rankine, 1);
    let field = measure(&a, &b, ["rankine_a.tif", "rankine_b.tif"])?;
    draw(&field, &a, "omega", &out("rankine_omega.png"))?;

    let shear = Flow::ShearZone {
        centre,
        width: 256.0,
        v_left: 0.0,
        v_right: 5.0,
        axis: Axis::X,
    };
    let (a, b) = render_pair(SIZE, SIZE, &particles, &shear, 2);
    let field = measure(&a, &b, ["shear_a.tif", "shear_b.tif"])?;
    draw(&field, &a, "exy", &out("shear_exy.png"))?;
    let profile = ProfileSettings {
        from: (40.0, centre),
        to: (SIZE as f64 - 40.0, centre),
        show: vec!["v".into(), "exy".into()],
        samples: 300,
        exact: Some(shear.clone()),
        width: WIDTH,
    };
    write_profile(
        &field,
        &profile,
        &out("shear_profile.csv"),
        &out("shear_profile.png"),
    )?;
    println!("{}", out("shear_profile.png").display());

    // A series of four frames: three pairs, drawn with shared limits over frame A of each.
    let frames: Vec<Image> = render_series(
        512,
        512,
        &particles,
        &Flow::ShearZone {
            centre: 256.0,
            width: 128.0,
            v_left: 0.0,
            v_right: 4.0,
            axis: Axis::X,
        },
        3,
        4,
    )?
    .collect();
    let mut fields = Vec::new();
    for k in 0..frames.len() - 1 {
        let names = [
            format!("frame_{k:04}.tif"),
            format!("frame_{:04}.tif", k + 1),
        ];
        fields.push(measure(&frames[k], &frames[k + 1], [&names[0], &names[1]])?);
    }
    let settings = AnimationSettings {
        render: RenderSettings {
            show: "gmax".into(),
            width: 420,
            ..RenderSettings::default()
        },
        delay_ms: 500,
        loops: 0,
    };
    animate(
        &fields,
        |k| Ok(Some(frames[k].clone())),
        &settings,
        &out("shear_series.png"),
    )?;
    println!("{}", out("shear_series.png").display());
    Ok(())
}

/// Draws `show` of `field` over `frame` into `path` and says what the colour map spans.
fn draw(field: &VectorField, frame: &Image, show: &str, path: &Path) -> tecpiv::Result<()> {
    let settings = RenderSettings {
        show: show.into(),
        width: WIDTH,
        ..RenderSettings::default()
    };
    report(path, &render_to_png(field, Some(frame), &settings, path)?);
    Ok(())
}

fn report(path: &Path, fig: &tecpiv::render::Figure) {
    println!(
        "{}: {} {}…{} ({})",
        path.display(),
        fig.quantity.name,
        fig.map.lo,
        fig.map.hi,
        fig.map.name()
    );
}
