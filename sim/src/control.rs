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
//! `hold_distance` (longer where the view empties before a straight row's end), then drives
//! slowly for `slow_distance`, then stops; a confident line resumes it. A frame that shows one
//! plausible edge of the corridor places the centre half a corridor width from it. A row-end
//! report stops it for good.

use std::collections::VecDeque;

use crate::camera::Camera;
use crate::chord::{ChordBias, Side};
use crate::error::{SimError, check_range};
use crate::robot::Command;
use goji_core::line::NavLine;
use goji_core::octagon::{ONE_PX, Octagon};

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
    /// The ground points (x, y) themselves (robot level frame); the first `points` are used.
    pub pts: [(f32, f32); 4],
    /// Whether each of those points came from a chord clipped by the image border.
    pub clipped: [bool; 4],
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

/// Spacing (m) and span (m) of the driven path the controller remembers.
const PATH_STEP: f32 = 0.25;
const PATH_SPAN: f32 = 4.0;

/// Where along a lone edge its implied centre is checked (m ahead of the robot).
const AHEAD: f32 = 2.0;

/// Ground distance beyond which image points are too foreshortened to trust (m).
pub const MAX_RANGE: f32 = 8.0;

/// Width (m, on the ground) of the octagon's top edge AB, the soil across the image's first
/// row: the far end of the corridor (see [`ControlParams::far_open_factor`]). None where that
/// row does not meet the ground.
pub fn far_width(oct: &Octagon, camera: &Camera) -> Option<f32> {
    let at = |q6: i32| camera.ground_point(q6 as f32 / ONE_PX as f32 + 0.5, 0.5, 0.0);
    let (a, b) = (at(oct.x[0])?, at(oct.x[1])?);
    Some((a - b).length())
}

/// Which of the line's points I, J, K, L carry lateral information: a chord midpoint whose left
/// or right octagon vertex lies on the image border (the GA clamps parameters there) only says
/// where the border is, not where the soil ends, and would pull the line toward the image
/// centre. With the wide camera the bottom chord is nearly always clipped.
pub fn unclipped_points(oct: &Octagon, width: usize) -> [bool; 4] {
    let hi = (width.max(1) as i32 - 1) * ONE_PX;
    let inside = |k: usize| {
        oct.x
            .get(k)
            .is_some_and(|&v| v >= ONE_PX && v <= hi - ONE_PX)
    };
    // Chord pairs of I, J, K, L (see goji_core::line): (x1,x2), (x8,x3), (x7,x4), (x6,x5).
    [(0, 1), (7, 2), (6, 3), (5, 4)].map(|(a, b)| inside(a) && inside(b))
}

/// Projects the points of the detector's line I–J–K–L marked in `use_point` onto the ground
/// plane z = 0 of `camera` (the camera in the robot's level frame) and fits y = y0 + slope·x by
/// least squares through those that land between 0.2 m and [`MAX_RANGE`] ahead. None when
/// fewer than two do.
pub fn ground_line(line: &NavLine, use_point: [bool; 4], camera: &Camera) -> Option<GroundLine> {
    ground_line_flagged(line, use_point, [false; 4], camera)
}

