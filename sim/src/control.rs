//! The controller: detected image line → ground line through the camera model → lateral offset
//! and heading error → pure pursuit → drive command, with a temporal filter and confidence
//! gating.
//!
//! Measurements arrive late (the detector's latency), so each is tied to the odometry pose at
//! capture and turned into a line in the odometry frame; between measurements the controller
//! steers by that stored line from the current odometry pose. A new measurement is fused with
//! the stored line's prediction by a fixed-gain filter (a steady-state Kalman gain), after an
//! innovation gate that drops jumps no robot can make in a tenth of a second.
//!
//! Gating: without a confident line the robot holds its course (the stored line) for
//! `hold_distance`, then drives slowly for `slow_distance`, then stops; a confident line resumes
//! it. A row-end report stops it for good.

use crate::camera::Camera;
use crate::error::{SimError, check_range};
use crate::robot::Command;
use goji_core::line::NavLine;
use goji_core::octagon::ONE_PX;

/// A straight ground line in the robot's level frame, from one detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundLine {
    /// Lateral position of the line at the body origin (m, + = left of the robot).
    pub y0: f32,
    /// Slope dy/dx of the line (robot frame).
    pub slope: f32,
    /// Ground points used (of 4).
    pub points: usize,
    /// Nearest and farthest ground distance of the points used (m).
    pub range: (f32, f32),
}

impl GroundLine {
    /// The robot's lateral offset from the line (m, + = robot left of the line).
    pub fn offset(&self) -> f32 {
        -self.y0 / (1.0 + self.slope * self.slope).sqrt()
    }

    /// The robot's heading relative to the line (rad, + = turned left of it).
    pub fn heading(&self) -> f32 {
        -self.slope.atan()
    }
}

/// Ground distance beyond which image points are too foreshortened to trust (m).
pub const MAX_RANGE: f32 = 8.0;

/// Projects the detector's line I–J–K–L onto the ground plane z = 0 of `camera` (the camera in
/// the robot's level frame) and fits y = y0 + slope·x by least squares through the points that
/// land between 0.2 m and [`MAX_RANGE`] ahead. None when fewer than two do.
pub fn ground_line(line: &NavLine, camera: &Camera) -> Option<GroundLine> {
    let mut pts = [(0.0f32, 0.0f32); 4];
    let mut n = 0;
    for (&row, &col) in line.rows.iter().zip(&line.cols_q6) {
        // Detector columns are pixel indices (centre of pixel x at x); the camera's are continuous.
        let u = col as f32 / ONE_PX as f32 + 0.5;
        let v = f32::from(row) + 0.5;
        if let Some(g) = camera.ground_point(u, v, 0.0)
            && g.x > 0.2
            && g.x < MAX_RANGE
            && let Some(slot) = pts.get_mut(n)
        {
            *slot = (g.x, g.y);
            n += 1;
        }
    }
    let pts = pts.get(..n)?;
    if n < 2 {
        return None;
    }
    let nf = n as f32;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / nf, sy / nf);
    let (sxx, sxy) = pts.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + (p.0 - mx) * (p.0 - mx), a.1 + (p.0 - mx) * (p.1 - my))
    });
    if sxx < 1e-6 {
        return None;
    }
    let slope = sxy / sxx;
    let (lo, hi) = pts
        .iter()
        .fold((f32::MAX, f32::MIN), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    Some(GroundLine {
        y0: my - slope * mx,
        slope,
        points: n,
        range: (lo, hi),
    })
}

/// Tuning of the controller.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlParams {
    /// Pure-pursuit look-ahead at 1 m/s (m); scaled by speed, clamped to `look_ahead_min`.
    pub look_ahead: f32,
    /// Smallest look-ahead (m).
    pub look_ahead_min: f32,
    /// Filter gain for the offset (0..1; 1 = take each measurement as is).
    pub gain_offset: f32,
    /// Filter gain for the heading.
    pub gain_heading: f32,
    /// Innovation gate: offset jump (m) beyond which a measurement is dropped.
    pub gate_offset: f32,
    /// Innovation gate: heading jump (rad).
    pub gate_heading: f32,
    /// Distance driven on the stored line after the last good measurement (m).
    pub hold_distance: f32,
    /// Further distance driven slowly before stopping (m).
    pub slow_distance: f32,
    /// Speed factor while slowing.
    pub slow_factor: f32,
    /// Yaw-rate limit of the command (rad/s).
    pub max_yaw_rate: f32,
    /// Consecutive dropped measurements after which the gate reopens (the line really moved).
    pub gate_reset: u32,
}

