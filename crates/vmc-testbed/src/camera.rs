//! The overhead camera: a simulated renderer of RGB frames, and a source that
//! replays a folder of images.
//!
//! The simulated camera looks down on the arena through a projective map
//! (the arena's rectangle becomes a slightly keystoned quadrilateral, as for a
//! camera that is not exactly overhead). It draws the floor, four calibration
//! fiducials, the obstacles as discs and each robot as a disc of its colour
//! with a heading dot ahead of its center. Every pixel is rendered by mapping
//! its center back to the arena, so the discs are the true perspective images
//! of circles. Gaussian pixel noise is added; a share of frames can be
//! dropped; frames can be written to disk as PNG.

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geom::{Homography, Pose};
use crate::scenario::{Arena, ScenarioError, fraction, non_negative, positive, reject};

/// Errors of a camera.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CameraError {
    /// Reading or writing an image failed.
    #[error("{path}: {source}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What failed.
        source: image::ImageError,
    },
    /// A folder could not be listed.
    #[error("{path}: {source}")]
    Io {
        /// The folder.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// The camera's projection is singular.
    #[error("camera projection is singular (check camera.margin and camera.keystone)")]
    Projection,
}

/// Settings of the camera and of the markers it sees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraSettings {
    /// Image width (px). Default 640 (the dissertation's Logitech C250).
    pub width: u32,
    /// Image height (px). Default 480.
    pub height: u32,
    /// Frames per second; the loop runs one control step per frame. Default 15.
    pub frame_rate: f64,
    /// Standard deviation of the Gaussian pixel noise (8-bit levels). Default 6.
    pub noise: f64,
    /// Share of frames the camera fails to deliver, in `[0, 1)`. Default 0.02.
    pub drop_rate: f64,
    /// Border around the arena in the image, as a share of the image size.
    /// Default 0.05.
    pub margin: f64,
    /// Perspective: the arena's far (top) edge appears narrower by this share
    /// of the image width on each side. Default 0.03.
    pub keystone: f64,
    /// Floor colour. Default light grey.
    pub floor_color: [u8; 3],
    /// Colour of every robot's heading dot. Default yellow.
    pub heading_color: [u8; 3],
    /// Colour of the obstacles. Default dark blue.
    pub obstacle_color: [u8; 3],
    /// Colour of the calibration fiducials. Default magenta.
    pub fiducial_color: [u8; 3],
    /// Arena positions of the four calibration fiducials (cm), one near each
    /// corner. Default 6 cm inside each corner of the arena.
    pub fiducials: Option<Vec<[f64; 2]>>,
    /// Fiducial radius (cm). Default 3.
    pub fiducial_radius: f64,
    /// Heading dot: distance ahead of the robot's center (cm). Default 4.5.
    pub heading_offset: f64,
    /// Heading dot radius (cm). Default 3.
    pub heading_radius: f64,
    /// Seed of the pixel noise and the frame drops. Default 5.
    pub seed: u64,
}

impl Default for CameraSettings {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            frame_rate: 15.0,
            noise: 6.0,
            drop_rate: 0.02,
            margin: 0.05,
            keystone: 0.03,
            floor_color: [200, 200, 200],
            heading_color: [240, 220, 40],
            obstacle_color: [30, 40, 170],
            fiducial_color: [220, 40, 220],
            fiducials: None,
            fiducial_radius: 3.0,
            heading_offset: 4.5,
            heading_radius: 3.0,
            seed: 5,
        }
    }
}