/// [`ground_line`] that also records which points came from clipped chords (see
/// [`unclipped_points`]), for the controller to weight them.
pub fn ground_line_flagged(
    line: &NavLine,
    use_point: [bool; 4],
    clipped: [bool; 4],
    camera: &Camera,
) -> Option<GroundLine> {
    let mut pts = [(0.0f32, 0.0f32); 4];
    let mut flags = [false; 4];
    let mut n = 0;
    for (((&row, &col), _), clip) in line
        .rows
        .iter()
        .zip(&line.cols_q6)
        .zip(use_point)
        .zip(clipped)
        .filter(|((_, u), _)| *u)
    {
        // Detector columns are pixel indices (centre of pixel x at x); the camera's are continuous.
        let u = col as f32 / ONE_PX as f32 + 0.5;
        let v = f32::from(row) + 0.5;
        if let Some(g) = camera.ground_point(u, v, 0.0)
            && g.x > 0.2
            && g.x < MAX_RANGE
            && let Some(slot) = pts.get_mut(n)
        {
            *slot = (g.x, g.y);
            if let Some(f) = flags.get_mut(n) {
                *f = clip;
            }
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
    let mut all = [(0.0f32, 0.0f32); 4];
    for (a, p) in all.iter_mut().zip(pts) {
        *a = *p;
    }
    Some(GroundLine {
        y0: my - slope * mx,
        slope,
        points: n,
        range: (lo, hi),
        pts: all,
        clipped: flags,
    })
}

/// Half the corridor's width (m) between a frame's left and right edges on the ground, measured
/// across the corridor midway along the stretch where both lines have points; None without
/// such a stretch or when the left edge is not left of the right one there.
pub fn half_width(left: &GroundLine, right: &GroundLine) -> Option<f32> {
    let lo = left.range.0.max(right.range.0);
    let hi = left.range.1.min(right.range.1);
    if hi <= lo {
        return None;
    }
    let x = 0.5 * (lo + hi);
    let slope = 0.5 * (left.slope + right.slope);
    let gap = (left.y0 - right.y0) + (left.slope - right.slope) * x;
    let half = 0.5 * gap / (1.0 + slope * slope).sqrt();
    (half.is_finite() && half > 0.0).then_some(half)
}

/// |kappa| / reference, capped at 1 (1 for a non-finite kappa).
fn ramp(kappa: f32, reference: f32) -> f32 {
    if kappa.is_finite() {
        (kappa.abs() / reference).min(1.0)
    } else {
        1.0
    }
}

/// Tuning of the controller.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlParams {
    /// Pure-pursuit look-ahead at 1 m/s (m); scaled by speed, clamped to `look_ahead_min`.
    pub look_ahead: f32,
    /// Smallest look-ahead (m). At 1.6 m (0.9 before session 14) the slow runs look as far as
    /// the 1 m/s ones: at 0.3 m/s the worst heading RMS fell from 0.95–2.05° to 0.77–1.27°,
    /// the seed-mean cross-track rose by about 0.1 cm; 1 m/s rows drive as before, but one
    /// slowed fault run (fault-gap seed 1) now stops safely after its gap instead of finishing.
    pub look_ahead_min: f32,
    /// Ground points captured within this much driving (m) make the row estimate, on a row
    /// bending at `curvature_ref` or more.
    pub window: f32,
    /// Lateral noise of one ground point at zero range (m), on a bending row.
    pub sigma_near: f32,
    /// Growth of that noise per metre of range (m/m), on a bending row: one pixel covers more
    /// ground farther out.
    pub sigma_per_m: f32,
    /// `window` on a straight row. Longer, with far points weighted more
    /// (`straight_sigma_*`), because the error that matters there is not pixel noise but the
    /// crowns: the near points see the one or two shrubs beside the robot, whose radii differ,
    /// while the far points and a long window average many. On a bending row the detector's
    /// straight image line is a chord of the curve, and its far points are the most biased, so
    /// the tuning moves to `window`, `sigma_near` and `sigma_per_m` as the estimated curvature
    /// grows to `curvature_ref`.
    pub straight_window: f32,
    /// `straight_window` where the path driven is straight as well as the estimate: the crowns'
    /// error averages out over more of them (a perfect free-corridor follower: 2.6 cm max off the
    /// midline over 8 m, 1.8 cm over 16 m, `examples/free_bound.rs`, session 24). Only there,
    /// because a bend's first estimates look straight, and a long straight-tuned window of a
    /// bend's chords kept them so (curved rows at `straight_window` 16: 21 cm max, 3 stops).
    /// Equal to `straight_window` = off. At 16 m (session 16, ten seeds, 30 m rows) 1 m/s
    /// heading RMS worst fell 0.73–0.88° → 0.69–0.80° on the straight-type presets, curved max
    /// 15.2 → 9.3 cm; 0.3 m/s about neutral, gaps 11.2 → 9.4 cm max. At 32 m (session 25, with the
    /// odometry's noise) 1 m/s shadows max 5.2 → 4.3 cm, bumpy seed 3 completes instead of
    /// stopping 2 m short, gaps heading RMS worst 1.06 → 0.99°: over 16 m a few crowns'
    /// asymmetry still turns the estimate (shadows seed 10: 0.5° over its last 5 m, 5 cm off).
    /// The odometry frame bends with the gyro's bias over so long a window; the quadratic takes
    /// that up as a slight curvature (0.01°/s at 0.3 m/s is 6·10⁻⁴ 1/m).
    pub long_window: f32,
    /// Turn of the path driven (1/m, over the remembered path) at and above which
    /// `long_window` no longer applies; linear from there to none at 0.
    pub long_turn: f32,
    /// `sigma_near` on a straight row (m).
    pub straight_sigma_near: f32,
    /// `sigma_per_m` on a straight row (m/m).
    pub straight_sigma_per_m: f32,
    /// Estimated curvature (1/m) at and above which the bending-row tuning applies fully.
    pub curvature_ref: f32,
    /// Weight factor of points from clipped chords (0 = ignore them). They sit at the image
    /// centre and so say "the row is where the robot is": a strong, biased anchor.
    pub clipped_weight: f32,
    /// Prior spread of the row's curvature (1/m): keeps the quadratic term small unless the
    /// points insist.
    pub curvature_prior: f32,
    /// Driving (m) over which a second, longer fit measures the row's curvature, when longer
    /// than the window in use (0 = off). Where that fit bends (by 3/4 of `curvature_ref` or
    /// more) the short window's fit takes its curvature as the prior's mean, with spread
    /// `curvature_sigma`. A bend's 4 m window alone let the curvature swing 0.006–0.038 1/m on
    /// a 0.024 1/m arc, with the gap frames it saw, and the far-open cue froze a low one (curved
    /// seed 6 at 1 m/s: 18 cm off at the row's end). At 12 m (session 26, ten seeds, 30 m rows)
    /// curved at 1 m/s went 18.0 → 9.8 cm max and 2.05 → 1.15° worst heading RMS, its mean
    /// unchanged; at 0.3 m/s seed 6's end stays (18.6 → 17.7 cm). Gaps rows are as before.
    pub curvature_window: f32,
    /// Prior spread (1/m) of the short window's curvature around the long fit's.
    pub curvature_sigma: f32,
    /// Innovation gate: a point farther than this (m) plus three of its sigmas from the estimate
    /// is dropped.
    pub gate_offset: f32,
    /// Innovation gate on direction: a frame whose points turn more than this (rad) against
    /// the estimate is dropped whole. One frame's heading is off by 1.6–2.8° RMS; at a row's
    /// end, where the far end opens, confident frames came 8–15° off and their far points,
    /// whose offset gate is wide, pulled the estimate 10–30 cm off.
    pub gate_angle: f32,
    /// Distance driven on the stored line after the last good measurement (m).
    pub hold_distance: f32,
    /// Further distance driven slowly before stopping (m).
    pub slow_distance: f32,
    /// Speed factor while slowing.
    pub slow_factor: f32,
    /// Yaw-rate limit of the command (rad/s).
    pub max_yaw_rate: f32,
    /// Consecutive wholly dropped measurements after which the estimate restarts from the new
    /// points (the line really moved), once they also span `gate_reset_distance`.
    pub gate_reset: u32,
    /// Driving (m) the dropped measurements must span before a restart. By frames alone, a slow
    /// robot restarted on a few wrong frames: gaps seed 1 at 0.3 m/s took four confident frames
    /// 11° off beside a gap (0.12 m of driving) as a moved line and stopped 8 m short.
    pub gate_reset_distance: f32,
    /// Consecutive wholly dropped measurements after which a robot that has stopped for want of
    /// a line restarts the estimate from the new points, without the driving
    /// `gate_reset_distance` asks for and while the far end is open too (0 = never). A standing
    /// robot drives no distance and was never restarted: curved seed 4 at 1 m/s stopped 1.5 m
    /// before the row's end, its frames showing the right edge where it was (the estimate 5–8 cm
    /// off it) for as long as the run lasted. A standing robot's frames all see one view, so the
    /// count is a wait (a second at 10 Hz), not agreement.
    pub parked_reset: u32,
    /// Distance from where the row-end cue fires to where the robot should stand (m): the cue
    /// fires when the last plants leave the wide view, about 0.7 m before the row's end.
    pub row_end_run_on: f32,
    /// Deceleration the platform manages when braking (m/s²), to stop at that point.
    pub brake_decel: f32,
    /// Half the corridor's width between its soil edges on the ground (m), before the detector
    /// has measured it: the centre's distance from the one edge a frame beside a gap shows.
    /// Row spacing minus a crown, halved (3 m rows, 0.8–0.9 m crowns: about 0.65 m).
    pub half_width: f32,
    /// Gain of the running estimate of `half_width` from frames that show both edges.
    pub half_width_gain: f32,
    /// Weight factor of centre points placed from one edge (0 = frames with one edge are not
    /// used): they carry that edge's crowns and the width estimate's error.
    pub one_edge_weight: f32,
    /// Largest angle (rad) between a lone edge and the row estimate (or, before there is one,
    /// the robot's heading) for the edge to be used. A corridor's edges run along the row; the
    /// last shrub at a row's end, seen from beside it, makes a lone "edge" 10–40° off.
    pub one_edge_max_angle: f32,
    /// Largest distance (m) between the centre a lone edge implies and the estimate's.
    pub one_edge_max_offset: f32,
    /// Driving (m) on lone edges alone, since the last whole line was kept, after which lone
    /// edges no longer count, so the gate holds, slows and stops (0 = no limit). A lone edge is
    /// placed by the half width, and the estimate it keeps can only agree with itself: behind
    /// a sun patch that demoted every frame to its left edge for 9.8 m, held-out fault-sun seed
    /// 17 at 0.3 m/s ran 36 cm off into the shrubs (11 contacts) while its estimate read the
    /// robot within 2 cm of the centre (session 33).
    pub one_edge_max_run: f32,
    /// Largest angle (rad) between a confident frame's two edges on the ground, on a straight
    /// row (0 = no check). Beside a gap the octagon's side on the gap's side runs from the
    /// corridor's far end to the image's corner: the frame is called confident, its centre
    /// line comes 20–40 cm and 4–7° off, and its edges disagree by 5–9°. Such a frame counts
    /// as its one edge that agrees best with the estimate. On bends `edge_skew_bent` applies.
    pub edge_skew_max: f32,
    /// `edge_skew_max` where the estimate or the path bends by half of `curvature_ref` or more
    /// (0 = no check there). The two edges' straight fits of a curve disagree more than on a
    /// straight row (good frames: median 2.8°, 90th percentile 7.3°); confident frames more
    /// than 20 px off, mostly beside gaps, had a median of 10.2° (curved seeds 5, 6, 9 at
    /// 1 m/s: 8° flags 91 of 132 of those and 58 of 782 good frames, which count as an edge).
    pub edge_skew_bent: f32,
    /// Largest angle (rad) between a skewed frame's centre line and the estimate for the frame
    /// to be used whole when neither of its edges is plausible. A metre or two before a row's
    /// end (and through a gap on both sides) the last shrubs make both edges converge, 12–17°
    /// each, while the centre line stays within 2.7° and 8 cm of the estimate: refused, the
    /// robot held course for 1.5 m and stopped 0.6 m before the row counted as completed
    /// (gaps seed 8 at 1 m/s).
    pub skew_centre_max_angle: f32,
    /// Largest distance (m) between such a frame's centre line 2 m ahead and the estimate's.
    /// Beside a gap on one side the centre line comes 15–40 cm off.
    pub skew_centre_max_offset: f32,
    /// Plant share of the frame (the net's) below which the view is emptying: the row's end is
    /// near (mid-row 0.2–0.4; a gap on one side about 0.2). The last metres before the end
    /// give no corridor (its far end opens), so there the robot holds its course for
    /// `end_hold_distance` instead of `hold_distance`, to reach the row-end cue.
    pub end_share: f32,
    /// While the far end is open, the view also counts as emptying once its plant share is
    /// below this fraction of its running mean from before (0 = only `end_share`). At a bent
    /// row's end the outer rows stay in view: the share fell from 0.36–0.45 to 0.18–0.26, never
    /// to 0.15, the hold was the short one and the robot stopped 0.4 m short of the end (curved
    /// seed 1 at 1 m/s).
    pub end_share_rel: f32,
    /// Hold distance while the view is emptying (m), on a straight row; it shrinks to
    /// `hold_distance` as the estimated curvature reaches `curvature_ref` (a curve's estimate
    /// from its last, biased frames does not hold for metres: curved seed 5 at 1 m/s drifted
    /// to 31 cm over its last 2.5 m with it).
    pub end_hold_distance: f32,
    /// Share of the modelled chord bias (see [`crate::chord`]) subtracted from each frame's
    /// ground points, at the curvature of the path driven (0 = none, 1 = all of it).
    pub chord_correction: f32,
    /// Estimated curvature (1/m) at and above which the chord correction applies in full; below
    /// it the correction fades to none at 0, because on a straight row the path's curvature is
    /// the robot's own weave. Apart from `curvature_ref`: bent rows' estimates run low (−0.012 on
    /// a −0.0157 1/m row), so at 1/80 m the correction held itself too small.
    pub chord_ref: f32,
    /// Factor on the chord model's bias at the far vertex (see
    /// [`crate::chord::ChordBias::with_far_scale`]; 1 = the model as it is). The detector's far
    /// vertex sits 1.5 times as far inside a bend as modelled (session 29, ten curved seeds at
    /// 1 m/s). Alone, at 1.5, curved rows at 1 m/s went 2.59 → 2.51 cm mean and 9.6 → 11.2 cm
    /// max (seed 5's last 4 m: the fit held at the far-open cue carried −0.0205 1/m on a
    /// −0.0191 row, and the robot ended 13.8 cm off, against 5.9); with `far_open_long` it is
    /// the default.
    pub chord_far_scale: f32,
    /// Width of the soil across the top of the image (on the ground, in corridor widths) above
    /// which the row's far end counts as open: the row ends within about 4.5 m, or a gap shows
    /// the headland or the next row. Mid-row it is 0.7–1.3; it passes 1.5 some 4.4 m before a
    /// row's end and keeps growing. From there the frames see the last shrubs and the open
    /// headland, and their lines straighten and turn: on a bend the estimate's curvature fell
    /// from 0.02 to 0 1/m over the last 4 m, confident frames came 2–10° and 10 cm off, and the
    /// robot ran 27 cm wide of the curve. While the far end is open the estimate's curvature is
    /// held (prior `far_open_sigma` around what it was `far_open_lookback` metres before the
    /// cue), points must lie within `far_open_gate` of it, it does not restart, and once the
    /// view also empties it holds for `end_hold_distance` on a bend too (0 = never).
    pub far_open_factor: f32,
    /// Distance (m) before the far-open cue at which the estimate's curvature is taken as the
    /// row's: the far points of the last few metres before the cue are already past the end.
    pub far_open_lookback: f32,
    /// Spread (1/m) of the curvature prior while the far end is open.
    pub far_open_sigma: f32,
    /// Innovation gate (m) while the far end is open, without the points' sigmas: the frames
    /// there see the last shrubs and the headland, confident ones 2–10° and 10 cm off.
    pub far_open_gate: f32,
    /// Driving (m) with a corridor-wide far end again before the held curvature is released
    /// (0 = on the first such frame). Beside a gap and at a bent row's end single frames still
    /// see a corridor among the open ones; released by each, the hold flickered on and off, and
    /// on curved seed 6 the estimate restarted from a bad frame 2 m before the end.
    pub far_open_release: f32,
    /// Driving (m) after the far-open cue over which the estimate, on a bend, is the one from
    /// `far_open_lookback` before the cue and no frame changes it (0 = frames keep refining it
    /// inside `far_open_gate`). Frames that would have been used still keep the gate tracking.
    /// There the frames see the last shrubs and the headland, and the few that pass the gate
    /// turned the estimate: on curved seeds 4–6 at 1 m/s it came 2–2.5° off the row and the
    /// robot ran 10–16 cm wide over the last 3 m. A bend is one the estimate has shown over
    /// all the remembered path (4 m), at half of `curvature_ref` or more, and the robot drove.
    pub far_open_blind: f32,
    /// Where the long curvature fit (`curvature_window`) bends, it is the estimate the path
    /// remembers for the far-open cue (the fit and the curvature held from `far_open_lookback`
    /// before it) instead of the short window's (0 = the short window's, 1 = the long fit's).
    /// A bend's 4 m window follows the last crowns before a row's end; 12 m of points follow
    /// them less. With `chord_far_scale` 1.5 (session 29, ten seeds, 30 m rows), curved rows
    /// went 2.59 → 2.46 cm mean at 1 m/s and 2.58 → 2.39 cm at 0.3 m/s, and their max fell on 14
    /// of the 20 runs (0.3 m/s seed 3 9.6 → 5.3 cm, seed 4 10.3 → 6.9 cm, seed 6 17.4 → 15.2 cm);
    /// curved seed 6 at 1 m/s rose 9.5 → 12.4 cm (a gap 23–25 m in, whose confident frames
    /// came 25–48 px off, takes both estimates 8 cm off before the cue).
    pub far_open_long: f32,
    /// How far (rad) the camera's learnt yaw on its mount must stray from zero before frames
    /// are cast through it (0 = never learnt). A camera knocked δ sideways turns every frame's
    /// points by δ about the camera, so a world point's lateral position drifts with its range
    /// as the robot drives up to it: each window's fit estimates that as a fourth unknown, and
    /// a running mean over `mount_span` of driving learns the mount. One window's estimate
    /// follows the crowns' own range-dependent errors (per 5 m on plain rows within ±1.3°,
    /// session 30), and used directly it cost the plain presets 0.4–1.2 cm of mean at 1 m/s
    /// (session 29); the trigger keeps a sound mount untouched.
    pub mount_yaw_trigger: f32,
    /// Driving (m) the running mean of the mount's yaw spans (`mount_yaw_trigger`).
    pub mount_span: f32,
    /// Prior spread (rad) of each window's estimate of the mount's yaw, around the yaw already
    /// applied (`mount_yaw_trigger`). The yaw shows only as the camera moves, a weak signal
    /// in one window, so a tight prior pulls the estimate in: at 0.1 the 4° knock was learnt
    /// at 2.6–3.7° on fault-knock seeds 2, 3, 6 and 7 (1 m/s, 10 m), at 1.0 at 2.6–4.3°
    /// (seeds 2 and 7 3.05 → 1.46 and 5.76 → 2.66 cm mean). But a loose prior lets sound
    /// cameras trigger too: on the held-out seeds 11–20 at 1 m/s, 6 of 70 plain rows applied a
    /// yaw for a while at 1.0 (gaps seed 15: 9.5 → 18.5 cm max), 1 of 70 at 0.1 (session 32).
    pub mount_fit_sigma: f32,
    /// Driving (m) from the first estimate over which the steering command ramps from
    /// [`START_GAIN`] of itself to all of it (0 = full from the start). The first estimate holds
    /// a metre or two of frames, which see the same few crowns: on straight rows at 1 m/s a run
    /// of such frames 5–8 cm off took the robot to 5–6 cm in the first 6 m (seeds 7, 8, 10).
    /// Off by default: at 1 m/s it lowers the straight rows' max (session 11), at 0.3 m/s it
    /// is neutral and doubles one cloudy row's heading RMS (session 14, sim/README.md).
    pub start_ramp: f32,
    /// Spread (m) of the start prior on the row's offset at the robot's start pose, 0 = none.
    /// The robot begins a row roughly in it and facing along it, and the first estimate,
    /// made of a few frames that see the same crowns, can be 5–20 cm off (bumpy seed 5, gaps
    /// seeds 4 and 7); the prior holds it until frames from further along outweigh it. Unlike
    /// `start_ramp` it leaves a bend's own turn alone: the prior is on the offset and the
    /// heading at the start only, which a curved row's frames agree with. The scenarios place
    /// the robot within ±3 cm and ±1.5° (uniform: σ 1.7 cm and 0.87°), and the defaults match
    /// that; a robot placed less well wants wider spreads (`--tune start_sigma=0.1`): from
    /// 15 cm and 3° off, the default leaves it 2.3 cm off until the prior has faded.
    pub start_sigma: f32,
    /// Spread (rad) of the start prior on the row's heading at the start pose, 0 = none.
    pub start_sigma_heading: f32,
    /// Driving (m) from the first estimate over which the start prior's weight fades to none
    /// (it also leaves with the window, as the start pose's points would).
    pub start_span: f32,
    /// Seconds of driving over which [`RateLoop`] measures the platform's turning efficiency;
    /// 0 turns it off (as before session 23).
    pub rate_window: f32,
    /// Evidence (rad²/s, Σ given² · dt) that [`RateLoop`] starts with for an efficiency of 1.
    pub rate_prior: f32,
    /// Time constant (s) over which [`RateLoop`] learns a steady yaw rate that the platform
    /// adds to what it is told (ruts and side slopes turn it), and takes it off the command;
    /// 0 = off, and so with the rate loop off. The proportional law answers such a yaw with a
    /// standing offset of about ω·L²/(2v): on held-out straight seed 18 at 0.3 m/s, 0.005 rad/s
    /// kept the robot 4–7 cm off for 13 m (2.50 / 6.6 cm; 1.57 / 5.0 cm at 5 s). Off: over the
    /// plain presets, seeds 1–20, 5 s lowered 13 of 14 means at 0.3 m/s by up to 0.14 cm and
    /// left 1 m/s within 0.08 cm, but with 5, 10 or 20 s knocked-camera seed 3 at 1 m/s
    /// brushes a leaf, which `a_knocked_camera_is_learnt_in_the_loop` forbids (session 34).
    pub rate_bias_tau: f32,
}

/// The share of the steering command at the first estimate when `start_ramp` is set.
pub const START_GAIN: f32 = 0.25;

/// Share of `curvature_ref` the long curvature fit must bend by for its curvature to be the
/// prior's mean (`ControlParams::curvature_window`).
const LONG_BEND: f32 = 0.75;

/// Share of `ControlParams::curvature_window` the kept points must span for the long fit to
/// count.
const LONG_SPAN: f32 = 0.75;

/// Driving (m) from the first estimate of the mount's yaw before it may be applied: the first
/// windows hold a metre of frames that see the same few crowns.
const MOUNT_SETTLE: f32 = 1.0;

/// Driving (m) of the mount's running mean from which its trigger is the trigger itself; over
/// less, it is raised by √(MOUNT_TRUST / driven). On 50 plain rows at 1 m/s (ten seeds each of
/// straight, evening, bumpy, gaps and curved) a 2.5° trigger so raised was never reached, and
/// a 4° knock reached it 1.0–5.4 m in on nine seeds of ten (session 30).
const MOUNT_TRUST: f32 = 4.0;

impl Default for ControlParams {
    fn default() -> Self {
        ControlParams {
            look_ahead: 1.6,
            look_ahead_min: 1.6,
            window: 4.0,
            sigma_near: 0.05,
            sigma_per_m: 0.03,
            straight_window: 8.0,
            long_window: 32.0,
            long_turn: 0.01,
            straight_sigma_near: 0.10,
            straight_sigma_per_m: 0.01,
            curvature_ref: 0.0125,
            clipped_weight: 1.0,
            curvature_prior: 0.03,
            curvature_window: 12.0,
            curvature_sigma: 0.002,
            gate_offset: 0.15,
            gate_angle: 8f32.to_radians(),
            hold_distance: 0.6,
            slow_distance: 0.8,
            slow_factor: 0.4,
            max_yaw_rate: 0.6,
            gate_reset: 4,
            gate_reset_distance: 0.35,
            parked_reset: 10,
            row_end_run_on: 0.7,
            brake_decel: 0.8,
            half_width: 0.65,
            half_width_gain: 0.1,
            one_edge_weight: 0.5,
            one_edge_max_run: 4.0,
            one_edge_max_angle: 5f32.to_radians(),
            one_edge_max_offset: 0.2,
            edge_skew_max: 4f32.to_radians(),
            edge_skew_bent: 8f32.to_radians(),
            skew_centre_max_angle: 4f32.to_radians(),
            skew_centre_max_offset: 0.1,
            end_share: 0.15,
            end_share_rel: 0.6,
            end_hold_distance: 2.5,
            chord_correction: 1.0,
            chord_ref: 0.006,
            chord_far_scale: 1.5,
            far_open_factor: 1.5,
            far_open_lookback: 2.0,
            far_open_sigma: 0.002,
            far_open_gate: 0.05,
            far_open_release: 0.5,
            far_open_blind: 5.0,
            far_open_long: 1.0,
            mount_yaw_trigger: 0.0436,
            mount_span: 8.0,
            mount_fit_sigma: 0.1,
            start_ramp: 0.0,
            start_sigma: 0.02,
            start_sigma_heading: 0.8f32.to_radians(),
            start_span: 8.0,
            rate_window: 60.0,
            rate_prior: 1e-3,
            rate_bias_tau: 0.0,
        }
    }
}

impl ControlParams {
    /// Names of the tunable fields, for `set` and its error message.
    pub const NAMES: [&'static str; 59] = [
        "look_ahead",
        "look_ahead_min",
        "window",
        "sigma_near",
        "sigma_per_m",
        "straight_window",
        "long_window",
        "long_turn",
        "straight_sigma_near",
        "straight_sigma_per_m",
        "curvature_ref",
        "clipped_weight",
        "curvature_prior",
        "curvature_window",
        "curvature_sigma",
        "gate_offset",
        "gate_angle",
        "hold_distance",
        "slow_distance",
        "slow_factor",
        "max_yaw_rate",
        "gate_reset",
        "gate_reset_distance",
        "parked_reset",
        "row_end_run_on",
        "brake_decel",
        "half_width",
        "half_width_gain",
        "one_edge_weight",
        "one_edge_max_run",
        "one_edge_max_angle",
        "one_edge_max_offset",
        "edge_skew_max",
        "edge_skew_bent",
        "skew_centre_max_angle",
        "skew_centre_max_offset",
        "end_share",
        "end_share_rel",
        "end_hold_distance",
        "chord_correction",
        "chord_ref",
        "chord_far_scale",
        "far_open_factor",
        "far_open_lookback",
        "far_open_sigma",
        "far_open_gate",
        "far_open_release",
        "far_open_blind",
        "far_open_long",
        "mount_yaw_trigger",
        "mount_span",
        "mount_fit_sigma",
        "start_ramp",
        "start_sigma",
        "start_sigma_heading",
        "start_span",
        "rate_window",
        "rate_prior",
        "rate_bias_tau",
    ];

    /// Sets one field by name (`goji sim --tune window=6`), then checks the whole tuning.
    /// Tuning experiments need no rebuild; the defaults stay the measured ones.
    pub fn set(&mut self, name: &str, value: f32) -> Result<(), SimError> {
        let field = match name {
            "look_ahead" => &mut self.look_ahead,
            "look_ahead_min" => &mut self.look_ahead_min,
            "window" => &mut self.window,
            "sigma_near" => &mut self.sigma_near,
            "sigma_per_m" => &mut self.sigma_per_m,
            "straight_window" => &mut self.straight_window,
            "long_window" => &mut self.long_window,
            "long_turn" => &mut self.long_turn,
            "straight_sigma_near" => &mut self.straight_sigma_near,
            "straight_sigma_per_m" => &mut self.straight_sigma_per_m,
            "curvature_ref" => &mut self.curvature_ref,
            "clipped_weight" => &mut self.clipped_weight,
            "curvature_prior" => &mut self.curvature_prior,
            "curvature_window" => &mut self.curvature_window,
            "curvature_sigma" => &mut self.curvature_sigma,
            "gate_offset" => &mut self.gate_offset,
            "gate_angle" => &mut self.gate_angle,
            "hold_distance" => &mut self.hold_distance,
            "slow_distance" => &mut self.slow_distance,
            "slow_factor" => &mut self.slow_factor,
            "max_yaw_rate" => &mut self.max_yaw_rate,
            "gate_reset_distance" => &mut self.gate_reset_distance,
            "row_end_run_on" => &mut self.row_end_run_on,
            "brake_decel" => &mut self.brake_decel,
            "half_width" => &mut self.half_width,
            "half_width_gain" => &mut self.half_width_gain,
            "one_edge_weight" => &mut self.one_edge_weight,
            "one_edge_max_run" => &mut self.one_edge_max_run,
            "one_edge_max_angle" => &mut self.one_edge_max_angle,
            "one_edge_max_offset" => &mut self.one_edge_max_offset,
            "edge_skew_max" => &mut self.edge_skew_max,
            "edge_skew_bent" => &mut self.edge_skew_bent,
            "skew_centre_max_angle" => &mut self.skew_centre_max_angle,
            "skew_centre_max_offset" => &mut self.skew_centre_max_offset,
            "end_share" => &mut self.end_share,
            "end_share_rel" => &mut self.end_share_rel,
            "end_hold_distance" => &mut self.end_hold_distance,
            "chord_correction" => &mut self.chord_correction,
            "chord_ref" => &mut self.chord_ref,
            "chord_far_scale" => &mut self.chord_far_scale,
            "far_open_factor" => &mut self.far_open_factor,
            "far_open_lookback" => &mut self.far_open_lookback,
            "far_open_sigma" => &mut self.far_open_sigma,
            "far_open_gate" => &mut self.far_open_gate,
            "far_open_release" => &mut self.far_open_release,
            "far_open_blind" => &mut self.far_open_blind,
            "far_open_long" => &mut self.far_open_long,
            "mount_yaw_trigger" => &mut self.mount_yaw_trigger,
            "mount_span" => &mut self.mount_span,
            "mount_fit_sigma" => &mut self.mount_fit_sigma,
            "start_ramp" => &mut self.start_ramp,
            "start_sigma" => &mut self.start_sigma,
            "start_sigma_heading" => &mut self.start_sigma_heading,
            "start_span" => &mut self.start_span,
            "rate_window" => &mut self.rate_window,
            "rate_prior" => &mut self.rate_prior,
            "rate_bias_tau" => &mut self.rate_bias_tau,
            "gate_reset" | "parked_reset" => {
                let (what, count) = if name == "gate_reset" {
                    ("control.gate_reset", &mut self.gate_reset)
                } else {
                    ("control.parked_reset", &mut self.parked_reset)
                };
                check_range(what, value, 0.0, 1000.0)?;
                if value.fract() != 0.0 {
                    return Err(SimError::spec(
                        what,
                        format!("must be a whole number, got {value}"),
                    ));
                }
                *count = value as u32;
                return self.validate();
            }
            _ => {
                return Err(SimError::spec(
                    "control",
                    format!(
                        "no tuning named {name:?}; known: {}",
                        Self::NAMES.join(", ")
                    ),
                ));
            }
        };
        *field = value;
        self.validate()
    }

    /// (window, sigma_near, sigma_per_m) for a row of estimated curvature `kappa`: linear from
    /// the straight-row values at 0 to the bending-row ones at `curvature_ref`.
    pub fn at_curvature(&self, kappa: f32) -> (f32, f32, f32) {
        let t = self.bend(kappa);
        let mix = |straight: f32, bent: f32| straight + (bent - straight) * t;
        (
            mix(self.straight_window, self.window),
            mix(self.straight_sigma_near, self.sigma_near),
            mix(self.straight_sigma_per_m, self.sigma_per_m),
        )
    }

    /// Window (m) added to [`ControlParams::at_curvature`]'s where neither the estimate
    /// (`kappa`) nor the path driven (`turn`, 1/m) bends: up to `long_window`.
    pub fn long_extra(&self, kappa: f32, turn: f32) -> f32 {
        let calm = (1.0 - self.bend(kappa)) * (1.0 - ramp(turn, self.long_turn));
        (self.long_window - self.straight_window).max(0.0) * calm
    }

    /// How bent a row of estimated curvature `kappa` counts: 0 straight … 1 at and above
    /// `curvature_ref` (and for a non-finite estimate).
    pub fn bend(&self, kappa: f32) -> f32 {
        ramp(kappa, self.curvature_ref)
    }

    /// Share of the chord correction for a row of estimated curvature `kappa`: 0 straight … 1 at
    /// and above `chord_ref` (and for a non-finite estimate).
    pub fn chord_bend(&self, kappa: f32) -> f32 {
        ramp(kappa, self.chord_ref)
    }

    /// Rejects nonsense tunings.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("control.look_ahead", self.look_ahead, 0.2, 10.0)?;
        check_range("control.look_ahead_min", self.look_ahead_min, 0.1, 10.0)?;
        check_range("control.window", self.window, 0.1, 50.0)?;
        check_range("control.sigma_near", self.sigma_near, 0.001, 1.0)?;
        check_range("control.sigma_per_m", self.sigma_per_m, 0.0, 1.0)?;
        check_range("control.straight_window", self.straight_window, 0.1, 50.0)?;
        check_range("control.long_window", self.long_window, 0.1, 50.0)?;
        check_range("control.long_turn", self.long_turn, 1e-4, 1.0)?;
        check_range(
            "control.straight_sigma_near",
            self.straight_sigma_near,
            0.001,
            1.0,
        )?;
        check_range(
            "control.straight_sigma_per_m",
            self.straight_sigma_per_m,
            0.0,
            1.0,
        )?;
        check_range("control.curvature_ref", self.curvature_ref, 1e-4, 1.0)?;
        check_range("control.clipped_weight", self.clipped_weight, 0.0, 1.0)?;
        check_range("control.curvature_prior", self.curvature_prior, 1e-4, 1.0)?;
        check_range("control.curvature_window", self.curvature_window, 0.0, 50.0)?;
        check_range("control.curvature_sigma", self.curvature_sigma, 1e-4, 1.0)?;
        check_range("control.gate_offset", self.gate_offset, 0.01, 2.0)?;
        check_range("control.gate_angle", self.gate_angle, 0.001, 1.5)?;
        check_range("control.hold_distance", self.hold_distance, 0.0, 10.0)?;
        check_range("control.slow_distance", self.slow_distance, 0.0, 10.0)?;
        check_range("control.slow_factor", self.slow_factor, 0.05, 1.0)?;
        check_range("control.max_yaw_rate", self.max_yaw_rate, 0.05, 5.0)?;
        check_range("control.row_end_run_on", self.row_end_run_on, 0.0, 5.0)?;
        check_range("control.brake_decel", self.brake_decel, 0.05, 10.0)?;
        check_range("control.half_width", self.half_width, 0.1, 5.0)?;
        check_range("control.half_width_gain", self.half_width_gain, 0.0, 1.0)?;
        check_range("control.one_edge_weight", self.one_edge_weight, 0.0, 1.0)?;
        check_range(
            "control.one_edge_max_run",
            self.one_edge_max_run,
            0.0,
            1000.0,
        )?;
        check_range(
            "control.one_edge_max_angle",
            self.one_edge_max_angle,
            0.0,
            1.5,
        )?;
        check_range(
            "control.one_edge_max_offset",
            self.one_edge_max_offset,
            0.01,
            2.0,
        )?;
        check_range("control.edge_skew_max", self.edge_skew_max, 0.0, 1.5)?;
        check_range("control.edge_skew_bent", self.edge_skew_bent, 0.0, 1.5)?;
        check_range(
            "control.skew_centre_max_angle",
            self.skew_centre_max_angle,
            0.0,
            1.5,
        )?;
        check_range(
            "control.skew_centre_max_offset",
            self.skew_centre_max_offset,
            0.0,
            2.0,
        )?;
        check_range("control.end_share", self.end_share, 0.0, 1.0)?;
        check_range("control.end_share_rel", self.end_share_rel, 0.0, 1.0)?;
        check_range(
            "control.end_hold_distance",
            self.end_hold_distance,
            0.0,
            10.0,
        )?;
        check_range("control.chord_correction", self.chord_correction, 0.0, 2.0)?;
        check_range("control.chord_ref", self.chord_ref, 1e-4, 1.0)?;
        check_range("control.chord_far_scale", self.chord_far_scale, 0.0, 5.0)?;
        check_range("control.far_open_factor", self.far_open_factor, 0.0, 20.0)?;
        check_range(
            "control.far_open_lookback",
            self.far_open_lookback,
            0.0,
            PATH_SPAN,
        )?;
        check_range("control.far_open_sigma", self.far_open_sigma, 1e-5, 1.0)?;
        check_range("control.far_open_gate", self.far_open_gate, 0.0, 1.0)?;
        check_range("control.far_open_release", self.far_open_release, 0.0, 10.0)?;
        check_range("control.far_open_blind", self.far_open_blind, 0.0, 20.0)?;
        check_range("control.far_open_long", self.far_open_long, 0.0, 1.0)?;
        check_range(
            "control.mount_yaw_trigger",
            self.mount_yaw_trigger,
            0.0,
            0.5,
        )?;
        check_range("control.mount_span", self.mount_span, 0.1, 100.0)?;
        check_range("control.mount_fit_sigma", self.mount_fit_sigma, 1e-3, 10.0)?;
        check_range("control.start_ramp", self.start_ramp, 0.0, 30.0)?;
        check_range("control.start_sigma", self.start_sigma, 0.0, 1.0)?;
        check_range(
            "control.start_sigma_heading",
            self.start_sigma_heading,
            0.0,
            1.0,
        )?;
        check_range("control.start_span", self.start_span, 0.01, 1000.0)?;
        check_range("control.rate_window", self.rate_window, 0.0, 3600.0)?;
        check_range("control.rate_prior", self.rate_prior, 1e-6, 10.0)?;
        check_range("control.rate_bias_tau", self.rate_bias_tau, 0.0, 3600.0)?;
        check_range(
            "control.gate_reset_distance",
            self.gate_reset_distance,
            0.0,
            10.0,
        )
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
    /// Only one edge of the corridor (a gap beside the robot), as a ground line in the robot's
    /// level frame at capture; `left` says which. The controller places the centre
    /// [`Controller::half_width`] from it.
    Edge {
        /// The edge on the ground.
        line: GroundLine,
        /// Whether it is the corridor's left edge.
        left: bool,
        /// The frame's centre line where it showed both edges but they disagreed (see
        /// [`Controller::skewed_sides`]): not for the row, only for the camera's yaw on its
        /// mount. A camera pitched off its mount spreads its edges past `edge_skew_max` on
        /// every frame, while their bisector still runs along the row.
        centre: Option<GroundLine>,
    },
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

fn wrap(a: f32) -> f32 {
    let t = std::f32::consts::TAU;
    (a + std::f32::consts::PI).rem_euclid(t) - std::f32::consts::PI
}

/// A planar pose used as a local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Frame2 {
    x: f32,
    y: f32,
    yaw: f32,
}

impl Frame2 {
    fn of(o: Odometry) -> Frame2 {
        Frame2 {
            x: o.x,
            y: o.y,
            yaw: o.yaw,
        }
    }

    /// A point given in this frame, in the odometry frame.
    fn lift(&self, p: (f32, f32)) -> (f32, f32) {
        let (s, c) = self.yaw.sin_cos();
        (self.x + c * p.0 - s * p.1, self.y + s * p.0 + c * p.1)
    }

    /// An odometry-frame point in this frame.
    fn local(&self, p: (f32, f32)) -> (f32, f32) {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (p.0 - self.x, p.1 - self.y);
        (c * dx + s * dy, -s * dx + c * dy)
    }
}

/// The row estimate: y = a + b·x + c·x² in the local frame `at` (the robot's pose when it was
/// fitted).
#[derive(Debug, Clone, Copy, PartialEq)]
struct RowFit {
    at: Frame2,
    a: f32,
    b: f32,
    c: f32,
}

impl RowFit {
    fn y(&self, x: f32) -> f32 {
        self.a + self.b * x + self.c * x * x
    }

    /// Curvature (1/m, + = bends left).
    fn curvature(&self) -> f32 {
        2.0 * self.c
    }

    /// Lateral residual of an odometry-frame point against the curve (m, + = left of it).
    fn residual(&self, p: (f32, f32)) -> f32 {
        let (x, y) = self.at.local(p);
        y - self.y(x)
    }

    /// (offset, heading) of a robot at `now` relative to the curve (m and rad, + = left).
    fn errors(&self, now: Odometry) -> (f32, f32) {
        let (x, y) = self.at.local((now.x, now.y));
        let slope = self.b + 2.0 * self.c * x;
        let e = (y - self.y(x)) / (1.0 + slope * slope).sqrt();
        (e, wrap(now.yaw - self.at.yaw - slope.atan()))
    }
}

/// One ground point in the odometry frame, with its weight and when (odometry distance) it was
/// seen.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OdoPoint {
    x: f32,
    y: f32,
    w: f32,
    seen_at: f32,
    /// The camera's odometry position at capture: a yaw of the camera on its mount turns the
    /// point about it (`mount_yaw_trigger`).
    cam: (f32, f32),
    /// From a lone edge placed by the half width, not a centre line.
    edge: bool,
}

