//! Exact values of a synthetic flow for profiles: displacement and every derivative quantity,
//! in the units the measured field uses (per pair or per second, pixels or millimetres).

use crate::derivatives::Gradient;
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::synth::{Axis, Flow};
use std::collections::BTreeMap;
use std::path::Path;

/// The exact value of quantity `name` at (x, y) for one pair, in pixels; `None` for names
/// without an exact counterpart (snr, peak_ratio, …).
pub fn exact_value(flow: &Flow, name: &str, x: f64, y: f64) -> Option<f64> {
    let (u, v) = flow.displacement(x, y);
    let d = flow.gradient(x, y);
    let g = Gradient {
        du_dx: d.du_dx,
        du_dy: d.du_dy,
        dv_dx: d.dv_dx,
        dv_dy: d.dv_dy,
    };
    let q = g.quantities();
    Some(match name {
        "u" => u,
        "v" => v,
        "mag" => u.hypot(v),
        "azimuth" => v.atan2(u).to_degrees(),
        "du_dx" => g.du_dx,
        "du_dy" => g.du_dy,
        "dv_dx" => g.dv_dx,
        "dv_dy" => g.dv_dy,
        "exx" => q.exx,
        "eyy" => q.eyy,
        "exy" => q.exy,
        "omega" => q.omega,
        "div" => q.div,
        "gmax" => q.gmax,
        "e1" => q.e1,
        "e2" => q.e2,
        "theta_p" => q.theta_p,
        "i1" => q.i1,
        "i2" => q.i2,
        _ => return None,
    })
}

/// The factor that turns an exact per-pair pixel value into `units` ("1/s", "mm/s", …), or
/// `None` when the field does not say the time step or scale that `units` needs.
pub fn unit_factor(units: &str, dt: Option<f64>, px_per_mm: Option<f64>) -> Option<f64> {
    let (length, time) = match units.split_once('/') {
        Some((l, t)) => (l.trim(), t.trim()),
        None => (units.trim(), ""),
    };
    let mut f = 1.0;
    if length == "mm" {
        f /= px_per_mm?;
    }
    match time {
        "s" => f /= dt?,
        "s^2" => f /= dt? * dt?,
        _ => {}
    }
    Some(f)
}

/// The time step a field's rates refer to: `delta_t`, else the `dt` of its settings.
pub fn field_dt(field: &VectorField) -> Option<f64> {
    field
        .delta_t
        .or_else(|| super::figure::setting_from_provenance(field, "dt"))
        .filter(|t| t.is_finite() && *t > 0.0)
}