impl CameraSettings {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Invalid`] naming `camera.<field>`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if !(16..=8192).contains(&self.width) {
            return reject("camera.width", "must be 16 to 8192 pixels");
        }
        if !(16..=8192).contains(&self.height) {
            return reject("camera.height", "must be 16 to 8192 pixels");
        }
        positive("camera.frame_rate", self.frame_rate)?;
        non_negative("camera.noise", self.noise)?;
        fraction("camera.drop_rate", self.drop_rate)?;
        fraction("camera.margin", self.margin)?;
        if self.margin >= 0.4 {
            return reject("camera.margin", "must be below 0.4");
        }
        fraction("camera.keystone", self.keystone)?;
        if self.keystone >= 0.2 {
            return reject("camera.keystone", "must be below 0.2");
        }
        positive("camera.fiducial_radius", self.fiducial_radius)?;
        non_negative("camera.heading_offset", self.heading_offset)?;
        positive("camera.heading_radius", self.heading_radius)?;
        if let Some(f) = &self.fiducials
            && f.len() != 4
        {
            return reject(
                "camera.fiducials",
                "needs exactly four points, one per corner",
            );
        }
        Ok(())
    }

    /// The fiducials' arena positions.
    pub fn fiducial_points(&self, arena: &Arena) -> Vec<[f64; 2]> {
        self.fiducials.clone().unwrap_or_else(|| {
            let (w, h, m) = (arena.width, arena.height, 6.0);
            vec![[m, m], [w - m, m], [w - m, h - m], [m, h - m]]
        })
    }

    /// The time between frames (s).
    pub fn period(&self) -> f64 {
        1.0 / self.frame_rate
    }
}

/// A camera frame.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Frame number.
    pub index: u64,
    /// Loop time it was taken at (s).
    pub time: f64,
    /// The picture.
    pub image: RgbImage,
}

/// What a simulated camera sees: the true robot poses and the visible obstacles.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// Robot poses, in robot order (their colours come from the camera's setup).
    pub robots: Vec<Pose>,
    /// Visible obstacles: center and radius (cm).
    pub obstacles: Vec<([f64; 2], f64)>,
}

/// A source of frames.
pub trait Camera {
    /// The frame at loop time `t`, or `None` when none is delivered (a dropped
    /// frame, or the end of a recording). A simulated camera renders `scene`;
    /// a real one ignores it.
    ///
    /// # Errors
    ///
    /// [`CameraError`] if a frame cannot be read or written.
    fn capture(&mut self, t: f64, scene: &Scene) -> Result<Option<Frame>, CameraError>;
}

/// The renderer of simulated frames.
#[derive(Debug)]
pub struct SimCamera {
    settings: CameraSettings,
    robot_colors: Vec<[u8; 3]>,
    robot_radius: f64,
    fiducials: Vec<[f64; 2]>,
    /// Arena (cm) → pixel, and its inverse.
    to_pixel: Homography,
    to_arena: Homography,
    noise: Vec<i16>,
    rng: SmallRng,
    index: u64,
    dump: Option<PathBuf>,
}

impl SimCamera {
    /// A camera over `arena` seeing robots of `robot_colors` with body radius
    /// `robot_radius`.
    ///
    /// # Errors
    ///
    /// [`CameraError::Projection`] if the projection is singular.
    pub fn new(
        settings: &CameraSettings,
        arena: &Arena,
        robot_colors: Vec<[u8; 3]>,
        robot_radius: f64,
    ) -> Result<Self, CameraError> {
        let (w, h) = (f64::from(settings.width), f64::from(settings.height));
        let (mu, mv) = (settings.margin * w, settings.margin * h);
        let k = settings.keystone * w;
        // Arena corners (x right, y up) to image corners (u right, v down).
        let from = [
            [0.0, 0.0],
            [arena.width, 0.0],
            [arena.width, arena.height],
            [0.0, arena.height],
        ];
        let to = [
            [mu, h - mv],
            [w - mu, h - mv],
            [w - mu - k, mv],
            [mu + k, mv],
        ];
        let to_pixel = Homography::fit(&from, &to).map_err(|_| CameraError::Projection)?;
        let to_arena = to_pixel.inverse().ok_or(CameraError::Projection)?;
        let mut rng = SmallRng::seed_from_u64(settings.seed);
        // A table of noise samples, read at random offsets: far cheaper than a
        // normal draw per channel, and indistinguishable for segmentation.
        let normal = Normal::new(0.0, settings.noise).map_err(|_| CameraError::Projection)?;
        let noise = (0..65_536)
            .map(|_| normal.sample(&mut rng).round().clamp(-255.0, 255.0) as i16)
            .collect();
        Ok(Self {
            settings: settings.clone(),
            robot_colors,
            robot_radius,
            fiducials: settings.fiducial_points(arena),
            to_pixel,
            to_arena,
            noise,
            rng,
            index: 0,
            dump: None,
        })
    }

    /// Writes every delivered frame to `dir` as `frame_NNNNN.png`.
    ///
    /// # Errors
    ///
    /// [`CameraError::Io`] if the folder cannot be created.
    pub fn dump_to(&mut self, dir: &Path) -> Result<(), CameraError> {
        std::fs::create_dir_all(dir).map_err(|source| CameraError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        self.dump = Some(dir.to_path_buf());
        Ok(())
    }

    /// The true arena → pixel map (for tests; the vision calibrates its own).
    pub fn projection(&self) -> &Homography {
        &self.to_pixel
    }

    /// Renders the scene without noise.
    pub fn render_clean(&self, scene: &Scene) -> RgbImage {
        let s = &self.settings;
        let mut img = RgbImage::from_pixel(s.width, s.height, Rgb(s.floor_color));
        for f in &self.fiducials {
            self.disc(&mut img, *f, s.fiducial_radius, s.fiducial_color);
        }
        for (c, r) in &scene.obstacles {
            self.disc(&mut img, *c, *r, s.obstacle_color);
        }
        for (i, p) in scene.robots.iter().enumerate() {
            let color = self.robot_colors.get(i).copied().unwrap_or([0, 0, 0]);
            self.disc(&mut img, p.position(), self.robot_radius, color);
            let dot = [
                p.x + s.heading_offset * p.theta.cos(),
                p.y + s.heading_offset * p.theta.sin(),
            ];
            self.disc(&mut img, dot, s.heading_radius, s.heading_color);
        }
        img
    }

    /// Fills the perspective image of the disc `(center, radius)`.
    fn disc(&self, img: &mut RgbImage, center: [f64; 2], radius: f64, color: [u8; 3]) {
        let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for (dx, dy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let p = self
                .to_pixel
                .apply([center[0] + dx * radius, center[1] + dy * radius]);
            u0 = u0.min(p[0]);
            v0 = v0.min(p[1]);
            u1 = u1.max(p[0]);
            v1 = v1.max(p[1]);
        }
        let (w, h) = (img.width() as f64, img.height() as f64);
        let clamp = |v: f64, hi: f64| v.floor().clamp(0.0, hi) as u32;
        let r2 = radius * radius;
        for v in clamp(v0, h - 1.0)..=clamp(v1, h - 1.0) {
            for u in clamp(u0, w - 1.0)..=clamp(u1, w - 1.0) {
                let a = self
                    .to_arena
                    .apply([f64::from(u) + 0.5, f64::from(v) + 0.5]);
                let (dx, dy) = (a[0] - center[0], a[1] - center[1]);
                if dx * dx + dy * dy <= r2 {
                    img.put_pixel(u, v, Rgb(color));
                }
            }
        }
    }

    fn add_noise(&mut self, img: &mut RgbImage) {
        if self.settings.noise == 0.0 {
            return;
        }
        let n = self.noise.len();
        let mut k: usize = self.rng.random_range(0..n);
        let stride = 1 + 2 * self.rng.random_range(0..n / 2);
        for px in img.as_mut() {
            k = (k + stride) % n;
            *px = (i16::from(*px) + self.noise[k]).clamp(0, 255) as u8;
        }
    }
}

impl Camera for SimCamera {
    fn capture(&mut self, t: f64, scene: &Scene) -> Result<Option<Frame>, CameraError> {
        let index = self.index;
        self.index += 1;
        if self.settings.drop_rate > 0.0 && self.rng.random::<f64>() < self.settings.drop_rate {
            return Ok(None);
        }
        let mut image = self.render_clean(scene);
        self.add_noise(&mut image);
        if let Some(dir) = &self.dump {
            let path = dir.join(format!("frame_{index:05}.png"));
            image
                .save(&path)
                .map_err(|source| CameraError::Image { path, source })?;
        }
        Ok(Some(Frame {
            index,
            time: t,
            image,
        }))
    }
}

/// Frames from a folder of PNG images, in file-name order, one per call.
#[derive(Debug)]
pub struct FolderCamera {
    files: Vec<PathBuf>,
    next: usize,
}

impl FolderCamera {
    /// The PNG files of `dir`.
    ///
    /// # Errors
    ///
    /// [`CameraError::Io`] if the folder cannot be read.
    pub fn open(dir: &Path) -> Result<Self, CameraError> {
        let io = |source| CameraError::Io {
            path: dir.to_path_buf(),
            source,
        };
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(io)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
            .collect();
        files.sort();
        Ok(Self { files, next: 0 })
    }

    /// Number of frames in the folder.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    /// Whether the folder has no frames.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }
}

impl Camera for FolderCamera {
    fn capture(&mut self, t: f64, _scene: &Scene) -> Result<Option<Frame>, CameraError> {
        let Some(path) = self.files.get(self.next) else {
            return Ok(None);
        };
        let index = self.next as u64;
        self.next += 1;
        let image = image::open(path)
            .map_err(|source| CameraError::Image {
                path: path.clone(),
                source,
            })?
            .to_rgb8();
        Ok(Some(Frame {
            index,
            time: t,
            image,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discs_land_where_the_projection_puts_them() {
        let s = CameraSettings {
            noise: 0.0,
            drop_rate: 0.0,
            ..CameraSettings::default()
        };
        let arena = Arena::default();
        let mut cam = SimCamera::new(&s, &arena, vec![[200, 30, 30]], 8.8).unwrap();
        let scene = Scene {
            robots: vec![Pose::new(140.0, 105.0, 0.0)],
            obstacles: vec![([50.0, 50.0], 6.0)],
        };
        let f = cam.capture(0.0, &scene).unwrap().unwrap();
        let p = cam.projection().apply([140.0, 105.0]);
        assert_eq!(f.image.get_pixel(p[0] as u32, p[1] as u32).0, [200, 30, 30]);
        let q = cam.projection().apply([50.0, 50.0]);
        assert_eq!(
            f.image.get_pixel(q[0] as u32, q[1] as u32).0,
            s.obstacle_color
        );
        // the heading dot is ahead (+x) of the center
        let d = cam.projection().apply([144.5, 105.0]);
        assert_eq!(
            f.image.get_pixel(d[0] as u32, d[1] as u32).0,
            s.heading_color
        );
        // arena y up is image v down
        assert!(cam.projection().apply([0.0, 200.0])[1] < cam.projection().apply([0.0, 10.0])[1]);
    }

    #[test]
    fn noise_and_drops_are_seeded() {
        let s = CameraSettings {
            drop_rate: 0.3,
            width: 64,
            height: 48,
            ..CameraSettings::default()
        };
        let arena = Arena::default();
        let run = || {
            let mut cam = SimCamera::new(&s, &arena, vec![], 8.8).unwrap();
            (0..40)
                .map(|_| {
                    cam.capture(0.0, &Scene::default())
                        .unwrap()
                        .map(|f| f.image.into_raw())
                })
                .collect::<Vec<_>>()
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b);
        let dropped = a.iter().filter(|f| f.is_none()).count();
        assert!((4..=20).contains(&dropped), "{dropped}");
        // the noise has the requested spread around the clean picture
        let cam = SimCamera::new(&s, &arena, vec![], 8.8).unwrap();
        let clean = cam.render_clean(&Scene::default()).into_raw();
        let f = a.iter().flatten().next().unwrap();
        let var = f
            .iter()
            .zip(&clean)
            .map(|(&v, &c)| (f64::from(v) - f64::from(c)).powi(2))
            .sum::<f64>()
            / f.len() as f64;
        assert!((var.sqrt() - s.noise).abs() < 0.3, "{}", var.sqrt());
    }
}
