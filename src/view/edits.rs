//! The page's edits applied to the project file's text with `toml_edit`, so that comments,
//! layout and every key the page does not know stay as they were; the result is checked by
//! [`Project::parse`] like any project file.
//!
//! Edits are a JSON object; a key left out is left as it is, `null` removes what it names:
//! `window`, `step` (px), `steps` (the pre-processing chain), `mask`
//! (`{"polygon": [[x, y], …], "outside": bool}`), `roi` (`{"rectangle": [x0, y0, x1, y1]}` or
//! `{"polygon": [[x, y], …]}`).

use crate::error::{Error, Result};
use crate::project::Project;
use serde_json::Value as Json;
use std::path::Path;
use toml_edit::{DocumentMut, Item, Table, Value};

/// The project text after `edits`, and the project it describes.
pub fn apply(text: &str, path: &Path, edits: &Json) -> Result<(String, Project)> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e| Error::Settings(format!("{}: {e}", path.display())))?;
    let edits = edits
        .as_object()
        .ok_or_else(|| Error::Settings("the edits must be a JSON object".into()))?;
    for (key, value) in edits {
        match key.as_str() {
            "window" | "step" => grid(&mut doc, key, value)?,
            "steps" => steps(&mut doc, value)?,
            "mask" => mask(&mut doc, value)?,
            "roi" => roi(&mut doc, value)?,
            "distance" => {}
            other => {
                return Err(Error::Settings(format!(
                    "edit `{other}`: the page edits window, step, steps, mask, roi and distance"
                )))
            }
        }
    }
    let text = doc.to_string();
    let project = Project::parse(&text, path)?;
    Ok((text, project))
}

/// The table `name`, made when missing; an inline table is left to the file's author.
fn table<'a>(doc: &'a mut DocumentMut, name: &str) -> Result<&'a mut Table> {
    doc.entry(name)
        .or_insert_with(toml_edit::table)
        .as_table_mut()
        .ok_or_else(|| {
            Error::Settings(format!(
                "[{name}] is written inline in the project file; write it as a table to edit it \
                 on the page"
            ))
        })
}

/// Sets `key`, keeping the comment that followed the old value on its line.
fn set(table: &mut Table, key: &str, mut value: Value) {
    if let Some(old) = table.get(key).and_then(Item::as_value) {
        *value.decor_mut() = old.decor().clone();
    }
    table.insert(key, Item::Value(value));
}

fn number(value: &Json, what: &str) -> Result<f64> {
    value
        .as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| Error::Settings(format!("{what}: {value} is not a finite number")))
}

fn grid(doc: &mut DocumentMut, key: &str, value: &Json) -> Result<()> {
    let piv = table(doc, "piv")?;
    if piv.contains_key("passes") {
        return Err(Error::Settings(format!(
            "piv.{key}: the project runs `passes`; edit them in the file"
        )));
    }
    let n = value
        .as_u64()
        .ok_or_else(|| Error::Settings(format!("piv.{key}: {value} is not a whole number")))?;
    set(piv, key, Value::from(n as i64));
    if key == "step" {
        piv.remove("overlap");
    }
    Ok(())
}

fn steps(doc: &mut DocumentMut, value: &Json) -> Result<()> {
    let enhance = table(doc, "enhance")?;
    let list: Vec<&str> = match value {
        Json::Null => Vec::new(),
        Json::Array(items) => items
            .iter()
            .map(|s| {
                s.as_str().ok_or_else(|| {
                    Error::Settings(format!("enhance.steps: {s} is not a step name"))
                })
            })
            .collect::<Result<_>>()?,
        other => {
            return Err(Error::Settings(format!(
                "enhance.steps: {other} is not a list of steps"
            )))
        }
    };
    if list.is_empty() {
        enhance.remove("steps");
    } else {
        set(enhance, "steps", Value::Array(list.into_iter().collect()));
    }
    Ok(())
}

