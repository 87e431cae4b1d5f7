//! Vision: colour segmentation, connected components, the pixel → arena
//! calibration and a tracker that keeps identities across frames.
//!
//! Each pixel is assigned the marker colour it is nearest to (within
//! `color_tolerance` in RGB) or the background; 8-connected components of equal
//! class (`imageproc`) with at least `min_area` pixels are the blobs. The
//! calibration maps pixels to centimetres by the homography fitted to the four
//! fiducials (matched to their known arena positions by quadrant). A robot is
//! its body blob plus the heading dot nearest to it: its position is the
//! centroid of their union (the whole disc, the dot lying on the body), its
//! heading the direction from there to the dot's centroid, both measured in
//! arena coordinates. Obstacles are the obstacle-coloured blobs.
//!
//! The [`Tracker`] keeps one track per robot (the identity is the body
//! colour) and gates each detection against the track's prediction; a dropped
//! frame or a missed or implausible detection lets the track coast on its
//! last velocity for up to `max_missed` frames before it is lost. An obstacle
//! becomes part of the world model after `obstacle_confirm` consecutive frames.

use std::collections::VecDeque;

use image::{GrayImage, Luma, RgbImage};
use imageproc::region_labelling::{Connectivity, connected_components};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geom::{Homography, HomographyError, Pose, distance, wrap_angle};
use crate::scenario::{ScenarioError, color_distance, positive, reject};

/// Errors of the vision stage.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum VisionError {
    /// Detection before calibration.
    #[error("the camera is not calibrated yet")]
    NotCalibrated,
    /// The fiducials were not all found.
    #[error("calibration: found {found} fiducials, need {expected} (one per quadrant)")]
    Fiducials {
        /// Blobs of the fiducial colour found.
        found: usize,
        /// Fiducials expected.
        expected: usize,
    },
    /// The fiducials give no homography.
    #[error("calibration: {0}")]
    Homography(#[from] HomographyError),
}

/// Settings of segmentation and tracking.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VisionSettings {
    /// Largest RGB distance from a marker colour for a pixel to take its class.
    /// Default 60.
    pub color_tolerance: f64,
    /// Smallest blob (px). Default 4.
    pub min_area: u32,
    /// A detection farther than this from its track's prediction is rejected
    /// (cm). Default 25.
    pub gate: f64,
    /// Frames a track may coast without a detection before it is lost.
    /// Default 8.
    pub max_missed: usize,
    /// Consecutive frames that confirm a new obstacle. Default 3.
    pub obstacle_confirm: usize,
    /// An obstacle blob within this distance of a known one is that one (cm).
    /// Default 10.
    pub obstacle_match: f64,
}

impl Default for VisionSettings {
    fn default() -> Self {
        Self {
            color_tolerance: 60.0,
            min_area: 4,
            gate: 25.0,
            max_missed: 8,
            obstacle_confirm: 3,
            obstacle_match: 10.0,
        }
    }
}

