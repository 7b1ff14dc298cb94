//! Analytic displacement fields of the standard test cases (DESIGN §5).
//!
//! A [`Flow`] is a displacement *map* per frame pair: a particle at p in frame A sits at
//! p + d(p) in frame B (so B(x + d(x)) = A(x), the project convention), and in a series the same
//! map is applied frame after frame, p_{k+1} = p_k + d(p_k). That step is exact by definition,
//! not an approximation of a velocity field, so the exact field of every pair of a series is
//! d at the positions of the pair's first frame. Coordinates are pixels, y down.

use crate::error::{require, Result};
use serde::{Deserialize, Serialize};

/// erfinv(0.95): a shear zone of width w holds 95 % of the velocity change when the erf
/// scale is w / (2 · this).
const ERFINV_095: f64 = 1.385_903_824_349_677_7;

/// Which coordinate a shear zone varies across.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// v(x): a vertical zone, displacement along y (the paper's case).
    #[default]
    X,
    /// u(y): a horizontal zone, displacement along x.
    Y,
}

/// A displacement field, pixels per frame pair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Flow {
    /// The same displacement everywhere.
    Uniform { u: f64, v: f64 },
    /// Rankine vortex: tangential displacement of magnitude `max_displacement · r / radius`
    /// inside the core and `max_displacement · radius / r` outside. A positive
    /// `max_displacement` turns counter-clockwise as the image is seen on screen (y down);
    /// a negative one clockwise.
    Rankine {
        cx: f64,
        cy: f64,
        radius: f64,
        max_displacement: f64,
    },
    /// Shear zone with an erf profile: with `axis = x`, u = 0 and
    /// v(x) = v_left + (v_right − v_left) · (1 + erf((x − centre) / s)) / 2, where
    /// s = width / (2 · erfinv(0.95)), so that 95 % of the change happens within
    /// `centre ± width / 2`. With `axis = y` the roles of x/u and y/v swap (u(y), v = 0;
    /// "left" is the side of smaller y).
    ShearZone {
        centre: f64,
        width: f64,
        v_left: f64,
        v_right: f64,
        #[serde(default)]
        axis: Axis,
    },
    /// Rigid rotation by `angle_rad` about (cx, cy), counter-clockwise on screen for a
    /// positive angle. The displacement is the exact chord of the rotation, so repeated
    /// steps keep particles on their circles.
    SolidRotation { cx: f64, cy: f64, angle_rad: f64 },
    /// Fault (or a shear zone of uniform strain): displacement along the trace through
    /// (cx, cy), `slip_left` on one side and `slip_right` on the other, changing linearly over
    /// `width` px centred on the trace (a true step for `width = 0`). At `angle_rad = 0` the
    /// trace is vertical: u = 0, v = slip_left for x < cx, as a [`Flow::ShearZone`] across x;
    /// a positive angle turns the trace counter-clockwise on screen, the displacement along
    /// (sin θ, cos θ) and the signed distance across along the normal (cos θ, −sin θ).
    Fault {
        cx: f64,
        cy: f64,
        angle_rad: f64,
        width: f64,
        slip_left: f64,
        slip_right: f64,
    },
}

/// The displacement gradient tensor at a point (pixels per pixel, i.e. dimensionless).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gradient {
    pub du_dx: f64,
    pub du_dy: f64,
    pub dv_dx: f64,
    pub dv_dy: f64,
}

impl Gradient {
    /// Engineering shear strain γ_xy = du/dy + dv/dx (twice the tensor shear strain).
    pub fn engineering_shear(&self) -> f64 {
        self.du_dy + self.dv_dx
    }

    /// Vorticity (rotation) dv/dx − du/dy in the image frame (y down).
    pub fn vorticity(&self) -> f64 {
        self.dv_dx - self.du_dy
    }

    /// Divergence du/dx + dv/dy.
    pub fn divergence(&self) -> f64 {
        self.du_dx + self.dv_dy
    }
}

impl Flow {
    /// The Rankine vortex centred at `(cx, cy)`: `max_displacement` px at `radius`.
    pub fn rankine((cx, cy): (f64, f64), radius: f64, max_displacement: f64) -> Self {
        Flow::Rankine {
            cx,
            cy,
            radius,
            max_displacement,
        }
    }