/// `[[x, y], …]` as the project's `x,y;x,y;…`, each number written so that it reads back
/// exactly.
fn polygon_text(value: &Json, what: &str) -> Result<String> {
    let points = value
        .as_array()
        .ok_or_else(|| Error::Settings(format!("{what}: not a list of [x, y] points")))?;
    let pairs = points
        .iter()
        .map(|p| match p.as_array().map(Vec::as_slice) {
            Some([x, y]) => Ok(format!("{},{}", number(x, what)?, number(y, what)?)),
            _ => Err(Error::Settings(format!(
                "{what}: {p} is not an [x, y] point"
            ))),
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(pairs.join(";"))
}

fn mask(doc: &mut DocumentMut, value: &Json) -> Result<()> {
    if value.is_null() {
        let keeps_image = doc
            .get("mask")
            .and_then(Item::as_table)
            .is_some_and(|t| t.contains_key("image"));
        if keeps_image {
            let mask = table(doc, "mask")?;
            mask.remove("polygon");
            mask.remove("outside");
        } else {
            doc.remove("mask");
        }
        return Ok(());
    }
    let polygon = polygon_text(&value["polygon"], "mask.polygon")?;
    let outside = value["outside"].as_bool().unwrap_or(false);
    let mask = table(doc, "mask")?;
    set(mask, "polygon", Value::from(polygon));
    if outside || mask.contains_key("outside") {
        set(mask, "outside", Value::from(outside));
    }
    Ok(())
}

fn roi(doc: &mut DocumentMut, value: &Json) -> Result<()> {
    if value.is_null() {
        doc.remove("roi");
        return Ok(());
    }
    let roi = table(doc, "roi")?;
    if let Some(r) = value.get("rectangle") {
        let corners = match r.as_array().map(Vec::as_slice) {
            Some(c @ [_, _, _, _]) => c
                .iter()
                .map(|x| number(x, "roi.rectangle"))
                .collect::<Result<Vec<f64>>>()?,
            _ => {
                return Err(Error::Settings(format!(
                    "roi.rectangle: {r} is not [x0, y0, x1, y1]"
                )))
            }
        };
        set(roi, "follow", Value::from("rectangle"));
        set(
            roi,
            "rectangle",
            Value::Array(corners.into_iter().collect()),
        );
        roi.remove("polygon");
        roi.remove("max_edge");
    } else if let Some(p) = value.get("polygon") {
        let text = polygon_text(p, "roi.polygon")?;
        set(roi, "follow", Value::from("polygon"));
        set(roi, "polygon", Value::from(text));
        roi.remove("rectangle");
    } else {
        return Err(Error::Settings(format!(
            "roi: {value} has neither `rectangle` nor `polygon`"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::project::{FollowRegion, Project};
    use serde_json::json;

    const TEXT: &str =
        "# my series\ndt = 2.0 # seconds\n\n[images]\nlist = [\"a.png\", \"b.png\"]\n\n\
                        [piv]\nwindow = 32 # px\noverlap = 50\n\n# kept\n[[filters]]\n\
                        filter = \"normalised_median\"\nthreshold = 3.0\n";

    fn apply_here(edits: Json) -> Result<(String, Project)> {
        apply(TEXT, Path::new("p.toml"), &edits)
    }

    #[test]
    fn edits_keep_comments_and_other_keys() {
        let (text, project) = apply_here(json!({
            "window": 48, "step": 24,
            "mask": {"polygon": [[10.5, 20.25], [100, 20], [60.125, 90]], "outside": false},
            "roi": {"rectangle": [1.5, 2, 300, 200.75]},
            "steps": ["localnorm", "clahe:32"]
        }))
        .unwrap();
        for kept in [
            "# my series",
            "dt = 2.0 # seconds",
            "window = 48 # px",
            "# kept",
            "threshold = 3.0",
        ] {
            assert!(text.contains(kept), "{kept} lost:\n{text}");
        }
        assert!(!text.contains("overlap"), "{text}");
        assert_eq!(project.settings.grid.window_x, 48);
        assert_eq!(project.settings.grid.step_y, 24);
        let mask = project.mask.unwrap().polygon.unwrap();
        assert_eq!(
            mask.vertices(),
            &[(10.5, 20.25), (100.0, 20.0), (60.125, 90.0)]
        );
        assert_eq!(
            project.roi,
            Some(FollowRegion::Rectangle([1.5, 2.0, 300.0, 200.75]))
        );
        assert_eq!(project.settings.enhance.steps.len(), 2);
        // Removing them again leaves the file as it was besides the grid.
        let (again, project) = apply(
            &text,
            Path::new("p.toml"),
            &json!({"mask": null, "roi": null, "steps": null}),
        )
        .unwrap();
        assert!(project.mask.is_none() && project.roi.is_none());
        assert!(
            !again.contains("[mask]") && !again.contains("[roi]"),
            "{again}"
        );
    }

    #[test]
    fn bad_edits_are_refused_with_the_key() {
        for (edits, says) in [
            (json!({"window": -3}), "piv.window"),
            (json!({"mask": {"polygon": [[1, 2], [3]]}}), "mask.polygon"),
            (json!({"roi": {"rectangle": [1, 2, 3]}}), "roi.rectangle"),
            (json!({"roi": {"circle": 3}}), "roi"),
            (json!({"colour": "red"}), "colour"),
            (json!([1, 2]), "JSON object"),
        ] {
            let e = apply_here(edits.clone()).unwrap_err().to_string();
            assert!(e.contains(says), "{edits}: {e}");
        }
    }
}