/// A prior that the row runs through a pose and along its heading, with weights 1/σ² on the
/// offset (1/m²) and on the heading's tangent (1/rad²).
#[derive(Debug, Clone, Copy, PartialEq)]
struct PosePrior {
    at: Odometry,
    w_offset: f32,
    w_heading: f32,
}

impl PosePrior {
    /// None when both spreads are 0 (off).
    fn new(at: Odometry, sigma_offset: f32, sigma_heading: f32) -> Option<PosePrior> {
        let w = |s: f32| if s > 0.0 { 1.0 / (s * s) } else { 0.0 };
        (sigma_offset > 0.0 || sigma_heading > 0.0).then(|| PosePrior {
            at,
            w_offset: w(sigma_offset),
            w_heading: w(sigma_heading),
        })
    }

    /// This prior with `share` of its weight; None at none.
    fn faded(self, share: f32) -> Option<PosePrior> {
        let share = share.min(1.0);
        (share > 0.0).then_some(PosePrior {
            w_offset: self.w_offset * share,
            w_heading: self.w_heading * share,
            ..self
        })
    }
}

/// Weighted least squares for y = a + b·x + c·x² with a prior (mean, spread) on c and, if
/// given, a pose prior, in the frame `at`. None without two distinct abscissae among the points.
/// With `yaw_sigma` a fourth unknown: a turn e (rad) of every point about the camera that saw
/// it, a lateral error e · its distance ahead of the camera, with a prior N(0, `yaw_sigma`).
/// Returns the row and e (0 without `yaw_sigma`, where the 3×3 system is solved alone).
fn fit_row(
    points: &[OdoPoint],
    pose: Option<&PosePrior>,
    at: Frame2,
    (c_mean, c_sigma): (f32, f32),
    yaw_sigma: Option<f32>,
) -> Option<(RowFit, f32)> {
    // Normal equations in f64: the sums of x⁴ over tens of points at up to 8 m are large.
    let mut m = [[0.0f64; 4]; 4];
    let mut v = [0.0f64; 4];
    // One weighted observation `basis · (a, b, c, e) = target`.
    let mut observe = |basis: [f64; 4], target: f64, w: f32| {
        let w = f64::from(w);
        for (i, bi) in basis.iter().enumerate() {
            for (j, bj) in basis.iter().enumerate() {
                m[i][j] += w * bi * bj;
            }
            v[i] += w * bi * target;
        }
    };
    let mut xs = (f32::MAX, f32::MIN);
    for p in points {
        let (x, y) = at.local((p.x, p.y));
        xs = (xs.0.min(x), xs.1.max(x));
        let x64 = f64::from(x);
        let ahead = f64::from(x - at.local(p.cam).0);
        observe([1.0, x64, x64 * x64, ahead], f64::from(y), p.w);
    }
    if xs.1 - xs.0 < 0.3 {
        return None;
    }
    if let Some(q) = pose {
        // The curve's height and slope at the pose are linear in (a, b, c).
        let (x, y) = at.local((q.at.x, q.at.y));
        let x = f64::from(x);
        let slope = f64::from(wrap(q.at.yaw - at.yaw).tan());
        observe([1.0, x, x * x, 0.0], f64::from(y), q.w_offset);
        observe([0.0, 1.0, 2.0 * x, 0.0], slope, q.w_heading);
    }
    let prior = 1.0 / f64::from(c_sigma * c_sigma);
    m[2][2] += prior;
    v[2] += prior * f64::from(c_mean);
    let [a, b, c, e] = match yaw_sigma {
        Some(s) => {
            m[3][3] += 1.0 / f64::from(s * s);
            solve4(m, v)?
        }
        None => {
            let top = |r: [f64; 4]| [r[0], r[1], r[2]];
            let [a, b, c] = solve3([top(m[0]), top(m[1]), top(m[2])], top(v))?;
            [a, b, c, 0.0]
        }
    };
    Some((
        RowFit {
            at,
            a: a as f32,
            b: b as f32,
            c: c as f32,
        },
        e as f32,
    ))
}

/// Solves a 4×4 system by Gaussian elimination with partial pivoting; None when singular.
fn solve4(mut m: [[f64; 4]; 4], mut v: [f64; 4]) -> Option<[f64; 4]> {
    for k in 0..4 {
        let p = (k..4).max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))?;
        if !m[p][k].is_finite() || m[p][k].abs() < 1e-12 {
            return None;
        }
        m.swap(k, p);
        v.swap(k, p);
        let (pivot, pv) = (m[k], v[k]);
        for (row, vi) in m.iter_mut().zip(v.iter_mut()).skip(k + 1) {
            let f = row[k] / pivot[k];
            for (x, p) in row.iter_mut().zip(&pivot).skip(k) {
                *x -= f * p;
            }
            *vi -= f * pv;
        }
    }
    let mut out = [0.0f64; 4];
    for k in (0..4).rev() {
        let tail: f64 = (k + 1..4).map(|j| m[k][j] * out[j]).sum();
        out[k] = (v[k] - tail) / m[k][k];
    }
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// Solves a 3×3 symmetric system by Cramer's rule; None when singular.
fn solve3(m: [[f64; 3]; 3], v: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    if !d.is_finite() || d.abs() < 1e-12 {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut mk = m;
        for (row, vi) in mk.iter_mut().zip(v) {
            row[k] = vi;
        }
        *o = det(&mk) / d;
    }
    Some(out)
}

/// The controller's state.
#[derive(Debug, Clone)]
pub struct Controller {
    /// Tuning.
    pub params: ControlParams,
    /// Cruise speed (m/s).
    pub cruise: f32,
    points: Vec<OdoPoint>,
    /// Capture distance from which `points` make the row estimate: the latest window's start,
    /// never moved back when the window grows again. Older points are kept only for the long
    /// curvature fit (`curvature_window`).
    window_from: f32,
    /// Where the row ran at the start, by assumption (`ControlParams::start_sigma`).
    start_prior: Option<PosePrior>,
    fit: Option<RowFit>,
    last_good: f32,
    gate: Gate,
    dropped: u32,
    /// Capture distance of the first of the `dropped` measurements.
    dropped_from: f32,
    /// Odometry distance at which the row-end cue arrived.
    row_end_at: Option<f32>,
    half_width: f32,
    /// The last frame's plant share was below `end_share` (or, with the far end open, below
    /// `end_share_rel` of `share_mean`).
    emptying: bool,
    /// Running mean of the plant share over frames while the far end was not open.
    share_mean: Option<f32>,
    /// (distance, yaw, the estimate) every quarter metre over the last few metres: the
    /// curvature the robot has been driving, a check on the estimate's own, and what the
    /// estimate said before the far end opened.
    path: VecDeque<(f32, f32, Option<RowFit>)>,
    /// The row's curvature (1/m) held while the far end is open (see
    /// [`ControlParams::far_open_factor`]).
    frozen_kappa: Option<f32>,
    /// Odometry distance from which the far end has looked corridor-wide again (on the path's
    /// quarter-metre steps, which is fine enough for `far_open_release`).
    narrow_since: Option<f32>,
    /// Odometry distance of the first lone edge since the last whole line was kept
    /// (`one_edge_max_run`).
    edges_since: Option<f32>,
    /// Odometry distance up to which frames leave the estimate alone (`far_open_blind`).
    blind_until: Option<f32>,
    /// The detector's chord bias on a bending row, for this camera (empty: no correction).
    chord: ChordBias,
    /// Odometry distance of the first estimate (for `start_ramp`).
    started: Option<f32>,
    /// The latest frame's long curvature fit, where it bends (`far_open_long`).
    long_fit: Option<RowFit>,
    /// The camera's distance ahead of the body origin (m), where points turn about.
    camera_ahead: f32,
    /// The camera's yaw on its mount, as learnt (`mount_yaw_trigger`).
    mount_yaw: MountYaw,
    /// The window's points from skewed frames' centre lines ([`Measurement::Edge`]'s
    /// `centre`), for the mount's fit only.
    mount_points: Vec<OdoPoint>,
}

/// The camera's yaw on its mount (rad, + = turned left), learnt as a running mean, over
/// driving, of the window fits' estimates (`ControlParams::mount_yaw_trigger`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct MountYaw {
    mean: f32,
    /// Odometry distances of the first estimate and of the latest.
    first: Option<f32>,
    last: f32,
    /// What frames are cast through: the mean while it is past the trigger, else 0.
    applied: f32,
}

impl MountYaw {
    /// Takes one estimate of the whole yaw at odometry distance `d`, from a window whose points
    /// were seen over `seen_over` metres of driving; returns the change to the correction.
    ///
    /// An estimate counts for the driving since the last one, but for no more than its window
    /// saw: the yaw shows only as the robot drives up to what it saw. After a restart a window
    /// is one frame, from one spot; following 5 m without learning (far-open spells beside a
    /// gap), such a frame's −3.8° took 79 % of the mean and a sound mount was turned by 3.4°
    /// (fault-gap seed 10 at 1 m/s).
    fn learn(&mut self, yaw: f32, d: f32, seen_over: f32, trigger: f32, span: f32) -> f32 {
        match self.first {
            None => {
                self.first = Some(d);
                self.mean = yaw;
            }
            Some(first) => {
                let span = (d - first).min(span);
                if span > 0.0 {
                    let step = (d - self.last).min(seen_over.max(0.0));
                    self.mean += (step / span).min(1.0) * (yaw - self.mean);
                }
            }
        }
        self.last = d;
        let learnt = self.first.map_or(0.0, |f| d - f);
        // A short mean must stray further (the trigger × √(MOUNT_TRUST / driven) until then);
        // half the trigger lets go again, so a mean near it does not flicker on and off.
        let need = if self.applied != 0.0 {
            0.5 * trigger
        } else {
            trigger * (MOUNT_TRUST / learnt.max(1e-3)).sqrt().max(1.0)
        };
        let settled = learnt >= MOUNT_SETTLE;
        let before = self.applied;
        self.applied = if settled && self.mean.abs() >= need {
            self.mean
        } else {
            0.0
        };
        self.applied - before
    }

    /// The running mean, once there is one.
    fn learnt(&self) -> Option<f32> {
        self.first.map(|_| self.mean)
    }
}

impl Controller {
    /// A controller that will cruise at `cruise` m/s once it has a line.
    pub fn new(params: ControlParams, cruise: f32) -> Result<Controller, SimError> {
        params.validate()?;
        check_range("speed", cruise, 0.0, 5.0)?;
        Ok(Controller {
            cruise,
            points: Vec::new(),
            window_from: f32::MIN,
            start_prior: None,
            fit: None,
            last_good: 0.0,
            gate: Gate::Waiting,
            dropped: 0,
            dropped_from: 0.0,
            row_end_at: None,
            half_width: params.half_width,
            emptying: false,
            share_mean: None,
            path: VecDeque::new(),
            frozen_kappa: None,
            long_fit: None,
            camera_ahead: 0.0,
            mount_yaw: MountYaw::default(),
            mount_points: Vec::new(),
            narrow_since: None,
            edges_since: None,
            blind_until: None,
            chord: ChordBias::default(),
            started: None,
            params,
        })
    }

    /// Sets the chord-bias model of the camera the measurements come from
    /// ([`ChordBias::of`]); without one, points are used as measured.
    pub fn set_chord_bias(&mut self, chord: ChordBias) {
        self.chord = chord;
    }

    /// Tells the controller where the camera sits (m ahead of the body origin), which a yaw on
    /// its mount turns the points about (`ControlParams::mount_yaw_trigger`).
    pub fn set_camera_ahead(&mut self, ahead: f32) {
        self.camera_ahead = ahead;
    }