    /// Checks that the parameters describe a field (finite numbers, positive sizes).
    pub fn validate(&self) -> Result<()> {
        // The parameters that must be finite, then the size that must be positive (or zero).
        let (finite, size): (Vec<(&str, f64)>, _) = match *self {
            Flow::Uniform { u, v } => (vec![("u", u), ("v", v)], None),
            Flow::Rankine {
                cx,
                cy,
                radius,
                max_displacement,
            } => (
                vec![
                    ("cx", cx),
                    ("cy", cy),
                    ("max_displacement", max_displacement),
                ],
                Some(("Rankine vortex radius", radius, false)),
            ),
            Flow::ShearZone {
                centre,
                width,
                v_left,
                v_right,
                ..
            } => (
                vec![("centre", centre), ("v_left", v_left), ("v_right", v_right)],
                Some(("shear zone width", width, false)),
            ),
            Flow::SolidRotation { cx, cy, angle_rad } => {
                (vec![("cx", cx), ("cy", cy), ("angle_rad", angle_rad)], None)
            }
            Flow::Fault {
                cx,
                cy,
                angle_rad,
                width,
                slip_left,
                slip_right,
            } => (
                vec![
                    ("cx", cx),
                    ("cy", cy),
                    ("angle_rad", angle_rad),
                    ("slip_left", slip_left),
                    ("slip_right", slip_right),
                ],
                Some(("fault width", width, true)),
            ),
        };
        for (name, x) in finite {
            require(x.is_finite(), || {
                format!("flow parameter {name} = {x} is not finite")
            })?;
        }
        let Some((what, x, step)) = size else {
            return Ok(());
        };
        require(x.is_finite() && (x > 0.0 || step && x == 0.0), || {
            let rule = if step {
                "zero (a step) or a positive number of pixels"
            } else {
                "a positive number of pixels"
            };
            format!("{what} {x} must be {rule}")
        })
    }

    /// For a shear zone: the erf argument t = (across − centre) / s at (x, y), the scale s, the
    /// change v_right − v_left, v_left and the axis.
    fn shear_zone_at(&self, x: f64, y: f64) -> Option<(f64, f64, f64, f64, Axis)> {
        let Flow::ShearZone {
            centre,
            width,
            v_left,
            v_right,
            axis,
        } = *self
        else {
            return None;
        };
        let s = width / (2.0 * ERFINV_095);
        let across = match axis {
            Axis::X => x,
            Axis::Y => y,
        };
        Some(((across - centre) / s, s, v_right - v_left, v_left, axis))
    }

    /// For a fault: the signed distance of (x, y) from its trace, the slip there, its slope
    /// d slip / d distance (zero off the ramp; zero for a step, whose slope is not finite)
    /// and the trace's direction.
    fn fault_slip(&self, x: f64, y: f64) -> Option<(f64, f64, (f64, f64))> {
        let Flow::Fault {
            cx,
            cy,
            angle_rad,
            width,
            slip_left,
            slip_right,
        } = *self
        else {
            return None;
        };
        let (s, c) = angle_rad.sin_cos();
        let across = (x - cx) * c - (y - cy) * s;
        let jump = slip_right - slip_left;
        let (fraction, slope) = if width > 0.0 && across.abs() < width / 2.0 {
            (across / width + 0.5, jump / width)
        } else if across > 0.0 {
            (1.0, 0.0)
        } else if across < 0.0 {
            (0.0, 0.0)
        } else {
            (0.5, 0.0)
        };
        Some((slip_left + jump * fraction, slope, (s, c)))
    }

    /// Displacement (u, v) of a particle at (x, y) in the first frame of a pair.
    pub fn displacement(&self, x: f64, y: f64) -> (f64, f64) {
        match *self {
            Flow::Uniform { u, v } => (u, v),
            Flow::Rankine {
                cx,
                cy,
                radius,
                max_displacement,
            } => {
                let (dx, dy) = (x - cx, y - cy);
                let r2 = dx * dx + dy * dy;
                // Speed over r: constant inside the core, radius²/r² outside.
                let k = if r2 <= radius * radius {
                    max_displacement / radius
                } else {
                    max_displacement * radius / r2
                };
                (k * dy, -k * dx)
            }
            Flow::ShearZone { .. } => {
                let (t, _, jump, v_left, axis) = self.shear_zone_at(x, y).expect("a shear zone");
                let along = v_left + jump * 0.5 * (1.0 + libm::erf(t));
                match axis {
                    Axis::X => (0.0, along),
                    Axis::Y => (along, 0.0),
                }
            }
            Flow::SolidRotation { cx, cy, angle_rad } => {
                let (dx, dy) = (x - cx, y - cy);
                let (s, c) = angle_rad.sin_cos();
                (dx * (c - 1.0) + dy * s, -dx * s + dy * (c - 1.0))
            }
            Flow::Fault { .. } => {
                let (slip, _, (s, c)) = self.fault_slip(x, y).expect("a fault");
                (slip * s, slip * c)
            }
        }
    }