impl Default for ControlParams {
    fn default() -> Self {
        ControlParams {
            look_ahead: 1.6,
            look_ahead_min: 0.9,
            gain_offset: 0.35,
            gain_heading: 0.35,
            gate_offset: 0.15,
            gate_heading: 0.15,
            hold_distance: 0.6,
            slow_distance: 0.8,
            slow_factor: 0.4,
            max_yaw_rate: 0.6,
            gate_reset: 4,
        }
    }
}

impl ControlParams {
    /// Rejects nonsense tunings.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("control.look_ahead", self.look_ahead, 0.2, 10.0)?;
        check_range("control.look_ahead_min", self.look_ahead_min, 0.1, 10.0)?;
        check_range("control.gain_offset", self.gain_offset, 0.01, 1.0)?;
        check_range("control.gain_heading", self.gain_heading, 0.01, 1.0)?;
        check_range("control.gate_offset", self.gate_offset, 0.01, 2.0)?;
        check_range("control.gate_heading", self.gate_heading, 0.01, 2.0)?;
        check_range("control.hold_distance", self.hold_distance, 0.0, 10.0)?;
        check_range("control.slow_distance", self.slow_distance, 0.0, 10.0)?;
        check_range("control.slow_factor", self.slow_factor, 0.05, 1.0)?;
        check_range("control.max_yaw_rate", self.max_yaw_rate, 0.05, 5.0)
    }
}

/// Planar odometry pose (odometry frame) and distance driven.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Odometry {
    /// Position (m).
    pub x: f32,
    /// Position (m).
    pub y: f32,
    /// Heading (rad).
    pub yaw: f32,
    /// Distance driven (m).
    pub distance: f32,
}

/// What one detector frame told the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measurement {
    /// A confident line, as a ground line in the robot's level frame at capture.
    Line(GroundLine),
    /// No usable line this frame.
    NoLine,
    /// The row has ended ahead.
    RowEnd,
}

/// Where the gating stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Gate {
    /// No line seen yet: stand still.
    Waiting,
    /// Steering by fresh measurements.
    Tracking,
    /// Holding course on the stored line.
    Holding,
    /// Still on the stored line, slowly.
    Slowing,
    /// Stopped for want of a line.
    Stopped,
    /// Stopped at the end of the row.
    RowEnd,
}

/// A line in the odometry frame: a point and a heading.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OdoLine {
    px: f32,
    py: f32,
    theta: f32,
}

fn wrap(a: f32) -> f32 {
    let t = std::f32::consts::TAU;
    (a + std::f32::consts::PI).rem_euclid(t) - std::f32::consts::PI
}

impl OdoLine {
    fn from_measurement(g: &GroundLine, at: Odometry) -> OdoLine {
        let (s, c) = at.yaw.sin_cos();
        OdoLine {
            px: at.x - s * g.y0,
            py: at.y + c * g.y0,
            theta: wrap(at.yaw + g.slope.atan()),
        }
    }

    /// (offset, heading) of a robot at `at` relative to this line.
    fn errors(&self, at: Odometry) -> (f32, f32) {
        let (s, c) = self.theta.sin_cos();
        let e = c * (at.y - self.py) - s * (at.x - self.px);
        (e, wrap(at.yaw - self.theta))
    }

    fn from_errors(at: Odometry, e: f32, psi: f32) -> OdoLine {
        let theta = wrap(at.yaw - psi);
        let (s, c) = theta.sin_cos();
        OdoLine {
            px: at.x + s * e,
            py: at.y - c * e,
            theta,
        }
    }
}

/// The controller's state.
#[derive(Debug, Clone)]
pub struct Controller {
    /// Tuning.
    pub params: ControlParams,
    /// Cruise speed (m/s).
    pub cruise: f32,
    line: Option<OdoLine>,
    last_good: f32,
    gate: Gate,
    dropped: u32,
}

impl Controller {
    /// A controller that will cruise at `cruise` m/s once it has a line.
    pub fn new(params: ControlParams, cruise: f32) -> Result<Controller, SimError> {
        params.validate()?;
        check_range("speed", cruise, 0.0, 5.0)?;
        Ok(Controller {
            params,
            cruise,
            line: None,
            last_good: 0.0,
            gate: Gate::Waiting,
            dropped: 0,
        })
    }

    /// The gate state.
    pub fn gate(&self) -> Gate {
        self.gate
    }

    /// The filtered (offset, heading) of the robot at `now` relative to the stored line.
    pub fn errors(&self, now: Odometry) -> Option<(f32, f32)> {
        self.line.map(|l| l.errors(now))
    }