/// A flow from `kind:key=value,…` (shear, fault, rankine, uniform, rotation) or from a
/// `synth.toml` written by `tecpiv synth` (its `[flow]` table).
///
/// - `shear:centre=C,width=W,v_left=A,v_right=B[,axis=x|y]`
/// - `fault:cx=X,cy=Y,angle=DEGREES,width=W,v_left=A,v_right=B` (width 0: a step)
/// - `rankine:cx=X,cy=Y,radius=R,max=M`
/// - `uniform:u=U,v=V`
/// - `rotation:cx=X,cy=Y,angle=DEGREES`
pub fn parse_flow(spec: &str) -> Result<Flow> {
    let path = Path::new(spec);
    if spec.ends_with(".toml") || path.is_file() {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        #[derive(serde::Deserialize)]
        struct Record {
            flow: Flow,
        }
        let flow = toml::from_str::<Record>(&text)
            .map(|r| r.flow)
            .or_else(|_| toml::from_str::<Flow>(&text))
            .map_err(|e| {
                Error::Settings(format!(
                    "{}: no flow in this file (expected a [flow] table): {e}",
                    path.display()
                ))
            })?;
        flow.validate()?;
        return Ok(flow);
    }
    let bad = |why: String| Error::Settings(format!("exact field '{spec}': {why}"));
    let (kind, rest) = spec
        .split_once(':')
        .ok_or_else(|| bad("expected KIND:key=value,… or a synth.toml file".into()))?;
    let mut keys = BTreeMap::new();
    for part in rest.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| bad(format!("'{part}' is not key=value")))?;
        keys.insert(k.trim().to_string(), v.trim().to_string());
    }
    let mut take = |k: &str| -> Result<f64> {
        let v = keys
            .remove(k)
            .ok_or_else(|| bad(format!("missing {k}=…")))?;
        v.parse::<f64>()
            .map_err(|_| bad(format!("{k}={v} is not a number")))
    };
    let flow = match kind.trim() {
        "shear" | "shear_zone" => {
            let (centre, width) = (take("centre")?, take("width")?);
            let (v_left, v_right) = (take("v_left")?, take("v_right")?);
            let axis = match keys.remove("axis").as_deref() {
                None | Some("x") => Axis::X,
                Some("y") => Axis::Y,
                Some(a) => return Err(bad(format!("axis={a}: expected x or y"))),
            };
            Flow::ShearZone {
                centre,
                width,
                v_left,
                v_right,
                axis,
            }
        }
        "rankine" => Flow::Rankine {
            cx: take("cx")?,
            cy: take("cy")?,
            radius: take("radius")?,
            max_displacement: take("max")?,
        },
        "uniform" => Flow::Uniform {
            u: take("u")?,
            v: take("v")?,
        },
        "rotation" => Flow::SolidRotation {
            cx: take("cx")?,
            cy: take("cy")?,
            angle_rad: take("angle")?.to_radians(),
        },
        "fault" => Flow::Fault {
            cx: take("cx")?,
            cy: take("cy")?,
            angle_rad: take("angle")?.to_radians(),
            width: take("width")?,
            slip_left: take("v_left")?,
            slip_right: take("v_right")?,
        },
        other => {
            return Err(bad(format!(
                "unknown kind '{other}': expected shear, fault, rankine, uniform or rotation"
            )))
        }
    };
    if let Some(k) = keys.keys().next() {
        return Err(bad(format!("unknown key '{k}'")));
    }
    flow.validate()?;
    Ok(flow)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shear_zone_exact_values_and_units() {
        let flow = parse_flow("shear:centre=100,width=40,v_left=0,v_right=5").unwrap();
        assert!((exact_value(&flow, "v", 100.0, 7.0).unwrap() - 2.5).abs() < 1e-12);
        let dvdx = flow.gradient(100.0, 0.0).dv_dx;
        assert!((exact_value(&flow, "exy", 100.0, 0.0).unwrap() - dvdx / 2.0).abs() < 1e-15);
        assert!((exact_value(&flow, "gmax", 100.0, 0.0).unwrap() - dvdx).abs() < 1e-12);
        assert_eq!(exact_value(&flow, "snr", 0.0, 0.0), None);
        assert_eq!(unit_factor("1/pair", None, None), Some(1.0));
        assert_eq!(unit_factor("1/s", Some(4.0), None), Some(0.25));
        assert_eq!(unit_factor("mm/s", Some(2.0), Some(10.0)), Some(0.05));
        assert_eq!(unit_factor("mm", None, None), None);
    }

    #[test]
    fn flow_specs_are_checked() {
        assert!(matches!(
            parse_flow("rankine:cx=1,cy=2,radius=3,max=4").unwrap(),
            Flow::Rankine { radius, .. } if radius == 3.0
        ));
        let e = parse_flow("rankine:cx=1,cy=2,radius=3")
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing max"), "{e}");
        let e = parse_flow("shear:centre=1,width=2,v_left=0,v_right=1,speed=3")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown key 'speed'"), "{e}");
        assert!(parse_flow("spiral:a=1").is_err());
        assert!(parse_flow("shear:centre=1,width=-2,v_left=0,v_right=1").is_err());
    }
}