    /// The analytic displacement gradient at (x, y).
    pub fn gradient(&self, x: f64, y: f64) -> Gradient {
        match *self {
            Flow::Uniform { .. } => Gradient::default(),
            Flow::Rankine {
                cx,
                cy,
                radius,
                max_displacement,
            } => {
                let (dx, dy) = (x - cx, y - cy);
                let r2 = dx * dx + dy * dy;
                if r2 <= radius * radius {
                    let k = max_displacement / radius;
                    Gradient {
                        du_dx: 0.0,
                        du_dy: k,
                        dv_dx: -k,
                        dv_dy: 0.0,
                    }
                } else {
                    // d = S·R·(dy, −dx) / r²
                    let k = max_displacement * radius / (r2 * r2);
                    Gradient {
                        du_dx: -2.0 * k * dx * dy,
                        du_dy: k * (dx * dx - dy * dy),
                        dv_dx: k * (dx * dx - dy * dy),
                        dv_dy: 2.0 * k * dx * dy,
                    }
                }
            }
            Flow::ShearZone { .. } => {
                let (t, s, jump, _, axis) = self.shear_zone_at(x, y).expect("a shear zone");
                let slope = jump * (-t * t).exp() / (s * std::f64::consts::PI.sqrt());
                match axis {
                    Axis::X => Gradient {
                        dv_dx: slope,
                        ..Gradient::default()
                    },
                    Axis::Y => Gradient {
                        du_dy: slope,
                        ..Gradient::default()
                    },
                }
            }
            Flow::SolidRotation { angle_rad, .. } => {
                let (s, c) = angle_rad.sin_cos();
                Gradient {
                    du_dx: c - 1.0,
                    du_dy: s,
                    dv_dx: -s,
                    dv_dy: c - 1.0,
                }
            }
            Flow::Fault { .. } => {
                // d = slip(n) · (sin θ, cos θ) with n = (x − cx) cos θ − (y − cy) sin θ.
                let (_, k, (s, c)) = self.fault_slip(x, y).expect("a fault");
                Gradient {
                    du_dx: k * c * s,
                    du_dy: -k * s * s,
                    dv_dx: k * c * c,
                    dv_dy: -k * s * c,
                }
            }
        }
    }

    /// Engineering shear strain du/dy + dv/dx at (x, y); for a shear zone across x this is
    /// the Gaussian dv/dx = (v_right − v_left) · exp(−((x − centre)/s)²) / (s·√π).
    pub fn shear_strain(&self, x: f64, y: f64) -> f64 {
        self.gradient(x, y).engineering_shear()
    }

    /// Where a particle starting at (x, y) is after `steps` frame pairs.
    pub fn advect(&self, mut x: f64, mut y: f64, steps: usize) -> (f64, f64) {
        for _ in 0..steps {
            let (u, v) = self.displacement(x, y);
            x += u;
            y += v;
        }
        (x, y)
    }