    /// Takes one measurement captured at odometry pose `at`, arriving when the robot is at `now`.
    /// Returns false when the innovation gate dropped it.
    pub fn observe(&mut self, m: Measurement, at: Odometry, now: Odometry) -> bool {
        match m {
            Measurement::RowEnd => {
                self.gate = Gate::RowEnd;
                true
            }
            Measurement::NoLine => true,
            Measurement::Line(g) => {
                if self.gate == Gate::RowEnd {
                    return true;
                }
                let measured = OdoLine::from_measurement(&g, at);
                let (em, pm) = measured.errors(now);
                let fused = match self.line {
                    None => measured,
                    Some(old) => {
                        let (ep, pp) = old.errors(now);
                        let (de, dp) = (em - ep, wrap(pm - pp));
                        let p = &self.params;
                        if (de.abs() > p.gate_offset || dp.abs() > p.gate_heading)
                            && self.dropped < p.gate_reset
                        {
                            self.dropped += 1;
                            return false;
                        }
                        let (ke, kp) = if self.dropped >= p.gate_reset {
                            (1.0, 1.0)
                        } else {
                            (p.gain_offset, p.gain_heading)
                        };
                        OdoLine::from_errors(now, ep + ke * de, pp + kp * dp)
                    }
                };
                self.dropped = 0;
                self.line = Some(fused);
                self.last_good = now.distance;
                self.gate = Gate::Tracking;
                true
            }
        }
    }

    /// The drive command at odometry pose `now`; updates the gate by the distance driven.
    pub fn command(&mut self, now: Odometry) -> Command {
        let p = &self.params;
        let since = now.distance - self.last_good;
        self.gate = match self.gate {
            Gate::RowEnd | Gate::Waiting => self.gate,
            _ if since <= p.hold_distance.max(0.15) => {
                if since <= 0.15 {
                    Gate::Tracking
                } else {
                    Gate::Holding
                }
            }
            _ if since <= p.hold_distance + p.slow_distance => Gate::Slowing,
            _ => Gate::Stopped,
        };
        let speed = match self.gate {
            Gate::Tracking | Gate::Holding => self.cruise,
            Gate::Slowing => self.cruise * p.slow_factor,
            Gate::Waiting | Gate::Stopped | Gate::RowEnd => 0.0,
        };
        let Some(line) = self.line else {
            return Command {
                speed: 0.0,
                yaw_rate: 0.0,
            };
        };
        Command {
            speed,
            yaw_rate: pure_pursuit(&line, now, speed, p),
        }
    }
}

