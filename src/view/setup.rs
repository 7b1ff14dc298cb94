//! The set-up view's calls: the project as the page draws it, frames raw or pre-processed, the
//! interrogation grid of edited settings, advice, a trial pair, save and run.

use super::{edits, paths, Reply, Request, View};
use crate::batch::Store;
use crate::calibration::{Calibration, ReferenceDistance};
use crate::cli::run::RunArgs;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::pipeline::Pipeline;
use crate::project::{FollowRegion, Project};
use crate::render::background::{auto_range, grey};
use serde_json::{json, Value};
use std::path::PathBuf;

/// The calibration file a reference distance drawn on the page is saved to, beside the project.
pub const DISTANCE_FILE: &str = "reference_distance.toml";

fn points(vertices: &[(f64, f64)]) -> Value {
    json!(vertices.iter().map(|&(x, y)| [x, y]).collect::<Vec<_>>())
}

/// The file name of a frame, for the strip.
fn name(path: &std::path::Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// What the page draws and edits: frames, pairs, grid settings, mask, followed region,
/// reference distance, and whether a series exists.
pub fn project(view: &View) -> Result<Value> {
    let p = view.project()?;
    let doc: toml::Table = toml::from_str(&read_text(view)?)
        .map_err(|e| Error::Settings(format!("{}: {e}", view.project_path.display())))?;
    let piv = doc.get("piv").and_then(|v| v.as_table());
    let int = |key: &str| piv.and_then(|t| t.get(key)).and_then(|v| v.as_integer());
    let steps: Vec<String> = p
        .settings
        .enhance
        .steps
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mask = p.mask.as_ref().and_then(|m| {
        m.polygon
            .as_ref()
            .map(|poly| json!({"polygon": points(poly.vertices()), "outside": m.outside}))
    });
    let roi = p.roi.as_ref().map(|r| match r {
        FollowRegion::Rectangle(c) => json!({"rectangle": c}),
        FollowRegion::Polygon(poly) => json!({"polygon": points(poly.vertices())}),
    });
    let distance = p
        .settings
        .calibration
        .as_ref()
        .and_then(|c| crate::calibration::load(&c.file).ok())
        .and_then(|c| c.reference)
        .map(|d| json!({"from": d.from_px, "to": d.to_px, "mm": d.mm}));
    let series = Store::new(&p).series_path();
    Ok(json!({
        "project": view.project_path.display().to_string(),
        "frames": p.frames.iter().map(|f| name(f)).collect::<Vec<_>>(),
        "pairs": p.pairs().iter().map(|q| [q.a, q.b]).collect::<Vec<_>>(),
        "window": int("window"),
        "step": int("step"),
        "passes": piv.is_some_and(|t| t.contains_key("passes")),
        "steps": steps,
        "mask": mask,
        "roi": roi,
        "distance": distance,
        "series": series.is_file(),
    }))
}

fn read_text(view: &View) -> Result<String> {
    std::fs::read_to_string(&view.project_path).map_err(|e| Error::io(&view.project_path, e))
}

/// The project with the page's edits (not saved).
fn edited(view: &View, req: &Request) -> std::result::Result<(String, Project), Reply> {
    let edits = req.json()?;
    Ok(edits::apply(&read_text(view)?, &view.project_path, &edits)?)
}

/// Frame `k` of `project`.
fn frame_path(project: &Project, req: &Request) -> std::result::Result<PathBuf, Reply> {
    let k: usize = req.number("k")?;
    project.frames.get(k).cloned().ok_or_else(|| {
        Reply::bad(format!(
            "frame {k}: the series has frames 0 to {}",
            project.frames.len() - 1
        ))
    })
}

/// An 8-bit grey PNG of `img` under the figures' grey stretch.
fn grey_png(img: &Image) -> Result<Vec<u8>> {
    let range = auto_range(&img.data);
    let bytes: Vec<u8> = img
        .data
        .iter()
        .map(|&v| (255.0 * grey(v, range)).round() as u8)
        .collect();
    let mut out = Vec::new();
    let err = |e: png::EncodingError| Error::Settings(format!("encoding the frame: {e}"));
    let mut enc = png::Encoder::new(&mut out, img.width as u32, img.height as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(err)?;
    w.write_image_data(&bytes).map_err(err)?;
    w.finish().map_err(err)?;
    Ok(out)
}

/// `GET /api/frame?k=K&look=raw|pre`: frame K as read, or as the correlation sees it with the
/// saved settings (the frame `tecpiv preview` draws under its grid).
pub fn frame(view: &View, req: &Request) -> std::result::Result<Reply, Reply> {
    let project = view.project()?;
    let path = frame_path(&project, req)?;
    let img = match req.query.get("look").map(String::as_str) {
        Some("pre") => crate::cli::preview::seen_frame(&path, &project.settings)?,
        Some("raw") | None => crate::image_io::read_image_as(&path, project.settings.enhance.grey)?,
        Some(other) => return Err(Reply::bad(format!("look={other}: raw or pre"))),
    };
    Ok(Reply::Bytes(grey_png(&img)?, "image/png"))
}

/// `POST /api/grid?k=K` with edits: the last pass's windows on frame K for those settings.
pub fn grid(view: &View, req: &Request) -> std::result::Result<Reply, Reply> {
    let (_, project) = edited(view, req)?;
    let path = frame_path(&project, req)?;
    let (w, h) = crate::image_io::read_image(&path).map(|i| (i.width, i.height))?;
    let g = crate::cli::preview::final_grid(&project.settings, w, h)?;
    Ok(Reply::Json(json!({
        "nx": g.nx, "ny": g.ny, "xs": g.xs(), "ys": g.ys(),
        "window": [g.window_x, g.window_y], "step": [g.step_x, g.step_y],
        "width": w, "height": h,
    })))
}

/// `POST /api/try?k=K` with edits: the pair that starts at frame K correlated with those
/// settings, as `tecpiv piv` correlates it; a job whose result is the vectors.
pub fn try_pair(view: &std::sync::Arc<View>, req: &Request) -> std::result::Result<Reply, Reply> {
    let (_, project) = edited(view, req)?;
    let k: usize = req.number("k")?;
    let pair = project
        .pairs()
        .into_iter()
        .find(|p| p.a == k)
        .ok_or_else(|| Reply::bad(format!("frame {k} starts no pair of the series")))?;
    let v = view.clone();
    let id = view.jobs.start("try", None, move || {
        let settings = project.pair_settings(pair);
        let pipeline = Pipeline::new(settings.clone())?;
        let (fa, fb) = (&project.frames[pair.a], &project.frames[pair.b]);
        let rt = v.runtime()?;
        let (a, b) = rt
            .threads()
            .install(|| crate::image_io::read_pair_as(fa, fb, settings.enhance.grey))?;
        let names = [fa, fb].map(|p| p.display().to_string());
        let (field, _) = crate::cli::piv::process_pair(&pipeline, &rt, (&a, &b), names)?;
        let g = field.grid;
        let (xs, ys) = (g.xs(), g.ys());
        let usable: Vec<bool> = (0..field.len())
            .map(|i| crate::render::sample::usable(&field, i))
            .collect();
        Ok(json!({
            "pair": [pair.a, pair.b], "nx": g.nx, "ny": g.ny, "xs": xs, "ys": ys,
            "u": field.u, "v": field.v, "usable": usable,
            "valid": field.valid_count(), "units": field.length_unit(),
        }))
    })?;
    Ok(Reply::Json(json!({ "job": id })))
}

/// `POST /api/advise?k=K&max_displacement=PX` with edits: `tecpiv advise` on frame K within
/// the edited PIV region; a job whose result is the advice's JSON.
pub fn advise(view: &std::sync::Arc<View>, req: &Request) -> std::result::Result<Reply, Reply> {
    let (_, project) = edited(view, req)?;
    let path = frame_path(&project, req)?;
    let options = crate::advise::AdviseOptions {
        roi: project
            .settings
            .multipass
            .as_ref()
            .map_or(project.settings.grid.roi, |m| m.roi),
        max_displacement: match req.query.get("max_displacement") {
            Some(_) => req.number("max_displacement")?,
            None => 4.0,
        },
        resolution: None,
    };
    options.check()?;
    let v = view.clone();
    let id = view.jobs.start("advise", None, move || {
        let rt = v.runtime()?;
        let grey = project.settings.enhance.grey;
        let frame = rt
            .threads()
            .install(|| crate::image_io::read_image_as(&path, grey))?;
        let advice = rt.install(|engine| {
            crate::advise::advise(
                engine,
                &frame,
                &options,
                &crate::cli::advise::candidate_settings,
            )
        })?;
        serde_json::from_str(&crate::cli::advise::json(&advice))
            .map_err(|e| Error::Settings(format!("advice: {e}")))
    })?;
    Ok(Reply::Json(json!({ "job": id })))
}

/// `POST /api/save` with edits: the project file rewritten atomically (comments and other
/// keys kept); a drawn reference distance is saved as `reference_distance.toml` and named by
/// `[calibration]`.
pub fn save(view: &View, req: &Request) -> std::result::Result<Reply, Reply> {
    let mut edits = req.json()?;
    let mut text = read_text(view)?;
    if let Some(d) = edits.get("distance").filter(|d| !d.is_null()).cloned() {
        text = with_distance(view, &text, &d)?;
    }
    if let Some(map) = edits.as_object_mut() {
        map.remove("distance");
    }
    let (text, _) = edits::apply(&text, &view.project_path, &edits)?;
    let path = &view.project_path;
    crate::image_io::atomic::write_atomically(path, |w| {
        std::io::Write::write_all(w, text.as_bytes()).map_err(|e| Error::io(path, e))
    })?;
    Ok(Reply::Json(json!({ "saved": path.display().to_string() })))
}

/// Saves the distance `d` (`{"from": [x, y], "to": [x, y], "mm": MM}`) measured on frame 0 and
/// returns `text` with `[calibration] file` naming it.
fn with_distance(view: &View, text: &str, d: &Value) -> Result<String> {
    let project = view.project()?;
    if let Some(c) = &project.settings.calibration {
        let own = c.file.file_name().is_some_and(|n| n == DISTANCE_FILE);
        if !own {
            return Err(Error::Settings(format!(
                "the project is calibrated by {}; a reference distance would replace it \
                 (remove [calibration] from the file first)",
                c.file.display()
            )));
        }
    }
    let distance: ReferenceDistance = serde_json::from_value(json!({
        "from_px": d["from"], "to_px": d["to"], "mm": d["mm"],
    }))
    .map_err(|e| Error::Settings(format!("distance {d}: {e}")))?;
    let spec = format!(
        "{},{},{},{},{}",
        distance.from_px[0], distance.from_px[1], distance.to_px[0], distance.to_px[1], distance.mm
    );
    let distance = ReferenceDistance::parse(&spec)?;
    let first = &project.frames[0];
    let img = crate::image_io::read_image(first)?;
    let cal = Calibration::from_distance(
        distance,
        img.width,
        img.height,
        &first.display().to_string(),
    )?;
    let file = paths::writable_inside(&view.root, &view.root.join(DISTANCE_FILE))?;
    cal.save(&file)?;
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e| Error::Settings(format!("{}: {e}", view.project_path.display())))?;
    doc.entry("calibration")
        .or_insert_with(toml_edit::table)
        .as_table_mut()
        .ok_or_else(|| Error::Settings("[calibration] is inline; write it as a table".into()))?
        .insert("file", toml_edit::value(DISTANCE_FILE));
    Ok(doc.to_string())
}

/// `POST /api/run`: `tecpiv run` on the saved project, as a job whose progress is the pairs on
/// disk.
pub fn run(view: &View) -> std::result::Result<Reply, Reply> {
    let project = view.project()?;
    paths::writable_inside(&view.root, &project.output.directory)?;
    let store = Store::new(&project);
    let pairs = project.pairs();
    let progress = move || {
        let done = pairs.iter().filter(|&&p| store.is_finished(p)).count();
        (done, pairs.len())
    };
    let args = RunArgs {
        project: view.project_path.clone(),
        shard: None,
        pairs: None,
        backend: view.compute.backend.clone(),
        threads: view.compute.threads,
        no_series: false,
        quiet: true,
    };
    let id = view.jobs.start("run", Some(Box::new(progress)), move || {
        let code = crate::cli::run::run(&args)?;
        Ok(json!({ "partial": code != crate::cli::ExitCode::Success }))
    })?;
    Ok(Reply::Json(json!({ "job": id })))
}