    /// An upper bound of |d| over the rectangle [x0, x1] × [y0, y1].
    pub fn max_displacement_in(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
        match *self {
            Flow::Uniform { u, v } => u.hypot(v),
            Flow::Rankine {
                max_displacement, ..
            } => max_displacement.abs(),
            Flow::ShearZone {
                v_left, v_right, ..
            } => v_left.abs().max(v_right.abs()),
            Flow::Fault {
                slip_left,
                slip_right,
                ..
            } => slip_left.abs().max(slip_right.abs()),
            Flow::SolidRotation { cx, cy, angle_rad } => {
                let far_x = (x0 - cx).abs().max((x1 - cx).abs());
                let far_y = (y0 - cy).abs().max((y1 - cy).abs());
                2.0 * (angle_rad / 2.0).sin().abs() * far_x.hypot(far_y)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rankine_turns_counter_clockwise_on_screen() {
        let f = Flow::Rankine {
            cx: 0.0,
            cy: 0.0,
            radius: 10.0,
            max_displacement: 2.0,
        };
        // Right of the centre: moves up on screen (−y).
        let (u, v) = f.displacement(5.0, 0.0);
        assert!(u.abs() < 1e-15 && (v + 1.0).abs() < 1e-12);
        // Above the centre on screen (y < 0): moves left.
        let (u, v) = f.displacement(0.0, -20.0);
        assert!((u + 1.0).abs() < 1e-12 && v.abs() < 1e-15);
    }

    #[test]
    fn rotation_keeps_the_radius() {
        let f = Flow::SolidRotation {
            cx: 3.0,
            cy: 4.0,
            angle_rad: 0.3,
        };
        let (x, y) = f.advect(13.0, 4.0, 5);
        assert!(((x - 3.0).hypot(y - 4.0) - 10.0).abs() < 1e-12);
        // Five steps of 0.3 rad counter-clockwise on screen (y down).
        assert!((x - (3.0 + 10.0 * 1.5f64.cos())).abs() < 1e-12);
        assert!((y - (4.0 - 10.0 * 1.5f64.sin())).abs() < 1e-12);
    }

    #[test]
    fn a_fault_steps_across_its_trace_at_any_angle() {
        let step = Flow::Fault {
            cx: 50.0,
            cy: 20.0,
            angle_rad: 0.0,
            width: 0.0,
            slip_left: -1.0,
            slip_right: 2.0,
        };
        assert_eq!(step.displacement(49.9, 0.0), (0.0, -1.0));
        assert_eq!(step.displacement(50.1, 300.0), (0.0, 2.0));
        assert_eq!(step.gradient(49.0, 0.0), Gradient::default());
        // Trace at 30° counter-clockwise from vertical, a 10-px ramp: the point 2.5 px across
        // the trace on the normal (cos θ, −sin θ) has three quarters of the slip.
        let t = 30f64.to_radians();
        let ramp = Flow::Fault {
            cx: 0.0,
            cy: 0.0,
            angle_rad: t,
            width: 10.0,
            slip_left: 0.0,
            slip_right: 4.0,
        };
        let (x, y) = (
            2.5 * t.cos() + 7.0 * t.sin(),
            -2.5 * t.sin() + 7.0 * t.cos(),
        );
        let (u, v) = ramp.displacement(x, y);
        assert!((u - 3.0 * t.sin()).abs() < 1e-12 && (v - 3.0 * t.cos()).abs() < 1e-12);
        // The gradient is the ramp's slope, and matches a central difference.
        let g = ramp.gradient(x, y);
        let h = 1e-4;
        let dv_dx = (ramp.displacement(x + h, y).1 - ramp.displacement(x - h, y).1) / (2.0 * h);
        let du_dy = (ramp.displacement(x, y + h).0 - ramp.displacement(x, y - h).0) / (2.0 * h);
        assert!((g.dv_dx - dv_dx).abs() < 1e-9 && (g.du_dy - du_dy).abs() < 1e-9);
        assert!((g.dv_dx - 0.4 * t.cos() * t.cos()).abs() < 1e-12);
        assert_eq!(
            ramp.displacement(-20.0 * t.cos(), 20.0 * t.sin()),
            (0.0, 0.0)
        );
    }

    #[test]
    fn an_8_px_shear_zone_holds_95_percent_of_its_change_within_its_width() {
        let zone = Flow::ShearZone {
            centre: 40.0,
            width: 8.0,
            v_left: 0.0,
            v_right: 3.0,
            axis: Axis::X,
        };
        let (_, lo) = zone.displacement(36.0, 0.0);
        let (_, hi) = zone.displacement(44.0, 0.0);
        assert!(((hi - lo) / 3.0 - 0.95).abs() < 1e-9);
    }

    #[test]
    fn bad_parameters_are_errors() {
        let f = Flow::ShearZone {
            centre: 0.0,
            width: 0.0,
            v_left: 0.0,
            v_right: 1.0,
            axis: Axis::X,
        };
        assert!(f.validate().unwrap_err().to_string().contains("width"));
        let fault = Flow::Fault {
            cx: 0.0,
            cy: 0.0,
            angle_rad: 0.0,
            width: -1.0,
            slip_left: 0.0,
            slip_right: 1.0,
        };
        assert!(fault
            .validate()
            .unwrap_err()
            .to_string()
            .contains("fault width"));
        assert!(Flow::Uniform {
            u: f64::NAN,
            v: 0.0
        }
        .validate()
        .is_err());
    }
}