    /// The yaw (rad, + = turned left) to add to the camera's nominal mount before a frame is
    /// cast onto the ground: the learnt mount once it passed `ControlParams::mount_yaw_trigger`,
    /// else 0. Measurements are expected cast through it.
    pub fn mount_yaw(&self) -> f32 {
        self.mount_yaw.applied
    }

    /// The running mean of the mount's yaw (rad) learnt so far, applied or not; None before the
    /// first estimate (always with the trigger at 0).
    pub fn mount_yaw_learnt(&self) -> Option<f32> {
        self.mount_yaw.learnt()
    }

    /// The gate state.
    pub fn gate(&self) -> Gate {
        self.gate
    }

    /// The estimate of half the corridor's width between its edges (m).
    pub fn half_width(&self) -> f32 {
        self.half_width
    }

    /// Whether a lone edge seen at odometry pose `at` can be the corridor's `left` (or right)
    /// edge: it runs within `one_edge_max_angle` of the row estimate (before there is one, of
    /// the robot's heading), and the centre it implies lies within `one_edge_max_offset` of the
    /// estimate's (before there is one, of the robot) 2 m ahead. A gap can show the next row's
    /// edge, 2–3 m out; the last shrub at a row's end, seen from beside it, a "side" 10–40° off.
    pub fn edge_is_plausible(&self, line: &GroundLine, left: bool, at: Odometry) -> bool {
        self.plausible_angle(line, left, at).is_some()
    }

    /// A plausible lone edge's angle off the estimate (rad, unsigned); None if implausible.
    fn plausible_angle(&self, line: &GroundLine, left: bool, at: Odometry) -> Option<f32> {
        let p = &self.params;
        let shift = self.edge_shift(left);
        self.agreeing_angle(line, shift, at, p.one_edge_max_angle, p.one_edge_max_offset)
    }

    /// A line's angle off the estimate (rad, unsigned) where it runs within `max_angle` of it
    /// and its point 2 m ahead, moved `shift` across it, lies within `max_offset` (m) of it;
    /// None otherwise.
    fn agreeing_angle(
        &self,
        line: &GroundLine,
        shift: f32,
        at: Odometry,
        max_angle: f32,
        max_offset: f32,
    ) -> Option<f32> {
        let (angle, off) = self.misfit(line, shift, at);
        (angle.abs() <= max_angle && off.abs() <= max_offset).then_some(angle.abs())
    }

    /// For a confident frame whose two edges (`sides`: left, right) disagree in direction by
    /// more than `edge_skew_max` (`edge_skew_bent` on a bend), the one edge to use instead of
    /// its `centre` line (`Some([None, None])` when neither edge nor the centre line is
    /// plausible); None for a frame to use whole.
    ///
    /// Where neither edge is plausible but the centre line is (within `skew_centre_max_angle`
    /// and `skew_centre_max_offset` of the estimate), the frame is used whole: its edges
    /// converge on both sides alike, as the last shrubs of a row do seen from a metre or two
    /// before them, and their bisector is the corridor's centre.
    pub fn skewed_sides(
        &self,
        sides: &[Option<GroundLine>; 2],
        centre: &GroundLine,
        at: Odometry,
    ) -> Option<[Option<GroundLine>; 2]> {
        let p = &self.params;
        let [Some(l), Some(r)] = sides else {
            return None;
        };
        let kappa = self.turn_seen();
        let skew = wrap(l.slope.atan() - r.slope.atan()).abs();
        let limit = if p.bend(kappa) >= 0.5 {
            p.edge_skew_bent
        } else {
            p.edge_skew_max
        };
        if limit <= 0.0 || skew <= limit {
            return None;
        }
        match (
            self.plausible_angle(l, true, at),
            self.plausible_angle(r, false, at),
        ) {
            (Some(a), Some(b)) if a <= b => Some([Some(*l), None]),
            (Some(_), None) => Some([Some(*l), None]),
            (_, Some(_)) => Some([None, Some(*r)]),
            (None, None) => self
                .agreeing_angle(
                    centre,
                    0.0,
                    at,
                    p.skew_centre_max_angle,
                    p.skew_centre_max_offset,
                )
                .is_none()
                .then_some([None, None]),
        }
    }

    /// How far a line's direction (rad) and its point 2 m ahead, moved `shift` across it (m),
    /// lie from the estimate (from straight ahead and the robot's axis before there is one).
    fn misfit(&self, line: &GroundLine, shift: f32, at: Odometry) -> (f32, f32) {
        // The implied centre 2 m ahead, in the capture frame.
        let centre = (AHEAD, line.y0 + line.slope * AHEAD + shift);
        let along = at.yaw + line.slope.atan();
        let (row, off) = match self.fit {
            Some(f) => {
                let (x, _) = f.at.local((at.x, at.y));
                let slope = f.b + 2.0 * f.c * x;
                (
                    f.at.yaw + slope.atan(),
                    f.residual(Frame2::of(at).lift(centre)),
                )
            }
            None => (at.yaw, centre.1),
        };
        (wrap(along - row), off)
    }

    /// How far across the corridor (m, + = left) its centre lies from its `left` (or right) edge.
    fn edge_shift(&self, left: bool) -> f32 {
        if left {
            -self.half_width
        } else {
            self.half_width
        }
    }

    /// Takes the plant share of the latest frame (the net's, whole frame): a view that empties
    /// means the row's end is near (see [`ControlParams::end_share`]).
    pub fn observe_plant_share(&mut self, share: f32) {
        let p = &self.params;
        if !share.is_finite() {
            return;
        }
        let relative = self.frozen_kappa.is_some()
            && self.share_mean.is_some_and(|m| share < p.end_share_rel * m);
        self.emptying = share < p.end_share || relative;
        if self.frozen_kappa.is_none() {
            self.share_mean = Some(self.share_mean.map_or(share, |m| m + 0.05 * (share - m)));
        }
    }

    /// Takes one measurement of half the corridor's width (m), from a frame that showed both
    /// edges ([`half_width`]). A value far from the estimate (a gap's far edge) is ignored, and
    /// so is every value while the far end is open: beside a gap the far edge recedes a little
    /// each frame, and the estimate crept from 0.66 to 1.06 m after it (gaps seed 3 at 0.3 m/s),
    /// which put the centre implied by the lone good edge 0.4 m off and stopped the robot.
    pub fn observe_half_width(&mut self, half: f32) {
        let p = &self.params;
        if self.frozen_kappa.is_some() {
            return;
        }
        if half.is_finite() && (half - self.half_width).abs() <= 0.5 * p.half_width {
            self.half_width += p.half_width_gain * (half - self.half_width);
        }
    }

    /// Takes the soil's width (m, on the ground) across the top of the latest frame, where the
    /// detector fitted one: a far end much wider than the corridor means the row ends within a
    /// few metres (see [`ControlParams::far_open_factor`]). On the first such frame the row's
    /// curvature is frozen at the estimate's from `far_open_lookback` metres before; frames
    /// with a corridor-wide far end again over `far_open_release` of driving release it (at
    /// once while the robot stands).
    pub fn observe_far_width(&mut self, width: Option<f32>) {
        let Some(w) = width.filter(|w| w.is_finite()) else {
            return;
        };
        let p = &self.params;
        let open = p.far_open_factor > 0.0 && w > p.far_open_factor * 2.0 * self.half_width;
        let here = self.path.back().map_or(0.0, |b| b.0);
        // A robot that does not drive cannot wait for distance: stopped, it would never release
        // the hold and never take the frames that could start it again.
        let parked = matches!(self.gate, Gate::Stopped | Gate::Waiting);
        if open {
            self.narrow_since = None;
        } else if here - *self.narrow_since.get_or_insert(here) >= p.far_open_release || parked {
            self.frozen_kappa = None;
            self.blind_until = None;
        }
        if open && self.frozen_kappa.is_none() {
            let before = here - p.far_open_lookback;
            let earlier = self
                .path
                .iter()
                .rev()
                .find(|e| e.0 <= before)
                .or(self.path.front())
                .and_then(|e| e.2);
            self.frozen_kappa = earlier.map(|f| f.curvature()).or(self.curvature());
            let kappa = self.frozen_kappa.unwrap_or(0.0);
            // A bend the estimate has shown over all the path remembered, not one spell of it
            // (on straight rows beside gaps and on bumps it bent to 0.008–0.012 1/m for a
            // metre, and holding that took gaps seed 2 and bumpy seed 2 at 0.3 m/s 15 cm off),
            // and one the robot has driven (with the camera knocked 4° the estimate bent the
            // same way all along a straight row: fault-knock seed 2 ran 33 cm off, 1 contact).
            let bends = |k: f32| k * kappa.signum() >= 0.5 * p.curvature_ref;
            let bent = self
                .path
                .iter()
                .all(|e| e.2.is_some_and(|f| bends(f.curvature())))
                && bends(self.path_turn());
            if p.far_open_blind > 0.0
                && bent
                && let Some(f) = earlier
            {
                self.fit = Some(f);
                self.blind_until = Some(here + p.far_open_blind);
            }
        }
    }

    /// The row curvature held while the far end is open (1/m), if it is.
    pub fn frozen_curvature(&self) -> Option<f32> {
        self.frozen_kappa
    }

    /// The estimated (offset, heading) of the robot at `now` relative to the row centre.
    pub fn errors(&self, now: Odometry) -> Option<(f32, f32)> {
        self.fit.map(|f| f.errors(now))
    }

    /// The estimate's curvature (1/m, + = bends left).
    pub fn curvature(&self) -> Option<f32> {
        self.fit.map(|f| f.curvature())
    }

    /// Takes one measurement captured at odometry pose `at`, arriving when the robot is at `now`.
    ///
    /// The measurement's ground points join those of the last `window` metres (see
    /// [`ControlParams::at_curvature`]: longer on straight rows) in the odometry
    /// frame, each weighted by its range-dependent noise, and the row is refitted as a gentle
    /// quadratic around `now`: many frames' points average the detector's frame-to-frame jitter
    /// away, which no single frame can. Points far off the current estimate are dropped (the
    /// innovation gate); when a whole frame is dropped `gate_reset` times running over at least
    /// `gate_reset_distance` of driving (or `parked_reset` times once stopped), the estimate
    /// restarts from the new points. For `far_open_blind` after the far-open cue on a bend a
    /// frame only keeps the gate tracking. Returns false when the gate dropped the whole frame.
    pub fn observe(&mut self, m: Measurement, at: Odometry, now: Odometry) -> bool {
        let mut mount_line = None;
        let (g, shift, weight, side) = match m {
            Measurement::RowEnd => {
                if self.gate != Gate::RowEnd {
                    self.row_end_at = Some(at.distance);
                }
                self.gate = Gate::RowEnd;
                return true;
            }
            Measurement::NoLine => return true,
            Measurement::Line(g) => (g, 0.0, 1.0, Side::Centre),
            Measurement::Edge { line, left, centre } => {
                if self.params.one_edge_weight <= 0.0 || !self.edge_is_plausible(&line, left, at) {
                    return true;
                }
                let run_max = self.params.one_edge_max_run;
                let since = *self.edges_since.get_or_insert(at.distance);
                if run_max > 0.0 && at.distance - since > run_max {
                    return true;
                }
                // Only a centre line that agrees with the estimate: beside a gap the far side's
                // edge pulls it out with range, which reads as a yaw (fault-gap seed 10 at
                // 1 m/s: centre lines 25–30 cm off at 5.5–6 m learnt −4.7° on a sound mount).
                let p = &self.params;
                mount_line = centre.filter(|c| {
                    self.agreeing_angle(
                        c,
                        0.0,
                        at,
                        p.skew_centre_max_angle,
                        p.skew_centre_max_offset,
                    )
                    .is_some()
                });
                let side = if left { Side::Left } else { Side::Right };
                (
                    line,
                    self.edge_shift(left),
                    self.params.one_edge_weight,
                    side,
                )
            }
        };
        if self.gate == Gate::RowEnd {
            return true;
        }
        // Past the far-open cue on a bend (set only with the estimate it keeps): the frame says
        // the row is still there, no more.
        if self.blind_until.is_some_and(|d| now.distance <= d) {
            self.last_good = now.distance;
            self.gate = Gate::Tracking;
            return true;
        }
        let p = &self.params;
        let kappa = self.frozen_kappa.or(self.curvature()).unwrap_or(0.0);
        let (window, sigma_near, sigma_per_m) = p.at_curvature(kappa);
        let turn = self.path_turn();
        let window = window + p.long_extra(kappa, turn);
        // The chord bias at the curvature the robot has been driving, not the estimate's: the
        // correction moves the far points along the bend, so at the estimate's own curvature it
        // feeds back into the next estimate (curved seeds 1–5 at 1 m/s: heading RMS up to 2.7°,
        // one stop). Scaled by how bent the estimate says the row is, because on a straight row
        // the path's curvature is the robot's own weave (a few cm over 7–8 m is 0.01 1/m), which
        // the correction would amplify (straight seeds 1–3: 1.8–2.1 cm mean became 1.7–2.6).
        let chord_kappa = turn * p.chord_bend(kappa);
        let capture = Frame2::of(at);
        let cam = capture.lift((self.camera_ahead, 0.0));
        // A line's points in the odometry frame, each with its sigma.
        let lift = |g: &GroundLine, shift: f32, weight: f32, side: Side| {
            let norm = (1.0 + g.slope * g.slope).sqrt();
            let across = (-g.slope / norm, 1.0 / norm);
            let mut out = [None; 4];
            for ((slot, &(x, y)), &clip) in out
                .iter_mut()
                .zip(g.pts.iter().take(g.points))
                .zip(&g.clipped)
            {
                if clip && p.clipped_weight <= 0.0 {
                    continue;
                }
                let factor = weight * if clip { p.clipped_weight } else { 1.0 };
                let sigma = (sigma_near + sigma_per_m * x.abs()) / factor.sqrt();
                // Off the chord onto the bend, then an edge's point across the edge by the
                // half width.
                let y = y - p.chord_correction * self.chord.at(side, x, chord_kappa);
                let (ox, oy) = capture.lift((x + across.0 * shift, y + across.1 * shift));
                *slot = Some((
                    OdoPoint {
                        x: ox,
                        y: oy,
                        w: 1.0 / (sigma * sigma),
                        seen_at: at.distance,
                        cam,
                        edge: side != Side::Centre,
                    },
                    sigma,
                ));
            }
            out
        };
        let fresh = lift(&g, shift, weight, side);
        let mount_fresh = mount_line.map(|c| lift(&c, 0.0, 1.0, Side::Centre));
        let frozen = self.frozen_kappa.is_some();
        let restart = (!frozen
            && self.dropped >= p.gate_reset
            && at.distance - self.dropped_from >= p.gate_reset_distance)
            || (self.gate == Gate::Stopped && p.parked_reset > 0 && self.dropped >= p.parked_reset);
        // The frame's turn against the estimate: the slope of its points' residuals along the
        // row. The estimate is a curve, so this compares like with like on a bend too.
        let skew = self.fit.and_then(|f| {
            let pts: Vec<(f32, f32)> = fresh
                .iter()
                .flatten()
                .map(|(q, _)| (f.at.local((q.x, q.y)).0, f.residual((q.x, q.y))))
                .collect();
            let near = pts.iter().min_by(|a, b| a.0.total_cmp(&b.0))?;
            let far = pts.iter().max_by(|a, b| a.0.total_cmp(&b.0))?;
            (far.0 - near.0 > 0.5).then(|| ((far.1 - near.1) / (far.0 - near.0)).atan())
        });
        let turned = !restart && skew.is_some_and(|a| a.abs() > p.gate_angle);
        let passes = |(q, sigma): &&(OdoPoint, f32)| {
            restart
                || self.fit.is_none_or(|f| {
                    let gate = if frozen {
                        p.far_open_gate
                    } else {
                        p.gate_offset + 3.0 * sigma
                    };
                    f.residual((q.x, q.y)).abs() <= gate
                })
        };
        let kept: Vec<OdoPoint> = fresh
            .iter()
            .flatten()
            .filter(passes)
            .filter(|_| !turned)
            .map(|(q, _)| *q)
            .collect();
        let mount_kept: Vec<OdoPoint> = mount_fresh
            .iter()
            .flatten()
            .flatten()
            .filter(passes)
            .map(|(q, _)| *q)
            .collect();
        if kept.is_empty() {
            if self.dropped == 0 {
                self.dropped_from = at.distance;
            }
            self.dropped += 1;
            return false;
        }
        if restart {
            self.points.clear();
            self.mount_points.clear();
            self.window_from = f32::MIN;
        }
        self.dropped = 0;
        if side == Side::Centre {
            self.edges_since = None;
        }
        if self.started.is_none() {
            self.start_prior = PosePrior::new(at, p.start_sigma, p.start_sigma_heading);
        }
        self.points.extend(kept);
        self.window_from = self.window_from.max(now.distance - window);
        let from = self.window_from;
        let kept_from = from.min(now.distance - p.curvature_window);
        self.points.retain(|q| q.seen_at >= kept_from);
        self.mount_points.extend(mount_kept);
        self.mount_points.retain(|q| q.seen_at >= from);
        let here = Frame2::of(now);
        let loose = (0.0, 0.5 * p.curvature_prior);
        // The start prior fades out over `start_span`, so the estimate does not step where the
        // start was off by more than it allows, and leaves with the fit's window.
        let start_prior = self
            .start_prior
            .and_then(|q| q.faded(1.0 - (now.distance - q.at.distance) / p.start_span));
        let start = |from: f32| start_prior.as_ref().filter(|q| q.at.distance >= from);
        // Points older than the window are kept only for the long fit, and it counts only once
        // they span most of its window: before, it is the short fit again, and holding its
        // curvature tightly held a gap's bend (fault-gap seed 2 at 1 m/s, a 10 m row: a straight
        // row's estimate bent to 0.02 1/m at 2.5 m, the robot 26 cm off by its end).
        // Points arrive in capture order, so the oldest is the first and the window's are a tail.
        let long = kept_from < from
            && self.points.first().map_or(f32::MAX, |q| q.seen_at)
                <= now.distance - LONG_SPAN * p.curvature_window;
        // Only a bend: on a straight row zero is the better mean (gaps at 1 m/s, where the
        // weave shortens the window, went 0.99 → 1.20° worst heading RMS without this gate,
        // with a 20 m long fit).
        let fit = |pts: &[OdoPoint], pose: Option<&PosePrior>, prior: (f32, f32)| {
            fit_row(pts, pose, here, prior, None)
        };
        self.long_fit = (self.frozen_kappa.is_none() && long)
            .then(|| fit(&self.points, start(kept_from), loose).map(|f| f.0))
            .flatten()
            .filter(|f| p.bend(f.curvature()) >= LONG_BEND);
        let prior = match (self.frozen_kappa, self.long_fit) {
            (Some(k), _) => (0.5 * k, 0.5 * p.far_open_sigma),
            (None, Some(f)) => (f.c, 0.5 * p.curvature_sigma),
            (None, None) => loose,
        };
        let recent = self.points.partition_point(|q| q.seen_at < from);
        if let Some((f, _)) = fit(&self.points[recent..], start(from), prior) {
            self.fit = Some(f);
        }
        // Not past the far-open cue, whose frames see the row's end.
        if p.mount_yaw_trigger > 0.0 && !frozen {
            // Centre lines only: a lone edge is placed by the half width, so a camera pitched
            // off its mount casts it out or in by a share of the half width that grows with
            // range, which reads as a yaw (fault-knock seed 6, knocked 4° left and 2° down, 2 m
            // in: −2.5° with the edges, +1.4° without). The same pitch spreads the edges past
            // `edge_skew_max` and demotes most frames to a lone edge (fault-knock seed 3: every
            // frame of the first 2 m), so those frames' centre lines join here, and only here:
            // the yaw was found 3.1 m in, not 4.1 (session 31).
            let window: Vec<OdoPoint> = self.points[recent..]
                .iter()
                .filter(|q| !q.edge)
                .chain(&self.mount_points)
                .copied()
                .collect();
            if let Some((_, e)) =
                fit_row(&window, start(from), here, prior, Some(p.mount_fit_sigma))
            {
                // The points are already turned by the correction; e is what is left of it.
                let whole = self.mount_yaw.applied - e;
                let seen_over = window.iter().map(|q| q.seen_at).fold(f32::MIN, f32::max)
                    - window.iter().map(|q| q.seen_at).fold(f32::MAX, f32::min);
                let turn = self.mount_yaw.learn(
                    whole,
                    now.distance,
                    seen_over,
                    p.mount_yaw_trigger,
                    p.mount_span,
                );
                if turn != 0.0 {
                    for q in self.points.iter_mut().chain(&mut self.mount_points) {
                        let (x, y) = q.cam;
                        (q.x, q.y) = Frame2 { x, y, yaw: turn }.lift((q.x - x, q.y - y));
                    }
                }
            }
        }
        if self.fit.is_some() {
            self.started.get_or_insert(now.distance);
            self.last_good = now.distance;
            self.gate = Gate::Tracking;
        }
        true
    }