/// Yaw rate that puts the robot on the circle through the line point `look-ahead` metres ahead.
fn pure_pursuit(line: &OdoLine, now: Odometry, speed: f32, p: &ControlParams) -> f32 {
    let (e, psi) = line.errors(now);
    let l = (p.look_ahead * speed.abs()).max(p.look_ahead_min);
    // Target in the robot frame: the foot of the robot on the line, then l along it.
    let (s, c) = psi.sin_cos();
    let (lx, ly) = (l * c - e * s, -e * c - l * s);
    let curvature = 2.0 * ly / (lx * lx + ly * ly).max(1e-6);
    (speed * curvature).clamp(-p.max_yaw_rate, p.max_yaw_rate)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{CameraPose, Intrinsics, Vec3};

    fn level_camera() -> Camera {
        Camera::new(
            Intrinsics::default(),
            CameraPose {
                position: Vec3::new(0.42, 0.0, 0.6),
                yaw: 0.0,
                pitch: 17f32.to_radians(),
                roll: 0.0,
            },
        )
        .unwrap()
    }

    /// The detector line of a ground line y = y0 + slope·x seen by `cam`.
    fn image_line(cam: &Camera, y0: f32, slope: f32) -> NavLine {
        let mut cols = [0i32; 4];
        let rows = [0u16, 69, 138, 207];
        for (c, &r) in cols.iter_mut().zip(&rows) {
            // Bisection along the ground line for the point that lands on row r.
            let v_target = f32::from(r) + 0.5;
            let at = |x: f32| cam.project(Vec3::new(x, y0 + slope * x, 0.0));
            let (mut lo, mut hi) = (0.5f32, 200.0f32);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                match at(mid) {
                    Some((_, v)) if v > v_target => lo = mid,
                    _ => hi = mid,
                }
            }
            let (u, _) = at(lo).unwrap();
            *c = ((u - 0.5) * ONE_PX as f32).round() as i32;
        }
        NavLine {
            rows,
            cols_q6: cols,
        }
    }

    #[test]
    fn ground_line_recovers_offset_and_heading() {
        let cam = level_camera();
        for &(y0, slope) in &[(0.0, 0.0), (0.1, 0.0), (-0.07, 0.05), (0.03, -0.08)] {
            let g = ground_line(&image_line(&cam, y0, slope), &cam).unwrap();
            assert!((g.y0 - y0).abs() < 0.01, "{y0} {slope}: {g:?}");
            assert!((g.slope - slope).abs() < 0.01, "{y0} {slope}: {g:?}");
            assert!(g.points >= 3);
        }
        // A robot 10 cm left of the line sees it 10 cm to its right.
        let g = ground_line(&image_line(&cam, -0.1, 0.0), &cam).unwrap();
        assert!((g.offset() - 0.1).abs() < 0.01);
    }

    #[test]
    fn a_line_above_the_horizon_gives_nothing() {
        let cam = level_camera();
        let line = NavLine {
            rows: [0, 0, 1, 1],
            cols_q6: [208 * 64; 4],
        };
        assert!(ground_line(&line, &cam).is_none());
    }

    /// Drives a unicycle with the controller on a synthetic line measured perfectly at 10 Hz.
    fn drive(e0: f32, psi0: f32, speed: f32) -> (f32, f32) {
        let mut c = Controller::new(ControlParams::default(), speed).unwrap();
        let mut o = Odometry {
            x: 0.0,
            y: e0,
            yaw: psi0,
            distance: 0.0,
        };
        let dt = 0.01;
        let mut worst_late = 0.0f32;
        for k in 0..3000 {
            if k % 10 == 0 {
                // The true line is y = 0 along +x; in the robot frame y0 = -(y cos + x sin)...
                let (s, cs) = o.yaw.sin_cos();
                let slope = (-s / cs).clamp(-10.0, 10.0);
                let y0 = -o.y / cs;
                let g = GroundLine {
                    y0,
                    slope,
                    points: 3,
                    range: (0.8, 3.0),
                };
                c.observe(Measurement::Line(g), o, o);
            }
            let cmd = c.command(o);
            o.yaw += cmd.yaw_rate * dt;
            o.x += cmd.speed * o.yaw.cos() * dt;
            o.y += cmd.speed * o.yaw.sin() * dt;
            o.distance += cmd.speed * dt;
            if k > 2000 {
                worst_late = worst_late.max(o.y.abs());
            }
        }
        (worst_late, o.x)
    }

    #[test]
    fn controller_converges_to_the_line_from_offset_and_yaw() {
        for &(e0, psi0) in &[(0.1, 0.0), (-0.15, 0.05), (0.0, -0.1)] {
            for speed in [0.3, 1.0] {
                let (late, x) = drive(e0, psi0, speed);
                assert!(late < 0.005, "{e0} {psi0} {speed}: {late}");
                assert!(x > speed * 25.0, "made progress: {x}");
            }
        }
    }

    #[test]
    fn gating_holds_then_slows_then_stops_and_resumes() {
        let mut c = Controller::new(ControlParams::default(), 1.0).unwrap();
        let o = |d: f32| Odometry {
            x: d,
            y: 0.0,
            yaw: 0.0,
            distance: d,
        };
        assert_eq!(c.command(o(0.0)).speed, 0.0, "no line yet: wait");
        let g = GroundLine {
            y0: 0.0,
            slope: 0.0,
            points: 4,
            range: (0.8, 3.0),
        };
        c.observe(Measurement::Line(g), o(0.0), o(0.0));
        assert_eq!(c.command(o(0.0)).speed, 1.0);
        c.observe(Measurement::NoLine, o(0.1), o(0.1));
        assert_eq!(c.command(o(0.4)).speed, 1.0);
        assert_eq!(c.gate(), Gate::Holding);
        assert!((c.command(o(1.0)).speed - 0.4).abs() < 1e-6);
        assert_eq!(c.gate(), Gate::Slowing);
        assert_eq!(c.command(o(1.5)).speed, 0.0);
        assert_eq!(c.gate(), Gate::Stopped);
        c.observe(Measurement::Line(g), o(1.5), o(1.5));
        assert_eq!(c.command(o(1.5)).speed, 1.0);
        c.observe(Measurement::RowEnd, o(1.6), o(1.6));
        c.observe(Measurement::Line(g), o(1.6), o(1.6));
        assert_eq!(c.command(o(1.6)).speed, 0.0);
        assert_eq!(c.gate(), Gate::RowEnd);
    }

    #[test]
    fn innovation_gate_drops_a_single_outlier() {
        let mut c = Controller::new(ControlParams::default(), 1.0).unwrap();
        let o = Odometry::default();
        let g = |y0: f32| GroundLine {
            y0,
            slope: 0.0,
            points: 4,
            range: (0.8, 3.0),
        };
        assert!(c.observe(Measurement::Line(g(0.0)), o, o));
        assert!(!c.observe(Measurement::Line(g(0.5)), o, o));
        let (e, _) = c.errors(o).unwrap();
        assert!(e.abs() < 1e-6);
        assert!(c.observe(Measurement::Line(g(0.05)), o, o));
        let (e, _) = c.errors(o).unwrap();
        assert!((e + 0.05 * 0.35).abs() < 1e-4, "{e}");
    }
}