impl VisionSettings {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Invalid`] naming `vision.<field>`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("vision.color_tolerance", self.color_tolerance)?;
        positive("vision.gate", self.gate)?;
        positive("vision.obstacle_match", self.obstacle_match)?;
        if self.min_area == 0 {
            return reject("vision.min_area", "must be at least 1");
        }
        if self.obstacle_confirm == 0 {
            return reject("vision.obstacle_confirm", "must be at least 1");
        }
        Ok(())
    }
}

/// Pixel classes: 0 is the background.
const FIDUCIAL: u8 = 1;
const OBSTACLE: u8 = 2;
const HEADING: u8 = 3;
const ROBOT0: u8 = 4;

/// The marker colours, by class.
#[derive(Debug, Clone, PartialEq)]
pub struct Palette {
    /// Colour of each class `1..`; index 0 is unused (background).
    colors: Vec<[u8; 3]>,
}

impl Palette {
    /// Fiducial, obstacle and heading-dot colours, then one per robot.
    pub fn new(fiducial: [u8; 3], obstacle: [u8; 3], heading: [u8; 3], robots: &[[u8; 3]]) -> Self {
        let mut colors = vec![[0, 0, 0], fiducial, obstacle, heading];
        colors.extend_from_slice(robots);
        Self { colors }
    }

    /// The class of a pixel colour (0: background).
    pub fn classify(&self, c: [u8; 3], tolerance: f64) -> u8 {
        let (k, d) = self
            .colors
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, &m)| (k, color_distance(c, m)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::INFINITY));
        if d <= tolerance { k as u8 } else { 0 }
    }
}

/// A connected component of one class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Its class.
    pub class: u8,
    /// Pixels.
    pub area: u32,
    /// Centroid of the pixel centers (px).
    pub centroid: [f64; 2],
    /// The largest distance from the centroid to a point of the blob (px):
    /// the radius of the smallest circle about the centroid that covers it.
    /// Two touching discs make one blob whose equivalent-area radius misses
    /// their far edges; this one does not.
    pub reach: f64,
}

/// A look-up table of [`Palette::classify`] on a 64³ grid of colours (4
/// levels per cell, classified at the cell's center): one table read per
/// pixel instead of a distance to every marker colour. Within 3.5 levels
/// (half a cell's diagonal) of the tolerance it can differ from the exact rule.
#[derive(Debug, Clone)]
pub struct Classifier {
    lut: Vec<u8>,
}

impl Classifier {
    /// The table of `palette` at `tolerance`.
    pub fn new(palette: &Palette, tolerance: f64) -> Self {
        let mut lut = vec![0u8; 1 << 18];
        for (i, c) in lut.iter_mut().enumerate() {
            let center = |k: usize| ((k & 63) * 4 + 2).min(255) as u8;
            *c = palette.classify([center(i >> 12), center(i >> 6), center(i)], tolerance);
        }
        Self { lut }
    }

    /// The class of a colour.
    #[inline]
    pub fn classify(&self, c: [u8; 3]) -> u8 {
        let i =
            (usize::from(c[0] >> 2) << 12) | (usize::from(c[1] >> 2) << 6) | usize::from(c[2] >> 2);
        self.lut[i]
    }
}

/// The class of every pixel.
pub fn segment(image: &RgbImage, classifier: &Classifier) -> GrayImage {
    let mut out = GrayImage::new(image.width(), image.height());
    for (o, p) in out.pixels_mut().zip(image.pixels()) {
        *o = Luma([classifier.classify(p.0)]);
    }
    out
}

/// The blobs of a class image: 8-connected components of equal class with at
/// least `min_area` pixels.
pub fn blobs(classes: &GrayImage, min_area: u32) -> Vec<Blob> {
    let labels = connected_components(classes, Connectivity::Eight, Luma([0u8]));
    let mut acc: Vec<(u8, u32, f64, f64)> = Vec::new();
    for ((u, v, l), c) in labels.enumerate_pixels().zip(classes.pixels()) {
        let l = l.0[0] as usize;
        if l == 0 {
            continue;
        }
        if acc.len() < l {
            acc.resize(l, (0, 0, 0.0, 0.0));
        }
        let a = &mut acc[l - 1];
        a.0 = c.0[0];
        a.1 += 1;
        a.2 += f64::from(u) + 0.5;
        a.3 += f64::from(v) + 0.5;
    }
    let centroids: Vec<[f64; 2]> = acc
        .iter()
        .map(|a| [a.2 / f64::from(a.1.max(1)), a.3 / f64::from(a.1.max(1))])
        .collect();
    // the farthest pixel center, plus half a pixel's diagonal for its corner
    let mut reach2 = vec![0.0f64; acc.len()];
    for (u, v, l) in labels.enumerate_pixels() {
        let l = l.0[0] as usize;
        if l == 0 {
            continue;
        }
        let c = centroids[l - 1];
        let (du, dv) = (f64::from(u) + 0.5 - c[0], f64::from(v) + 0.5 - c[1]);
        reach2[l - 1] = reach2[l - 1].max(du * du + dv * dv);
    }
    acc.into_iter()
        .zip(centroids)
        .zip(reach2)
        .filter(|((a, _), _)| a.1 >= min_area)
        .map(|(((class, area, _, _), centroid), r2)| Blob {
            class,
            area,
            centroid,
            reach: r2.sqrt() + std::f64::consts::FRAC_1_SQRT_2,
        })
        .collect()
}

/// The pixel → arena map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Pixel → arena (cm).
    pub to_arena: Homography,
    /// Arena → pixel.
    pub to_pixel: Homography,
}

impl Calibration {
    /// The homography through the fiducial blobs, matched to the known arena
    /// positions by quadrant about their centroids (image `u` right is arena
    /// `x` right, image `v` down is arena `y` up).
    ///
    /// # Errors
    ///
    /// [`VisionError::Fiducials`] unless exactly one blob lies in each
    /// quadrant, [`VisionError::Homography`] for degenerate points.
    pub fn from_fiducials(pixels: &[[f64; 2]], arena: &[[f64; 2]]) -> Result<Self, VisionError> {
        let wrong = VisionError::Fiducials {
            found: pixels.len(),
            expected: arena.len(),
        };
        if pixels.len() != 4 || arena.len() != 4 {
            return Err(wrong);
        }
        let centroid = |p: &[[f64; 2]]| {
            [
                p.iter().map(|q| q[0]).sum::<f64>() / 4.0,
                p.iter().map(|q| q[1]).sum::<f64>() / 4.0,
            ]
        };
        let quadrant = |p: [f64; 2], c: [f64; 2], flip: bool| {
            let up = if flip { p[1] < c[1] } else { p[1] > c[1] };
            usize::from(p[0] > c[0]) + 2 * usize::from(up)
        };
        let (cp, ca) = (centroid(pixels), centroid(arena));
        let mut from = [[f64::NAN; 2]; 4];
        let mut to = [[f64::NAN; 2]; 4];
        for p in pixels {
            from[quadrant(*p, cp, true)] = *p;
        }
        for a in arena {
            to[quadrant(*a, ca, false)] = *a;
        }
        if from.iter().chain(&to).flatten().any(|v| v.is_nan()) {
            return Err(wrong);
        }
        let to_arena = Homography::fit(&from, &to)?;
        let to_pixel = to_arena.inverse().ok_or(HomographyError::Degenerate)?;
        Ok(Self { to_arena, to_pixel })
    }
}

/// An obstacle as seen in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObstacleSeen {
    /// Center (cm).
    pub center: [f64; 2],
    /// The radius of the circle about the center that covers the blob (cm).
    pub radius: f64,
}

/// What one frame shows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detections {
    /// Frame time (s).
    pub time: f64,
    /// Each robot's pose, `None` when its markers were not found.
    pub robots: Vec<Option<Pose>>,
    /// The obstacles.
    pub obstacles: Vec<ObstacleSeen>,
}

/// The detector: palette, calibration and the marker geometry it expects.
#[derive(Debug, Clone)]
pub struct Vision {
    settings: VisionSettings,
    classifier: Classifier,
    fiducials: Vec<[f64; 2]>,
    robots: usize,
    calibration: Option<Calibration>,
}

impl Vision {
    /// A detector of `robot_colors` robots, calibrated later from fiducials at
    /// the arena positions `fiducials`.
    pub fn new(
        settings: &VisionSettings,
        palette: Palette,
        fiducials: Vec<[f64; 2]>,
        robots: usize,
    ) -> Self {
        Self {
            settings: settings.clone(),
            classifier: Classifier::new(&palette, settings.color_tolerance),
            fiducials,
            robots,
            calibration: None,
        }
    }

    /// The calibration, once made.
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// Calibrates from the fiducials of `image`.
    ///
    /// # Errors
    ///
    /// As [`Calibration::from_fiducials`].
    pub fn calibrate(&mut self, image: &RgbImage) -> Result<Calibration, VisionError> {
        let classes = segment(image, &self.classifier);
        let found: Vec<[f64; 2]> = blobs(&classes, self.settings.min_area)
            .into_iter()
            .filter(|b| b.class == FIDUCIAL)
            .map(|b| b.centroid)
            .collect();
        let c = Calibration::from_fiducials(&found, &self.fiducials)?;
        self.calibration = Some(c);
        Ok(c)
    }

    /// The robots and obstacles in `image`, taken at `time`.
    ///
    /// # Errors
    ///
    /// [`VisionError::NotCalibrated`] before [`Vision::calibrate`].
    pub fn detect(&self, image: &RgbImage, time: f64) -> Result<Detections, VisionError> {
        let cal = self.calibration.ok_or(VisionError::NotCalibrated)?;
        let classes = segment(image, &self.classifier);
        let all = blobs(&classes, self.settings.min_area);
        let dots: Vec<&Blob> = all.iter().filter(|b| b.class == HEADING).collect();
        let robots = (0..self.robots)
            .map(|i| {
                let class = ROBOT0 + i as u8;
                let body = all
                    .iter()
                    .filter(|b| b.class == class)
                    .max_by_key(|b| b.area)?;
                // the dot lies on the body: within its equivalent radius (+ a pixel)
                let reach = (f64::from(body.area) / std::f64::consts::PI).sqrt() + 1.5;
                let dot = dots
                    .iter()
                    .map(|d| (d, distance(d.centroid, body.centroid)))
                    .filter(|(_, r)| *r <= reach)
                    .min_by(|a, b| a.1.total_cmp(&b.1))?
                    .0;
                let (ab, ad) = (f64::from(body.area), f64::from(dot.area));
                let c = [
                    (ab * body.centroid[0] + ad * dot.centroid[0]) / (ab + ad),
                    (ab * body.centroid[1] + ad * dot.centroid[1]) / (ab + ad),
                ];
                let p = cal.to_arena.apply(c);
                let q = cal.to_arena.apply(dot.centroid);
                Some(Pose::new(p[0], p[1], (q[1] - p[1]).atan2(q[0] - p[0])))
            })
            .collect();
        let obstacles = all
            .iter()
            .filter(|b| b.class == OBSTACLE)
            .map(|b| {
                let center = cal.to_arena.apply(b.centroid);
                let scale = cal.to_arena.area_scale(b.centroid);
                ObstacleSeen {
                    center,
                    radius: b.reach * scale.sqrt(),
                }
            })
            .collect();
        Ok(Detections {
            time,
            robots,
            obstacles,
        })
    }
}

/// The state of a robot's track.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackStatus {
    /// Never seen.
    Unseen,
    /// Seen in the last frame.
    Tracking,
    /// Predicted for this many frames without a detection.
    Coasting(usize),
    /// Not seen for more than `max_missed` frames.
    Lost,
}

#[derive(Debug, Clone)]
struct RobotTrack {
    pose: Pose,
    time: f64,
    /// `(ẋ, ẏ, θ̇)` smoothed over the detections.
    velocity: [f64; 3],
    status: TrackStatus,
    missed: usize,
    history: VecDeque<(f64, Pose)>,
}

/// A known obstacle or a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObstacleTrack {
    /// Mean center (cm).
    pub center: [f64; 2],
    /// Mean radius (cm).
    pub radius: f64,
    /// Frames it was seen in.
    pub hits: usize,
    /// Whether it is part of the world model.
    pub confirmed: bool,
    /// Consecutive frames (with detections) it was not seen in.
    misses: usize,
}

/// What changed with an update.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrackEvents {
    /// Obstacles confirmed in this update (indices into [`Tracker::obstacles`]).
    pub new_obstacles: Vec<usize>,
    /// Robots whose track was lost in this update.
    pub lost: Vec<usize>,
    /// Robots found again after being lost.
    pub reacquired: Vec<usize>,
    /// Robots whose detection was rejected by the gate.
    pub rejected: Vec<usize>,
}

/// Robot and obstacle tracks.
#[derive(Debug, Clone)]
pub struct Tracker {
    settings: VisionSettings,
    robots: Vec<Option<RobotTrack>>,
    obstacles: Vec<ObstacleTrack>,
}

impl Tracker {
    /// A tracker of `robots` robots.
    pub fn new(settings: &VisionSettings, robots: usize) -> Self {
        Self {
            settings: settings.clone(),
            robots: vec![None; robots],
            obstacles: Vec::new(),
        }
    }

    /// Takes a frame's detections at time `t` (`None`: no frame came).
    pub fn update(&mut self, t: f64, detections: Option<&Detections>) -> TrackEvents {
        let mut ev = TrackEvents::default();
        let s = self.settings.clone();
        for (i, slot) in self.robots.iter_mut().enumerate() {
            let seen = detections.and_then(|d| d.robots.get(i).copied().flatten());
            match (slot.as_mut(), seen) {
                (None, Some(p)) => {
                    *slot = Some(RobotTrack {
                        pose: p,
                        time: t,
                        velocity: [0.0; 3],
                        status: TrackStatus::Tracking,
                        missed: 0,
                        history: VecDeque::from([(t, p)]),
                    });
                }
                (None, None) => {}
                (Some(tr), seen) => {
                    let predicted = predict(tr, t);
                    let lost = tr.status == TrackStatus::Lost;
                    let accept = seen.filter(|p| lost || p.distance(&predicted) <= s.gate);
                    if seen.is_some() && accept.is_none() {
                        ev.rejected.push(i);
                    }
                    match accept {
                        Some(p) => {
                            let dt = t - tr.time;
                            if dt > 0.0 && !lost {
                                let raw = [
                                    (p.x - tr.pose.x) / dt,
                                    (p.y - tr.pose.y) / dt,
                                    wrap_angle(p.theta - tr.pose.theta) / dt,
                                ];
                                for (v, r) in tr.velocity.iter_mut().zip(raw) {
                                    *v = 0.5 * *v + 0.5 * r;
                                }
                            } else {
                                tr.velocity = [0.0; 3];
                            }
                            if lost {
                                ev.reacquired.push(i);
                            }
                            tr.pose = p;
                            tr.time = t;
                            tr.status = TrackStatus::Tracking;
                            tr.missed = 0;
                            tr.history.push_back((t, p));
                        }
                        None => {
                            tr.missed += 1;
                            if tr.missed > s.max_missed {
                                if tr.status != TrackStatus::Lost {
                                    ev.lost.push(i);
                                }
                                tr.status = TrackStatus::Lost;
                            } else {
                                tr.status = TrackStatus::Coasting(tr.missed);
                            }
                        }
                    }
                    while tr.history.len() > 2 && tr.history[0].0 < t - 2.0 {
                        tr.history.pop_front();
                    }
                }
            }
        }
        if let Some(d) = detections {
            let mut seen = vec![false; self.obstacles.len()];
            for o in &d.obstacles {
                let near = self
                    .obstacles
                    .iter()
                    .enumerate()
                    .map(|(k, tr)| (k, distance(tr.center, o.center)))
                    .filter(|(_, r)| *r <= s.obstacle_match)
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                match near {
                    Some((k, _)) => {
                        let tr = &mut self.obstacles[k];
                        if seen[k] {
                            continue;
                        }
                        seen[k] = true;
                        tr.hits += 1;
                        let w = 1.0 / tr.hits as f64;
                        for c in 0..2 {
                            tr.center[c] += w * (o.center[c] - tr.center[c]);
                        }
                        tr.radius += w * (o.radius - tr.radius);
                        tr.misses = 0;
                        if !tr.confirmed && tr.hits >= s.obstacle_confirm {
                            tr.confirmed = true;
                            ev.new_obstacles.push(k);
                        }
                    }
                    None => {
                        let confirmed = s.obstacle_confirm <= 1;
                        self.obstacles.push(ObstacleTrack {
                            center: o.center,
                            radius: o.radius,
                            hits: 1,
                            confirmed,
                            misses: 0,
                        });
                        seen.push(true);
                        if confirmed {
                            ev.new_obstacles.push(self.obstacles.len() - 1);
                        }
                    }
                }
            }
            // Candidates must be seen in consecutive frames; known ones stay.
            let mut k = 0;
            let mut keep = Vec::with_capacity(self.obstacles.len());
            for (tr, seen) in self.obstacles.iter_mut().zip(&seen) {
                if !seen {
                    tr.misses += 1;
                }
                keep.push(tr.confirmed || tr.misses == 0);
            }
            let remap: Vec<Option<usize>> = keep
                .iter()
                .map(|&kp| {
                    kp.then(|| {
                        k += 1;
                        k - 1
                    })
                })
                .collect();
            let mut it = keep.iter();
            self.obstacles.retain(|_| *it.next().unwrap_or(&true));
            ev.new_obstacles = ev
                .new_obstacles
                .iter()
                .filter_map(|&j| remap.get(j).copied().flatten())
                .collect();
        }
        ev
    }

    /// Robot `i`'s latest estimate (predicted while coasting), `None` if
    /// unseen or lost.
    pub fn pose(&self, i: usize, t: f64) -> Option<Pose> {
        let tr = self.robots.get(i)?.as_ref()?;
        match tr.status {
            TrackStatus::Lost | TrackStatus::Unseen => None,
            _ => Some(predict(tr, t)),
        }
    }

    /// Robot `i`'s track status.
    pub fn status(&self, i: usize) -> TrackStatus {
        self.robots
            .get(i)
            .and_then(Option::as_ref)
            .map_or(TrackStatus::Unseen, |t| t.status)
    }

    /// Whether robot `i` has moved less than `tolerance` (cm) over the last
    /// `window` seconds of detections (and was seen at both ends of it).
    pub fn at_rest(&self, i: usize, t: f64, window: f64, tolerance: f64) -> bool {
        let Some(tr) = self.robots.get(i).and_then(Option::as_ref) else {
            return false;
        };
        if tr.status != TrackStatus::Tracking {
            return false;
        }
        let recent: Vec<&(f64, Pose)> = tr.history.iter().filter(|h| h.0 >= t - window).collect();
        let spans = recent.first().is_some_and(|h| h.0 <= t - 0.75 * window);
        spans && recent.iter().all(|h| h.1.distance(&tr.pose) <= tolerance)
    }

    /// Every obstacle track, confirmed or candidate.
    pub fn obstacles(&self) -> &[ObstacleTrack] {
        &self.obstacles
    }

    /// The confirmed obstacles' centers.
    pub fn known_obstacles(&self) -> Vec<ObstacleSeen> {
        self.obstacles
            .iter()
            .filter(|o| o.confirmed)
            .map(|o| ObstacleSeen {
                center: o.center,
                radius: o.radius,
            })
            .collect()
    }
}

fn predict(tr: &RobotTrack, t: f64) -> Pose {
    let dt = (t - tr.time).max(0.0);
    Pose::new(
        tr.pose.x + tr.velocity[0] * dt,
        tr.pose.y + tr.velocity[1] * dt,
        wrap_angle(tr.pose.theta + tr.velocity[2] * dt),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Camera, CameraSettings, Scene, SimCamera};
    use crate::scenario::Arena;

    const RED: [u8; 3] = [200, 30, 30];
    const GREEN: [u8; 3] = [30, 160, 60];

    fn setup(s: &CameraSettings) -> (SimCamera, Vision) {
        let arena = Arena::default();
        let cam = SimCamera::new(s, &arena, vec![RED, GREEN], 8.8).unwrap();
        let palette = Palette::new(
            s.fiducial_color,
            s.obstacle_color,
            s.heading_color,
            &[RED, GREEN],
        );
        let vision = Vision::new(
            &VisionSettings::default(),
            palette,
            s.fiducial_points(&arena),
            2,
        );
        (cam, vision)
    }

    #[test]
    fn the_table_classifies_as_the_exact_rule() {
        use rand::{RngExt, SeedableRng};
        let s = CameraSettings::default();
        let palette = Palette::new(
            s.fiducial_color,
            s.obstacle_color,
            s.heading_color,
            &[RED, GREEN],
        );
        let c = Classifier::new(&palette, 60.0);
        let mut rng = rand::rngs::SmallRng::seed_from_u64(3);
        for _ in 0..200_000 {
            // around the marker colours, where it matters
            let base = [
                RED,
                GREEN,
                s.heading_color,
                s.obstacle_color,
                s.fiducial_color,
            ][rng.random_range(0..5)];
            let col = base.map(|v| (i32::from(v) + rng.random_range(-70..=70)).clamp(0, 255) as u8);
            let exact = palette.classify(col, 60.0);
            if c.classify(col) != exact {
                // only next to the tolerance's boundary
                let d = (1..palette.colors.len())
                    .map(|k| color_distance(col, palette.colors[k]))
                    .fold(f64::INFINITY, f64::min);
                assert!((d - 60.0).abs() <= 3.5, "{col:?}: {d}");
            }
        }
    }

    #[test]
    fn calibration_recovers_the_cameras_projection() {
        let s = CameraSettings {
            drop_rate: 0.0,
            ..CameraSettings::default()
        };
        let (mut cam, mut vision) = setup(&s);
        assert_eq!(
            vision.detect(&RgbImage::new(8, 8), 0.0),
            Err(VisionError::NotCalibrated)
        );
        let f = cam.capture(0.0, &Scene::default()).unwrap().unwrap();
        let cal = vision.calibrate(&f.image).unwrap();
        // against the renderer's true map, over the whole arena
        let truth = cam.projection();
        let mut worst: f64 = 0.0;
        for i in 0..=10 {
            for j in 0..=10 {
                let a = [28.0 * i as f64, 21.0 * j as f64];
                let back = cal.to_arena.apply(truth.apply(a));
                worst = worst.max(distance(back, a));
            }
        }
        // fiducial centroids are good to a small fraction of a pixel (0.45 cm)
        assert!(worst < 0.3, "{worst} cm");
    }

    #[test]
    fn poses_and_obstacles_are_measured_within_the_stated_bound() {
        // The bound of the testbed's vision (default camera, noise 6):
        // position within 0.5 cm, heading within 0.06 rad, obstacle centers
        // within 0.5 cm and radii within 1 cm.
        let s = CameraSettings {
            drop_rate: 0.0,
            ..CameraSettings::default()
        };
        let (mut cam, mut vision) = setup(&s);
        let f = cam.capture(0.0, &Scene::default()).unwrap().unwrap();
        vision.calibrate(&f.image).unwrap();
        let mut worst = (0.0f64, 0.0f64);
        for k in 0..24 {
            let th = wrap_angle(0.27 * k as f64);
            let p1 = Pose::new(30.0 + 9.0 * k as f64, 40.0 + 5.0 * k as f64, th);
            let p2 = Pose::new(250.0 - 8.0 * k as f64, 180.0 - 3.0 * k as f64, -th);
            let scene = Scene {
                robots: vec![p1, p2],
                obstacles: vec![([140.0, 30.0], 6.0), ([40.0, 190.0], 6.0)],
            };
            let f = cam.capture(0.0, &scene).unwrap().unwrap();
            let d = vision.detect(&f.image, 0.0).unwrap();
            for (truth, seen) in [p1, p2].iter().zip(&d.robots) {
                let seen = seen.expect("both robots found");
                worst.0 = worst.0.max(seen.distance(truth));
                worst.1 = worst.1.max(wrap_angle(seen.theta - truth.theta).abs());
            }
            assert_eq!(d.obstacles.len(), 2);
            for c in [[140.0, 30.0], [40.0, 190.0]] {
                let o = d
                    .obstacles
                    .iter()
                    .min_by(|a, b| distance(a.center, c).total_cmp(&distance(b.center, c)))
                    .unwrap();
                assert!(distance(o.center, c) < 0.5, "{o:?}");
                assert!((o.radius - 6.0).abs() < 1.0, "{o:?}");
            }
        }
        assert!(worst.0 < 0.5 && worst.1 < 0.06, "{worst:?}");
    }

    /// Two touching discs are one blob; the obstacle seen covers both (the
    /// equivalent-area circle, `√2 r` about the midpoint, would miss their
    /// far edges by `(2 − √2) r`).
    #[test]
    fn touching_obstacles_are_covered_by_the_circle_seen() {
        let s = CameraSettings {
            drop_rate: 0.0,
            ..CameraSettings::default()
        };
        let (mut cam, mut vision) = setup(&s);
        let f = cam.capture(0.0, &Scene::default()).unwrap().unwrap();
        vision.calibrate(&f.image).unwrap();
        let discs = [
            ([120.0, 100.0], 6.0),
            ([132.0, 100.0], 6.0),
            ([126.0, 110.0], 6.0),
        ];
        for n in [2, 3] {
            let scene = Scene {
                robots: vec![Pose::new(30.0, 40.0, 0.0), Pose::new(250.0, 180.0, 0.0)],
                obstacles: discs[..n].to_vec(),
            };
            let f = cam.capture(0.0, &scene).unwrap().unwrap();
            let d = vision.detect(&f.image, 0.0).unwrap();
            assert_eq!(
                d.obstacles.len(),
                1,
                "{n} touching discs: {:?}",
                d.obstacles
            );
            let o = d.obstacles[0];
            for (c, r) in &discs[..n] {
                let far = distance(o.center, *c) + r;
                // within the rendering's half pixel (0.45 cm per pixel)
                assert!(far <= o.radius + 0.25, "{n} discs: {far} > {}", o.radius);
            }
            // and not much more than needed
            let need = discs[..n]
                .iter()
                .map(|(c, r)| distance(o.center, *c) + r)
                .fold(0.0, f64::max);
            assert!(o.radius < need + 1.0, "{} vs {need}", o.radius);
        }
    }

    #[test]
    fn tracker_coasts_over_gaps_and_keeps_identities() {
        let mut tr = Tracker::new(&VisionSettings::default(), 2);
        let det = |t: f64, a: Option<Pose>, b: Option<Pose>| Detections {
            time: t,
            robots: vec![a, b],
            obstacles: vec![],
        };
        let at = |t: f64| Pose::new(10.0 + 20.0 * t, 50.0, 0.0);
        let other = Pose::new(200.0, 100.0, 3.0);
        for k in 0..5 {
            let t = k as f64 / 15.0;
            tr.update(t, Some(&det(t, Some(at(t)), Some(other))));
        }
        // a dropped frame and a missed detection: the track coasts at 20 cm/s
        let t = 5.0 / 15.0;
        tr.update(t, None);
        assert_eq!(tr.status(0), TrackStatus::Coasting(1));
        let t = 6.0 / 15.0;
        tr.update(t, Some(&det(t, None, Some(other))));
        assert!(tr.pose(0, t).unwrap().distance(&at(t)) < 0.5);
        // a wrong detection far from the prediction is rejected, not taken
        let t = 7.0 / 15.0;
        let ev = tr.update(t, Some(&det(t, Some(other), Some(other))));
        assert_eq!(ev.rejected, vec![0]);
        let t = 8.0 / 15.0;
        tr.update(t, Some(&det(t, Some(at(t)), Some(other))));
        assert_eq!(tr.status(0), TrackStatus::Tracking);
        assert!(tr.pose(0, t).unwrap().distance(&at(t)) < 1e-9);
        // long silence loses the track; the next detection reacquires it
        let mut lost = false;
        for k in 9..20 {
            let t = k as f64 / 15.0;
            lost |= tr.update(t, Some(&det(t, None, Some(other)))).lost == vec![0];
        }
        assert!(lost && tr.pose(0, 1.4).is_none());
        let ev = tr.update(1.5, Some(&det(1.5, Some(at(1.5)), Some(other))));
        assert_eq!(ev.reacquired, vec![0]);
        assert!(tr.at_rest(1, 1.5, 0.4, 1.0) && !tr.at_rest(0, 1.5, 0.4, 1.0));
    }

    #[test]
    fn obstacles_are_confirmed_after_consecutive_frames() {
        let s = VisionSettings::default();
        let mut tr = Tracker::new(&s, 0);
        let frame = |t, obs: Vec<[f64; 2]>| Detections {
            time: t,
            robots: vec![],
            obstacles: obs
                .into_iter()
                .map(|c| ObstacleSeen {
                    center: c,
                    radius: 6.0,
                })
                .collect(),
        };
        let a = [50.0, 50.0];
        let b = [150.0, 80.0];
        let mut new = Vec::new();
        for k in 0..3 {
            // a speck of noise at a new place each frame never confirms
            let speck = [10.0 + 30.0 * k as f64, 200.0];
            new.extend(
                tr.update(k as f64, Some(&frame(k as f64, vec![a, speck])))
                    .new_obstacles,
            );
        }
        let centers = |tr: &Tracker| -> Vec<[f64; 2]> {
            tr.known_obstacles().iter().map(|o| o.center).collect()
        };
        assert_eq!(centers(&tr), vec![a]);
        assert_eq!(new.len(), 1);
        tr.update(3.0, Some(&frame(3.0, vec![[50.3, 49.8], b])));
        tr.update(4.0, None);
        tr.update(5.0, Some(&frame(5.0, vec![a, b])));
        let ev = tr.update(6.0, Some(&frame(6.0, vec![a, [150.2, 80.1]])));
        assert_eq!(ev.new_obstacles.len(), 1);
        let known = centers(&tr);
        assert_eq!(known.len(), 2);
        assert!(distance(known[1], b) < 0.2 && distance(known[0], a) < 0.2);
    }
}