    /// How bent the row looks (1/m, unsigned): by the estimate or by the path driven, whichever
    /// says more.
    fn turn_seen(&self) -> f32 {
        self.curvature()
            .unwrap_or(0.0)
            .abs()
            .max(self.path_turn().abs())
    }

    /// Signed curvature (1/m, + = turning left) of the path driven over the last
    /// [`PATH_SPAN`] metres (0 before there are 2 m of it).
    fn path_turn(&self) -> f32 {
        match (self.path.front(), self.path.back()) {
            (Some(&(d0, y0, _)), Some(&(d1, y1, _))) if d1 - d0 >= 2.0 => wrap(y1 - y0) / (d1 - d0),
            _ => 0.0,
        }
    }

    /// The drive command at odometry pose `now`; updates the gate by the distance driven.
    pub fn command(&mut self, now: Odometry) -> Command {
        let p = &self.params;
        let since = now.distance - self.last_good;
        if self
            .path
            .back()
            .is_none_or(|&(d, _, _)| now.distance - d >= PATH_STEP)
        {
            let remembered = if p.far_open_long > 0.5 {
                self.long_fit.or(self.fit)
            } else {
                self.fit
            };
            self.path.push_back((now.distance, now.yaw, remembered));
            while self
                .path
                .front()
                .is_some_and(|&(d, _, _)| now.distance - d > PATH_SPAN)
            {
                self.path.pop_front();
            }
        }
        let hold = if self.emptying && self.frozen_kappa.is_some() {
            // The curvature is held at what it was before the end came into view, so the
            // estimate holds for metres on a bend too. Not on the far-open cue alone: a sun
            // patch opens the far end too, and the robot drove 2.5 m blind into the shrubs.
            p.end_hold_distance.max(p.hold_distance)
        } else if self.emptying {
            // On a bend by the estimate or by the path driven, hold only the usual distance.
            let kappa = self.turn_seen();
            let straight = 1.0 - p.bend(kappa);
            p.hold_distance + (p.end_hold_distance - p.hold_distance).max(0.0) * straight
        } else {
            p.hold_distance
        };
        self.gate = match self.gate {
            Gate::RowEnd | Gate::Waiting => self.gate,
            _ if since <= hold.max(0.15) => {
                if since <= 0.15 {
                    Gate::Tracking
                } else {
                    Gate::Holding
                }
            }
            _ if since <= hold + p.slow_distance => Gate::Slowing,
            _ => Gate::Stopped,
        };
        let speed = match self.gate {
            Gate::Tracking | Gate::Holding => self.cruise,
            Gate::Slowing => self.cruise * p.slow_factor,
            Gate::RowEnd => {
                // Drive on to the stop point, braking in time to stand there.
                let left = self
                    .row_end_at
                    .map_or(0.0, |at| at + p.row_end_run_on - now.distance);
                let braking = self.cruise * self.cruise / (2.0 * p.brake_decel);
                if left > braking { self.cruise } else { 0.0 }
            }
            Gate::Waiting | Gate::Stopped => 0.0,
        };
        let Some(fit) = self.fit else {
            return Command {
                speed: 0.0,
                yaw_rate: 0.0,
            };
        };
        Command {
            speed,
            yaw_rate: self.start_gain(now) * pure_pursuit(&fit, now, speed, p),
        }
    }

    /// The share of the steering command while the first estimate is young (`start_ramp`).
    fn start_gain(&self, now: Odometry) -> f32 {
        let ramp = self.params.start_ramp;
        match self.started {
            Some(at) if ramp > 0.0 => (START_GAIN
                + (1.0 - START_GAIN) * (now.distance - at) / ramp)
                .clamp(START_GAIN, 1.0),
            _ => 1.0,
        }
    }
}

/// The platform's turning efficiency, learned from a gyro, and the share of the bend it costs.
///
/// A skid-steer platform turns less than it is told (its wheels slip sideways), so a robot that
/// follows its row estimate by pure pursuit alone sits outside every bend: 1.2–1.7 cm on curved
/// rows (sim/README.md, Session 20). This loop compares the yaw rate the drive was given with
/// the one the gyro measures (a least-squares ratio over the last `rate_window` seconds, drawn
/// toward 1 by `rate_prior`) and adds only what the *estimated row's* curvature needs on top:
/// `v · κ · (1/η − 1)`. It leaves the corrections alone. A full rate loop (integral on the
/// yaw-rate error) also sped up every correction by 1/η; on straight rows that followed the
/// estimate's wander more closely and cost 0.1 cm of mean cross-track (Session 23). Integral
/// action on the estimated offset fed the estimate's wander into the steering (Session 20).
#[derive(Debug, Clone, Copy, Default)]
pub struct RateLoop {
    /// Σ given · measured and Σ given², forgetting over `rate_window` (rad²/s).
    given_measured: f32,
    given_sq: f32,
    /// The yaw rate given to the drive last step, which the gyro now measures.
    given: f32,
    /// The yaw rate (rad/s) the platform turns by beyond the efficiency times what it was
    /// given, low-passed over `rate_bias_tau`.
    bias: f32,
}

/// The efficiency is taken within these bounds; one below means the platform turns short.
const EFFICIENCY_RANGE: (f32, f32) = (0.5, 1.0);

impl RateLoop {
    /// The command to drive this step: the controller's `cmd`, plus the bend's share of the
    /// turn deficit for the estimate's `curvature`; `measured` is the gyro's yaw rate now (the
    /// last command's result).
    pub fn drive(
        &mut self,
        cmd: Command,
        curvature: Option<f32>,
        measured: f32,
        p: &ControlParams,
        dt: f32,
    ) -> Command {
        if !Self::is_on(p) {
            return cmd;
        }
        if p.rate_bias_tau > 0.0 {
            let residual = measured - self.efficiency(p.rate_prior) * self.given;
            self.bias += (dt / p.rate_bias_tau).min(1.0) * (residual - self.bias);
        }
        // The efficiency from what the platform turned less its bias: a bias taken off the
        // command would otherwise read as a platform that does not turn at all.
        let keep = (-dt / p.rate_window).exp();
        self.given_measured = keep * self.given_measured + self.given * (measured - self.bias) * dt;
        self.given_sq = keep * self.given_sq + self.given * self.given * dt;
        let efficiency = self.efficiency(p.rate_prior);
        // A robot told to stand must stand: the bias is a turn the platform makes while it
        // drives (and the gyro's own, which no command cancels).
        let bias = if cmd.speed == 0.0 { 0.0 } else { self.bias };
        let out = Command {
            speed: cmd.speed,
            yaw_rate: (cmd.yaw_rate
                + cmd.speed * curvature.unwrap_or(0.0) * (1.0 / efficiency - 1.0)
                - bias / efficiency)
                .clamp(-p.max_yaw_rate, p.max_yaw_rate),
        };
        self.given = out.yaw_rate;
        out
    }

    /// Whether the loop acts at all (`rate_window` 0 turns it off).
    fn is_on(p: &ControlParams) -> bool {
        p.rate_window > 0.0
    }

    /// The efficiency [`RateLoop::drive`] corrects for, for logs; `None` with the loop off.
    pub fn efficiency_in_use(&self, p: &ControlParams) -> Option<f32> {
        Self::is_on(p).then(|| self.efficiency(p.rate_prior))
    }

    /// The turning efficiency measured so far (achieved / given), drawn toward 1 (no
    /// correction) by `prior` of evidence: the gyro reads the chassis rocking on the ground
    /// (±0.06 rad/s beside a command of 0.01), so a few seconds of small corrections say
    /// little, and a low ratio would multiply a phantom bend.
    pub fn efficiency(&self, prior: f32) -> f32 {
        ((self.given_measured + prior) / (self.given_sq + prior).max(f32::MIN_POSITIVE))
            .clamp(EFFICIENCY_RANGE.0, EFFICIENCY_RANGE.1)
    }
}

/// Yaw rate that puts the robot on the circle through the row point `look-ahead` metres ahead
/// along the estimated curve.
fn pure_pursuit(fit: &RowFit, now: Odometry, speed: f32, p: &ControlParams) -> f32 {
    let l = (p.look_ahead * speed.abs()).max(p.look_ahead_min);
    let (x, _) = fit.at.local((now.x, now.y));
    // Target along the curve, `l` ahead of the robot's foot point (the curve is nearly parallel
    // to the fit frame's x axis, so the abscissa step is the arc length to within a percent).
    let xt = x + l;
    let target = fit.at.lift((xt, fit.y(xt)));
    let (lx, ly) = Frame2::of(now).local(target);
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
    fn tuning_moves_from_straight_to_bending_rows() {
        let p = ControlParams::default();
        let straight = (
            p.straight_window,
            p.straight_sigma_near,
            p.straight_sigma_per_m,
        );
        let bent = (p.window, p.sigma_near, p.sigma_per_m);
        assert_eq!(p.at_curvature(0.0), straight);
        assert_eq!(p.at_curvature(p.curvature_ref), bent);
        assert_eq!(p.at_curvature(-3.0 * p.curvature_ref), bent);
        assert_eq!(p.at_curvature(f32::NAN), bent);
        let half = p.at_curvature(-0.5 * p.curvature_ref);
        assert!(
            (half.0 - 0.5 * (straight.0 + bent.0)).abs() < 1e-5,
            "{half:?}"
        );
        assert!(
            (half.2 - 0.5 * (straight.2 + bent.2)).abs() < 1e-6,
            "{half:?}"
        );
    }

    #[test]
    fn the_long_window_needs_a_straight_estimate_and_a_straight_path() {
        let mut p = ControlParams::default();
        p.set("long_window", 16.0).unwrap();
        let extra = p.long_window - p.straight_window;
        assert_eq!(p.long_extra(0.0, 0.0), extra);
        // Either bending takes it away, whichever way it bends.
        assert_eq!(p.long_extra(p.curvature_ref, 0.0), 0.0);
        assert_eq!(p.long_extra(0.0, -p.long_turn), 0.0);
        assert_eq!(p.long_extra(0.0, f32::NAN), 0.0);
        assert!((p.long_extra(0.0, 0.5 * p.long_turn) - 0.5 * extra).abs() < 1e-5);
        // Not longer than the straight window: no extra, never less.
        p.set("long_window", 4.0).unwrap();
        assert_eq!(p.long_extra(0.0, 0.0), 0.0);
    }

    /// Where the oldest point the estimate keeps was seen, after 20 m of frames every 0.1 m
    /// along the x axis of a straight row.
    fn oldest_kept(p: ControlParams) -> f32 {
        let mut c = Controller::new(p, 1.0).unwrap();
        for k in 0..=200 {
            let o = along(k as f32 * 0.1);
            c.observe(Measurement::Line(seen(o, &|_| 0.0, [0.0; 2])), o, o);
            c.command(o);
        }
        // The window's points, not those kept for the long curvature fit.
        c.points
            .iter()
            .map(|q| q.seen_at)
            .filter(|&s| s >= c.window_from)
            .fold(f32::MAX, f32::min)
    }

    #[test]
    fn a_straight_row_driven_straight_keeps_the_long_window() {
        let p = ControlParams::default();
        let at = |long_window: f32| oldest_kept(ControlParams { long_window, ..p });
        let short = 20.0 - p.straight_window;
        let kept = at(p.straight_window);
        assert!((kept - short).abs() < 0.15, "{kept}");
        let kept = at(p.straight_window + 8.0);
        assert!((kept - (short - 8.0)).abs() < 0.15, "{kept}");
    }

    #[test]
    fn the_chord_correction_has_its_own_reference() {
        let p = ControlParams::default();
        assert!(p.chord_ref < p.curvature_ref);
        // A row bent at 1/100 m: corrected in full, though its tuning is not yet the bent one.
        assert_eq!(p.chord_bend(-0.01), 1.0);
        assert!(p.bend(-0.01) < 0.9);
        assert_eq!(p.chord_bend(0.0), 0.0);
        assert!((p.chord_bend(0.5 * p.chord_ref) - 0.5).abs() < 1e-6);
        assert_eq!(p.chord_bend(f32::NAN), 1.0);
    }

    #[test]
    fn tunings_are_set_by_name_and_checked() {
        let mut p = ControlParams::default();
        p.set("window", 6.5).unwrap();
        p.set("gate_reset", 7.0).unwrap();
        assert_eq!((p.window, p.gate_reset), (6.5, 7));
        // Every documented name is settable to its own default.
        let d = ControlParams::default();
        let mut q = ControlParams::default();
        for n in ControlParams::NAMES {
            let v = match n {
                "gate_reset" => d.gate_reset as f32,
                "parked_reset" => d.parked_reset as f32,
                _ => {
                    let mut probe = d.clone();
                    probe.set(n, 0.45).unwrap();
                    assert_ne!(probe, d, "{n} did not change anything");
                    continue;
                }
            };
            q.set(n, v).unwrap();
        }
        assert_eq!(q, d);
        let e = p.set("windw", 1.0).unwrap_err().to_string();
        assert!(e.contains("windw") && e.contains("look_ahead"), "{e}");
        assert!(p.set("window", f32::NAN).is_err());
        assert!(p.set("window", -1.0).is_err());
        assert!(p.set("gate_reset", 1.5).is_err());
    }

    #[test]
    fn ground_line_recovers_offset_and_heading() {
        let cam = level_camera();
        for &(y0, slope) in &[(0.0, 0.0), (0.1, 0.0), (-0.07, 0.05), (0.03, -0.08)] {
            let g = ground_line(&image_line(&cam, y0, slope), [true; 4], &cam).unwrap();
            assert!((g.y0 - y0).abs() < 0.01, "{y0} {slope}: {g:?}");
            assert!((g.slope - slope).abs() < 0.01, "{y0} {slope}: {g:?}");
            assert!(g.points >= 3);
        }
        // A robot 10 cm left of the line sees it 10 cm to its right.
        let g = ground_line(&image_line(&cam, -0.1, 0.0), [true; 4], &cam).unwrap();
        assert!((g.offset() - 0.1).abs() < 0.01);
    }

    #[test]
    fn a_line_above_the_horizon_gives_nothing() {
        let cam = level_camera();
        let line = NavLine {
            rows: [0, 0, 1, 1],
            cols_q6: [208 * 64; 4],
        };
        assert!(ground_line(&line, [true; 4], &cam).is_none());
    }

    /// The ground line a robot at `o` sees of the row y = row(x) (odometry frame): the row points
    /// at forward distances 1.9 m and 6.5 m (the detector's J and I with this camera), each
    /// shifted sideways by `noise` (m).
    fn seen(o: Odometry, row: &dyn Fn(f32) -> f32, noise: [f32; 2]) -> GroundLine {
        let (s, c) = o.yaw.sin_cos();
        let mut pts = [(0.0f32, 0.0f32); 4];
        for (k, d) in [1.9f32, 6.5].into_iter().enumerate() {
            // Fixed-point iteration for the lateral position of the row at forward distance d.
            let mut ly = 0.0f32;
            for _ in 0..8 {
                let (x, y) = (o.x + c * d - s * ly, o.y + s * d + c * ly);
                ly += (row(x) - y) * c;
            }
            pts[k] = (d, ly + noise[k]);
        }
        let slope = (pts[1].1 - pts[0].1) / (pts[1].0 - pts[0].0);
        GroundLine {
            y0: pts[0].1 - slope * pts[0].0,
            slope,
            points: 2,
            range: (1.9, 6.5),
            pts,
            clipped: [false; 4],
        }
    }

    /// A small seeded generator of uniform noise in [-1, 1).
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((self.0 >> 40) as f32 / (1u64 << 23) as f32) - 1.0
        }
    }

    /// One step of `dt` seconds of a unicycle turning at `yaw_rate`, then moving at `speed`.
    fn advance(o: &mut Odometry, speed: f32, yaw_rate: f32, dt: f32) {
        o.yaw += yaw_rate * dt;
        o.x += speed * o.yaw.cos() * dt;
        o.y += speed * o.yaw.sin() * dt;
        o.distance += speed * dt;
    }

    /// Drives a unicycle with the controller along `row`, measured at 10 Hz with 0.1 s latency
    /// and uniform point noise of ±`noise` m. Returns (mean |e|, max |e|) over the last third and
    /// the distance made along x.
    fn drive(
        e0: f32,
        psi0: f32,
        speed: f32,
        row: &dyn Fn(f32) -> f32,
        noise: f32,
    ) -> (f32, f32, f32) {
        let c = Controller::new(ControlParams::default(), speed).unwrap();
        drive_biased(c, e0, psi0, row, noise, &|_| 0.0)
    }

    /// [`drive`] with controller `c`, each measured point moved by `bias(range)` m.
    fn drive_biased(
        c: Controller,
        e0: f32,
        psi0: f32,
        row: &dyn Fn(f32) -> f32,
        noise: f32,
        bias: &dyn Fn(f32) -> f32,
    ) -> (f32, f32, f32) {
        drive_traced(c, e0, psi0, row, noise, bias, &mut |_| {})
    }

    /// [`drive_biased`], showing `trace` the controller after each of the last third's steps.
    fn drive_traced(
        mut c: Controller,
        e0: f32,
        psi0: f32,
        row: &dyn Fn(f32) -> f32,
        noise: f32,
        bias: &dyn Fn(f32) -> f32,
        trace: &mut dyn FnMut(&Controller),
    ) -> (f32, f32, f32) {
        let mut o = Odometry {
            x: 0.0,
            y: row(0.0) + e0,
            yaw: psi0,
            distance: 0.0,
        };
        let mut rng = Lcg(7);
        let dt = 0.01;
        let steps = 3000;
        let (mut sum, mut n, mut worst) = (0.0f32, 0, 0.0f32);
        let mut pending: Option<(GroundLine, Odometry)> = None;
        for k in 0..steps {
            if k % 10 == 0 {
                if let Some((g, at)) = pending.take() {
                    c.observe(Measurement::Line(g), at, o);
                }
                let mut g = seen(o, row, [rng.next() * noise, rng.next() * noise]);
                for p in &mut g.pts {
                    p.1 += bias(p.0);
                }
                pending = Some((g, o));
                if k == 0 {
                    c.observe(Measurement::Line(g), o, o);
                }
            }
            let cmd = c.command(o);
            advance(&mut o, cmd.speed, cmd.yaw_rate, dt);
            if k > steps * 2 / 3 {
                let e = (o.y - row(o.x)).abs();
                sum += e;
                n += 1;
                worst = worst.max(e);
                trace(&c);
            }
        }
        (sum / n as f32, worst, o.x)
    }

    /// The default tuning without the start prior, for tests of what comes after the start:
    /// their robots do not start on the row.
    fn without_start_prior() -> ControlParams {
        ControlParams {
            start_sigma: 0.0,
            start_sigma_heading: 0.0,
            ..ControlParams::default()
        }
    }

    #[test]
    fn controller_converges_to_a_straight_line_from_offset_and_yaw() {
        // Starts well outside the start prior (2 cm, 0.8°): without it the robot is on the line
        // within 5 mm over the last third. With it the estimate leans toward the start pose
        // until the prior has faded (8 m): 2.3 cm at 6–9 m from 15 cm and 3° off at 0.3 m/s
        // (at 1 m/s the last third, 20–30 m, is past the fade: 0.006 mm).
        for &(e0, psi0) in &[(0.1, 0.0), (-0.15, 0.05), (0.0, -0.1)] {
            for speed in [0.3, 1.0] {
                for (p, bound) in [
                    (without_start_prior(), 0.005),
                    (ControlParams::default(), 0.03),
                ] {
                    let c = Controller::new(p, speed).unwrap();
                    let (_, worst, x) = drive_biased(c, e0, psi0, &|_| 0.0, 0.0, &|_| 0.0);
                    assert!(
                        worst < bound,
                        "{e0} {psi0} {speed}: {worst} (bound {bound})"
                    );
                    assert!(x > speed * 25.0, "made progress: {x}");
                }
            }
        }
    }

    #[test]
    fn the_rate_loop_takes_a_steady_platform_yaw_off_the_command_when_asked() {
        // A platform that turns 0.85 of what it is told plus 0.005 rad/s of its own (a rut or
        // a side slope), on a straight estimate that asks for no turn at 0.3 m/s.
        let dt = 0.01;
        let straight = Command {
            speed: 0.3,
            yaw_rate: 0.0,
        };
        let run = |p: &ControlParams| {
            let mut rl = RateLoop::default();
            let mut measured = 0.0;
            for _ in 0..6_000 {
                measured = 0.85 * rl.drive(straight, Some(0.0), measured, p, dt).yaw_rate + 0.005;
            }
            (rl.efficiency(p.rate_prior), measured)
        };
        let p = ControlParams::default();
        assert_eq!(p.rate_bias_tau, 0.0, "off by default");
        let (eta, measured) = run(&p);
        assert_eq!(
            (eta, measured),
            (1.0, 0.005),
            "off: the platform's own turn stays"
        );
        let on = ControlParams {
            rate_bias_tau: 5.0,
            ..p.clone()
        };
        let (eta, measured) = run(&on);
        assert!(
            measured.abs() < 2e-4,
            "60 s in, the platform turns {measured} rad/s"
        );
        // The command that cancels the bias is not read as a platform that does not turn.
        assert!(eta > 0.95, "efficiency {eta}");
        // Told to stand, it is not told to turn on the spot.
        let mut rl = RateLoop::default();
        for _ in 0..6_000 {
            rl.drive(straight, Some(0.0), 0.005, &on, dt);
        }
        let stand = Command::default();
        assert_eq!(rl.drive(stand, None, 0.005, &on, dt), stand);
    }

    #[test]
    fn the_rate_loop_learns_the_turn_deficit_and_adds_it_on_bends_only() {
        // A platform that turns 0.85 of what it is told, as RobotParams::default's; the gyro
        // reads last step's result. The controller asks 0.02 rad/s at 1 m/s on a bend of
        // 0.02 1/m.
        let dt = 0.01;
        let cmd = Command {
            speed: 1.0,
            yaw_rate: 0.02,
        };
        let drive = |p: &ControlParams, steps: usize| {
            let mut rl = RateLoop::default();
            let mut measured = 0.0;
            for _ in 0..steps {
                measured = 0.85 * rl.drive(cmd, Some(0.02), measured, p, dt).yaw_rate;
            }
            (rl, measured)
        };
        let p = ControlParams::default();
        assert_eq!(
            RateLoop::default().efficiency(p.rate_prior),
            1.0,
            "no evidence yet"
        );
        // With the default prior, 3 s of this bend leave the efficiency above 0.91; a long bend
        // brings it most of the way to 0.85, and with almost no prior all of the way.
        let (short, _) = drive(&p, 300);
        assert!(short.efficiency(p.rate_prior) > 0.91);
        let (long, _) = drive(&p, 20_000);
        let eta = long.efficiency(p.rate_prior);
        assert!(eta > 0.85 && eta < 0.9, "{eta}");
        let sure = ControlParams {
            rate_prior: 1e-6,
            ..p.clone()
        };
        let (mut rl, measured) = drive(&sure, 20_000);
        assert!((rl.efficiency(sure.rate_prior) - 0.85).abs() < 1e-3);
        assert!((measured - 0.02).abs() < 1e-4, "achieved {measured}");
        // A correction on a straight estimate passes unchanged, and so does everything with the
        // loop off.
        let turn = Command {
            speed: 1.0,
            yaw_rate: -0.05,
        };
        assert_eq!(rl.drive(turn, Some(0.0), 0.0, &sure, dt), turn);
        let off = ControlParams {
            rate_window: 0.0,
            ..p.clone()
        };
        assert_eq!(
            RateLoop::default().drive(cmd, Some(0.02), 0.0, &off, dt),
            cmd
        );
        assert_eq!(
            rl.efficiency_in_use(&off),
            None,
            "nothing to log with the loop off"
        );
        assert_eq!(
            rl.efficiency_in_use(&sure),
            Some(rl.efficiency(sure.rate_prior))
        );
        // A platform that does not turn at all gives the bounded efficiency, not a blow-up.
        let mut stuck = RateLoop::default();
        for _ in 0..20_000 {
            stuck.drive(cmd, Some(0.02), 0.0, &sure, dt);
        }
        assert_eq!(stuck.efficiency(sure.rate_prior), EFFICIENCY_RANGE.0);
    }

    #[test]
    fn the_steering_ramps_in_over_the_start_ramp() {
        // The same estimate (the row 10 cm to the left), commanded from the same pose, at
        // growing distances from the first estimate.
        let at = |distance: f32| Odometry {
            x: 0.0,
            y: -0.1,
            yaw: 0.0,
            distance,
        };
        let yaw_rate = |ramp: f32, d: f32| {
            let mut c = Controller::new(
                ControlParams {
                    start_ramp: ramp,
                    ..without_start_prior()
                },
                1.0,
            )
            .unwrap();
            // The same line again where the command is taken, so the gate still tracks.
            for o in [at(0.0), at(d)] {
                c.observe(Measurement::Line(seen(o, &|_| 0.0, [0.0; 2])), o, o);
            }
            c.command(at(d)).yaw_rate
        };
        let full = yaw_rate(0.0, 0.0);
        assert!(full > 0.01, "{full}");
        for (d, share) in [(0.0, START_GAIN), (1.0, 0.625), (2.0, 1.0), (5.0, 1.0)] {
            let got = yaw_rate(2.0, d) / full;
            assert!(
                (got - share).abs() < 1e-4,
                "{d}: {got} of the command, not {share}"
            );
            assert_eq!(yaw_rate(0.0, d), full);
        }
    }

    #[test]
    fn the_start_prior_damps_a_bad_first_frame_and_then_fades() {
        let controller = |p: ControlParams| Controller::new(p, 1.0).unwrap();
        let at = |x: f32| Odometry {
            x,
            y: 0.0,
            yaw: 0.0,
            distance: x,
        };
        // A straight row 3 cm to the left; the first frame sees it 9 cm to the left.
        let first = |c: &mut Controller| {
            c.observe(
                Measurement::Line(seen(at(0.0), &|_| 0.03, [0.06; 2])),
                at(0.0),
                at(0.0),
            );
            -c.errors(at(0.0)).unwrap().0
        };
        let (mut off, mut on) = (
            controller(without_start_prior()),
            controller(ControlParams::default()),
        );
        let (free, held) = (first(&mut off), first(&mut on));
        assert!((free - 0.09).abs() < 1e-3, "{free}");
        assert!(
            held.abs() < 0.045,
            "the prior holds the first estimate, {held} m"
        );
        // Good frames for 40 m: the prior fades over its 8 m, and the estimates agree again.
        for k in 1..=400 {
            let o = at(0.1 * k as f32);
            for c in [&mut off, &mut on] {
                c.observe(Measurement::Line(seen(o, &|_| 0.03, [0.0; 2])), o, o);
            }
        }
        let end = at(40.0);
        let (a, b) = (off.errors(end).unwrap(), on.errors(end).unwrap());
        assert!(
            (a.0 - b.0).abs() < 1e-4 && (a.1 - b.1).abs() < 1e-5,
            "{a:?} {b:?}"
        );
    }

    #[test]
    fn the_start_prior_agrees_with_a_bend() {
        // On a 40 m arc the first frame's chord says little of the bend; the prior, on the
        // robot's start pose along its tangent, says the rest.
        let r = 40.0f32;
        let row = |x: f32| r - (r * r - x * x).max(0.0).sqrt();
        let start = Odometry::default();
        let first_curvature = |p: ControlParams| {
            let mut c = Controller::new(p, 1.0).unwrap();
            c.observe(Measurement::Line(seen(start, &row, [0.0; 2])), start, start);
            c.curvature().unwrap()
        };
        let (free, held) = (
            first_curvature(without_start_prior()),
            first_curvature(ControlParams::default()),
        );
        assert!(
            (held - 1.0 / r).abs() < 0.5 * (free - 1.0 / r).abs(),
            "{free} {held}"
        );
    }

    #[test]
    fn controller_averages_point_noise_away() {
        // ±15 cm of independent noise per point and frame (the detector's J jitter).
        for speed in [0.3, 1.0] {
            let (mean, worst, _) = drive(0.03, 0.02, speed, &|_| 0.0, 0.15);
            assert!(mean < 0.02, "{speed}: mean {mean}");
            assert!(worst < 0.05, "{speed}: worst {worst}");
        }
    }

    #[test]
    fn a_long_curvature_fit_steadies_the_bend() {
        // Noisy chords of a 40 m arc: over the 4 m bend window alone the curvature wanders; the
        // long fit's prior holds it near the arc's. On white noise that costs some cross-track
        // (1.65 → 1.91 cm; the gain in the sweeps is on frames whose errors last for metres:
        // sim/README.md, session 26), so the robot need only follow within a bound.
        let run = |p: ControlParams| {
            let c = Controller::new(p, 1.0).unwrap();
            let (mut sum, mut n) = (0.0f32, 0);
            let (mean, _, _) = drive_traced(c, 0.0, 0.0, &arc(40.0), 0.15, &|_| 0.0, &mut |c| {
                if let Some(k) = c.curvature() {
                    sum += (k - 1.0 / 40.0).powi(2);
                    n += 1;
                }
            });
            ((sum / n as f32).sqrt(), mean)
        };
        let short = ControlParams {
            curvature_window: 0.0,
            ..ControlParams::default()
        };
        let (k_short, e_short) = run(short);
        let (k_long, e_long) = run(ControlParams::default());
        assert!(
            k_long < 0.4 * k_short,
            "curvature RMS error {k_long} vs {k_short}"
        );
        assert!(
            e_long < 0.025,
            "mean cross-track {e_long} (short window: {e_short})"
        );
    }

    #[test]
    fn on_a_straight_row_the_long_curvature_fit_changes_nothing() {
        // Its curvature is near zero there, so the prior stays the loose one at zero, and the
        // window keeps its points as without it: the same track to the bit.
        let straight = |_: f32| 0.0;
        let with = |cw: f32| {
            let p = ControlParams {
                curvature_window: cw,
                ..ControlParams::default()
            };
            drive_biased(
                Controller::new(p, 1.0).unwrap(),
                0.1,
                0.05,
                &straight,
                0.05,
                &|_| 0.0,
            )
        };
        assert_eq!(with(0.0), with(ControlParams::default().curvature_window));
    }

    #[test]
    fn a_gyro_bias_bends_the_odometry_frame_and_the_fit_takes_it_up() {
        // A straight row driven at 0.3 m/s for 100 s with a gyro 0.025°/s off (2.5 times the
        // simulated residual's spread): in the odometry frame the row is an arc of curvature
        // bias / speed, and the quadratic fit takes that up. What it cannot take up: each
        // frame's points lie on the tangent at its capture pose, outside the arc the robot
        // then drives by κ·r²/2, so the robot settles 1–2 cm to the outside (with points at
        // 1.9 and 6.5 m weighted as on a straight row, κ times their weighted r² of 17 m², over
        // 2, is 1.2 cm).
        let speed = 0.3;
        for bias in [0.025f32, -0.025].map(f32::to_radians) {
            let mut c = Controller::new(ControlParams::default(), speed).unwrap();
            let (mut truth, mut odo) = (Odometry::default(), Odometry::default());
            let mut pending: Option<(GroundLine, Odometry)> = None;
            let dt = 0.01;
            for k in 0..10_000 {
                if k % 10 == 0 {
                    if let Some((g, at)) = pending.take() {
                        c.observe(Measurement::Line(g), at, odo);
                    }
                    pending = Some((seen(truth, &|_| 0.0, [0.0; 2]), odo));
                }
                let cmd = c.command(odo);
                advance(&mut truth, cmd.speed, cmd.yaw_rate, dt);
                advance(&mut odo, cmd.speed, cmd.yaw_rate + bias, dt);
            }
            let apparent = bias / speed;
            let kappa = c.curvature().unwrap();
            assert!(
                (kappa - apparent).abs() < 0.15 * apparent.abs(),
                "fit {kappa} 1/m, apparent {apparent} 1/m"
            );
            // Off to the outside of the apparent arc: right of the row for a left-turning bias.
            let off = truth.y * bias.signum();
            assert!((-0.02..-0.01).contains(&off), "{} m off", truth.y);
            assert!(
                truth.yaw.abs() < 0.1f32.to_radians(),
                "{}°",
                truth.yaw.to_degrees()
            );
        }
    }

    #[test]
    fn controller_follows_a_40_m_arc() {
        for r in [40.0f32, -40.0] {
            let row = move |x: f32| r.signum() * (r.abs() - (r * r - x * x).max(0.0).sqrt());
            for speed in [0.3, 1.0] {
                let (mean, worst, _) = drive(0.0, 0.0, speed, &row, 0.0);
                assert!(mean < 0.01, "{r} {speed}: mean {mean}");
                assert!(worst < 0.02, "{r} {speed}: worst {worst}");
            }
        }
    }

    /// Every frame's points biased as a straight fit of a 50 m arc would be (outside the bend far
    /// out): the controller that knows the bias drives nearer the row than one that does not.
    #[test]
    fn a_known_chord_bias_is_taken_off_on_a_bend() {
        let r = 50.0f32;
        let row = arc(r);
        let table = [(1.0, -0.3), (1.9, 0.6), (4.0, -2.0), (6.5, -9.0)];
        let chord = ChordBias::uniform(table);
        let bias = move |x: f32| chord.at(Side::Centre, x, 1.0 / r);
        let run = |correction: f32| {
            let p = ControlParams {
                chord_correction: correction,
                ..ControlParams::default()
            };
            let mut c = Controller::new(p, 1.0).unwrap();
            c.set_chord_bias(chord);
            drive_biased(c, 0.0, 0.0, &row, 0.0, &bias)
        };
        let (plain, _, _) = run(0.0);
        let (corrected, worst, _) = run(1.0);
        assert!(plain > 0.01, "the bias should matter: {plain} m");
        assert!(
            corrected < 0.5 * plain,
            "{corrected} m corrected vs {plain} m"
        );
        assert!(worst < 0.03, "worst {worst} m");
    }

    #[test]
    fn fit_recovers_a_quadratic_and_rejects_one_abscissa() {
        let at = Frame2 {
            x: 1.0,
            y: -2.0,
            yaw: 0.3,
        };
        let pts: Vec<OdoPoint> = (0..12)
            .map(|k| {
                let x = k as f32 * 0.6;
                let (ox, oy) = at.lift((x, 0.1 - 0.05 * x + 0.01 * x * x));
                OdoPoint {
                    x: ox,
                    y: oy,
                    w: 100.0,
                    seen_at: 0.0,
                    cam: (at.x, at.y),
                    edge: false,
                }
            })
            .collect();
        let (f, _) = fit_row(&pts, None, at, (0.0, 1.0), None).unwrap();
        assert!((f.a - 0.1).abs() < 1e-3, "{f:?}");
        assert!((f.b + 0.05).abs() < 1e-3, "{f:?}");
        assert!((f.c - 0.01).abs() < 1e-3, "{f:?}");
        // A tight prior wins over the points, and pulls c towards its mean, not towards 0.
        let (held, _) = fit_row(&pts, None, at, (0.02, 1e-5), None).unwrap();
        assert!((held.c - 0.02).abs() < 1e-4, "{held:?}");
        let same_x: Vec<OdoPoint> = pts.iter().map(|p| OdoPoint { x: 3.0, ..*p }).collect();
        assert!(
            fit_row(
                &same_x,
                None,
                Frame2::of(Odometry::default()),
                (0.0, 1.0),
                None
            )
            .is_none()
        );
    }

    /// The 4×4 solver against the systems it was built from: seeded symmetric positive-definite
    /// matrices (AᵀA + I) and known solutions; a singular one gives None.
    #[test]
    fn solve4_recovers_known_solutions() {
        let mut rng = Lcg(7);
        for _ in 0..200 {
            let a: [[f64; 4]; 4] =
                std::array::from_fn(|_| std::array::from_fn(|_| f64::from(rng.next())));
            let m: [[f64; 4]; 4] = std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    (0..4).map(|k| a[k][i] * a[k][j]).sum::<f64>() + f64::from(u8::from(i == j))
                })
            });
            let x: [f64; 4] = std::array::from_fn(|_| 10.0 * f64::from(rng.next()));
            let v: [f64; 4] = std::array::from_fn(|i| (0..4).map(|j| m[i][j] * x[j]).sum());
            let got = solve4(m, v).expect("positive definite");
            for (g, want) in got.iter().zip(&x) {
                assert!(
                    (g - want).abs() < 1e-9 * (1.0 + want.abs()),
                    "{got:?} vs {x:?}"
                );
            }
        }
        let mut singular = [[1.0f64; 4]; 4];
        singular[0][0] = 2.0;
        assert_eq!(solve4(singular, [1.0; 4]), None);
    }

    #[test]
    fn clipped_chords_are_not_used() {
        let w = 416;
        let hi = (w as i32 - 1) * ONE_PX;
        // I inside; J's left vertex x8 on the border; K's right vertex x4 on it; L both.
        let oct = Octagon {
            x: [
                150 * ONE_PX,
                260 * ONE_PX,
                390 * ONE_PX,
                hi,
                hi,
                0,
                0,
                20 * ONE_PX,
            ],
        };
        assert_eq!(unclipped_points(&oct, w), [true, true, false, false]);
        let oct = Octagon {
            x: [150 * ONE_PX, 260 * ONE_PX, 390 * ONE_PX, hi, hi, 0, 0, 0],
        };
        assert_eq!(unclipped_points(&oct, w), [true, false, false, false]);
    }

    fn straight_ahead() -> GroundLine {
        seen(Odometry::default(), &|_| 0.0, [0.0, 0.0])
    }

    /// Drives 14 m of a 50 m arc whose far end opens 10 m in; from there every frame sees the
    /// row as the straight tangent at the robot (the last shrubs and the headland), turned by
    /// `turn` (rad) about the robot. The worst distance from the row after the cue, and the
    /// curvature the cue held.
    fn past_the_cue(p: ControlParams, turn: f32) -> (f32, Option<f32>) {
        let r = 50.0f32;
        let row = arc(r);
        let slope = move |x: f32| x / (r * r - x * x).max(1e-6).sqrt();
        let mut c = Controller::new(p, 1.0).unwrap();
        let mut o = Odometry::default();
        let (dt, mut worst, mut frozen) = (0.01, 0.0f32, None);
        for k in 0..1400 {
            let open = o.distance > 10.0;
            if k % 10 == 0 {
                c.observe_far_width(Some(if open { 4.0 } else { 1.2 }));
                let (x0, y0) = (o.x, row(o.x));
                let turned = (slope(x0).atan() + turn).tan();
                let tangent = move |x: f32| y0 + turned * (x - x0);
                let g = if open {
                    seen(o, &tangent, [0.0; 2])
                } else {
                    seen(o, &row, [0.0; 2])
                };
                c.observe(Measurement::Line(g), o, o);
                frozen = frozen.or(c.frozen_curvature());
            }
            let cmd = c.command(o);
            advance(&mut o, cmd.speed, cmd.yaw_rate, dt);
            if open {
                worst = worst.max((o.y - row(o.x)).abs());
            }
        }
        (worst, frozen)
    }

    /// Holding the curvature from before the cue keeps the robot on the arc; following the
    /// tangent frames does not.
    #[test]
    fn an_open_far_end_holds_the_curvature() {
        let with = |far_open_factor: f32, far_open_blind: f32| ControlParams {
            far_open_factor,
            far_open_blind,
            ..ControlParams::default()
        };
        let (followed, none) = past_the_cue(with(0.0, 0.0), 0.0);
        let (held, frozen) = past_the_cue(with(1.5, 0.0), 0.0);
        assert_eq!(none, None, "factor 0 never freezes");
        let k = frozen.expect("the cue froze the curvature");
        assert!((k - 0.02).abs() < 0.004, "frozen at {k} 1/m, row 0.02");
        assert!(
            followed > 0.04,
            "the tangent frames should matter: {followed} m"
        );
        assert!(
            held < 0.5 * followed,
            "{held} m held vs {followed} m followed"
        );
        assert!(held < 0.03, "held {held} m");
    }

    /// Frames past the cue that are also turned 3° out of the bend: their near points pass the
    /// tight gate and turn a refined estimate with them (5.5 cm off); the estimate from before
    /// the cue stays on the arc (0.6 cm).
    #[test]
    fn on_a_bend_the_estimate_from_before_the_cue_is_kept() {
        let turn = -3f32.to_radians();
        let refined = past_the_cue(
            ControlParams {
                far_open_blind: 0.0,
                ..ControlParams::default()
            },
            turn,
        )
        .0;
        let kept = past_the_cue(ControlParams::default(), turn).0;
        assert!(
            refined > 0.04,
            "the turned frames should matter: {refined} m"
        );
        assert!(kept < 0.5 * refined, "{kept} m kept vs {refined} m refined");
        assert!(kept < 0.015, "kept {kept} m");
    }

    /// Drives 16.1 m of a 50 m arc (1/50 m) whose far end opens 16 m in. From 12 m to the cue
    /// every frame sees the row ahead of the robot bend half as much (the last crowns of a
    /// bent row's end, straightening its frames' lines). The curvature the cue holds.
    fn straightening_before_the_cue(p: ControlParams) -> f32 {
        let r = 50.0f32;
        let row = arc(r);
        let slope = move |x: f32| x / (r * r - x * x).max(1e-6).sqrt();
        let mut c = Controller::new(p, 1.0).unwrap();
        let mut o = Odometry::default();
        for k in 0..1610 {
            let open = o.distance > 16.0;
            if k % 10 == 0 {
                c.observe_far_width(Some(if open { 4.0 } else { 1.2 }));
                let g = if o.distance > 12.0 {
                    let (x0, y0, s0) = (o.x, row(o.x), slope(o.x));
                    let half = move |x: f32| y0 + s0 * (x - x0) + 0.25 / r * (x - x0).powi(2);
                    seen(o, &half, [0.0; 2])
                } else {
                    seen(o, &row, [0.0; 2])
                };
                c.observe(Measurement::Line(g), o, o);
            }
            let cmd = c.command(o);
            advance(&mut o, cmd.speed, cmd.yaw_rate, 0.01);
        }
        c.frozen_curvature().expect("the cue fired")
    }

    /// At the cue on a bend the curvature held is the long fit's, whose 12 m of points saw the
    /// straightened frames for 2 m of 12; the short window saw them for 2 m of 4, and its
    /// curvature prior (the long fit's) did not hold it. Measured: 0.0175 against 0.0167 1/m.
    /// The far points of the straightened frames lever both fits, so the gain is a quarter of
    /// the error, not most of it.
    #[test]
    fn the_long_fit_is_held_at_the_cue() {
        let with = |far_open_long: f32| ControlParams {
            far_open_long,
            ..ControlParams::default()
        };
        let short = straightening_before_the_cue(with(0.0));
        let long = straightening_before_the_cue(with(1.0));
        assert!(
            short < 0.9 / 50.0,
            "the straightened frames should matter: {short} 1/m"
        );
        assert!(
            (long - 0.02).abs() < 0.85 * (short - 0.02).abs(),
            "held {long} 1/m long vs {short} short on a 0.02 1/m row"
        );
    }

    /// Drives 20 m of a straight row seen by a camera 0.42 m ahead and knocked `knock` (rad) to
    /// the left on its mount, which the controller does not know: every frame's points are
    /// turned by −knock about the camera, less the mount's yaw the controller has learnt (as
    /// closed_loop casts frames through it). With `skewed` every frame comes as its right edge,
    /// with (`Some(true)`) or without its centre line for the mount, as closed_loop sends a
    /// frame whose edges disagree. The mean |offset| over the last 10 m and the mount's yaw
    /// learnt.
    fn knocked(p: ControlParams, knock: f32, skewed: Option<bool>) -> (f32, Option<f32>) {
        let ahead = 0.42;
        let mut c = Controller::new(p, 1.0).unwrap();
        c.set_camera_ahead(ahead);
        let mut o = Odometry::default();
        let (mut sum, mut n) = (0.0f32, 0u32);
        for step in 0..2000 {
            if step % 10 == 0 {
                let (s, k) = (c.mount_yaw() - knock).sin_cos();
                let mut g = seen(o, &|_| 0.0, [0.0; 2]);
                for pt in g.pts.iter_mut().take(g.points) {
                    let (dx, dy) = (pt.0 - ahead, pt.1);
                    *pt = (ahead + k * dx - s * dy, s * dx + k * dy);
                }
                let slope = (g.pts[1].1 - g.pts[0].1) / (g.pts[1].0 - g.pts[0].0);
                (g.slope, g.y0) = (slope, g.pts[0].1 - slope * g.pts[0].0);
                let m = match skewed {
                    None => Measurement::Line(g),
                    Some(with_centre) => Measurement::Edge {
                        line: shifted_by(g, -c.half_width()),
                        left: false,
                        centre: with_centre.then_some(g),
                    },
                };
                c.observe(m, o, o);
            }
            let cmd = c.command(o);
            advance(&mut o, cmd.speed, cmd.yaw_rate, 0.01);
            if o.distance > 10.0 {
                (sum, n) = (sum + o.y.abs(), n + 1);
            }
        }
        (sum / n.max(1) as f32, c.mount_yaw_learnt())
    }

    /// A knocked camera turns the frames and the robot follows them off the row; learning the
    /// camera's yaw on its mount while driving finds the knock and keeps the robot on.
    #[test]
    fn a_knocked_camera_is_found_while_driving() {
        let knock = 4f32.to_radians();
        // Lone edges for all 20 m: no limit on them, which would stop the robot 4 m in.
        let learn = ControlParams {
            one_edge_max_run: 0.0,
            ..ControlParams::default()
        };
        let (off, none) = knocked(
            ControlParams {
                mount_yaw_trigger: 0.0,
                ..learn.clone()
            },
            knock,
            None,
        );
        assert_eq!(none, None, "nothing is learnt with the trigger at 0");
        let (on, yaw) = knocked(learn.clone(), knock, None);
        let yaw = yaw.expect("an estimate");
        assert!(off > 0.05, "the knock should matter: {off} m");
        assert!(
            on < 0.25 * off,
            "{on} m with the yaw estimated vs {off} m without"
        );
        assert!(
            (yaw - knock).abs() < 0.2 * knock,
            "estimated {}° for a {}° knock",
            yaw.to_degrees(),
            knock.to_degrees()
        );
        // Frames taken as their one edge: the edges tell nothing of the mount (a pitched
        // camera casts them out by a share of the half width that grows with range), but a
        // skewed frame's centre line does.
        let (edges, yaw) = knocked(learn.clone(), knock, Some(false));
        assert_eq!(yaw, None, "edges alone teach nothing");
        assert!(edges > 0.05, "{edges} m");
        let (centres, yaw) = knocked(learn.clone(), knock, Some(true));
        assert!(centres < 0.25 * edges, "{centres} m vs {edges} m");
        assert!(
            yaw.is_some_and(|y| (y - knock).abs() < 0.2 * knock),
            "{yaw:?}"
        );
        // On a camera that sits true the estimate stays near zero and the robot on the row.
        let (true_on, yaw) = knocked(learn, 0.0, None);
        assert!(true_on < 0.005, "{true_on} m");
        assert!(
            yaw.is_some_and(|y| y.abs() < 0.2f32.to_radians()),
            "{yaw:?}"
        );
    }

    /// The mount's yaw is a running mean over driving, applied only past its trigger (raised
    /// over the first metres) and let go below half of it.
    #[test]
    fn the_mount_is_learnt_past_its_trigger() {
        let (trigger, span) = (0.035, 8.0);
        // 1.4 × the trigger: not over the first 2 m (√2 × it there), then at once.
        let mut early = MountYaw::default();
        let mut d = 0.0;
        while early.learn(1.4 * trigger, d, span, trigger, span) == 0.0 {
            d += 0.1;
        }
        assert!((2.0..2.2).contains(&d), "applied from {d} m");
        let mut m = MountYaw::default();
        // A sound mount's small estimates are learnt, never applied.
        for k in 0..100 {
            assert_eq!(m.learn(0.02, k as f32 * 0.1, span, trigger, span), 0.0);
        }
        assert!((m.learnt().unwrap() - 0.02).abs() < 1e-6);
        // A knock pulls the mean over the trigger within the span and is applied whole.
        let mut turned = 0.0;
        let mut d = 10.0;
        while m.learnt().unwrap() < trigger {
            turned += m.learn(0.06, d, span, trigger, span);
            d += 0.1;
            assert!(d < 18.0, "the knock should be found within the span");
        }
        assert_eq!(turned, m.learnt().unwrap());
        // The mean falling below the trigger keeps it applied; below half of it lets go.
        while m.learnt().unwrap() > 0.5 * trigger {
            m.learn(0.0, d, span, trigger, span);
            assert!(m.learnt().unwrap() <= 0.5 * trigger || m.applied != 0.0);
            d += 0.1;
        }
        m.learn(0.0, d, span, trigger, span);
        assert_eq!(m.applied, 0.0);
        // Standing still (no driving) changes nothing.
        let before = m;
        m.learn(0.3, d, span, trigger, span);
        assert_eq!(m.learnt(), before.learnt());
        // After 5 m without an estimate, one from a window seen from one spot counts for
        // nothing; one seen over a metre counts for that metre.
        m.learn(0.3, d + 5.0, 0.0, trigger, span);
        assert_eq!(m.learnt(), before.learnt());
        m.learn(0.3, d + 10.0, 1.0, trigger, span);
        let want = before.mean + (0.3 - before.mean) / span;
        assert!(
            (m.learnt().unwrap() - want).abs() < 1e-6,
            "{:?}",
            m.learnt()
        );
    }

    /// The estimate bends 1/50 m all along, but only one robot drives the bend: the other's
    /// odometry runs straight (a knocked camera shows such a phantom bend). At the far-open cue
    /// only the first keeps its estimate and takes a frame 30 cm off as "the row is there"; the
    /// second's tight gate drops that frame.
    #[test]
    fn only_a_bend_the_robot_drives_keeps_the_estimate_at_the_cue() {
        let r = 50.0f32;
        let row = arc(r);
        let cue_takes_a_shifted_frame = |on_the_arc: bool| {
            let mut c = Controller::new(ControlParams::default(), 1.0).unwrap();
            let pose = |s: f32| {
                if on_the_arc {
                    Odometry {
                        x: r * (s / r).sin(),
                        y: r * (1.0 - (s / r).cos()),
                        yaw: s / r,
                        distance: s,
                    }
                } else {
                    along(s)
                }
            };
            for k in 0..=80 {
                let o = pose(k as f32 * 0.1);
                c.observe_far_width(Some(1.2));
                c.observe(Measurement::Line(seen(o, &row, [0.0; 2])), o, o);
                c.command(o);
            }
            let k = c.curvature().unwrap();
            assert!((k - 1.0 / r).abs() < 0.005, "estimate bends {k} 1/m");
            c.observe_far_width(Some(4.0));
            let o = pose(8.1);
            let shifted = move |x: f32| row(x) + 0.3;
            c.observe(Measurement::Line(seen(o, &shifted, [0.0; 2])), o, o)
        };
        assert!(cue_takes_a_shifted_frame(true), "a driven bend is kept");
        assert!(!cue_takes_a_shifted_frame(false), "a phantom bend is not");
    }

    /// A row bending left on a circle of radius `r` from the origin along x: its y at x.
    fn arc(r: f32) -> impl Fn(f32) -> f32 + Copy {
        move |x| r - (r * r - x * x).max(0.0).sqrt()
    }

    /// The odometry of a robot `d` metres along the x axis.
    fn along(d: f32) -> Odometry {
        Odometry {
            x: d,
            y: 0.0,
            yaw: 0.0,
            distance: d,
        }
    }

    /// A controller with a straight estimate along x from the origin, in the tracking gate.
    fn tracking() -> Controller {
        let mut c = Controller::new(ControlParams::default(), 1.0).unwrap();
        c.observe(Measurement::Line(straight_ahead()), along(0.0), along(0.0));
        c.command(along(0.0));
        c
    }

    #[test]
    fn a_corridor_wide_far_end_releases_the_hold() {
        let mut c = tracking();
        // Released on the first narrow frame; the driving it can need is the next test's.
        c.params.far_open_release = 0.0;
        c.observe_far_width(Some(1.2));
        assert_eq!(c.frozen_curvature(), None, "1.2 m is a corridor's far end");
        c.observe_far_width(Some(2.5));
        assert!(
            c.frozen_curvature().is_some(),
            "2.5 m is past 1.5 corridor widths"
        );
        c.observe_far_width(None);
        c.observe_far_width(Some(f32::NAN));
        assert!(
            c.frozen_curvature().is_some(),
            "no measurement changes nothing"
        );
        c.observe_far_width(Some(1.0));
        assert_eq!(c.frozen_curvature(), None);
    }

    #[test]
    fn the_hold_is_released_only_after_some_driving_with_a_narrow_far_end() {
        let mut c = Controller::new(
            ControlParams {
                far_open_release: 0.5,
                ..ControlParams::default()
            },
            1.0,
        )
        .unwrap();
        let mut d = 0.0;
        let mut drive_to = |c: &mut Controller, to: f32| {
            while d < to {
                d += 0.05;
                c.observe(Measurement::Line(straight_ahead()), along(d), along(d));
                c.command(along(d));
            }
        };
        drive_to(&mut c, 3.0);
        c.observe_far_width(Some(2.5));
        assert!(c.frozen_curvature().is_some());
        c.observe_far_width(Some(1.2));
        drive_to(&mut c, 3.3);
        c.observe_far_width(Some(1.2));
        assert!(c.frozen_curvature().is_some(), "0.3 m of a narrow far end");
        c.observe_far_width(Some(2.5));
        drive_to(&mut c, 3.6);
        c.observe_far_width(Some(1.2));
        drive_to(&mut c, 3.85);
        c.observe_far_width(Some(1.2));
        assert!(
            c.frozen_curvature().is_some(),
            "an open frame starts the distance again: 0.85 m since the first narrow one"
        );
        drive_to(&mut c, 4.35);
        c.observe_far_width(Some(1.2));
        assert_eq!(c.frozen_curvature(), None, "0.75 m of a narrow far end");
        // A robot that has stopped releases at once.
        c.observe_far_width(Some(2.5));
        c.gate = Gate::Stopped;
        c.observe_far_width(Some(1.2));
        assert_eq!(c.frozen_curvature(), None, "stopped");
    }

    #[test]
    fn a_frame_whose_edges_disagree_counts_as_its_better_edge() {
        let o = along(0.0);
        let edge = |y: f32, slope: f32| Some(seen(o, &move |x| y + slope * (x - 1.9), [0.0; 2]));
        let (left, right) = (edge(0.65, 0.0), edge(-0.65, 0.0));
        // The octagon's left side beside a gap: from the corridor's far end to the image's corner.
        let (left_skewed, right_skewed) = (edge(0.65, 0.12), edge(-0.65, -0.12));
        let with = |limit_deg: f32| {
            let p = ControlParams {
                edge_skew_max: limit_deg.to_radians(),
                ..ControlParams::default()
            };
            let mut c = Controller::new(p, 1.0).unwrap();
            for _ in 0..3 {
                c.observe(Measurement::Line(straight_ahead()), o, o);
            }
            c
        };
        // The centre line such a frame gives beside a gap: 20 cm and 3.4° off.
        let off_centre = edge(0.2, 0.06).unwrap();
        let off = with(0.0);
        assert_eq!(
            off.skewed_sides(&[left_skewed, right], &off_centre, o),
            None,
            "no check"
        );
        let c = with(4.0);
        assert_eq!(
            c.skewed_sides(&[left, right], &straight_ahead(), o),
            None,
            "parallel edges"
        );
        assert_eq!(
            c.skewed_sides(&[left_skewed, None], &off_centre, o),
            None,
            "one side only"
        );
        assert_eq!(
            c.skewed_sides(&[left_skewed, right], &off_centre, o),
            Some([None, right])
        );
        assert_eq!(
            c.skewed_sides(&[left, right_skewed], &off_centre, o),
            Some([left, None])
        );
        // Both 3.4° off the estimate, so both plausible: the left one is kept on a tie.
        let (l, r) = (edge(0.65, 0.06), edge(-0.65, -0.06));
        assert_eq!(c.skewed_sides(&[l, r], &off_centre, o), Some([l, None]));
        // Both 7° off: neither edge is used, nor the frame, unless its centre line is the
        // estimate's (both edges turned alike, as the last shrubs before a row's end).
        assert_eq!(
            c.skewed_sides(&[left_skewed, right_skewed], &off_centre, o),
            Some([None, None])
        );
        assert_eq!(
            c.skewed_sides(&[left_skewed, right_skewed], &straight_ahead(), o),
            None
        );
        let turned = edge(0.0, 0.08).unwrap();
        assert_eq!(
            c.skewed_sides(&[left_skewed, right_skewed], &turned, o),
            Some([None, None]),
            "a centre line 4.6° off"
        );
    }

    #[test]
    fn on_a_bend_the_edges_may_disagree_more() {
        // Frames along a 50 m arc bend the estimate (0.02 1/m, past half of `curvature_ref`).
        let r = 50.0f32;
        let row = arc(r);
        let on_arc = |d: f32| Odometry {
            x: d,
            y: row(d),
            yaw: (d / r).asin(),
            distance: d,
        };
        let bent = |limit_deg: f32| {
            let p = ControlParams {
                edge_skew_bent: limit_deg.to_radians(),
                ..ControlParams::default()
            };
            let mut c = Controller::new(p, 1.0).unwrap();
            for k in 0..=20 {
                let o = on_arc(0.2 * k as f32);
                c.observe(Measurement::Line(seen(o, &row, [0.0; 2])), o, o);
            }
            c
        };
        let o = on_arc(4.0);
        let edge = |y: f32, slope: f32| {
            Some(GroundLine {
                y0: y,
                slope,
                ..straight_ahead()
            })
        };
        let c = bent(8.0);
        assert!(
            c.turn_seen() > 0.5 * c.params.curvature_ref,
            "{}",
            c.turn_seen()
        );
        // Edges 6° apart: flagged on a straight row (4°), not on this bend (8°). The frames'
        // centre line is 50 cm off, so a flagged frame is never used whole.
        let far = edge(0.5, 0.0).unwrap();
        let six = [edge(0.65, 0.0), edge(-0.65, 6f32.to_radians().tan())];
        assert_eq!(c.skewed_sides(&six, &far, o), None, "6° on a bend");
        assert!(
            tracking().skewed_sides(&six, &far, along(0.0)).is_some(),
            "6° straight"
        );
        let ten = [edge(0.65, 0.0), edge(-0.65, 10f32.to_radians().tan())];
        assert!(c.skewed_sides(&ten, &far, o).is_some(), "10° on a bend");
        assert_eq!(
            bent(0.0).skewed_sides(&ten, &far, o),
            None,
            "no check on bends"
        );
    }

    #[test]
    fn the_corridor_width_holds_while_the_far_end_is_open() {
        let mut c = tracking();
        c.params.far_open_release = 0.0;
        c.observe_half_width(0.7);
        let before = c.half_width();
        assert!(before > 0.65, "a corridor-wide measurement moves it");
        c.observe_far_width(Some(2.5));
        // Beside a gap the far edge recedes a little each frame.
        for i in 0..20 {
            c.observe_half_width(before + 0.02 * i as f32);
        }
        assert_eq!(c.half_width(), before);
        c.observe_far_width(Some(1.2));
        c.observe_half_width(0.8);
        assert!(c.half_width() > before, "released with the far end");
    }

    #[test]
    fn far_width_grows_with_the_octagons_top_edge() {
        // The robot's mount: 32° down, so the first image row meets the ground (about 6.6 m).
        let cam = Camera::new(
            Intrinsics::default(),
            CameraPose {
                position: Vec3::new(0.42, 0.0, 0.6),
                yaw: 0.0,
                pitch: 32f32.to_radians(),
                roll: 0.0,
            },
        )
        .unwrap();
        assert_eq!(
            far_width(&Octagon::default(), &level_camera()),
            None,
            "row 0 above the ground"
        );
        let px = |c: i32| c * ONE_PX;
        let top = |a: i32, b: i32| Octagon {
            x: [px(a), px(b), 0, 0, 0, 0, 0, 0],
        };
        let narrow = far_width(&top(188, 228), &cam).unwrap();
        let wide = far_width(&top(100, 316), &cam).unwrap();
        assert!(narrow > 0.3 && narrow < 3.0, "{narrow} m");
        assert!(wide > 4.0 * narrow, "{wide} m vs {narrow} m");
        assert_eq!(far_width(&top(200, 200), &cam), Some(0.0));
    }

    #[test]
    fn gating_holds_then_slows_then_stops_and_resumes() {
        let mut c = Controller::new(ControlParams::default(), 1.0).unwrap();
        let o = along;
        assert_eq!(c.command(o(0.0)).speed, 0.0, "no line yet: wait");
        let g = straight_ahead();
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
        // Run on 0.7 m past the cue, braking from 1 m/s at 0.8 m/s² (0.625 m) in time.
        assert_eq!(c.command(o(1.6)).speed, 1.0);
        assert_eq!(c.gate(), Gate::RowEnd);
        assert_eq!(c.command(o(1.7)).speed, 0.0);
        c.observe(Measurement::RowEnd, o(1.7), o(1.7));
        assert_eq!(
            c.command(o(1.7)).speed,
            0.0,
            "a repeated cue does not move the stop"
        );
    }

    /// `g` moved sideways by `dy` (m).
    fn shifted_by(g: GroundLine, dy: f32) -> GroundLine {
        let mut pts = g.pts;
        for p in &mut pts {
            p.1 += dy;
        }
        GroundLine {
            y0: g.y0 + dy,
            pts,
            ..g
        }
    }

    #[test]
    fn half_width_is_measured_across_the_corridor() {
        let centre = seen(Odometry::default(), &|x| 0.2 + 0.1 * x, [0.0, 0.0]);
        // Edges 0.5 m either side of the centre, measured across it (not along y).
        let across = 0.5 * (1.0f32 + 0.01).sqrt();
        let (left, right) = (shifted_by(centre, across), shifted_by(centre, -across));
        let half = half_width(&left, &right).unwrap();
        assert!((half - 0.5).abs() < 1e-4, "{half}");
        assert_eq!(
            half_width(&right, &left),
            None,
            "left of right is not a corridor"
        );
        let far = GroundLine {
            range: (7.0, 8.0),
            ..left
        };
        assert_eq!(half_width(&far, &right), None, "no common stretch");
    }

    #[test]
    fn one_edge_places_the_centre_half_a_width_in() {
        let o = Odometry::default();
        // Learn the width quickly from frames with both edges, 0.55 m from the centre.
        let mut p = ControlParams {
            half_width_gain: 0.5,
            ..without_start_prior()
        };
        let mut c = Controller::new(p.clone(), 1.0).unwrap();
        assert_eq!(c.half_width(), p.half_width, "the prior before any frame");
        for _ in 0..20 {
            c.observe_half_width(0.55);
        }
        assert!((c.half_width() - 0.55).abs() < 1e-3);
        c.observe_half_width(2.0);
        assert!(
            (c.half_width() - 0.55).abs() < 1e-3,
            "a gap's far edge is ignored"
        );
        // Only the left edge, 0.55 m left of a centre 4 cm right of the robot.
        let centre = shifted_by(straight_ahead(), -0.04);
        let left_edge = shifted_by(centre, 0.55);
        assert!(c.observe(
            Measurement::Edge {
                line: left_edge,
                left: true,
                centre: None,
            },
            o,
            o
        ));
        let (e, h) = c.errors(o).unwrap();
        assert!((e - 0.04).abs() < 1e-3 && h.abs() < 1e-3, "{e} {h}");
        assert_eq!(c.gate(), Gate::Tracking);
        // The right edge alone says the same.
        let mut c = Controller::new(p.clone(), 1.0).unwrap();
        c.observe_half_width(0.55);
        let right_edge = shifted_by(centre, -c.half_width());
        c.observe(
            Measurement::Edge {
                line: right_edge,
                left: false,
                centre: None,
            },
            o,
            o,
        );
        assert!((c.errors(o).unwrap().0 - 0.04).abs() < 1e-3);
        // A lone edge at 20° to the row (the last shrub's side at a row's end) is not used,
        // with or without a row estimate.
        let skew = GroundLine {
            slope: 20f32.to_radians().tan(),
            ..right_edge
        };
        let before = c.errors(o);
        c.observe(
            Measurement::Edge {
                line: skew,
                left: false,
                centre: None,
            },
            o,
            o,
        );
        assert_eq!(c.errors(o), before);
        let mut fresh = Controller::new(p.clone(), 1.0).unwrap();
        fresh.observe(
            Measurement::Edge {
                line: skew,
                left: false,
                centre: None,
            },
            o,
            o,
        );
        assert_eq!(fresh.gate(), Gate::Waiting);
        // Through a gap, the next row's edge 2.3 m out is no corridor edge; the near one is.
        let next_row = shifted_by(centre, -2.3);
        assert!(!c.edge_is_plausible(&next_row, false, o));
        assert!(!fresh.edge_is_plausible(&next_row, false, o));
        assert!(c.edge_is_plausible(&left_edge, true, o));
        assert!(fresh.edge_is_plausible(&left_edge, true, o));
        assert!(
            !fresh.edge_is_plausible(&left_edge, false, o),
            "the wrong side"
        );
        // Switched off, a frame with one edge is no measurement.
        p.one_edge_weight = 0.0;
        let mut c = Controller::new(p, 1.0).unwrap();
        c.observe(
            Measurement::Edge {
                line: left_edge,
                left: true,
                centre: None,
            },
            o,
            o,
        );
        assert_eq!(c.errors(o), None);
        assert_eq!(c.gate(), Gate::Waiting);
    }

    #[test]
    fn lone_edges_alone_keep_the_gate_only_for_one_edge_max_run() {
        let o = along;
        let left = || Measurement::Edge {
            line: shifted_by(straight_ahead(), ControlParams::default().half_width),
            left: true,
            centre: None,
        };
        // A whole line at 0 m, then only the left edge, every 0.1 m to 8 m.
        let drive = |p: ControlParams, whole_at: Option<f32>| {
            let mut c = Controller::new(p, 1.0).unwrap();
            c.observe(Measurement::Line(straight_ahead()), o(0.0), o(0.0));
            let mut gates = Vec::new();
            for k in 1..=80 {
                let d = k as f32 * 0.1;
                let m = if whole_at.is_some_and(|w| (d - w).abs() < 0.05) {
                    Measurement::Line(straight_ahead())
                } else {
                    left()
                };
                c.observe(m, o(d), o(d));
                c.command(o(d));
                gates.push((d, c.gate()));
            }
            gates
        };
        let first_stop = |gates: &[(f32, Gate)]| {
            gates
                .iter()
                .find(|(_, g)| *g == Gate::Stopped)
                .map(|(d, _)| *d)
        };
        let p = ControlParams {
            one_edge_max_run: 0.0,
            ..ControlParams::default()
        };
        let free = drive(p.clone(), None);
        assert!(free.iter().all(|(_, g)| *g == Gate::Tracking), "{free:?}");
        let limited = ControlParams {
            one_edge_max_run: 3.0,
            ..p
        };
        let gates = drive(limited.clone(), None);
        // Tracking on the edges for 3 m past the first one (0.1 m), then hold, slow and stop.
        assert!(
            gates
                .iter()
                .take_while(|(d, _)| *d < 3.1)
                .all(|(_, g)| *g == Gate::Tracking)
        );
        let stop = first_stop(&gates).expect("stops");
        assert!(stop > 3.1 && stop < 6.0, "stopped at {stop} m");
        // A whole line at 2.5 m starts the count again.
        let gates = drive(limited, Some(2.5));
        let stop = first_stop(&gates).expect("stops");
        assert!(stop > 5.6, "stopped at {stop} m");
    }

    #[test]
    fn an_emptying_view_holds_course_longer() {
        let mut c = Controller::new(ControlParams::default(), 1.0).unwrap();
        let o = along;
        c.observe(Measurement::Line(straight_ahead()), o(0.0), o(0.0));
        c.observe_plant_share(0.3);
        c.command(o(1.0));
        assert_eq!(c.gate(), Gate::Slowing, "mid-row: the usual 0.6 m hold");
        // The last plants leave the view: hold for 2.5 m, then slow for 0.8 m, then stop.
        c.observe_plant_share(0.1);
        assert_eq!(c.command(o(2.4)).speed, 1.0);
        assert_eq!(c.gate(), Gate::Holding);
        assert!((c.command(o(3.0)).speed - 0.4).abs() < 1e-6);
        assert_eq!(c.command(o(3.4)).speed, 0.0);
        assert_eq!(c.gate(), Gate::Stopped);
    }

    #[test]
    fn a_halved_share_with_the_far_end_open_is_an_emptying_view() {
        let o = along;
        let run = |far_width: f32, shares: &[f32]| {
            let mut c = tracking();
            for _ in 0..40 {
                c.observe_plant_share(0.4);
            }
            c.observe_far_width(Some(far_width));
            for &s in shares {
                c.observe_plant_share(s);
            }
            c.command(o(2.4));
            c.gate()
        };
        // Outer rows in view at a bend's end: 0.4 → 0.2, never below end_share (0.15).
        assert_eq!(run(2.5, &[0.2]), Gate::Holding, "the long hold");
        assert_eq!(run(1.2, &[0.2]), Gate::Stopped, "far end closed: a gap");
        assert_eq!(run(2.5, &[0.3]), Gate::Stopped, "share not halved");
        // The mean is not taken while the far end is open, so a long fade still counts.
        assert_eq!(run(2.5, &[0.3, 0.3, 0.3, 0.3, 0.2]), Gate::Holding);
        assert_eq!(run(2.5, &[f32::NAN]), Gate::Stopped, "no share, no change");
    }

    #[test]
    fn innovation_gate_drops_outliers_then_restarts_on_a_moved_line() {
        let mut c = Controller::new(without_start_prior(), 1.0).unwrap();
        let o = Odometry::default();
        let shifted = |dy: f32| seen(o, &move |_| dy, [0.0, 0.0]);
        for _ in 0..3 {
            assert!(c.observe(Measurement::Line(shifted(0.0)), o, o));
        }
        let (e, _) = c.errors(o).unwrap();
        assert!(e.abs() < 1e-4, "{e}");
        // 1.2 m off: beyond 0.15 m + 3 sigma of both points (0.88 m at 6.5 m). Dropped, estimate untouched.
        assert!(!c.observe(Measurement::Line(shifted(1.2)), o, o));
        let (e, _) = c.errors(o).unwrap();
        assert!(e.abs() < 1e-4, "{e}");
        // A small shift is taken and moves the estimate part of the way.
        assert!(c.observe(Measurement::Line(shifted(0.04)), o, o));
        let (e, _) = c.errors(o).unwrap();
        assert!(e < -0.001 && e > -0.04, "{e}");
        // Many dropped frames over too little driving (a slow robot beside a gap) are not yet a
        // moved line.
        for _ in 0..8 {
            assert!(!c.observe(Measurement::Line(shifted(1.2)), o, o));
        }
        // The line really moved: after gate_reset dropped frames over gate_reset_distance of
        // driving the estimate restarts there.
        let on = Odometry { distance: 0.4, ..o };
        assert!(c.observe(Measurement::Line(shifted(1.2)), on, on));
        let (e, _) = c.errors(o).unwrap();
        assert!((e + 1.2).abs() < 1e-3, "{e}");
    }

    #[test]
    fn a_stopped_robot_restarts_on_what_it_sees() {
        let o = Odometry::default();
        let here = Odometry { distance: 2.0, ..o };
        let shifted = |at: Odometry, dy: f32| Measurement::Line(seen(at, &move |_| dy, [0.0, 0.0]));
        // Frames after the stop that show the corridor 8 cm off the stored line (beyond the
        // far-open gate); how many are dropped before one is taken.
        let dropped_before_restart = |parked_reset: u32| {
            let params = ControlParams {
                parked_reset,
                ..without_start_prior()
            };
            let mut c = Controller::new(params, 1.0).unwrap();
            for _ in 0..3 {
                assert!(c.observe(shifted(o, 0.0), o, o));
            }
            // The far end opens (the curvature is held), the frames go: it holds, slows, stops.
            c.observe_far_width(Some(10.0));
            assert!(c.frozen_curvature().is_some());
            c.command(here);
            assert_eq!(c.gate(), Gate::Stopped);
            let mut dropped = 0;
            while !c.observe(shifted(here, 0.08), here, here) {
                assert_eq!(c.gate(), Gate::Stopped);
                dropped += 1;
                if dropped > 100 {
                    return None;
                }
            }
            assert_eq!(c.gate(), Gate::Tracking);
            let (e, _) = c.errors(here).unwrap();
            assert!((e + 0.08).abs() < 0.01, "{e}");
            Some(dropped)
        };
        assert_eq!(dropped_before_restart(10), Some(10));
        assert_eq!(dropped_before_restart(3), Some(3));
        assert_eq!(dropped_before_restart(0), None, "off: it stands for good");
    }
}
